"""``blade predict``: every photo of the inputs through :class:`Predictor`, files per photo,
a contact sheet and a summary. A bad photo (not an image, no person, a mask of the wrong
size) is one line naming it; the others are still processed and the exit code is 1. Each done
photo gets a summary line; a failed plausibility check is a ``warning:`` line."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from tqdm import tqdm

from bedlamcc.atomic import atomic_write_bytes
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


def predict_photos(inputs: list[str], out: Path, *, tz=None, pose=None, masks=None,
                   device: str = "cpu", predictor=None, lifter=None, keypoints=None,
                   strict: bool = False) -> int:
    """Run the whole command; returns its exit code (0: every photo done, 1: some failed, or with
    ``strict`` some prediction failed a plausibility check, :mod:`blade.wild.checks`; its files
    are written all the same)."""
    paths = expand_inputs(inputs)
    if not paths:
        raise ImageInputError(f"no JPEG/PNG/WebP images in {', '.join(map(str, inputs))}")
    predictor = predictor or Predictor(tz=tz, pose=pose, device=device, lifter=lifter, keypoints=keypoints)
    done, failed = [], []
    for path in tqdm(paths, desc="predict", unit="image", dynamic_ncols=True, disable=len(paths) < 2):
        try:
            photo = read_photo(path)
            prediction = predictor.predict(photo, mask=mask_for(photo, masks))
        except ImageInputError as error:
            print(f"blade predict: {error}", file=sys.stderr)
            failed.append({"image": str(path), "error": str(error)})
            continue
        write_prediction(prediction, photo, out)
        for warning in prediction.warnings:
            print(f"warning: {path}: {warning}", file=sys.stderr)
        print(prediction.summary_line())
        if strict and prediction.failed_checks:
            failed.append({"image": str(path), "error": "failed checks: "
                           + ", ".join(c["name"] for c in prediction.failed_checks)})
        done.append((photo, prediction))
    out.mkdir(parents=True, exist_ok=True)
    if done:
        contact_sheet([(p.original, r) for p, r in done], out / "contact_sheet.png")
    summary = {"done": [r.name for _, r in done], "failed": failed,
               "tz_checkpoint": str(predictor.tz_path), "pose_checkpoint": str(predictor.pose_path)}
    atomic_write_bytes(out / "summary.json", (json.dumps(summary, indent=1) + "\n").encode())
    print(f"{len(done)} of {len(paths)} image(s) done, {len(failed)} failed; files in {out}"
          + (f" (contact sheet: {out / 'contact_sheet.png'})" if done else ""))
    return 1 if failed else 0
