"""Shared helpers of the reliability, fuzz and interrupt tests.

One command-line runner (a fresh interpreter in its own process group, so a hang or a stray
worker can be found and killed), the error contract every command keeps, and probes for
what a run may leave behind: hidden staging entries and processes of its group.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from scmc.routes import Options, UnduloidSpec, generate

ROOT = Path(__file__).resolve().parents[1]
CLI_MODULE = "scmc.cli"
CLI = [sys.executable, "-m", CLI_MODULE]
# Markers of output that must never reach a user's terminal.
FORBIDDEN = ("Traceback", "Warning:", "warnings.warn", "Exception ignored")


@dataclass
class Run:
    """One finished (or killed) command: exit code, both streams, wall time, hang flag."""

    args: list[str]
    returncode: int | None
    stdout: str
    stderr: str
    seconds: float
    hung: bool


def cli_env(**extra: str) -> dict[str, str]:
    """The environment of a user's shell with this checkout on the path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PYTHONWARNINGS", None)
    env.update(extra)
    return env


def run_cli(*args: str, timeout: float = 120, cwd: str | os.PathLike | None = None,
            env: dict[str, str] | None = None) -> Run:
    """Run ``scmc-fab ARGS`` with stdin closed; a run past ``timeout`` is killed (with its
    whole process group) and reported as hung."""
    start = time.perf_counter()
    proc = subprocess.Popen([*CLI, *args], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd, env=env or cli_env(),
                            start_new_session=True, errors="replace")
    try:
        out, err = proc.communicate(timeout=timeout)
        hung = False
    except subprocess.TimeoutExpired:
        kill_group(proc.pid)
        out, err = proc.communicate()
        hung = True
    return Run(list(args), None if hung else proc.returncode, out, err,
               time.perf_counter() - start, hung)


def kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def error_lines(stderr: str) -> list[str]:
    """stderr without the ``[k/n] stage ...`` progress lines."""
    return [line for line in stderr.splitlines() if line.strip() and not line.startswith("[")]


def contract_problems(run: Run, codes: tuple[int, ...] = (0, 1, 2)) -> list[str]:
    """Every way ``run`` breaks the error contract (empty when it keeps it): it returned,
    with an allowed exit code, no traceback or warning, and when it failed exactly one
    ``scmc-fab: …`` line on stderr."""
    problems = []
    if run.hung:
        problems.append(f"hung (killed after {run.seconds:.0f} s)")
        return problems
    if run.returncode not in codes:
        problems.append(f"exit code {run.returncode}, expected one of {codes}")
    for marker in FORBIDDEN:
        if marker in run.stderr:
            problems.append(f"{marker!r} on stderr")
    if run.returncode != 0:
        lines = error_lines(run.stderr)
        if len(lines) != 1:
            problems.append(f"{len(lines)} error lines instead of one")
        elif not lines[0].startswith("scmc-fab"):
            problems.append(f"error line not from scmc-fab: {lines[0][:80]!r}")
    return problems


def assert_contract(run: Run, *codes: int) -> None:
    problems = contract_problems(run, codes or (0, 1, 2))
    assert not problems, f"{run.args}: {'; '.join(problems)}\n{run.stderr[-3000:]}"


def assert_one_line_error(run: Run, code: int, *words: str) -> None:
    """Failed with ``code`` and one error line naming every one of ``words``."""
    assert_contract(run, code)
    line = error_lines(run.stderr)[0]
    for w in words:
        assert w in line, line


def hidden_entries(folder: str | os.PathLike) -> list[str]:
    """Names starting with a dot: staging folders, temporary files, stray links."""
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


def snapshot(folder: str | os.PathLike) -> dict[str, bytes | str]:
    """Every file (its bytes) and link (its target) under ``folder``, by relative path."""
    folder = Path(folder)
    out: dict[str, bytes | str] = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif p.is_file():
            out[rel] = p.read_bytes()
        elif p.is_dir():
            out[rel + "/"] = ""
    return out


def group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes of process group ``pgid`` (Linux /proc)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if fields[0] != "Z" and int(fields[2]) == pgid:
            pids.append(int(entry))
    return pids


def wait_until(predicate, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return bool(predicate())


def small_mesh_dict() -> dict:
    """A small solved unduloid patch (6 x 6 cells, scale 10) as its decoded scmc-mesh JSON."""
    return json.loads(_small_mesh_text())


_CACHE: dict[str, str] = {}


def _small_mesh_text() -> str:
    if "mesh" not in _CACHE:
        from scmc.codec import mesh_to_json_dict

        mesh = generate(UnduloidSpec(0.3, (6, 6), 0.1), Options(scale=10)).mesh
        data = mesh_to_json_dict(mesh)
        data["meta"] = {}   # no timings: files made from it are the same on every run
        _CACHE["mesh"] = json.dumps(data, separators=(",", ":"))
    return _CACHE["mesh"]


def write_small_mesh(path: str | os.PathLike) -> Path:
    path = Path(path)
    path.write_text(_small_mesh_text() + "\n", encoding="utf-8")
    return path


def dump_json(data, path: str | os.PathLike) -> Path:
    """Write ``data`` as JSON whatever its integers' size (a hostile file, not a mesh)."""
    limit = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)
    try:
        text = json.dumps(data, separators=(",", ":"))
    finally:
        sys.set_int_max_str_digits(limit)
    Path(path).write_text(text, encoding="utf-8")
    return Path(path)
