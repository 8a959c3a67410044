"""``blade evaluate`` end to end on a real tiny render with tiny trained networks: the oracle
rows are exact, the report is complete and its page loads, an interrupted run resumes, and bad
input is one line."""
import html.parser
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from blade.cli import main as blade_main
from tests.helpers import built_once, requires_bpy

pytestmark = [pytest.mark.render, requires_bpy]


@pytest.fixture(scope="module")
def report(tiny_dataset, tiny_models, tmp_path_factory):
    def evaluate(folder):
        assert blade_main(["evaluate", "--data", str(tiny_dataset), "--split", "test", "--tz",
                           str(tiny_models["tz"]), "--pose", str(tiny_models["pose"]), "--base-pose",
                           str(tiny_models["base"]), "--out", str(folder / "report"), "--limit", "2"]) == 0

    return built_once(tmp_path_factory, "evaluation", evaluate) / "report"


def summary_of(out: Path) -> dict:
    return json.loads((out / "results.json").read_text())["summary"]


def test_every_row_is_scored_and_the_oracles_are_exact(report):
    summary = summary_of(report)
    assert list(summary)[:2] == ["BLADE", "BLADE with the base F^pose (no Tz)"]
    solver_only = summary["oracle: GT Tz, pose and shape (solver only)"]["all"]
    assert solver_only["E_Tz"]["mean"] == 0 and solver_only["E_1/Tz"]["mean"] == 0
    assert solver_only["MPJPE"]["mean"] < 1e-6 and solver_only["PVE"]["mean"] < 1e-6
    assert solver_only["mIoU"]["mean"] > 95 and solver_only["E_f"]["mean"] < 5
    assert summary["oracle: GT pose and shape"]["all"]["PA-MPJPE"]["mean"] < 1e-6
    assert summary["oracle: GT Tz"]["all"]["E_Tz"]["mean"] == 0
    rows = json.loads((report / "results.json").read_text())["rows"]
    assert len(rows) == 2 * len(summary)


class _Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.tables = [], 0

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs)["src"])
        self.tables += tag == "table"


def test_the_report_is_complete_and_its_page_embeds_every_figure(report):
    import base64

    for name in ("table.md", "results.json", "summary.csv", "metric_vs_tz.png", "distributions.png",
                 "overlays.png", "index.html"):
        assert (report / name).stat().st_size > 0, name
    text = (report / "table.md").read_text()
    assert "paper: BLADE (Unreal Bedlam-cc)" in text and "## Per depth band" in text
    page = _Page()
    page.feed((report / "index.html").read_text())
    assert page.tables >= 3 and len(page.images) == 3
    for src in page.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_interrupted_evaluation_continues_where_it_stopped(report, tiny_dataset, tiny_models,
                                                             tmp_path, monkeypatch):
    from blade.evaluation import pipeline

    copy = tmp_path / "report"
    shutil.copytree(report, copy)
    lines = (copy / "results.jsonl").read_text().splitlines()
    (copy / "results.jsonl").write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # killed mid-write
    scored = []
    real = pipeline.score_case
    monkeypatch.setattr(pipeline, "score_case", lambda job: scored.append(job[0].key) or real(job))
    pipeline.evaluate(tiny_dataset, copy, split="test", tz=str(tiny_models["tz"]),
                      pose=str(tiny_models["pose"]), base_pose=str(tiny_models["base"]), limit=2,
                      show_progress=False)
    assert scored == [json.loads(lines[1])["key"]]
    assert summary_of(copy)["BLADE"]["all"]["E_Tz"] == summary_of(report)["BLADE"]["all"]["E_Tz"]


def one_line_error(capsys, argv) -> str:
    code = blade_main(argv)
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


def test_bad_input_is_one_line(capsys, tiny_dataset, tiny_models, tmp_path):
    base = ["evaluate", "--data", str(tiny_dataset), "--out", str(tmp_path / "r")]
    tz, pose = str(tiny_models["tz"]), str(tiny_models["pose"])
    assert "no 'val' samples" in one_line_error(capsys, base + ["--split", "val", "--tz", tz, "--pose", pose])
    assert "is a 'tz' checkpoint" in one_line_error(capsys, base + ["--tz", tz, "--pose", tz])
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"\x00not a checkpoint")
    assert "garbage.pt" in one_line_error(capsys, base + ["--tz", str(garbage), "--pose", pose])
    assert "noisy:S" in one_line_error(capsys, base + ["--tz", "noisy:-1", "--pose", pose])


