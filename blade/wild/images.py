"""Reading photographs for ``blade predict``: any size, EXIF orientation applied, downscaled
for the networks and the solver with the factor kept, so results come back in original pixels.

Pixel conventions as everywhere (centres on integer coordinates): an image downscaled by ``s``
maps original pixel ``x`` to ``s (x + 0.5) - 0.5``; a focal length in pixels scales by ``s``.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from bedlamcc.errors import BedlamError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".webp")
WORK_SIDE = 512
"""Longest side (px) of the image the mask, the networks and the solver work on."""
MAX_PIXELS = 120_000_000
"""Largest photo read (120 megapixels, about 360 MB decoded as RGB): a larger one is refused from its
header before decoding, as a decompression bomb or a scan that needs downscaling first."""
TOO_LARGE = (f"over the {MAX_PIXELS // 1_000_000} megapixels read (a decompression bomb, or a scan "
             f"to downscale first)")


class ImageInputError(BedlamError, ValueError):
    """An input that is not a usable photo of a person (names the file and the problem)."""


@dataclass
class Photo:
    """One input photo: ``original`` (H, W, 3) uint8 as displayed (EXIF applied), ``work`` the
    same downscaled by ``scale`` (<= 1) to at most ``WORK_SIDE`` px."""

    path: Path
    original: np.ndarray
    work: np.ndarray
    scale: float

    @property
    def name(self) -> str:
        return self.path.stem


def read_photo(path: Path, work_side: int = WORK_SIDE) -> Photo:
    """Read ``path`` (JPEG/PNG/WebP) as RGB; ImageInputError when it is none, is empty, is cut
    short, or has more than ``MAX_PIXELS`` pixels (checked from the header, before decoding)."""
    return photo_from_array(read_rgb(Path(path), "image"), Path(path), work_side)


def read_rgb(path: Path, what: str, mode: str = "RGB") -> np.ndarray:
    """The decoded pixels of image file ``path`` in PIL ``mode``, EXIF orientation applied;
    ImageInputError naming the file and ``what`` it should have been."""
    if path.is_file() and path.stat().st_size == 0:
        raise ImageInputError(f"{path}: empty file (0 bytes), not a readable {what}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # MAX_PIXELS decides
            with Image.open(path) as image:
                check_pixel_count(path, image.size)
                return np.asarray(ImageOps.exif_transpose(image).convert(mode))
    except ImageInputError:
        raise
    except Image.DecompressionBombError:  # over PIL's own limit, found before our check
        raise ImageInputError(f"{path}: {TOO_LARGE}") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as error:
        detail = " (cut short)" if "truncated" in str(error) else f" ({error.__class__.__name__})"
        raise ImageInputError(f"{path}: not a readable {what}{detail}") from None


def check_pixel_count(path: Path, size: tuple[int, int]) -> None:
    """ImageInputError when a ``(width, height)`` image is over ``MAX_PIXELS``."""
    width, height = size
    if width * height > MAX_PIXELS:
        raise ImageInputError(f"{path}: {width}x{height} px, {TOO_LARGE}")


def photo_from_array(original: np.ndarray, path: Path, work_side: int = WORK_SIDE) -> Photo:
    """A Photo of an (H, W, 3) uint8 RGB array (ImageInputError for anything else)."""
    if original.ndim != 3 or original.shape[2] != 3 or original.dtype != np.uint8:
        raise ImageInputError(f"{path}: expected an (H, W, 3) uint8 RGB image, got "
                              f"{original.shape} {original.dtype}")
    height, width = original.shape[:2]
    scale = min(1.0, work_side / max(height, width))
    if scale < 1.0:
        size = (max(1, round(width * scale)), max(1, round(height * scale)))
        work = np.asarray(Image.fromarray(original).resize(size, Image.Resampling.LANCZOS))
        scale = size[0] / width
    else:
        work = original
    return Photo(Path(path), original, work, scale)


def expand_inputs(paths: list[str | Path]) -> list[Path]:
    """Files as given and the images inside folders (sorted); ImageInputError for a missing one."""
    found = []
    for path in map(Path, paths):
        if path.is_dir():
            found += sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        elif path.is_file():
            found.append(path)
        else:
            raise ImageInputError(f"{path}: no such file or folder")
    return found


def read_mask(path: Path, shape: tuple[int, int]) -> np.ndarray:
    """A user's person mask (any non-zero pixel is the person), same size as its photo."""
    mask = read_rgb(Path(path), "mask image", mode="L") > 0
    if mask.shape != shape:
        raise ImageInputError(f"{path}: mask is {mask.shape[1]}x{mask.shape[0]} px but its photo is "
                              f"{shape[1]}x{shape[0]} px")
    return mask


def resize_mask(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A bool mask resized to (H, W) (nearest neighbour)."""
    if mask.shape == shape:
        return mask
    image = Image.fromarray(mask.astype(np.uint8) * 255).resize((shape[1], shape[0]), Image.Resampling.NEAREST)
    return np.asarray(image) > 127
