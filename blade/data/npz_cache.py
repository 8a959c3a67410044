"""Arrays kept in one ``.npz`` file with the fingerprint of what made them (a body pool, a
detected set): read back when the fingerprint matches, rebuilt otherwise; a folder or a file
that is not such an archive is a one-line ConfigError naming the config key, never overwritten."""
from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from bedlamcc.atomic import atomic_write_bytes
from bedlamcc.errors import ConfigError


def save_arrays(path: Path, fingerprint: str, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` and ``fingerprint`` to ``path`` atomically."""
    buffer = io.BytesIO()
    np.savez(buffer, fingerprint=np.array(fingerprint), **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def load_arrays(path: Path, fingerprint: str, names: list[str], key: str, what: str) -> dict[str, np.ndarray] | None:
    """The arrays ``names`` stored at ``path`` if they were made with ``fingerprint``, else None
    (also when there is no file); ConfigError naming config ``key`` when ``path`` is a folder or
    not an archive of ``what`` (e.g. "body pool")."""
    if path.is_dir():
        raise ConfigError(f"{key} {path}: a folder; name a file (e.g. {path}/{what.replace(' ', '_')}.npz)")
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            if str(data["fingerprint"]) != fingerprint:
                return None
            return {name: data[name] for name in names}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        raise ConfigError(f"{path}: not a {what} ({type(error).__name__}); remove it or give "
                          f"{key} another path") from None
