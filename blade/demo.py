"""``make demo``: the main job on the embedded quickstart preset, end to end.

generate a small dataset -> verify -> stats -> preview -> train F^Tz briefly -> evaluate it ->
solve cameras on the test split -> ``report.md`` with pictures. Every step resumes: re-running
after an interruption skips what is complete (shards, checkpoints).

    python -m blade.demo --out out/demo [--train-steps 300]
"""
from __future__ import annotations

import argparse
import itertools
from pathlib import Path

from bedlamcc.config import load_config
from bedlamcc.generate import generate
from bedlamcc.preview import write_preview
from bedlamcc.shards import iter_samples, load_topology
from bedlamcc.stats import dataset_stats
from bedlamcc.verify import verify_dataset
from blade.eval_tz import eval_tz
from blade.report import ReportWriter, demote_headings
from blade.solve_camera import solve_dataset, write_report
from blade.train_tz import train_tz


def step(title: str) -> None:
    print(f"\n== {title}", flush=True)


def run_demo(out: Path, train_steps: int, camera_samples: int) -> Path:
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
                                     f"optim.warmup_steps={max(1, train_steps // 10)}"])
    step("evaluate F^Tz on the test split")
    eval_tz(checkpoint, data, split="test", out_dir=out / "eval_tz")
    step("solve cameras on the test split (GT mesh, GT Tz, rendered mask)")
    topology = load_topology(data)
    results = solve_dataset(itertools.islice(iter_samples(data, "test"), camera_samples),
                            topology["faces"], topology["vertex_part"], tz_source="gt")
    write_report(results, out / "camera")
    path = write_summary(out, report)
    print(f"\nreport: {path}")
    return path


def write_summary(out: Path, verify_report) -> Path:
    """report.md: links and pictures of every step."""
    camera_md = demote_headings((out / "camera" / "camera_report.md").read_text(), 2)
    tz_md = demote_headings((out / "eval_tz" / "tz_eval.md").read_text(), 2)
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
"""
    return ReportWriter(out).markdown("report.md", text)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/demo")
    parser.add_argument("--train-steps", type=int, default=300)
    parser.add_argument("--camera-samples", type=int, default=8)
    args = parser.parse_args(argv)
    run_demo(Path(args.out), args.train_steps, args.camera_samples)


if __name__ == "__main__":
    main()
