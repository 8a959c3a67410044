"""``make demo``: the main job on the embedded quickstart preset, end to end.

generate a small dataset -> verify -> stats -> preview -> train F^Tz and F^pose briefly (to
show training) -> evaluate F^Tz -> solve cameras on the test split -> the whole pipeline
(``blade evaluate``) with the shipped default models (``blade/models/default``; the briefly
trained ones where none are shipped) -> ``blade predict`` on a real photograph (scikit-image's
astronaut, MediaPipe's person mask) -> ``report.md`` with pictures and the evaluation's
``index.html``. Every step resumes: re-running after an interruption skips what is complete
(shards, checkpoints, scored images).

    python -m blade.demo --out out/demo [--train-steps 300] [--pose-steps 60]
"""
from __future__ import annotations

import argparse
import itertools
from pathlib import Path

from bedlamcc.config.dataset import load_config
from bedlamcc.generation import generate
from bedlamcc.inspect.preview import write_preview
from bedlamcc.inspect.stats import dataset_stats
from bedlamcc.inspect.verify import verify_dataset
from bedlamcc.shards import iter_samples, load_topology
from blade.camera.evaluate import solve_dataset, write_report
from blade.evaluation.pipeline import evaluate
from blade.models.default import DEFAULT_DIR
from blade.pose.train import train_pose
from blade.report import ReportWriter, demote_headings
from blade.training.checkpoint import latest_checkpoint
from blade.tz.evaluate import eval_tz
from blade.tz.train import train_tz
from blade.wild.run import predict_photos


def step(title: str) -> None:
    print(f"\n== {title}", flush=True)


def run_demo(out: Path, train_steps: int, camera_samples: int, pose_steps: int = 60,
             eval_samples: int = 8) -> Path:
    data = out / "data"
    step("generate the quickstart dataset (Blender Cycles)")
    print(generate(load_config("quickstart"), data).text())
    step("verify")
    report = verify_dataset(data, mask_every=1)
    print(report.text())
    (out / "verify.txt").write_text(report.text() + "\n")
    step("stats")
    print(dataset_stats(data, out / "stats").text())
    step("preview")
    write_preview(data, out / "preview.png", split="test", count=12)
    step(f"train F^Tz ({train_steps} steps, CPU preset)")
    checkpoint = train_tz("tz-cpu", data, out / "tz_run",
                          overrides=[f"steps={train_steps}", f"checkpoint_every={max(1, train_steps // 3)}",
                                     f"optim.warmup_steps={max(1, train_steps // 10)}"]).checkpoint
    step("evaluate F^Tz on the test split")
    eval_tz(checkpoint, data, split="test", out_dir=out / "eval_tz")
    step("solve cameras on the test split (GT mesh, GT Tz, rendered mask)")
    topology = load_topology(data)
    results = solve_dataset(itertools.islice(iter_samples(data, "test"), camera_samples),
                            topology["faces"], topology["vertex_part"], tz_source="gt")
    write_report(results, out / "camera")
    step(f"train F^pose ({pose_steps} steps of the base stage, CPU preset)")
    train_pose("pose-cpu", data, out / "pose_run",
               overrides=[f"steps={pose_steps}", f"checkpoint_every={pose_steps}",
                          f"optim.warmup_steps={max(1, pose_steps // 10)}"])
    pose_checkpoint = latest_checkpoint(out / "pose_run")
    models = demo_models(checkpoint, pose_checkpoint)
    step(f"the whole pipeline on {eval_samples} test images ({models['which']} models)")
    evaluate(data, out / "evaluate", split="test", tz=str(models["tz"]), pose=str(models["pose"]),
             limit=eval_samples)
    step("a real photograph: blade predict on scikit-image's astronaut")
    photo_note = predict_astronaut(out / "predict", models)
    path = write_summary(out, report, models["which"], photo_note)
    print(f"\nreport: {path}")
    return path


def demo_models(tz_checkpoint: Path, pose_checkpoint: Path) -> dict:
    """The shipped default checkpoints when the package has them, else the demo's own."""
    shipped = {name: DEFAULT_DIR / f"{name}.pt" for name in ("tz", "pose")}
    if all(path.is_file() for path in shipped.values()):
        return {**shipped, "which": "the shipped default"}
    return {"tz": tz_checkpoint, "pose": pose_checkpoint, "which": "the briefly trained demo"}


def predict_astronaut(out: Path, models: dict) -> str:
    """``blade predict`` on the astronaut photo; the report's paragraph (or why it was skipped)."""
    try:
        from PIL import Image
        from skimage import data as skimage_data

        from blade.wild.person_mask import MediaPipeSegmenter  # noqa: F401  (the wild extra)
    except ImportError as missing:
        return f"Skipped: {missing.name} is not installed (`pip install '.[wild,dev]'`)."

    out.mkdir(parents=True, exist_ok=True)
    Image.fromarray(skimage_data.astronaut()).save(out / "astronaut.png")
    code = predict_photos([str(out / "astronaut.png")], out, tz=str(models["tz"]), pose=str(models["pose"]))
    if code:
        return "blade predict failed on the astronaut (see the console)."
    import json

    result = json.loads((out / "astronaut.json").read_text())
    return (f"Tz {result['tz']:.2f} m ({result['tz_source']}), f {result['f_px']:.0f} px, body from "
            f"{result['pose_source']}, silhouette IoU {result['mask_iou_percent']:.1f} % against MediaPipe's "
            f"mask; the overlay's right panel shows the mesh from the side.\n\n"
            "![astronaut](predict/astronaut_overlay.png)")


def write_summary(out: Path, verify_report, which_models: str = "", photo_note: str = "") -> Path:
    """report.md: links and pictures of every step."""
    camera_md = demote_headings((out / "camera" / "camera_report.md").read_text(), 2)
    tz_md = demote_headings((out / "eval_tz" / "tz_eval.md").read_text(), 2)
    evaluate_md = demote_headings((out / "evaluate" / "table.md").read_text(), 2)
    text = f"""# bedlamcc + BLADE demo report

Quickstart preset (`configs/quickstart.yaml`), rendered with Blender Cycles on this machine.

## Dataset

```
{verify_report.text()}
```

![preview](preview.png)

![Tz CDF](stats/tz_cdf.png)

![distributions](stats/distributions.png)

## F^Tz

Brief CPU training: numbers from so few samples and steps are a smoke test.

{tz_md}

![Tz scatter](eval_tz/tz_scatter.png)

## Camera solver

{camera_md}

![overlays](camera/camera_overlays.png)

## The whole pipeline (`blade evaluate`)

F^Tz, F^pose and the camera solver on the test images, with {which_models} models; the full
page with every plot: [evaluate/index.html](evaluate/index.html).

{evaluate_md}

![evaluation overlays](evaluate/overlays.png)

## A real photograph (`blade predict`)

scikit-image's astronaut with {which_models} models: {photo_note}
"""
    return ReportWriter(out).markdown("report.md", text)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/demo")
    parser.add_argument("--train-steps", type=int, default=300)
    parser.add_argument("--camera-samples", type=int, default=8)
    parser.add_argument("--pose-steps", type=int, default=60)
    parser.add_argument("--eval-samples", type=int, default=8)
    args = parser.parse_args(argv)
    run_demo(Path(args.out), args.train_steps, args.camera_samples, args.pose_steps, args.eval_samples)


if __name__ == "__main__":
    main()
