"""``scmc-fab sweep`` against a real Dask scheduler and two workers started here as separate
processes (``dask scheduler``, ``dask worker`` over TCP on 127.0.0.1 only), a worker killed
by SIGKILL in the middle of a variant, and the client interrupted by SIGINT then resumed.

The reference is the same SPEC run in this process without Dask (``serial``): the same
variant folders, the same files and the same metrics whichever worker ran what."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT
from fabrication.sweep import read_spec, run_sweep
from test_sweep import SPEC as WINDOW_SPEC
from test_sweep import tree

# small unduloids (0.03 s a mesh) through check and the DXF export (which forks its writers
# inside the worker); beams sized for cells of about 0.1
SPEC = """
stages = ["generate", "check", "export"]
keep = ["generate", "export"]
[generate]
surface = "unduloid"
neck = 0.3
cells = [6, 6]
step = 0.1
[export]
formats = "dxf"
beam_height = 0.01
beam_width = 0.005
[axes]
"generate.neck" = {{ start = 0.2, stop = 0.4, num = {necks} }}
"generate.step" = [0.08, 0.1, 0.12]
"""
TIMEOUT = 120


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def start(*args: str, log: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], env=env(), stdout=open(log, "wb"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def stop(procs: list[subprocess.Popen]) -> None:
    """The workers first (a scheduler gone first leaves them retrying to reach it)."""
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two single-threaded workers on 127.0.0.1; its address and the
    workers' processes (which run the tasks themselves: no nanny), in process id order."""
    from distributed import Client

    file = tmp_path / "scheduler.json"
    procs = [start("dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                   "--scheduler-file", str(file), log=tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + TIMEOUT
        while not file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for k in range(2):
            procs.append(start("dask", "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                               "--no-nanny", "--no-dashboard", "--name", f"w{k}",
                               log=tmp_path / f"worker{k}.log"))
        with Client(address, timeout=TIMEOUT) as client:
            client.wait_for_workers(2, timeout=TIMEOUT)
            pids = sorted(client.run(os.getpid).values())
        assert sorted(p.pid for p in procs[1:]) == pids
        yield address, sorted(procs[1:], key=lambda p: p.pid)
    finally:
        stop(procs)


def spec_file(tmp_path: Path, necks: int) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(SPEC.format(necks=necks), encoding="utf-8")
    return path


def sweep_cli(*args: str) -> subprocess.Popen:
    """The command in a process group of its own, as a terminal starts it."""
    return subprocess.Popen([sys.executable, "-m", "scmc.cli", "sweep", *args], env=env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def same_as_serial(tmp_path: Path, spec_path: Path, out: Path) -> list[dict]:
    """Every variant of ``out`` ok, its files and metrics those of the serial run."""
    ref = run_sweep(read_spec(spec_path), tmp_path / "serial", serial=True)
    rows = [json.loads((out / "variants" / r["variant"] / "result.json").read_text()) for r in ref.rows]
    for mine, theirs in zip(rows, ref.rows):
        assert mine["status"] == theirs["status"] == "ok", mine["error"]
        assert mine["metrics"] == theirs["metrics"]
        a, b = (tree(o / "variants" / mine["variant"]) for o in (out, tmp_path / "serial"))
        a.pop("result.json"), b.pop("result.json")
        assert a == b and any(k.startswith("export/panels/") for k in a)
    return rows


def test_real_scheduler_two_workers(tmp_path, cluster):
    """The window sweep (volume x edge length through the export, one variant refused by
    the ODCP) through the command line against the scheduler: as the serial run."""
    address, workers = cluster
    spec_path = tmp_path / "window.toml"
    spec_path.write_text(WINDOW_SPEC, encoding="utf-8")
    proc = sweep_cli(str(spec_path), "-o", str(tmp_path / "out"), "--scheduler", address)
    out, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, err
    assert "4 variants, 1 not ok, 4 run" in out and "on 2 worker(s)" in out
    assert err.count("dashboard") == 1 and err.count("failed (generate): ") == 1
    ref = run_sweep(read_spec(spec_path), tmp_path / "serial", serial=True)
    for theirs in ref.rows:
        mine = json.loads((tmp_path / "out" / "variants" / theirs["variant"] / "result.json").read_text())
        assert (mine["status"], mine["error"], mine["metrics"]) == \
            (theirs["status"], theirs["error"], theirs["metrics"])
        a, b = (tree(o / "variants" / mine["variant"]) for o in (tmp_path / "out", tmp_path / "serial"))
        assert a.pop("result.json") and b.pop("result.json") and a == b
        assert int(mine["worker"].rsplit(":", 1)[1]) in {w.pid for w in workers}


def staging_of(folder: Path, pid: int) -> list[str]:
    """Staging folders of the variants process ``pid`` is writing."""
    pattern = re.compile(rf"^\.(\w+)\.scmc-{pid}-\d+-\w+\.tmp$")
    try:
        return [m[1] for name in os.listdir(folder) if (m := pattern.match(name))]
    except OSError:
        return []


def test_worker_killed_mid_variant(tmp_path, cluster):
    """SIGKILL one worker while it writes a variant: the scheduler reruns that variant on the
    other worker, the sweep completes with every result, and the killed worker's staging
    folder is cleaned away."""
    address, workers = cluster
    pids = [w.pid for w in workers]
    spec_path = spec_file(tmp_path, necks=8)
    variants = tmp_path / "out" / "variants"
    proc = sweep_cli(str(spec_path), "-o", str(tmp_path / "out"), "--scheduler", address)
    try:
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline and not (caught := staging_of(variants, pids[0])):
            time.sleep(0.002)
        assert caught, "the worker never started a variant"
        os.kill(pids[0], signal.SIGKILL)
        workers[0].wait(timeout=TIMEOUT)   # reaped: no zombie holding its process id
        out, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "24 variants, 0 not ok, 24 run" in out
    rows = same_as_serial(tmp_path, spec_path, tmp_path / "out")
    rerun = next(r for r in rows if r["variant"] == caught[0])
    assert rerun["worker"].endswith(f":{pids[1]}")   # finished by the surviving worker
    assert not [n for n in os.listdir(variants) if n.startswith(".")]


def test_interrupt_then_resume(tmp_path):
    """SIGINT to the client and its local cluster of two (the whole process group, as Ctrl-C
    in a terminal): one line, no worker's traceback, exit 130, the finished variants kept
    (and in the table); ``--resume`` runs only the others."""
    spec_path = spec_file(tmp_path, necks=6)
    variants = tmp_path / "out" / "variants"
    proc = sweep_cli(str(spec_path), "-o", str(tmp_path / "out"), "--workers", "2")
    try:
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline and len(list(variants.glob("*/result.json"))) < 3:
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err.rstrip("\n").splitlines()[-1] == "scmc-fab: interrupted"
    assert "Traceback" not in err
    kept = {p.parent.name: p.stat().st_mtime_ns for p in variants.glob("*/result.json")}
    assert 3 <= len(kept) < 18
    with open(tmp_path / "out" / "results.csv") as fh:
        status = [line.split(",")[4] for line in fh.readlines()[1:]]
    assert status.count("ok") == len(kept) and status.count("pending") == 18 - len(kept)
    proc = sweep_cli(str(spec_path), "-o", str(tmp_path / "out"), "--workers", "2", "--resume")
    out, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, err
    assert f"{18 - len(kept)} run" in out and f"{len(kept)} kept from before" in out
    assert {k: (variants / k / "result.json").stat().st_mtime_ns for k in kept} == kept
    with open(tmp_path / "out" / "results.csv") as fh:
        assert [line.split(",")[4] for line in fh.readlines()[1:]] == ["ok"] * 18
