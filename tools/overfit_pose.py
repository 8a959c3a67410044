"""The image F^pose's overfit check (docs/results/lifter.md): train `pose-cpu` on the first 64
samples of a dataset split and score it on the same 64.

    OMP_NUM_THREADS=1 .venv/bin/python tools/overfit_pose.py data/cpu-study-val val runs/overfit64 800
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from blade.data.sources import MemorySource, ShardSource  # noqa: E402
from blade.pose.evaluate import eval_pose  # noqa: E402
from blade.pose.train import dataset_body_model, train_pose  # noqa: E402

COUNT = 64


def main() -> None:
    data, split, out, steps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    shards = ShardSource(data)
    samples = [shards.decode(r) for u in shards.units(split) for r in shards.records(u)
               if shards.split_of(r) == split][:COUNT]
    memory = MemorySource([samples[i:i + 16] for i in range(0, len(samples), 16)])
    body_model = dataset_body_model(data)
    summary = train_pose("pose-cpu", None, out, [f"steps={steps}", f"data.train_split={split}", "data.num_workers=0",
                                                 "optim.warmup_steps=50", "checkpoint_every=200"],
                         source=memory, body_model=body_model)
    report = eval_pose(summary.checkpoint, None, split, Path(out) / "eval", source=memory, body_model=body_model)
    print(json.dumps({row: report[row]["all"] for row in ("model", "constant")}, indent=1))


if __name__ == "__main__":
    main()
