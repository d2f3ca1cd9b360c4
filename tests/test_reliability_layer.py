"""The shared validation and interrupt layer, in-process."""

from __future__ import annotations

import codecs
import os
import signal
import subprocess
import sys
import time

import pytest

from reliability_support import cli_env, wait_until
from scmc.errors import SCMCError
from scmc.interrupts import Interrupted, deferred_signals, handle_termination
from scmc.validation import (MAX_MAGNITUDE, magnitude_problem, parse_json, read_text,
                             regular_file)


def test_fifo_refused_without_opening_it(tmp_path):
    fifo = tmp_path / "p.json"
    os.mkfifo(fifo)
    start = time.monotonic()
    with pytest.raises(SCMCError, match="FIFO, not a regular file"):
        read_text(fifo)
    assert time.monotonic() - start < 1


@pytest.mark.parametrize("path, words", [("", "empty path"), ("/dev/null", "device"),
                                         ("/usr", "folder"), ("nope/x.json", "no such file")])
def test_non_files_refused(path, words):
    with pytest.raises(SCMCError, match=words):
        regular_file(path)


def test_trailing_slash_refused(tmp_path):
    (tmp_path / "m.json").write_text("{}")
    with pytest.raises(SCMCError, match="cannot end with '/'"):
        regular_file(f"{tmp_path}/m.json/")
    assert regular_file(tmp_path / "m.json") == tmp_path / "m.json"


def test_text_with_bom_and_not_utf8(tmp_path):
    (tmp_path / "a").write_bytes(codecs.BOM_UTF8 + b'{"x": 1}')
    assert parse_json(read_text(tmp_path / "a"), "a") == {"x": 1}
    (tmp_path / "b").write_bytes(b'{"x": "M\xfcller"}')
    with pytest.raises(SCMCError, match="not UTF-8 text"):
        read_text(tmp_path / "b")


@pytest.mark.parametrize("text, words", [("[1, " + "9" * 21 + "]", "integer of 21 digits"),
                                         ("[" + "9" * 5000 + "]", "integer of 5000 digits"),
                                         ("[NaN]", "NaN"), ("[-Infinity]", "-Infinity"),
                                         ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
                                         ("[1,", "not valid JSON")])
def test_json_refusals(text, words):
    with pytest.raises(SCMCError, match=words):
        parse_json(text, "f.json")


def test_json_keeps_64_bit_integers():
    assert parse_json(f"[{2 ** 63}, -{2 ** 63}, 1.5e308]", "f") == [2 ** 63, -2 ** 63, 1.5e308]


def test_magnitude_band():
    assert magnitude_problem([0.0, 1e-20, -3e29]) is None
    assert "exceeds" in magnitude_problem([1.0, 2 * MAX_MAGNITUDE])
    assert "below" in magnitude_problem([1.0, 1e-320])
    assert "below" in magnitude_problem([0.0, 1.0], allow_zero=False)


def test_deferred_signal_arrives_after_the_block():
    old = signal.getsignal(signal.SIGTERM)
    handle_termination()
    reached_end = False
    try:
        with pytest.raises(Interrupted) as info:
            with deferred_signals():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)
                reached_end = True
        assert reached_end and info.value.exit_code == 143
    finally:
        signal.signal(signal.SIGTERM, old)
        signal.signal(signal.SIGINT, signal.default_int_handler)


# A SIGINT in the middle of the command's imports (sent here by an import hook as a sub-command
# module loads: a core one with the package, an extension's as main() builds the parser): the
# command's first statement holds it, main() answers with one line.
_START_PROBE = """
import os, signal, sys
class Hook:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r}:
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, Hook())
sys.argv = [{argv0!r}, "--version"]
from scmc.cli import main
sys.exit(main())
"""


@pytest.mark.parametrize("module", ["scmc.cli.inflate", "fabrication.commands.nest"])
@pytest.mark.parametrize("argv0", ["/usr/local/bin/scmc-fab", "-m"])
def test_sigint_during_the_start_is_one_line(argv0, module):
    run = subprocess.run([sys.executable, "-c", _START_PROBE.format(argv0=argv0, module=module)],
                         env=cli_env(),
                         capture_output=True, text=True, timeout=60)
    assert (run.returncode, run.stderr, run.stdout) == (130, "scmc-fab: interrupted\n", "")


def test_importing_the_cli_keeps_the_callers_handlers():
    """A program importing the command line (not running it) keeps Python's own SIGINT."""
    code = ("import signal, scmc.cli; "
            "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)")
    run = subprocess.run([sys.executable, "-c", code], env=cli_env(), capture_output=True, text=True,
                         timeout=60)
    assert run.stdout.strip() == "True", run.stderr


