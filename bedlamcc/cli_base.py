"""What both command lines (``bedlamcc``, ``blade``) share (stdlib only, so ``--help`` stays
instant): bad input is one line on stderr, every option shows its default, ``--version``.

``OneLineParser`` reports argparse's own errors (unknown option, bad ``--batch-size``) as
``PROG: error: MESSAGE`` without the usage block; ``run_command`` turns any ``BedlamError``
into ``PROG COMMAND: error: MESSAGE`` with the error's ``exit_code`` (2, or 130 for Ctrl-C).
Anything else is a bug and keeps its traceback.
"""
from __future__ import annotations

import argparse
import os
import re
import sys

from bedlamcc.errors import BedlamError


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows "(default: X)" after every option that has a default; required options and options
    whose help states their default themselves are left as written. In the description and the
    epilog, lines indented by two spaces (the examples) are kept as written; the rest is filled."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        parts, prose = [], []
        for line in text.splitlines():
            if line.startswith("  ") or not line.strip():
                if prose:
                    parts.append(super()._fill_text(" ".join(prose), width, indent))
                    prose = []
                parts.append(indent + line if line.strip() else "")
            else:
                prose.append(line)
        if prose:
            parts.append(super()._fill_text(" ".join(prose), width, indent))
        return "\n".join(parts)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        states_it = "%(default)" in text or "default:" in text
        flag = isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction))  # its name says it
        unset = flag or default is None or default is argparse.SUPPRESS or default is False or default == []
        if states_it or action.required or unset:
            return text
        return text + " (default: %(default)s)"


def add_examples(parser: argparse.ArgumentParser, *examples: str) -> None:
    """Append an "examples:" block (each a command line, kept as written) to ``parser``'s epilog."""
    block = "examples:\n" + "\n".join(f"  {line}" for line in examples)
    parser.epilog = f"{parser.epilog}\n\n{block}" if parser.epilog else block


def package_version() -> str:
    """The installed distribution's version (``unknown`` when run from an uninstalled tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("bedlamcc")
    except PackageNotFoundError:
        return "unknown (not installed)"


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line (exit code 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _int_at_least(text: str, minimum: int) -> int:
    if not re.fullmatch(r"\s*[+-]?[0-9]+\s*", text):
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}")
    value = int(text)
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _int_at_least(text, 1)


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _int_at_least(text, 0)


def fraction(text: str) -> float:
    """argparse type: a finite number in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:  # NaN fails too
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text}")
    return value


def keep_caches_out_of_tmp() -> None:
    """torch makes its compiler cache folder ``$TMPDIR/torchinductor_USER`` when it is imported
    (transformers imports it): point it at ``~/.cache/torchinductor`` instead, unless the user
    chose (``TORCHINDUCTOR_CACHE_DIR``), so that a killed run leaves nothing in TMPDIR."""
    os.environ.setdefault("TORCHINDUCTOR_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "torchinductor"))


def run_command(args: argparse.Namespace, prog: str) -> int:
    """Run ``args.func(args)``; a BedlamError becomes one line on stderr and its exit code."""
    keep_caches_out_of_tmp()
    try:
        return int(args.func(args) or 0)
    except BedlamError as error:
        print(f"{prog} {args.command}: error: {error}", file=sys.stderr)
        return error.exit_code
