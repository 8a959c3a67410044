"""blade command line: train, evaluate and export BLADE's networks; predict on photos.

Every parser lives here and imports nothing heavy: torch, transformers and the commands' modules
are imported when a command runs, so ``blade --help`` answers at once. One flag per meaning
(``--data`` the dataset folder, ``--out`` the output folder, ``--limit`` how many samples to
use, ``--workers`` processes, ``--loader-workers`` dataloader workers, ``--device auto`` the GPU
when there is one); older spellings still parse but are not shown. Bad input (any ``BedlamError``) is
reported as one clear line with exit code 2 instead of a traceback.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bedlamcc.cli_base import (  # stdlib only
    HelpFormatter,
    OneLineParser,
    add_examples,
    fraction,
    non_negative_int,
    positive_int,
    run_command,
)
from bedlamcc.cli_base import package_version as _version
from bedlamcc.config.presets import SPLITS
from bedlamcc.errors import ConfigError, DatasetError  # light: no torch


def _hidden_alias(parser: argparse.ArgumentParser, *flags: str, dest: str, **kwargs) -> None:
    """Old spellings of an option: they parse into ``dest`` but are not listed in --help."""
    parser.add_argument(*flags, dest=dest, default=argparse.SUPPRESS, help=argparse.SUPPRESS, **kwargs)


def _add_data(parser: argparse.ArgumentParser, several: bool = False) -> None:
    if several:
        parser.add_argument("--data", required=True, nargs="+", metavar="DIR",
                            help="bedlamcc dataset folder(s) (manifest.json + shards; bedlamcc generate --out); "
                                 "with several, the training samples of all of them")
        _hidden_alias(parser, "--dataset", "--data-dir", dest="data", nargs="+")
        return
    parser.add_argument("--data", required=True, metavar="DIR",
                        help="bedlamcc dataset folder (manifest.json + shards; bedlamcc generate --out)")
    _hidden_alias(parser, "--dataset", "--data-dir", dest="data")


def _add_limit(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--limit", type=positive_int, default=None, metavar="N",
                        help=f"{what} only the first N samples of the split (default: all)")
    _hidden_alias(parser, "--num-samples", "--max-samples", dest="limit", type=positive_int)


def _add_split(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--split", default="test", choices=SPLITS, help="dataset split")


def _add_device(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"),
                        help="where the networks run (auto: CUDA when there is a GPU)")


# --- train-tz ----------------------------------------------------------------------------------

def add_train_tz_args(parser: argparse.ArgumentParser) -> None:
    _add_train_args(parser, "tz")


def _add_train_args(parser: argparse.ArgumentParser, task: str) -> None:
    from blade.training.presets import train_preset_names

    presets = [name for name in train_preset_names() if name.split("-", 1)[0] == task]
    parser.add_argument("--config", default=f"{task}-cpu", metavar="PRESET|YAML",
                        help=f"training preset ({', '.join(presets)}; in configs/train/) or a YAML file")
    _add_data(parser, several=True)
    parser.add_argument("--out", required=True, metavar="RUN",
                        help="run folder; a run holding checkpoints resumes from the newest")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. --set optim.lr_head=1e-4 (repeatable; default: none)")


def run_train_tz(args: argparse.Namespace) -> int:
    """Train (or resume) F^Tz; the loop prints the summary (steps, time, loss, checkpoint)."""
    from blade.tz.train import train_tz

    train_tz(args.config, args.data, args.out, args.overrides)
    return 0


# --- train-pose --------------------------------------------------------------------------------

def add_train_pose_args(parser: argparse.ArgumentParser) -> None:
    _add_train_args(parser, "pose")
    parser.epilog = ("stages: --set stage=base (default; e.g. on far-study), then --set stage=control "
                     "--set base_checkpoint=RUN/checkpoints/step_N.pt [--set tz_source=gt|noisy:S|TZ_CHECKPOINT] "
                     "on close range, or stage=finetune")


def run_train_pose(args: argparse.Namespace) -> int:
    """Train (or resume) F^pose; the loop prints the summary (steps, time, loss, checkpoint)."""
    from blade.pose.train import train_pose

    train_pose(args.config, args.data, args.out, args.overrides)
    return 0


# --- train-keypoints ---------------------------------------------------------------------------

def add_train_keypoints_args(parser: argparse.ArgumentParser) -> None:
    _add_train_args(parser, "keypoints")


def run_train_keypoints(args: argparse.Namespace) -> int:
    """Train (or resume) the 2D-joint heatmap network; the loop prints the summary."""
    from blade.keypoints.train import train_keypoints

    train_keypoints(args.config, args.data, args.out, args.overrides)
    return 0


# --- eval-keypoints ----------------------------------------------------------------------------

def add_eval_keypoints_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", default=None, metavar="FILE",
                        help="a heatmap-network checkpoint (train-keypoints) to score (default: none)")
    parser.add_argument("--mediapipe", action="store_true", help="also score MediaPipe's landmarks")
    parser.add_argument("--no-flip-test", dest="flip_test", action="store_false",
                        help="score the heatmap network on the crop alone, without averaging in its mirror image")
    _add_data(parser)
    _add_split(parser)
    _add_limit(parser, "evaluate")
    parser.add_argument("--out", required=True, metavar="DIR", help="report folder")


def joint_sources(checkpoint: str | None, mediapipe: bool, flip_test: bool = True) -> dict:
    """Named 2D sources (``joints_from`` callables) of ``eval-keypoints``; ``flip_test`` False
    scores the heatmap network without its flip test (the detector's default otherwise)."""
    from blade.wild.landmarks import joint_source

    sources = {}
    if checkpoint:
        options = {} if flip_test else {"flip_test": False}
        name = "heatmap network" + ("" if flip_test else ", no flip test")
        sources[name] = joint_source(checkpoint, "--checkpoint", **options)
    if mediapipe:
        sources["MediaPipe"] = joint_source("mediapipe")
    return sources


def run_eval_keypoints(args: argparse.Namespace) -> int:
    """Score the 2D sources, print the Markdown tables and where the files went."""
    from blade.data.sources import ShardSource
    from blade.keypoints.evaluate import eval_sources, markdown
    from blade.report import ReportWriter

    sources = joint_sources(args.checkpoint, args.mediapipe, args.flip_test)
    if not sources:
        raise ConfigError("give --checkpoint FILE, --mediapipe or both: there is nothing to score")
    report = eval_sources(sources, ShardSource(args.data), args.split, args.limit)
    writer = ReportWriter(args.out)
    writer.json("keypoints_eval.json", report)
    writer.markdown("keypoints_eval.md", markdown(report))
    print(markdown(report))
    print(f"written to {args.out}")
    return 0


# --- train-lifter ------------------------------------------------------------------------------

def add_drawn_training_args(parser: argparse.ArgumentParser, task: str, default: str, epilog: str) -> None:
    """The options of a training on drawn examples (no --data): preset of ``task``, run folder, --set."""
    from blade.training.presets import train_preset_names

    presets = [name for name in train_preset_names() if name.split("-", 1)[0] == task]
    parser.add_argument("--config", default=default, metavar="PRESET|YAML",
                        help=f"training preset ({', '.join(presets)}; in configs/train/) or a YAML file")
    parser.add_argument("--out", required=True, metavar="RUN",
                        help="run folder; a run holding checkpoints resumes from the newest")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. --set data.dataset=quickstart (repeatable; default: none)")
    parser.epilog = "no --data: examples are drawn from the generator config data.dataset. " + epilog


def add_train_lifter_args(parser: argparse.ArgumentParser) -> None:
    add_drawn_training_args(parser, "lifter", "lifter-cpu", "Stages: base (default), then --set stage=control "
                            "--set base_checkpoint=RUN/checkpoints/step_N.pt")


def add_train_tz_joints_args(parser: argparse.ArgumentParser) -> None:
    add_drawn_training_args(parser, "tzjoints", "tzjoints-cpu", "Evaluate with blade eval-tz --joints-tz "
                            "RUN/checkpoints/step_N.pt.")


def run_drawn_training(args: argparse.Namespace) -> int:
    """Train (or resume) a network on drawn examples (train-lifter, train-tz-joints); the loop
    prints the summary."""
    from blade.pose.lift import train

    trainer = {"train-lifter": train.train_lifter, "train-tz-joints": train.train_tz_joints}[args.command]
    trainer(args.config, args.out, args.overrides)
    return 0


# --- eval-lifter -------------------------------------------------------------------------------

def add_eval_lifter_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--base", required=True, metavar="FILE", help="a base-stage lifter checkpoint (train-lifter)")
    parser.add_argument("--control", default=None, metavar="FILE",
                        help="a control-stage lifter checkpoint (adds the rows with Tz; default: none)")
    parser.add_argument("--tz-model", dest="tz_model", default=None, metavar="FILE",
                        help="a F^Tz checkpoint for the control row with predicted Tz (default: no such row)")
    parser.add_argument("--joints", default="gt", metavar="SOURCE",
                        help="2D joints given to the lifter: gt (the labels) | mediapipe | a heatmap-network "
                             "checkpoint (train-keypoints) (default: gt)")
    _add_data(parser)
    _add_split(parser)
    _add_limit(parser, "evaluate")
    parser.add_argument("--train-data", default=None, metavar="DIR",
                        help="dataset whose train split gives the mean body (default: --data)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="report folder (default: RUN/eval-lifter/SPLIT-step_N of the base)")


def run_eval_lifter(args: argparse.Namespace) -> int:
    """Evaluate the lifter rows, print the Markdown tables and where the files went."""
    from blade.pose.lift.evaluate import eval_lifter, markdown
    from blade.wild.landmarks import joint_source

    joints_from = None if args.joints == "gt" else joint_source(args.joints)
    report = eval_lifter(args.base, args.data, args.split, args.out, control=args.control, tz_model=args.tz_model,
                         joints=args.joints, joints_from=joints_from, limit=args.limit,
                         train_data=args.train_data)
    print(markdown(report))
    print(f"written to {report['out_dir']}")
    return 0


# --- eval-tz -----------------------------------------------------------------------------------

def _add_eval_args(parser: argparse.ArgumentParser, trainer: str, report: str) -> None:
    """The options every eval command shares (checkpoint of ``trainer``, report folder ``RUN/report``)."""
    parser.add_argument("--checkpoint", required=True, metavar="FILE", help=f"a RUN/checkpoints/step_N.pt of {trainer}")
    _add_data(parser)
    _add_split(parser)
    _add_limit(parser, "evaluate")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help=f"report folder (default: RUN/{report}/SPLIT-step_N, next to the checkpoint's run)")
    parser.add_argument("--batch-size", type=positive_int, default=None, metavar="B",
                        help="samples per batch (default: the checkpoint's training batch size)")
    parser.add_argument("--loader-workers", dest="loader_workers", type=non_negative_int, default=0, metavar="K",
                        help="dataloader worker processes (default: 0, in the main process)")
    _hidden_alias(parser, "--workers", dest="loader_workers", type=non_negative_int)
    _add_device(parser)


def add_eval_tz_args(parser: argparse.ArgumentParser) -> None:
    _add_eval_args(parser, "train-tz", "eval")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="test-time averaging, e.g. --set data.test_time.mirror=true "
                             "--set 'data.test_time.box_scales=[1.15,1.25,1.35]' (default: the checkpoint's)")
    parser.add_argument("--train-data", default=None, metavar="DIR",
                        help="dataset whose train split gives the constant baseline (default: --data)")
    rows = parser.add_argument_group("depth rows beside F^Tz (per band: constant, image F^Tz, joints Tz, "
                                     "combined, PnP camera)")
    rows.add_argument("--joints-tz", default=None, metavar="FILE",
                      help="a train-tz-joints checkpoint: Tz from the 2D joints' layout (default: none)")
    rows.add_argument("--lifter", default=None, metavar="FILE",
                      help="a base lifter checkpoint: its 3D joints give the PnP camera rows (default: none)")
    rows.add_argument("--joints", default="gt", metavar="SOURCE",
                      help="2D joints of those rows: gt | mediapipe | a heatmap-network checkpoint")
    rows.add_argument("--combine", type=fraction, default=None, metavar="W",
                      help="weight of the joints' Tz in the combined row (default: the best on this split; "
                           "choose it on validation, then pass it for test)")


