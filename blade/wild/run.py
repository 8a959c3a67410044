"""``blade predict``: every photo of the inputs through :class:`Predictor`, files per photo,
a contact sheet and a summary. A bad photo (not an image, empty, cut short, a decompression
bomb, no person, a mask of the wrong size) is one line naming it; the others are still processed
and the exit code is 1. Each done photo gets a summary line; a failed plausibility check is a
``warning:`` line."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from tqdm import tqdm

from bedlamcc.atomic import atomic_write_bytes
from bedlamcc.errors import BedlamError, OutputError
from blade.wild.images import ImageInputError, expand_inputs, read_mask, read_photo
from blade.wild.outputs import contact_sheet, write_prediction
from blade.wild.predictor import Predictor


def mask_for(photo, masks: str | None):
    """The user's mask of ``photo`` (a file, or NAME.* in a folder), or None for MediaPipe."""
    if masks is None:
        return None
    path = Path(masks)
    if path.is_dir():
        found = sorted(p for p in path.iterdir() if p.stem == photo.name)
        if not found:
            raise ImageInputError(f"{photo.path}: no mask named {photo.name}.* in {path}")
        path = found[0]
    return read_mask(path, photo.original.shape[:2])


SHEET_SIZE = 36
"""Photos on the contact sheet: the first done ones (a folder of thousands keeps only these
in memory; every photo still gets its own overlay)."""


def predict_photos(inputs: list[str], out: Path, *, tz=None, pose=None, masks=None,
                   device: str = "cpu", predictor=None, lifter="default", keypoints="default",
                   tz_joints="default", camera: str = "auto", strict: bool = False) -> int:
    """Run the whole command; returns its exit code (0: every photo done, 1: some failed, or with
    ``strict`` some prediction failed a plausibility check, :mod:`blade.wild.checks`; its files
    are written all the same). A photo that fails in any way is one line and an entry of the
    summary; the batch goes on. A failed write (full disk, read-only ``out``) stops it with one
    line, as every later photo would fail the same way."""
    paths = expand_inputs(inputs)
    if not paths:
        raise ImageInputError(f"no JPEG/PNG/WebP images in {', '.join(map(str, inputs))}")
    predictor = predictor or Predictor(tz=tz, pose=pose, device=device, lifter=lifter, keypoints=keypoints,
                                       tz_joints=tz_joints, camera=camera)
    done, failed, sheet = [], [], []
    for path in tqdm(paths, desc="predict", unit="image", dynamic_ncols=True, disable=len(paths) < 2):
        try:
            photo, prediction = predict_one(predictor, path, masks)
        except ImageInputError as error:
            failed.append(failure(path, str(error)))
            continue
        except BedlamError:
            raise  # a set-up problem (a missing extra, a bad checkpoint): every photo would fail alike
        except Exception as error:  # noqa: BLE001 - one photo's bug must not stop a batch
            failed.append(failure(path, f"{path}: unexpected {error.__class__.__name__}: {error} "
                                        f"(a bug; please report it with this photo)"))
            continue
        try:
            write_prediction(prediction, photo, out)
        except OSError as error:
            raise OutputError(f"cannot write the files of {path} into {out} ({error.strerror or error}); "
                              f"{len(done)} photo(s) were done before") from None
        for warning in prediction.warnings:
            tqdm.write(f"warning: {path}: {warning}", file=sys.stderr)
        tqdm.write(prediction.summary_line(), file=sys.stdout)
        if strict and prediction.failed_checks:
            failed.append({"image": str(path), "error": "failed checks: "
                           + ", ".join(c["name"] for c in prediction.failed_checks)})
        done.append(prediction.name)
        if len(sheet) < SHEET_SIZE:
            sheet.append((photo.original, prediction))
    write_run_files(out, done, failed, sheet, predictor)
    print(f"{len(done)} of {len(paths)} image(s) done, {len(failed)} failed; files in {out}"
          + (f" (contact sheet: {out / 'contact_sheet.png'}"
             + (f", the first {SHEET_SIZE}" if len(done) > SHEET_SIZE else "") + ")" if done else ""))
    return 1 if failed else 0


def predict_one(predictor, path: Path, masks: str | None):
    """Read and predict one photo; returns (photo, prediction)."""
    photo = read_photo(path)
    return photo, predictor.predict(photo, mask=mask_for(photo, masks))


def failure(path: Path, error: str) -> dict:
    """Print a failed photo's one line; its entry of the summary."""
    tqdm.write(f"blade predict: {error}", file=sys.stderr)
    return {"image": str(path), "error": error}


def write_run_files(out: Path, done: list[str], failed: list[dict], sheet: list, predictor) -> None:
    """``contact_sheet.png`` (when a photo was done) and ``summary.json``."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        if sheet:
            contact_sheet(sheet, out / "contact_sheet.png")
        summary = {"done": done, "failed": failed,
                   "tz_checkpoint": str(predictor.tz_path), "pose_checkpoint": str(predictor.pose_path),
                   **{f"{name}_checkpoint": str(path) if path else None for name, path in
                      (("lifter", getattr(predictor, "lifter_path", None)),
                       ("keypoints", getattr(predictor, "keypoints_path", None)),
                       ("tz_joints", getattr(predictor, "tz_joints_path", None)))}}
        atomic_write_bytes(out / "summary.json", (json.dumps(summary, indent=1) + "\n").encode())
    except OSError as error:
        raise OutputError(f"cannot write the summary into {out} ({error.strerror or error})") from None
