"""What a user meets first: help texts, `bedlamcc config`, the plan and estimate of a run
(`generate --dry-run`), growing a dataset, and a quiet `generate`."""
import argparse
import subprocess
import sys
import tarfile

import pytest
import yaml

from bedlamcc.cli import build_parser
from bedlamcc.cli import main as bedlamcc_main
from bedlamcc.config.dataset import DatasetConfig, load_config
from bedlamcc.errors import ConfigError
from bedlamcc.estimate import RenderRate, estimate_line, extrapolate, first_shard_announcer, quick_sizes
from bedlamcc.plan import plan_text
from tests.helpers import requires_bpy

TINY = ["render.resolution=[64, 64]", "render.samples=2", "camera.distance.far=[1.2, 3.0]"]


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_option_of_every_command_has_help_and_shows_its_default(capsys):
    for name, command in subcommands(build_parser()).items():
        for action in command._actions:
            assert action.help, f"bedlamcc {name} {action.option_strings or action.dest} has no help"
        with pytest.raises(SystemExit):
            build_parser().parse_args([name, "--help"])
        out = capsys.readouterr().out
        assert "(default: None)" not in out
    with pytest.raises(SystemExit):
        build_parser().parse_args(["generate", "--help"])
    out = capsys.readouterr().out
    assert "(default: 1)" in out and "(default: local)" in out and "released-code" in out
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--version"])
    assert capsys.readouterr().out.startswith("bedlamcc ")


def test_config_prints_every_key_commented_and_loads_back(capsys, tmp_path):
    assert bedlamcc_main(["config", "paper", "--set", "render.samples=16"]) == 0
    text = capsys.readouterr().out
    path = tmp_path / "resolved.yaml"
    path.write_text(text)
    assert load_config(path) == load_config("paper", ["render.samples=16"])
    lines = text.splitlines()
    keys = [i for i, line in enumerate(lines) if not line.lstrip().startswith("#")]
    uncommented = [lines[i] for i in keys if not lines[i - 1].lstrip().startswith("#")]
    assert uncommented == [], uncommented
    assert "# Cycles samples per pixel" in text and "samples: 16" in text
    assert "# near band, metres" in text


def test_config_of_an_unknown_preset_is_one_line(capsys):
    assert bedlamcc_main(["config", "papper"]) == 2
    assert "unknown preset 'papper'" in capsys.readouterr().err


def test_paper_estimate_says_worker_days_and_terabytes():
    """The paper preset's measured rate (512², 64 spp: 22.9 s, ~490 KB per sample)."""
    line = estimate_line(2_000_000, RenderRate(22.9, 490e3, 2, "measured"), workers=100)
    assert "530 worker-days" in line and "980 GB" in line and "5.3 days on 100 workers" in line


def test_the_quick_measurement_renders_two_smaller_sizes_and_extrapolates_in_pixels():
    assert quick_sizes([512, 512]) == [(64, 64), (128, 128)]
    assert quick_sizes([1280, 720]) == [(160, 90), (320, 180)]  # the aspect ratio kept
    assert quick_sizes([64, 64]) == [(16, 16), (32, 32)]  # small images: still two distinct sizes
    rows = [{"pixels": 64 * 64, "wall_s": 0.2}, {"pixels": 128 * 128, "wall_s": 0.5}]
    assert extrapolate(rows, "wall_s", 512 * 512) == pytest.approx(0.1 + 0.3 / (128**2 - 64**2) * 512**2)
    noisy = [{"pixels": 100, "wall_s": 0.5}, {"pixels": 400, "wall_s": 0.4}]  # noise, not a law
    assert extrapolate(noisy, "wall_s", 10_000) == pytest.approx(0.5)


def test_plan_lists_splits_shards_and_render_settings(tmp_path):
    text = plan_text(load_config("paper"), tmp_path / "new")
    assert "2,000,000 in 4,000 shard(s) of 500" in text
    assert "train 1,800,000, val 100,000, test 100,000" in text
    assert "512x512 px, 16 samples per pixel" in text and "device auto" in text
    assert "new folder" in text and not (tmp_path / "new").exists()


def test_a_large_run_announces_its_estimate_after_the_first_shard_only(tmp_path):
    (tmp_path / "shards").mkdir()
    (tmp_path / "shards" / "shard-000000.tar").write_bytes(b"x" * 50_000)
    record = {"path": "shards/shard-000000.tar", "count": 100, "timing": {"wall_s": 50.0}}
    said = []
    announce = first_shard_announcer(5000, tmp_path, 2, said.append)
    announce(record)
    announce(record)
    assert len(said) == 1 and "5,000 samples: 0.5 s/sample" in said[0] and "2.5 MB" in said[0]
    small = []
    first_shard_announcer(1000, tmp_path, 1, small.append)(record)
    assert small == []


def shard_bytes(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "shards").glob("shard-*.tar"))}


@pytest.mark.render
@requires_bpy
def test_a_grown_dataset_equals_a_fresh_one_and_shrinking_is_refused(tmp_path):
    from bedlamcc.generation import generate

    base = ["shard_size=5", *TINY]
    grown, fresh = tmp_path / "grown", tmp_path / "fresh"
    generate(load_config("quickstart", ["num_samples=8", *base]), grown, show_progress=False)
    old = shard_bytes(grown)
    summary = generate(load_config("quickstart", ["num_samples=12", *base]), grown, show_progress=False)
    assert summary.samples_rendered == 7 and summary.manifest is not None  # 5 redone + 2 new
    assert "grew the dataset from 8 to 12 samples" in summary.text()
    assert "shard-000001 (the old plan's last, partial shard) redone" in summary.text()
    generate(load_config("quickstart", ["num_samples=12", *base]), fresh, show_progress=False)
    assert shard_bytes(grown) == shard_bytes(fresh)
    assert shard_bytes(grown)["shard-000000.tar"] == old["shard-000000.tar"]
    with tarfile.open(grown / "shards" / "shard-000002.tar") as tar:
        assert len(tar.getnames()) == 2 * 5
    with pytest.raises(ConfigError, match="Shrinking is not supported"):
        generate(load_config("quickstart", ["num_samples=10", *base]), grown, show_progress=False)
    with pytest.raises(ConfigError, match="different config"):
        generate(load_config("quickstart", ["num_samples=14", "seed=1", *base]), grown,
                 show_progress=False)


@pytest.mark.render
@requires_bpy
def test_quiet_generate_prints_only_the_summary_and_dry_run_renders_nothing(tmp_path):
    out = tmp_path / "data"
    args = [sys.executable, "-m", "bedlamcc.cli", "generate", "--config", "quickstart", "--out",
            str(out), "--num-samples", "3", "--set", "shard_size=2", *sum((["--set", s] for s in TINY), [])]
    result = subprocess.run([*args, "--quiet"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert [line.split(" ")[0] for line in lines] == ["rendered", "samples", "manifest:"], result.stdout
    dry = subprocess.run([*args, "--num-samples", "30", "--dry-run", "--workers", "3"],
                         capture_output=True, text=True)
    assert dry.returncode == 0, dry.stderr
    assert "Warp" not in dry.stdout and "1 of 15 shards complete (grown from 3 samples); 14 to render" in dry.stdout
    assert "estimate for 30 samples" in dry.stdout and "measured render used device CPU" in dry.stdout
    assert "extrapolated from 2 samples timed at 16x16 and 32x32 px" in dry.stdout
    assert "on 3 workers with their own cores" in dry.stdout
    assert DatasetConfig.model_validate(yaml.safe_load((out / "dataset.yaml").read_text())).num_samples == 3
