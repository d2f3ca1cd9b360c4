"""Fuzzing every option of every command, end to end (a fresh interpreter per run).

The options are read from the parser itself, so a new option is fuzzed as soon as it exists.
Each run happens in a fresh folder holding a valid mesh, a mutant, a FIFO, an earlier export and
an unrelated folder; the property: the error contract (exit code 0/1/2, one ``scmc-fab`` line
when it fails, no traceback, no warning, no hang) and, when it fails, the folder exactly as it
was; when it succeeds, the inputs and unrelated folders still as they were and nothing hidden
left behind.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import examples
from reliability_support import CLI_MODULE, assert_contract, hidden_entries, run_cli, snapshot

COMMANDS = [("check",), ("export",), ("nest",), ("generate", "unduloid"), ("generate", "trinoid"),
            ("generate", "noid")]
HOSTILE = ["0", "-1", "1", "2", "0.5", "1e-9", "1e-320", "1e308", "-1e308", "nan", "inf", "-inf",
           "1e400", "9" * 400, "abc", "", " ", "1x", "0x10", "1_0", "6000x3210", "1e308x1e308",
           "0x0", "-5x5", "2x"]
# Values that keep a run cheap when every option is valid.
SANE = {"--neck": ["0.3", "0.2"], "--step": ["0.1", "0.08"], "--cells": ["4", "6"],
        "--ends": ["2", "3", "4"], "--end-angle": ["30", "20"], "--t": ["1.0005", "1.2"],
        "--scale": ["1", "10"], "--sheet": ["6000x3210", "3000x2000", "plus", "minus"],
        "--time-limit": ["1", "2"], "--evaluations": ["5", "50"], "--seed": ["0", "3"]}
# Not drawn here (the nesting tests own them): time limits beyond the sane ones, negative seeds
# and seeds or evaluation counts beyond 64 bits.
NESTING_OWNED = {"--time-limit": {"1e308", "1e400", "inf", "9" * 400},
                 "--seed": {"-1", "9" * 400, "-1e308"}, "--evaluations": {"9" * 400}}
# An option that makes the default size expensive draws its size option too (through folds the
# default 8 x 16 piece is followed over ~15 continuation steps: 6-7 s of CPU per run).
NEEDS_SIZE = {"--folds": "--cells"}
INPUTS = ["m.json", "bad.json", "fifo.json", "dir", "nope.json", "m.json/", "/dev/null", "",
          "fab", "o.csv"]
OUTPUTS = ["out", "fab", "unrelated", ".", "", "m.json", "m.json/x", "dir/sub/deep", "/proc/x"]


def subparser(path: tuple[str, ...]) -> argparse.ArgumentParser:
    parser = importlib.import_module(CLI_MODULE).build_parser()
    for word in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[word]
    return parser


def option_values(action: argparse.Action) -> st.SearchStrategy:
    if action.choices:
        return st.sampled_from([*map(str, action.choices), "", "x"])
    name = action.option_strings[-1] if action.option_strings else action.dest
    if name in ("--out", "--output", "-o"):
        return st.sampled_from(OUTPUTS)
    pool = [v for v in HOSTILE if v not in NESTING_OWNED.get(name, ())]
    default = action.default if isinstance(action.default, (int, float)) and \
        not isinstance(action.default, bool) else None
    sane = SANE.get(name, []) + ([str(default), str(default * 2)] if default is not None else [])
    return st.one_of(st.sampled_from(sane or pool), st.sampled_from(pool))


@st.composite
def command_lines(draw, path: tuple[str, ...]):
    parser = subparser(path)
    argv = list(path)
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        if not action.option_strings:                       # the input file or folder
            argv.append(draw(st.sampled_from(INPUTS if path != ("check",) else INPUTS[:8])))
            continue
        if not action.required and not draw(st.booleans()):
            continue
        argv.append(draw(st.sampled_from(action.option_strings)))
        count = action.nargs if isinstance(action.nargs, int) else (0 if action.nargs == 0 else 1)
        argv += [draw(option_values(action)) for _ in range(count)]
    for flag, size in NEEDS_SIZE.items():
        if flag in argv and size not in argv:
            action = next(a for a in parser._actions if size in a.option_strings)
            argv += [size] + [draw(option_values(action)) for _ in range(action.nargs)]
    if "-q" not in argv and "--quiet" not in argv and draw(st.booleans()):
        argv.append("-q")
    return argv


@pytest.fixture(scope="module")
def earlier(small_export):
    """One real export (the session's, by the command line) to seed every run's folder."""
    return small_export


def stage(earlier, folder) -> None:
    shutil.copy(earlier / "m.json", folder / "m.json")
    shutil.copytree(earlier / "fab", folder / "fab", symlinks=True)
    text = (earlier / "m.json").read_text()
    (folder / "bad.json").write_text(text.replace('"t":', '"t":-', 1))
    os.mkfifo(folder / "fifo.json")
    (folder / "dir").mkdir()
    (folder / "unrelated").mkdir()
    (folder / "unrelated" / "keep.txt").write_text("not ours")
    (folder / "o.csv").write_text("panel,x_mm,y_mm\nA,0,0\nA,900,0\nA,900,600\nA,0,600\n")


def fuzz_run(earlier, tmp_path_factory, argv):
    folder = tmp_path_factory.mktemp("run", numbered=True)
    stage(earlier, folder)
    before = snapshot(folder)
    run = run_cli(*argv, cwd=folder, timeout=90)
    assert_contract(run)
    after = snapshot(folder)
    if run.returncode != 0:
        assert after == before, f"{argv}: a failed run changed its folder"
        return
    assert hidden_entries(folder) == [], argv
    kept = {k: v for k, v in before.items() if k.startswith(("m.json", "bad.json", "o.csv", "dir/"))}
    if "--force" not in argv:
        kept.update({k: v for k, v in before.items() if k.startswith("unrelated/")})
    assert {k: after.get(k) for k in kept} == kept, f"{argv}: an input or unrelated file changed"


@pytest.mark.parametrize("path", COMMANDS, ids=[" ".join(p) for p in COMMANDS])
def test_every_option(earlier, tmp_path_factory, path):
    @examples(default=3, long=80)
    @given(argv=command_lines(path))
    def one(argv):
        fuzz_run(earlier, tmp_path_factory, argv)

    one()
