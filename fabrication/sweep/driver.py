"""The sweep on Dask: every variant a task chain, results streamed back, nothing lost.

A film task per distinct set of inflate options (keyed by its content, so Dask runs it once
however many variants need it), then one task per variant (:func:`.variant.run_variant`),
which writes its folder itself as soon as it is finished. The input files are scattered to
every worker once. The scheduler reruns the tasks of a worker that dies; a task that still
fails (a worker killed over and over) is recorded in the table and rerun by ``--resume``.
An interrupt cancels what is left and closes the cluster; the table is written in every case
from the variant folders on disk, which are the record.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scmc.errors import SCMCError
from scmc.staging import OUTPUT_MARKER, clean_stale, output_folder

from .spec import SweepSpec
from .variant import RESULT, VARIANTS, VariantTask, digest, one_line, plan, run_film, run_variant

CONNECT_TIMEOUT_S = 10.0   # an unreachable scheduler is reported after this long
TABLE_EVERY_S = 30.0       # the results table is rewritten this often while a sweep runs


@dataclass
class SweepOutcome:
    """What a sweep did: every variant's row in SPEC order and how many ran this time."""

    out: Path
    tasks: list[VariantTask]
    rows: list[dict[str, Any]]
    reused: int                       # finished before (--resume) and not rerun
    ran: int = 0
    wall_s: float = 0.0               # the whole call: cluster start and close, variants, tables, plots
    run_s: float = 0.0                # from the first task submitted to the last result
    workers: int = 0
    dashboard: str | None = None
    lost: dict[str, str] = field(default_factory=dict)   # key -> error of a task that never wrote

    @property
    def failed(self) -> int:
        return sum(r["status"] != "ok" for r in self.rows)


def read_inputs(spec: SweepSpec) -> tuple[dict[str, tuple[str, bytes]], dict[str, str]]:
    """The input files (name, bytes) by digest, and "stage.option" -> digest."""
    files, names = {}, {}
    for name, path in spec.inputs.items():
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise SCMCError(f"{spec.path}: {name}: cannot read {path}: {exc.strerror}") from None
        names[name] = digest(data)
        files[names[name]] = (path.name, data)
    return files, names


def sweep_folder(out: Path) -> Path:
    """The real sweep folder ``out`` names, once it may be written: refused if it holds
    anything but a sweep of this tool (nothing is written here)."""
    real = output_folder(out)
    marker = real / OUTPUT_MARKER
    if marker.is_file() and '"sweep"' not in marker.read_text(encoding="utf-8", errors="replace"):
        raise SCMCError(f"cannot write {out}: scmc-fab wrote it, but not as a sweep folder")
    return real


def prepare_out(real: Path) -> None:
    """Create the sweep folder with the tool's marker, and clean it of what killed runs left."""
    (real / VARIANTS).mkdir(parents=True, exist_ok=True)
    if not (real / OUTPUT_MARKER).is_file():
        (real / OUTPUT_MARKER).write_text('{"written_by": "scmc-fab", "kind": "sweep"}\n',
                                          encoding="utf-8")
    clean_stale(real / VARIANTS)   # staging folders of workers killed in an earlier run


