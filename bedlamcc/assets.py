"""Asset lookup: sky HDRIs (built-in or a user's folder). No Blender import needed.

The built-in backdrop set is the 8 CC0 studio-light world HDRIs inside the bpy wheel
(``bpy/<version>/datafiles/studiolights/world/*.exr``); ``lighting.hdri_dir`` replaces them
with every ``.hdr``/``.exr`` file of a folder. Names are file stems, sorted, so sample draws
are stable across machines.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

from bedlamcc.errors import ConfigError

HDRI_SUFFIXES = (".hdr", ".exr")
TEXTURE_SUFFIXES = (".png", ".jpg", ".jpeg", ".exr", ".tif", ".tiff")


def builtin_hdri_dir() -> Path:
    """The bpy wheel's studio-light world folder; raises when bpy is not installed."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError("bpy is not installed (pip install '.[render]'); it also "
                                "provides the built-in HDRIs. Or set lighting.hdri_dir.")
    root = Path(next(iter(spec.submodule_search_locations)))
    found = sorted(root.glob("*/datafiles/studiolights/world"))
    if not found:
        raise ConfigError(f"no datafiles/studiolights/world folder inside {root}")
    return found[-1]


def files_by_stem(folder: Path, suffixes: tuple[str, ...], key: str) -> dict[str, Path]:
    """Files of ``folder`` with one of ``suffixes``, by stem, sorted; FileNotFoundError naming
    the config ``key`` when the folder is missing or holds none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(f"{key} {folder} is not a folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in suffixes)
    if not files:
        raise ConfigError(f"{key} {folder} holds no {', '.join(suffixes)} files")
    return {p.stem: p for p in files}


def list_hdris(hdri_dir: Path | None) -> dict[str, Path]:
    """HDRI name -> file. ``None`` means the built-in set."""
    folder = builtin_hdri_dir() if hdri_dir is None else hdri_dir
    return files_by_stem(folder, HDRI_SUFFIXES, "lighting.hdri_dir")


def list_textures(texture_dir: Path | None) -> dict[str, Path]:
    """Skin texture name -> image file (UV albedo maps in the body model's UV layout);
    empty when ``texture_dir`` is None."""
    if texture_dir is None:
        return {}
    return files_by_stem(texture_dir, TEXTURE_SUFFIXES, "appearance.texture_dir")
