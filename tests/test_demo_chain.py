"""The Makefile's demos as commands: every ``scmc-fab`` line parses with the command line's own
parser, reads only files of the repository or of an earlier line, and every target is phony.

The chains themselves are run by ``make demo`` and ``make demo-dome`` (too slow for the suite);
the README's quick start runs the same window chain in ``tests/test_readme.py``.
"""

from __future__ import annotations

import argparse
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from scmc.cli import build_parser
from scmc.film import read_boundary

ROOT = Path(__file__).resolve().parents[1]
MAKEFILE = (ROOT / "Makefile").read_text(encoding="utf-8")
needs_make = pytest.mark.skipif(shutil.which("make") is None, reason="GNU make is not installed")


def recipe(target: str, tmp: Path) -> list[list[str]]:
    """The ``scmc-fab`` command lines of ``target`` as make would run them (``make -n``), with
    the venv's stamp taken as up to date and the outputs under ``tmp``."""
    venv = tmp / "venv"
    out = subprocess.run(["make", "-n", "-o", f"{venv}/.installed-stamp", target, f"VENV={venv}",
                          f"OUT={tmp / 'out'}", f"DOME_OUT={tmp / 'dome'}"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    lines = [shlex.split(line) for line in out.replace("\\\n", " ").splitlines()]
    return [words[1:] for words in lines if words and words[0] == f"{venv}/bin/scmc-fab"]


def command_parser(argv: list[str]) -> argparse.ArgumentParser:
    """The sub-command's own parser (``generate mesh`` → the parser of ``mesh``)."""
    parser = build_parser()
    for word in argv:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or word not in subs[0].choices:
            return parser
        parser = subs[0].choices[word]
    return parser


def read_paths(argv: list[str]) -> list[Path]:
    """The files a command line reads: the values of its positional arguments."""
    args = vars(build_parser().parse_args(argv))
    positionals = [a.dest for a in command_parser(argv)._actions if not a.option_strings]
    return [Path(args[name]) for name in positionals if name in args and isinstance(args[name], str)]


@needs_make
@pytest.mark.parametrize("target, commands", [
    ("demo", ["inflate", "generate", "check", "export", "nest"]),
    ("demo-dome", ["generate", "check", "export", "nest"])])
def test_demo_lines_parse_and_chain(target, commands, tmp_path):
    lines = recipe(target, tmp_path)
    assert [argv[0] for argv in lines] == commands
    written: set[Path] = set()
    for argv in lines:
        args = build_parser().parse_args(argv)      # an unknown or malformed option exits here
        for path in read_paths(argv):
            assert path in written or (ROOT / path).is_file(), (argv, path)
        written |= {Path(p) for p in (getattr(args, "output", None), getattr(args, "out", None)) if p}


@needs_make
def test_demo_starts_from_the_drawn_window(tmp_path):
    inflate = recipe("demo", tmp_path)[0]
    (points,) = read_boundary(ROOT / read_paths(inflate)[0]).curves
    # the 2 x 2 m square wire of docs/whole-films.md, at z = 0
    assert np.allclose(np.abs(points[:, :2]).max(axis=0), 1.0) and np.allclose(points[:, 2], 0.0)
    assert build_parser().parse_args(inflate).volume == 1.0


def test_every_target_is_phony():
    targets = set(re.findall(r"^([A-Za-z][\w-]*):", MAKEFILE, re.M))
    (phony,) = re.findall(r"^\.PHONY:(.*)$", MAKEFILE, re.M)
    assert {"demo", "demo-dome", "test", "clean"} <= targets
    assert set(phony.split()) == targets
