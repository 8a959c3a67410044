"""The whole demo, end to end (slow: `make test-all` or `pytest -m slow`)."""
import pytest

from tests.helpers import requires_bpy


@pytest.mark.slow
@requires_bpy
def test_demo_writes_a_report_with_its_pictures(tmp_path):
    from blade.demo import run_demo

    report = run_demo(tmp_path, train_steps=5, camera_samples=2, pose_steps=3, eval_samples=2)
    text = report.read_text()
    assert "Camera solving" in text and "F^Tz on split `test`" in text
    assert "The whole pipeline" in text and "evaluate/index.html" in text
    for picture in ("preview.png", "stats/tz_cdf.png", "eval_tz/tz_scatter.png", "camera/camera_overlays.png",
                    "evaluate/index.html", "evaluate/overlays.png", "predict/astronaut_overlay.png"):
        assert (tmp_path / picture).stat().st_size > 1000, picture
    assert "A real photograph" in text and "the shipped default models" in text