def run_eval_tz(args: argparse.Namespace) -> int:
    """Evaluate, print the Markdown table and where the files went."""
    from blade.tz.evaluate import eval_tz, markdown

    if args.joints_tz or args.lifter:
        return run_eval_depth(args)
    report = eval_tz(args.checkpoint, args.data, args.split, args.out, batch_size=args.batch_size,
                     num_workers=args.loader_workers, device=args.device, limit=args.limit,
                     overrides=args.overrides, train_data=args.train_data)
    print(markdown(report))
    print(f"written to {report['out_dir']}")
    return 0


def run_eval_depth(args: argparse.Namespace) -> int:
    """eval-tz with --joints-tz / --lifter: the depth rows of :mod:`blade.evaluation.depth`
    (one sample at a time on the CPU: --batch-size, --loader-workers and --device do not apply)."""
    from blade.evaluation.depth import eval_depth, markdown

    if args.overrides:
        raise ConfigError("eval-tz --set (test-time averaging) does not apply to the depth rows of "
                          "--joints-tz / --lifter; run eval-tz without them for it")
    from blade.report import default_report_dir

    out = args.out or default_report_dir(args.checkpoint, "eval-depth", args.split, args.limit)
    report = eval_depth(args.data, args.split, out, image_tz=args.checkpoint, joints_tz_path=args.joints_tz,
                        joints=args.joints, lifter=args.lifter, combine=args.combine, train_data=args.train_data,
                        limit=args.limit)
    print(markdown(report))
    print(f"written to {report['out_dir']}")
    return 0


