"""Lazy public names for a package ``__init__``: ``import bedlamcc`` stays light (no numpy,
torch or bpy) and each name imports its module on first use."""
from __future__ import annotations

import importlib
from typing import Callable


def lazy_getattr(package: str, names: dict[str, str],
                 renamed: dict[str, str] | None = None) -> Callable[[str], object]:
    """A module ``__getattr__`` serving ``names`` (public name -> defining module); ``renamed``
    maps a public name to its name in that module. A public name must not be a submodule's
    name: importing the submodule would replace it on the package."""
    renamed = renamed or {}

    def __getattr__(name: str):
        if name in names:
            return getattr(importlib.import_module(names[name]), renamed.get(name, name))
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
