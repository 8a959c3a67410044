"""Reading bedlamcc shards with the plain ``webdataset`` library.

``webdataset``'s own decoders leave ``{key}.depth.exr`` as bytes and turn ``{key}.seg.png``
into three channels (its image handlers match on the last extension, ``png``). Pass
``webdataset_decoders()`` to ``WebDataset.decode`` to get, per sample::

    "png"        RGB, as the image spec asks (default "rgb8": uint8 (H, W, 3))
    "depth.exr"  float32 (H, W), planar depth in metres, 0 off the person
    "seg.png"    uint8 (H, W): 0 background, part id + 1 (bedlamcc.bodies.PART_NAMES)
    "json"       dict, the labels (units: bedlamcc/labels.py)
    "npz"        dict of arrays: vertices_world (V, 3) m, joints_world / joints_cam (22, 3) m,
                 joints_2d (22, 2) px, joints_in_front / joints_in_image / joints_visible (22,) bool

``sample_labels(sample)`` turns the decoded "json" and "npz" back into ``SampleLabels``.
"""
from __future__ import annotations

from bedlamcc.labels import SampleLabels
from bedlamcc.shards import decode_depth_exr, decode_mask_png


def depth_exr_handler(key: str, data: bytes):
    """webdataset handler: ``depth.exr`` -> float32 (H, W) metres; None for other fields."""
    return decode_depth_exr(data) if key.lower().endswith("depth.exr") else None


def seg_png_handler(key: str, data: bytes):
    """webdataset handler: ``seg.png`` -> uint8 (H, W) part mask; None for other fields."""
    return decode_mask_png(data) if key.lower().endswith("seg.png") else None


def webdataset_decoders(image: str = "rgb8") -> list:
    """Handlers for ``webdataset.WebDataset(urls).decode(*webdataset_decoders())``: depth and
    mask first, then webdataset's image handler ``image`` ("rgb8", "torchrgb", ...) for the RGB
    and its defaults for json and npz."""
    return [depth_exr_handler, seg_png_handler, image]


def sample_labels(sample: dict) -> SampleLabels:
    """The ``SampleLabels`` of a sample decoded with ``webdataset_decoders`` ("json" a dict,
    "npz" a mapping of arrays), validated against the label schema."""
    return SampleLabels.from_parts(dict(sample["json"]), {k: sample["npz"][k] for k in sample["npz"]})