def test_mediapipe_masks_replace_the_rendered_ones_and_are_scored_against_them(tiny_dataset, tiny_models,
                                                                               tmp_path):
    pytest.importorskip("mediapipe")
    out = tmp_path / "mp"
    assert blade_main(["evaluate", "--data", str(tiny_dataset), "--split", "test", "--tz",
                       str(tiny_models["tz"]), "--pose", "gt", "--out", str(out), "--limit", "2",
                       "--mask", "mediapipe"]) == 0
    rows = json.loads((out / "results.json").read_text())["rows"]
    ious = {r["key"]: r["mask_IoU"] for r in rows}
    assert len(ious) == 2 and all(0 <= v <= 100 for v in ious.values())
    assert any(v < 100 for v in ious.values())  # MediaPipe's mask is never the rendered one exactly
    assert "Person masks from mediapipe" in (out / "table.md").read_text()
    assert json.loads((out / "evaluation.json").read_text())["mask"] == "mediapipe"


def test_a_lifter_is_scored_on_the_label_joints_like_any_pose_network(tiny_dataset, tiny_models, tmp_path):
    out = tmp_path / "lifter"
    assert blade_main(["evaluate", "--data", str(tiny_dataset), "--split", "test", "--tz", "gt",
                       "--pose", str(tiny_models["lifter"]), "--base-pose", str(tiny_models["lifter_base"]),
                       "--joints", "gt", "--out", str(out), "--limit", "2"]) == 0
    summary = summary_of(out)
    lifter, oracle = summary["BLADE"]["all"], summary["oracle: GT pose and shape"]["all"]
    assert lifter["PA-MPJPE"]["mean"] > 1.0 and oracle["PA-MPJPE"]["mean"] < 1e-6
    # the control lifter two steps from its zero connections is (nearly) its base
    base = summary["BLADE with the base F^pose (no Tz)"]["all"]
    assert abs(lifter["PA-MPJPE"]["mean"] - base["PA-MPJPE"]["mean"]) < 5.0
    assert json.loads((out / "evaluation.json").read_text()).get("joints", "gt") == "gt"


def test_a_pose_network_of_another_body_model_is_one_line(capsys, tiny_dataset, tiny_models, smplx_model,
                                                         tmp_path):
    from blade.data.sources import MemorySource
    from blade.pose.train import train_pose
    from tests.helpers import synthetic_body_sample

    source = MemorySource([[synthetic_body_sample(smplx_model, i) for i in range(4)]])
    smplx_pose = train_pose("pose-tiny", None, tmp_path / "smplx", ["steps=1"], source=source,
                            body_model=smplx_model).checkpoint
    capsys.readouterr()  # the training's progress bar
    err = one_line_error(capsys, ["evaluate", "--data", str(tiny_dataset), "--out", str(tmp_path / "r"),
                                  "--tz", str(tiny_models["tz"]), "--pose", str(smplx_pose)])
    assert "predicts 'smplx' bodies, but the dataset is rendered with 'anny'" in err
    assert not (tmp_path / "r" / "table.md").exists()  # no partial report presented as complete


def test_other_arguments_are_refused_in_the_same_report_folder(capsys, report, tiny_dataset, tiny_models, tmp_path):
    shutil.copytree(report, tmp_path / "report")  # the shared report is never written into
    err = one_line_error(capsys, ["evaluate", "--data", str(tiny_dataset), "--out", str(tmp_path / "report"),
                                  "--tz", "gt", "--pose", str(tiny_models["pose"]), "--limit", "2"])
    assert "other arguments" in err


@pytest.mark.slow
def test_the_page_loads_in_a_real_browser_without_broken_images(report, tmp_path):
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("no chromium installed (apt-get install chromium)")
    probe = ("<script>window.onload=()=>{const bad=[...document.images].filter(i=>!i.complete||"
             "i.naturalWidth===0).length;document.title='broken:'+bad+' of '+document.images.length}</script>")
    page = tmp_path / "page.html"
    page.write_text((report / "index.html").read_text().replace("</body>", probe + "</body>"))
    result = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom",
                             page.as_uri()], capture_output=True, text=True, timeout=120)
    assert "<title>broken:0 of 3</title>" in result.stdout, result.stdout[-500:]
