"""Command lines: clear one-line errors on bad input, and the camera report on real data."""
import subprocess
import sys

import pytest

from bedlamcc.cli import main as bedlamcc_main
from blade.cli import main as blade_main
from tests.helpers import requires_bpy


def test_misspelt_override_is_one_clear_line(capsys, tmp_path):
    code = bedlamcc_main(["generate", "--config", "quickstart", "--out", str(tmp_path / "d"),
                          "--set", "render.sampels=4"])
    err = capsys.readouterr().err
    assert code == 2
    assert "did you mean 'render.samples'" in err and "Traceback" not in err


def test_verify_of_a_non_dataset_fails_cleanly(capsys, tmp_path):
    assert bedlamcc_main(["verify", str(tmp_path)]) == 1
    assert "manifest.json not found" in capsys.readouterr().out


def test_solve_camera_rejects_an_unknown_tz_source(capsys, tmp_path):
    code = blade_main(["solve-camera", "--data", str(tmp_path), "--tz", "oracle"])
    assert code == 2
    assert "neither gt, noisy:SIGMA nor a checkpoint" in capsys.readouterr().err


def test_console_scripts_answer_help():
    for module in ("bedlamcc.cli", "blade.cli"):
        result = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True)
        assert result.returncode == 0 and "usage" in result.stdout


@pytest.mark.render
@requires_bpy
def test_solve_camera_writes_its_report(tiny_dataset, tmp_path, capsys):
    out = tmp_path / "camera"
    assert blade_main(["solve-camera", "--data", str(tiny_dataset), "--split", "test", "--tz", "noisy:0.1",
                       "--limit", "2", "--out", str(out)]) == 0
    text = (out / "camera_report.md").read_text()
    for method in ("blade", "f5000", "zolly", "cliff"):
        assert f"| {method} |" in text
    assert (out / "camera_overlays.png").is_file()
