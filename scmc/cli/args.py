"""The one set of argparse pieces of ``scmc-fab``: the parser class and the value converters.

Every converter raises :class:`argparse.ArgumentTypeError` with a message saying what was
expected; argparse turns it into one ``scmc-fab …: error: …`` line with exit code 2.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

_SIZE = re.compile(r"^\s*(\d+(?:\.\d*)?)\s*[xX×]\s*(\d+(?:\.\d*)?)\s*$")


# What a negative number looks like on the command line: argparse's own pattern knows only
# "-1" and "-.5", so "--volume -1e3" or "--volume -inf" would be read as an unknown option.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$",
                              re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2 (usage errors are user errors), and
    every float spelling of a negative number taken as a value."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parsed(text: str, kind: type, expected: str):
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None


def whole(text: str) -> int:
    """A whole number."""
    return _parsed(text, int, "a whole number")


def positive_int(text: str) -> int:
    """A whole number > 0."""
    value = whole(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {value}")
    return value


def number(text: str) -> float:
    """Any number (range checks belong to the library, which names the option)."""
    return _parsed(text, float, "a number")


def positive_float(text: str) -> float:
    """A positive finite number."""
    value = number(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return value


def sheet_size(text: str) -> tuple[float, float]:
    """A stock sheet size ``LENGTHxHEIGHT`` in millimetres."""
    match = _SIZE.match(text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected LENGTHxHEIGHT in mm (e.g. 6000x3210), "
                                         f"got {text!r}")
    return float(match.group(1)), float(match.group(2))


def output_folder_name(text: str) -> str:
    """An output folder of its own: not empty, not ``.`` or ``..`` (replacing the folder one
    stands in, or its parent, is never what was meant). The folder's contents are checked
    later, by :func:`scmc.staging.output_folder`."""
    if text.strip() == "" or Path(text).name in ("", ".", ".."):
        raise argparse.ArgumentTypeError(f"give the output folder a name of its own, got {text!r}")
    return text