def test_worker_dies_with_its_parent(tmp_path):
    """A parent forks a worker (which calls worker_setup) and is SIGKILLed: the worker ends."""
    code = f"""
import os, sys, time
from scmc.interrupts import worker_setup
parent = os.getpid()
pid = os.fork()
if pid == 0:
    worker_setup(parent)
    time.sleep(60)
    os._exit(0)
open({str(tmp_path / 'pid')!r}, 'w').write(str(pid))
time.sleep(60)
"""
    proc = subprocess.Popen([sys.executable, "-c", code], env=cli_env())
    assert wait_until(lambda: (tmp_path / "pid").exists() and (tmp_path / "pid").read_text(), 20)
    worker = int((tmp_path / "pid").read_text())
    proc.kill()
    proc.wait()

    def gone() -> bool:
        try:
            state = open(f"/proc/{worker}/stat").read().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        return state == "Z"
    assert wait_until(gone, 5)


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_stale_staging_cleaned_only_when_ours_and_dead(tmp_path):
    from scmc.staging import OUTPUT_MARKER, STAGE_MARKER, clean_stale, staged_folder

    dead = _dead_pid()
    stale = tmp_path / f".out.scmc-{dead}-123-abc.tmp"
    stale.mkdir()
    (stale / STAGE_MARKER).write_text(str(dead))
    (stale / "big.step").write_text("half written")
    no_marker = tmp_path / f".out.scmc-{dead}-123-def.tmp"   # not provably ours: kept
    no_marker.mkdir()
    (no_marker / "x").write_text("?")
    live = tmp_path / f".out.scmc-{os.getpid()}-0-ghi.tmp"     # its owner still runs: kept
    live.mkdir()
    (live / STAGE_MARKER).write_text("")
    stale_file = tmp_path / f".m.json.scmc-{dead}-123-jkl.tmp"
    stale_file.write_text("{")
    user = tmp_path / ".config"
    user.mkdir()
    with staged_folder(tmp_path / "out", "test") as tmp:
        (tmp / "a.txt").write_text("new")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted([".config", no_marker.name, live.name, "out"])
    assert (tmp_path / "out" / OUTPUT_MARKER).is_file() and (tmp_path / "out" / "a.txt").is_file()
    assert clean_stale(tmp_path) == []


def test_old_output_of_a_killed_swap_is_restored(tmp_path):
    from scmc.staging import clean_stale

    dead = _dead_pid()
    old = tmp_path / f".fab.scmc-{dead}-123-xyz.old"      # killed between the two renames
    old.mkdir()
    (old / "gridshell.step").write_text("previous")
    assert clean_stale(tmp_path) == [old.name]
    assert (tmp_path / "fab" / "gridshell.step").read_text() == "previous"


def test_output_folder_rules(tmp_path, monkeypatch):
    from scmc.staging import OUTPUT_MARKER, output_folder

    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / OUTPUT_MARKER).write_text("{}")
    (tmp_path / "mine" / "x").write_text("")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "x").write_text("")
    (tmp_path / "empty").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "mine")
    assert output_folder("mine") == tmp_path / "mine"
    assert output_folder("empty") == tmp_path / "empty"
    assert output_folder("link") == tmp_path / "mine"          # the link stays, its target changes
    assert output_folder("other", force=True) == tmp_path / "other"
    for path, force, inputs, words in [("other", False, (), "did not write"),
                                       ("mine", True, ("mine/x",), "holds the input"),
                                       (".", True, (), "a name of its own"),
                                       ("", True, (), "a name of its own"),
                                       (str(tmp_path.parent), True, (), "current folder"),
                                       ("mine/x", False, (), "not a folder"),
                                       ("nope/out", False, (), "does not exist")]:
        with pytest.raises(SCMCError, match=words):
            output_folder(path, force, inputs)


def test_error_line_after_a_stage_line_left_open(capsys):
    """A signal between a stage's label and its ``try`` leaves the line open (no " failed"):
    the command's one error line must still start a line of its own."""
    from scmc.progress import Progress, end_open_line

    stage = Progress(1).stage("writing")
    stage.__enter__()
    end_open_line()
    print("scmc-fab: interrupted", file=sys.stderr)
    assert capsys.readouterr().err.splitlines() == ["[1/1] writing ...", "scmc-fab: interrupted"]
    end_open_line()   # once ended, nothing more
    assert capsys.readouterr().err == ""
    stage.__exit__(None, None, None)