# --- eval-pose ---------------------------------------------------------------------------------

def add_eval_pose_args(parser: argparse.ArgumentParser) -> None:
    _add_eval_args(parser, "train-pose", "eval-pose")
    parser.add_argument("--tz", default=None, metavar="SOURCE",
                        help="Tz given to a control-stage model: gt | noisy:SIGMA | a F^Tz checkpoint "
                             "(default: the one it was trained with)")
    parser.add_argument("--shuffle-tz", action="store_true",
                        help="give each sample the Tz of the next one in its batch (does the model use Tz?)")


def run_eval_pose(args: argparse.Namespace) -> int:
    """Evaluate F^pose, print the Markdown table and where the files went."""
    from blade.pose.evaluate import eval_pose, markdown

    report = eval_pose(args.checkpoint, args.data, args.split, args.out, tz_source=args.tz,
                       batch_size=args.batch_size, num_workers=args.loader_workers, device=args.device,
                       limit=args.limit, shuffle_tz=args.shuffle_tz)
    print(markdown(report))
    print(f"written to {report['out_dir']}")
    return 0


# --- solve-camera ------------------------------------------------------------------------------

def add_solve_camera_args(parser: argparse.ArgumentParser) -> None:
    _add_data(parser)
    _add_split(parser)
    parser.add_argument("--tz", default="gt", metavar="SOURCE",
                        help="pelvis depth given to the solvers: gt | noisy:SIGMA (relative, e.g. noisy:0.1) "
                             "| a F^Tz checkpoint file")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="report folder (default with a checkpoint: RUN/camera/SPLIT-step_N; "
                             "required with gt and noisy:SIGMA)")
    _add_limit(parser, "solve")


