"""What both command lines (``bedlamcc``, ``blade``) share: bad input is one line on stderr.

``OneLineParser`` reports argparse's own errors (unknown option, bad ``--batch-size``) as
``PROG: error: MESSAGE`` without the usage block; ``run_command`` turns any ``BedlamError``
into ``PROG COMMAND: error: MESSAGE`` with the error's ``exit_code`` (2, or 130 for Ctrl-C).
Anything else is a bug and keeps its traceback.
"""
from __future__ import annotations

import argparse
import re
import sys

from bedlamcc.errors import BedlamError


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


def run_command(args: argparse.Namespace, prog: str) -> int:
    """Run ``args.func(args)``; a BedlamError becomes one line on stderr and its exit code."""
    try:
        return int(args.func(args) or 0)
    except BedlamError as error:
        print(f"{prog} {args.command}: error: {error}", file=sys.stderr)
        return error.exit_code
