"""``blade`` command line: train-tz, eval-tz, solve-camera.

Bad input is reported as one clear line (exit code 2) instead of a traceback.
"""
from __future__ import annotations

import argparse
import sys


def build_parser() -> argparse.ArgumentParser:
    from blade.eval_tz import add_eval_tz_args, run_eval_tz
    from blade.solve_camera_cli import add_solve_camera_args, run_solve_camera
    from blade.train_tz import add_train_tz_args, run_train_tz

    parser = argparse.ArgumentParser(prog="blade", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    commands = (
        ("train-tz", "train the pelvis-depth network F^Tz", add_train_tz_args, run_train_tz),
        ("eval-tz", "evaluate F^Tz on a split (E_Tz, E_1/Tz per depth band)", add_eval_tz_args, run_eval_tz),
        ("solve-camera", "solve f and T by silhouette alignment against the heuristics",
         add_solve_camera_args, run_solve_camera),
    )
    for name, help_text, add_args, run in commands:
        command = sub.add_parser(name, help=help_text)
        add_args(command)
        command.set_defaults(func=run)
    return parser


def main(argv: list[str] | None = None) -> int:
    from bedlamcc.errors import BedlamError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BedlamError as error:
        print(f"blade {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
