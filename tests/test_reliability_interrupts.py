"""Interrupted exports and nestings: the previous output survives, no staging folder outlives
the next run, no worker outlives its parent, and SIGINT/SIGTERM end with one line."""

from __future__ import annotations

import shutil
import signal
import subprocess
import threading
import time

import pytest

from reliability_support import (CLI, cli_env, error_lines, group_members, hidden_entries,
                                 kill_group, run_cli, snapshot, wait_until, write_small_mesh)

EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Started:
    """A command running in its own process group, its stderr collected line by line."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen([*CLI, *args], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                     env=cli_env(), start_new_session=True)
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        buf = ""
        for chunk in iter(lambda: self.proc.stderr.read(1), ""):
            buf += chunk
            if chunk in ("\n", "."):       # a stage line is printed before its work starts
                self.lines = buf.splitlines()

    def wait_for(self, marker: str | float, timeout: float = 120) -> None:
        """Until a stderr line starts with ``marker`` (a stage, e.g. ``"[4/7]"``) or, for a
        number, that many seconds."""
        if isinstance(marker, float):
            time.sleep(marker)
            return
        assert wait_until(lambda: any(ln.startswith(marker) for ln in self.lines)
                          or self.proc.poll() is not None, timeout), self.lines

    def finish(self, timeout: float = 60) -> int:
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            kill_group(self.proc.pid)
            raise AssertionError(f"still running {timeout} s after the signal")
        self.reader.join(5)
        return code


@pytest.fixture(scope="module")
def previous(tmp_path_factory):
    """A mesh, its export and its nesting: the 'previous outputs' every interrupt must spare.
    The export is made again once the nesting is there, as every later export here is (its
    report shows the nesting beside it): an export the signal comes too late for writes the
    same files."""
    root = tmp_path_factory.mktemp("interrupts")
    mesh = write_small_mesh(root / "mesh.json")
    export = ("export", str(mesh), "--out", str(root / "fab"), "-q")
    for args in (export, ("nest", str(root / "fab"), "--out", str(root / "nesting"), "-q",
                          "--time-limit", "4"), export):
        run = run_cli(*args)
        assert run.returncode == 0, run.stderr
    return root, {name: snapshot(root / name) for name in ("fab", "nesting")}


@pytest.fixture()
def workspace(previous, tmp_path):
    """A fresh copy of the previous outputs for one test."""
    src, before = previous
    for name in ("mesh.json", "fab", "nesting"):
        if (src / name).is_dir():
            shutil.copytree(src / name, tmp_path / name, symlinks=True)
        else:
            shutil.copy2(src / name, tmp_path / name)
    return tmp_path, before


def interrupted(started: Started, sig: signal.Signals, pgid: int) -> int:
    started.proc.send_signal(sig)
    code = started.finish()
    # every worker of the group dies with its parent
    assert wait_until(lambda: not group_members(pgid), 5), f"workers alive: {group_members(pgid)}"
    return code


def assert_clean_end(started: Started, code: int, sig: signal.Signals) -> None:
    if sig == signal.SIGKILL:
        assert code == -signal.SIGKILL
        return
    if code == 0:                    # the run was already done: a complete new output
        return
    assert code in (130, EXIT[sig]), started.lines
    assert error_lines("\n".join(started.lines)) == ["scmc-fab: interrupted"], started.lines


def next_run_cleans(root, out: str) -> None:
    """A later run with the same output folder leaves no staging folder of a killed one.
    Stale staging is cleared when a run stages its folder, whatever it writes: the DXF sheets
    alone (no OCCT checkers, no rendering) make it a real export that stages and swaps."""
    run = run_cli("export", str(root / "mesh.json"), "--out", str(root / out), "-q",
                  "--no-preview", "--formats", "dxf")
    assert run.returncode == 0, run.stderr
    assert hidden_entries(root) == []
    shutil.rmtree(root / out)


EXPORT_POINTS = [
    pytest.param(signal.SIGINT, 0.6, id="SIGINT-startup"),
    pytest.param(signal.SIGINT, "[4/7]", id="SIGINT-step-and-workers"),
    pytest.param(signal.SIGINT, "[6/7]", id="SIGINT-validity"),
    pytest.param(signal.SIGTERM, "[1/7]", id="SIGTERM-offset-check"),
    pytest.param(signal.SIGTERM, "[4/7]", id="SIGTERM-step-and-workers"),
    pytest.param(signal.SIGKILL, "[4/7]", id="SIGKILL-step-and-workers"),
    pytest.param(signal.SIGKILL, "[6/7]", id="SIGKILL-validity"),
]


def interrupt_and_judge(workspace, out: str, argv: list[str], sig, point, settle: float = 0.0) -> None:
    """Start ``argv``, signal it at ``point``, then judge: a clean end, the previous ``out``
    intact, no staging left (after a SIGKILL: none after the next run), no worker alive."""
    root, before = workspace
    started = Started(*argv)
    started.wait_for(point)
    time.sleep(settle)
    code = interrupted(started, sig, started.proc.pid)
    assert_clean_end(started, code, sig)
    assert snapshot(root / out) == before[out]
    if sig != signal.SIGKILL:
        assert hidden_entries(root) == []
    next_run_cleans(root, "fab-next")


@pytest.mark.parametrize("sig, point", EXPORT_POINTS)
def test_interrupted_export(workspace, sig, point):
    root = workspace[0]
    interrupt_and_judge(workspace, "fab", ["export", str(root / "mesh.json"), "--out", str(root / "fab")],
                        sig, point)


NEST_POINTS = [
    pytest.param(signal.SIGINT, "[2/4]", id="SIGINT-nesting"),
    pytest.param(signal.SIGTERM, "[2/4]", id="SIGTERM-nesting"),
    pytest.param(signal.SIGKILL, "[2/4]", id="SIGKILL-nesting"),
]


@pytest.mark.parametrize("sig, point", NEST_POINTS)
def test_interrupted_nest(workspace, sig, point):
    root = workspace[0]
    interrupt_and_judge(workspace, "nesting", ["nest", str(root / "fab"), "--out", str(root / "nesting"),
                                               "--time-limit", "30"], sig, point, settle=1.0)