def _camera_out(args: argparse.Namespace) -> Path:
    """--out, or RUN/camera/SPLIT-step_N[-firstN] for a checkpoint (never the dataset folder)."""
    if args.out:
        return Path(args.out)
    if args.tz == "gt" or args.tz.startswith("noisy:"):
        raise ConfigError(f"--out is required with --tz {args.tz} (a report folder; it is never "
                          f"written into the dataset folder)")
    from blade.report import default_report_dir
    return default_report_dir(args.tz, "camera", args.split, args.limit)


def run_solve_camera(args: argparse.Namespace) -> int:
    """Solve f and T on a split with every method; print the table and where the files went."""
    import itertools

    from tqdm import tqdm

    from bedlamcc.shards import iter_samples, load_manifest, load_topology
    from blade.camera.evaluate import solve_dataset, write_report
    from blade.data.sources import require_pinhole

    data = Path(args.data)
    from blade.tz.source import tz_resolver

    tz_source = tz_resolver(args.tz)  # a bad --tz fails before the dataset is read
    out = _camera_out(args)
    topology = load_topology(data)
    manifest = load_manifest(data)
    require_pinhole(manifest, data)
    splits = manifest["splits"]
    count = splits.get(args.split, 0)
    if count == 0:
        raise DatasetError(f"{data}: the {args.split!r} split has no samples to solve (splits: {splits})")
    samples = tqdm(itertools.islice(iter_samples(data, args.split), args.limit), desc=f"solve-camera {args.split}",
                   total=min(count, args.limit or count), unit="sample", dynamic_ncols=True)
    results = solve_dataset(samples, topology["faces"], topology["vertex_part"], tz_source=tz_source)
    if not results.rows:
        raise DatasetError(f"{data}: no {args.split!r} sample could be read")
    paths = write_report(results, out)
    print((out / "camera_report.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


# --- evaluate ----------------------------------------------------------------------------------

def add_evaluate_args(parser: argparse.ArgumentParser) -> None:
    _add_data(parser)
    _add_split(parser)
    parser.add_argument("--tz", default=None, metavar="SOURCE",
                        help="F^Tz checkpoint | a train-tz-joints checkpoint (Tz from the --joints 2D joints) | "
                             "gt | noisy:S (relative noise on the GT Tz) (default: the shipped F^Tz)")
    parser.add_argument("--pose", default=None, metavar="SOURCE",
                        help="F^pose checkpoint (image network: control or finetuned; or a lifter) | gt "
                             "(the label mesh) (default: the shipped F^pose)")
    parser.add_argument("--base-pose", default=None, metavar="FILE",
                        help="the unconditioned base F^pose, for its own row (default: no such row)")
    parser.add_argument("--joints", default="gt", metavar="SOURCE",
                        help="2D joints a lifter --pose / --base-pose and a joints' --tz are given: gt | mediapipe | a "
                             "heatmap-network checkpoint (default: gt; image networks ignore it)")
    parser.add_argument("--out", required=True, metavar="REPORT",
                        help="report folder (table.md, results.json, summary.csv, plots, index.html); "
                             "an interrupted run resumes there")
    _add_limit(parser, "evaluate")
    parser.add_argument("--workers", type=positive_int, default=1, metavar="K",
                        help="processes for the per-image camera solver")
    _add_device(parser)
    parser.add_argument("--mask", default="gt", choices=("gt", "mediapipe"),
                        help="person mask F^Tz crops and the solver fits: the rendered one, or "
                             "MediaPipe's on the RGB (as on photos)")


def run_evaluate(args: argparse.Namespace) -> int:
    """Score the whole pipeline; print the table and where the report is."""
    from blade.evaluation.pipeline import evaluate
    from blade.models.default import default_checkpoint

    tz = args.tz or str(default_checkpoint("tz"))
    pose = args.pose or str(default_checkpoint("pose"))
    out = evaluate(args.data, args.out, split=args.split, tz=tz, pose=pose,
                   base_pose=args.base_pose, limit=args.limit, workers=args.workers, device=args.device,
                   mask=args.mask, joints=args.joints)
    print((out / "table.md").read_text())
    print(f"report: {out / 'index.html'}")
    return 0


# --- predict -----------------------------------------------------------------------------------

def add_predict_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("inputs", nargs="+", metavar="IMAGE_OR_FOLDER", help="JPEG/PNG/WebP photos or folders of them")
    parser.add_argument("--tz", default=None, metavar="FILE", help="F^Tz checkpoint (default: the shipped model)")
    parser.add_argument("--pose", default=None, metavar="FILE", help="F^pose checkpoint (default: the shipped model)")
    parser.add_argument("--lifter", default="default", metavar="FILE|none",
                        help="a lifter checkpoint (train-lifter): the body from 2D joints, MediaPipe's or "
                             "--keypoints', falling back to --pose where neither finds the joints; none: the image "
                             "network always (default: the shipped lifter)")
    parser.add_argument("--keypoints", default="default", metavar="FILE|none",
                        help="a heatmap-network checkpoint (train-keypoints): 2D joints where MediaPipe finds none "
                             "(default: the shipped one)")
    parser.add_argument("--tz-joints", default="default", metavar="FILE|none",
                        help="a train-tz-joints checkpoint: Tz from the 2D joints' layout where a 2D source finds "
                             "them, else --tz on the image (default: the shipped one)")
    parser.add_argument("--camera", default="auto", choices=("auto", "silhouette"),
                        help="auto: the PnP camera of the lifted joints where there are a lifter and 2D joints, "
                             "else the silhouette solver; silhouette: always the silhouette solver")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for NAME.json, NAME.ply, NAME_overlay.png")
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 when a prediction fails a plausibility check (mesh behind the camera, "
                             "field of view, Tz range, 2D joints off the mesh); its files are still written")
    parser.add_argument("--mask", default=None, metavar="MASK_OR_FOLDER",
                        help="your own person masks instead of MediaPipe's: one image, or a folder "
                             "holding NAME.png per photo (default: MediaPipe)")
    _add_device(parser)


def run_predict(args: argparse.Namespace) -> int:
    """Predict every photo; one line per failure, a summary, exit 1 if any failed."""
    from blade.wild.run import predict_photos

    return predict_photos(args.inputs, Path(args.out), tz=args.tz, pose=args.pose, masks=args.mask,
                          device=args.device, lifter=args.lifter, keypoints=args.keypoints,
                          tz_joints=args.tz_joints, camera=args.camera, strict=args.strict)


# --- export ------------------------------------------------------------------------------------

def add_export_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", required=True, metavar="FILE", help="a RUN/checkpoints/step_N.pt")
    parser.add_argument("--out", required=True, metavar="FILE", help="the model file to write (and FILE.json beside it)")
    parser.add_argument("--precision", default="fp16", choices=("fp32", "fp16", "int8"),
                        help="weight storage: as trained, half precision, or int8 rows with a scale each")
    parser.add_argument("--data", default=None, nargs="+", metavar="DIR",
                        help="the training dataset(s), recorded (name, seed, size)")
    parser.add_argument("--report", action="append", default=[], metavar="JSON",
                        help="an evaluation report to record (e.g. RUN/eval/test-step_N/tz_eval.json); repeatable")
    parser.add_argument("--reference-data", default=None, metavar="DIR",
                        help="record the model's predictions on this dataset's first samples (checked by tests)")
    parser.add_argument("--reference-samples", type=positive_int, default=8, metavar="N",
                        help="how many samples --reference-data records")
    parser.add_argument("--command-line", default=None, metavar="TEXT", help="how the checkpoint was trained, recorded")


def run_export(args: argparse.Namespace) -> int:
    """Write a compact model file with its provenance; print the provenance."""
    import json

    from blade.export import add_reference, export_model, training_provenance

    provenance = training_provenance(args.data, args.report, args.command_line)
    record = export_model(args.checkpoint, args.out, args.precision, provenance)
    if args.reference_data:
        record = add_reference(args.out, args.reference_data, args.reference_samples)
    print(json.dumps({k: v for k, v in record.items() if k != "reports"}, indent=1))
    print(f"wrote {args.out} ({record['file_bytes'] / 1e6:.2f} MB) and {args.out}.json")
    return 0


COMMANDS = (
    ("train-tz", "train the pelvis-depth network F^Tz (resumes a run folder)", add_train_tz_args, run_train_tz),
    ("train-pose", "train the Tz-conditioned body-mesh network F^pose (stages base, finetune, control)",
     add_train_pose_args, run_train_pose),
    ("train-keypoints", "train the 2D-joint heatmap network on a dataset's person crops",
     add_train_keypoints_args, run_train_keypoints),
    ("eval-keypoints", "score 2D joint sources (heatmap network, MediaPipe) on a split: PCK, recall per depth band",
     add_eval_keypoints_args, run_eval_keypoints),
    ("train-lifter", "train F^pose as a lifter from 2D joints (+ Tz) on drawn bodies and cameras (stages base, control)",
     add_train_lifter_args, run_drawn_training),
    ("train-tz-joints", "train Tz from the 2D joints' layout (no image, no intrinsics) on drawn bodies and cameras",
     add_train_tz_joints_args, run_drawn_training),
    ("eval-lifter", "evaluate the lifter on a split (Table 5 rows: no Tz, F^Tz, GT, shuffled; per depth band)",
     add_eval_lifter_args, run_eval_lifter),
    ("eval-tz", "evaluate F^Tz on a split (E_Tz, E_1/Tz per depth band, against a constant)",
     add_eval_tz_args, run_eval_tz),
    ("eval-pose", "evaluate F^pose on a split (MPJPE, PA-MPJPE, PVE per depth band, against the mean body)",
     add_eval_pose_args, run_eval_pose),
    ("solve-camera", "solve f and T by silhouette alignment, against the heuristic cameras",
     add_solve_camera_args, run_solve_camera),
    ("evaluate", "the whole pipeline (F^Tz, F^pose, camera) on a split, in the paper's table",
     add_evaluate_args, run_evaluate),
    ("predict", "mesh and camera for photos of people (MediaPipe person masks)",
     add_predict_args, run_predict),
    ("export", "a compact model file (weights only, fp16 or int8) with its provenance",
     add_export_args, run_export),
)


EXAMPLES = {
    "train-tz": ("blade train-tz --config tz-cpu --data out/cpu-study --out runs/tz",
                 "blade train-tz --config tz-cpu --data out/cpu-study --out runs/tz --set seed=1"),
    "train-pose": ("blade train-pose --config pose-cpu --data out/cpu-study --out runs/pose-base",
                   "blade train-pose --config pose-cpu --data out/cpu-study --out runs/pose-control --set stage=control "
                   "--set base_checkpoint=runs/pose-base/checkpoints/step_00003000.pt"),
    "train-keypoints": ("blade train-keypoints --config keypoints-cpu --data out/cpu-study --out runs/keypoints",),
    "eval-keypoints": ("blade eval-keypoints --checkpoint runs/keypoints/checkpoints/step_00003000.pt --mediapipe "
                       "--data out/cpu-study --split test --out runs/eval/keypoints",),
    "train-lifter": ("blade train-lifter --config lifter-cpu --set data.dataset=cpu-study --out runs/lifter-base",),
    "train-tz-joints": ("blade train-tz-joints --config tzjoints-cpu --out runs/tzj",),
    "eval-lifter": ("blade eval-lifter --base runs/lifter-base/checkpoints/step_00006000.pt --joints gt "
                    "--data out/cpu-study --split test",),
    "eval-tz": ("blade eval-tz --checkpoint runs/tz/checkpoints/step_00004800.pt --data out/cpu-study",
                "blade eval-tz --checkpoint blade/models/default/tz.pt --data out/cpu-study "
                "--joints-tz runs/tzj/checkpoints/step_00003000.pt --lifter runs/lifter-base/checkpoints/step_00006000.pt"),
    "eval-pose": ("blade eval-pose --checkpoint runs/pose-control/checkpoints/step_00003000.pt --data out/cpu-study",),
    "solve-camera": ("blade solve-camera --data out/cpu-study --split test --tz gt --limit 16",),
    "evaluate": ("blade evaluate --data out/cpu-study --split test --out out/eval",
                 "blade evaluate --data out/cpu-study --tz runs/tzj/checkpoints/step_00003000.pt "
                 "--pose runs/lifter-base/checkpoints/step_00006000.pt --joints gt --out out/eval-joints"),
    "predict": ("blade predict photo.jpg --out out/predict",
                "blade predict photos/ --out out/predict --strict --lifter none"),
    "export": ("blade export --checkpoint runs/tz/checkpoints/step_00004800.pt --out tz.pt --precision fp16",),
}
"""One or two command lines per command, shown at the end of its --help."""


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="blade", description=__doc__.splitlines()[0].replace("``", ""), formatter_class=HelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, help_text, add_args, run in COMMANDS:
        command = sub.add_parser(name, help=help_text, description=help_text, formatter_class=HelpFormatter)
        add_args(command)
        add_examples(command, *EXAMPLES[name])
        command.set_defaults(func=run)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_command(build_parser().parse_args(argv), "blade")


if __name__ == "__main__":
    sys.exit(main())
