"""What both command lines share in their ``--help`` (stdlib only, so help stays instant):
the formatter that shows every default, and the installed version for ``--version``."""
from __future__ import annotations

import argparse


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows "(default: X)" after every option that has a default; required options and options
    whose help states their default themselves are left as written."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("%(default)" in text or action.required or default is None or default is argparse.SUPPRESS
                or default is False or default == []):
            return text
        return text + " (default: %(default)s)"


def package_version() -> str:
    """The installed distribution's version (``unknown`` when run from an uninstalled tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("bedlamcc")
    except PackageNotFoundError:
        return "unknown (not installed)"