def finished(out: Path, key: str) -> dict[str, Any] | None:
    """The row of a finished variant, or None."""
    try:
        return json.loads((out / VARIANTS / key / RESULT).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def run_sweep(spec: SweepSpec, out: str | os.PathLike, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, serial: bool = False,
              report: Callable[[str], None] | None = None) -> SweepOutcome:
    """Run every variant of ``spec`` into ``out``: in this process (``serial``), on the Dask
    scheduler at ``scheduler``, or on a local cluster of ``workers`` processes (default one
    per core). With ``resume``, variants finished before are kept and not rerun. The table
    and the plots are written even when an interrupt ends the sweep."""
    real = sweep_folder(Path(out))   # refused before anything starts
    files, names = read_inputs(spec)
    tasks = plan(spec, names)
    done = {t.key: row for t in tasks if resume and (row := finished(real, t.key)) is not None}
    todo = [t for t in tasks if t.key not in done]
    outcome = SweepOutcome(real, tasks, [], reused=len(done))
    say = report or (lambda line: None)
    from .table import write_tables

    lines = _Lines(say, len(todo),
                   lambda: write_tables(spec, collect_rows(real, tasks, outcome.lost), real))
    clock = time.perf_counter()
    try:
        with (nullcontext() if serial or not todo else dask_client(scheduler, workers)) as client:
            prepare_out(real)
            start = time.perf_counter()
            if client is None:
                outcome.workers = 1 if todo else 0
                _run_serial(todo, files, real, outcome, lines)
            else:
                outcome.workers = len(client.scheduler_info(n_workers=-1)["workers"])
                outcome.dashboard = client.dashboard_link
                say(f"sweep: {len(tasks)} variants, {len(done)} finished before, {len(todo)} to "
                    f"run on {outcome.workers} workers; dashboard {outcome.dashboard}")
                _run_dask(client, todo, files, real, outcome, lines)
            outcome.run_s = time.perf_counter() - start
    finally:   # after the cluster is closed: no variant is still being written meanwhile
        outcome.wall_s = time.perf_counter() - clock
        if (real / VARIANTS).is_dir():
            clean_stale(real / VARIANTS)
            outcome.rows = collect_rows(real, tasks, outcome.lost)
            from .table import write_outputs

            write_outputs(spec, outcome)
            outcome.wall_s = time.perf_counter() - clock
    return outcome


def collect_rows(out: Path, tasks: list[VariantTask], lost: dict[str, str]) -> list[dict[str, Any]]:
    """Every variant's row from its folder; those without one are 'lost' (their task never
    finished: the error says why) or 'pending' (not run yet)."""
    rows = []
    for task in tasks:
        row = finished(out, task.key)
        if row is None:
            status = "lost" if task.key in lost else "pending"
            row = {"variant": task.key, "params": task.params, "status": status, "stage": None,
                   "error": lost.get(task.key), "metrics": {}, "times": {}}
        rows.append(row)
    return rows


def _run_serial(todo: list[VariantTask], files: dict[str, tuple[str, bytes]], out: Path,
                outcome: SweepOutcome, lines: _Lines) -> None:
    """The same tasks one after the other in this process (the reference for the cluster)."""
    films: dict[str, dict[str, Any]] = {}
    for task in todo:
        film = None
        if task.film_key is not None:
            if task.film_key not in films:
                films[task.film_key] = run_film(task.options["inflate"], files)
            film = films[task.film_key]
        row = run_variant(task, film, files, str(out))
        outcome.ran += 1
        lines.row(row)


@contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A client of the scheduler at ``scheduler``, or of a new local cluster of ``workers``
    single-threaded processes on 127.0.0.1 (closed on leaving)."""
    import dask
    from distributed import Client, LocalCluster

    for name in ("distributed", "tornado", "bokeh"):
        logging.getLogger(name).setLevel(logging.CRITICAL)   # the sweep's own lines only
    if scheduler is not None:
        check_address(scheduler)
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SCMCError(f"cannot reach the scheduler {scheduler}: {one_line(exc)}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    # the export forks its writers and the nesting its solvers: workers must not be daemons
    with dask.config.set({"distributed.worker.daemon": False}), workers_ignore_sigint():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def check_address(address: str) -> None:
    """Refuse an address Dask cannot even parse (a half-made client would hang at exit)."""
    from distributed.comm.addressing import parse_address
    from distributed.comm.registry import get_backend

    try:
        get_backend(parse_address(address)[0])
    except (ValueError, TypeError) as exc:
        raise SCMCError(f"cannot reach the scheduler {address}: {one_line(exc)}") from None


@contextmanager
def workers_ignore_sigint() -> Iterator[None]:
    """Start the local workers with SIGINT ignored, which a new interpreter keeps: Ctrl-C in
    a terminal reaches the whole process group, and the client alone answers it (cancels,
    closes the cluster, writes the table) instead of each worker printing a traceback. A
    Ctrl-C during the start itself is not seen."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_dask(client: Any, todo: list[VariantTask], files: dict[str, tuple[str, bytes]], out: Path,
              outcome: SweepOutcome, lines: _Lines) -> None:
    """Submit the film and variant tasks; take the rows as they finish."""
    from distributed import as_completed

    (files_f,) = client.scatter([files], broadcast=True)
    films: dict[str, Any] = {}
    futures = {}
    for task in todo:
        film = None
        if task.film_key is not None:
            if task.film_key not in films:
                films[task.film_key] = client.submit(run_film, task.options["inflate"], files_f,
                                                     key=f"film-{task.film_key}")
            film = films[task.film_key]
        fut = client.submit(run_variant, task, film, files_f, str(out), key=f"variant-{task.key}")
        futures[fut.key] = (fut, task)
    try:
        for fut in as_completed([f for f, _ in futures.values()], loop=client.loop):
            task = futures[fut.key][1]
            try:
                row = fut.result()
            except Exception as exc:   # the task never wrote its folder (e.g. KilledWorker)
                outcome.lost[task.key] = one_line(exc)
                row = {"variant": task.key, "params": task.params, "status": "lost",
                       "error": outcome.lost[task.key], "times": {}}
            outcome.ran += 1
            lines.row(row)
            fut.release()
    finally:
        client.cancel([f for f, _ in futures.values()])


class _Lines:
    """One progress line per finished variant: how many, time so far and left (at the mean
    pace so far), failures, then the variant's key, parameters, time and status; and the
    results table rewritten every :data:`TABLE_EVERY_S` (``checkpoint``), so that it can be
    read while a long sweep runs."""

    def __init__(self, say: Callable[[str], None], total: int, checkpoint: Callable[[], None]) -> None:
        self.say, self.total, self.done, self.bad = say, total, 0, 0
        self.start = self.written = time.perf_counter()
        self.checkpoint = checkpoint

    def row(self, row: dict[str, Any]) -> None:
        self.done += 1
        self.bad += row["status"] != "ok"
        elapsed = time.perf_counter() - self.start
        left = elapsed / self.done * (self.total - self.done)
        params = " ".join(f"{name}={value}" for name, value in row["params"].items())
        status = row["status"] if row["status"] == "ok" else \
            f"{row['status']} ({row.get('stage')}): {row['error']}"
        took = row.get("times", {}).get("total")
        self.say(f"[{self.done}/{self.total} {elapsed:.0f} s, ~{left:.0f} s left, {self.bad} not ok] "
                 f"{row['variant'][:10]} {params}{f' {took:.2f} s' if took is not None else ''} {status}")
        if time.perf_counter() - self.written >= TABLE_EVERY_S and self.done < self.total:
            self.checkpoint()
            self.written = time.perf_counter()


def stderr_report(quiet: bool) -> Callable[[str], None]:
    """Progress lines on stderr (none when quiet)."""
    def say(line: str) -> None:
        if not quiet:
            print(line, file=sys.stderr, flush=True)
    return say
