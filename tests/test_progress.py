"""Progress inside a stage: a bar redrawn in place on a terminal, a few plain lines in a log,
nothing when disabled; the stage lines themselves unchanged."""

from __future__ import annotations

import io

import numpy as np
import pytest

from scmc.routes import Options, UnduloidSpec, generate
from scmc.progress import LOG_EVERY, Progress


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def run(stream: io.StringIO, enabled: bool = True, total: int | None = 1000, n: int = 1000,
        step: float = 0.05, notes: bool = True) -> str:
    """A stage of ``n`` units, each taking ``step`` seconds of the fake clock (and naming
    its part in the note, with ``notes``)."""
    clock = Clock()
    progress = Progress(1, enabled=enabled, stream=stream, clock=clock)
    with progress.stage("work"):
        bar = progress.bar(total, "parts")
        for k in range(n):
            clock.now += step
            bar.advance(note=f"part {k}" if notes else None)
    return stream.getvalue()


def test_log_gets_bounded_plain_lines():
    text = run(io.StringIO())           # 1000 parts in 50 s
    lines = text.splitlines()
    assert "\r" not in text
    assert lines[0] == "[1/1] work ..."
    assert lines[-1] == "[1/1] work ... done in 50.00 s"
    body = lines[1:-1]
    # one line per tenth at most, plus one per LOG_EVERY seconds: never a flood
    assert 5 <= len(body) <= 10 + 50 / LOG_EVERY
    assert all(line.startswith("[1/1]   ") and "/1000 parts, " in line for line in body)
    assert body[0] == "[1/1]   100/1000 parts, 10 %, part 99, 5.0 s"


def test_log_without_total_counts_every_few_seconds():
    lines = run(io.StringIO(), total=None, n=400, step=0.1).splitlines()    # 40 s
    body = lines[1:-1]
    assert 1 <= len(body) <= 40 / LOG_EVERY + 1
    assert all(line.startswith("[1/1]   ") and " parts, part " in line and "%" not in line
               for line in body)


def test_short_stage_logs_no_progress_line():
    assert run(io.StringIO(), n=10, step=0.01) == "[1/1] work ... done in 0.10 s\n"


def test_terminal_gets_updates_in_place():
    text = run(Terminal(), n=100, step=0.2)
    assert text.count("\n") == 1 and text.endswith("\n")     # one line, redrawn
    draws = text.split("\r")
    assert draws[0] == "[1/1] work ..."
    assert len(draws) > 10
    assert draws[1].startswith("[1/1] work ... 1/1000 parts |")
    assert draws[-1].startswith("[1/1] work ... done in 20.00 s")
    # the end overwrites the longest bar drawn
    assert len(draws[-1].rstrip("\n")) >= max(len(d) for d in draws[1:-1])


def test_terminal_redraws_at_most_every_tenth_of_a_second():
    text = run(Terminal(), n=1000, step=0.001, notes=False)     # 1 s
    assert 2 <= text.count("\r") <= 12
    # a new note is drawn at once
    assert run(Terminal(), n=100, step=0.001).count("\r") == 101


def test_stages_run_again_are_said_and_counted():
    """A job that runs stages again says why in one line and counts them in [k/n]."""
    stream = io.StringIO()
    progress = Progress(2, stream=stream, clock=Clock())
    for label in ("a", "b"):
        with progress.stage(label):
            pass
    progress.again(1, "wire 0 left uncovered; again with 1 ring of cells more")
    with progress.stage("b"):
        pass
    lines = stream.getvalue().splitlines()
    assert lines[2] == "wire 0 left uncovered; again with 1 ring of cells more: 1 stages more"
    assert [ln.split("]")[0] for ln in lines if ln.startswith("[")] == ["[1/2", "[2/2", "[3/3"]


@pytest.mark.parametrize("stream", [io.StringIO(), Terminal()])
def test_disabled_progress_writes_nothing(stream):
    assert run(stream, enabled=False) == ""


def test_failed_stage_repeats_its_line_after_progress_lines():
    clock = Clock()
    stream = io.StringIO()
    progress = Progress(2, stream=stream, clock=clock)
    with pytest.raises(RuntimeError):
        with progress.stage("work"):
            bar = progress.bar(10, "parts")
            for _ in range(5):
                clock.now += 1.0
                bar.advance()
            raise RuntimeError
    lines = stream.getvalue().splitlines()
    assert lines[0] == "[1/2] work ..." and lines[-1] == "[1/2] work ... failed"
    assert all(line.startswith("[1/2]   ") for line in lines[1:-1]) and len(lines) > 2


def test_film_continuation_logs_its_steps_and_solves_the_same():
    from scmc.film.wires import boundary_from_json_dict
    from scmc.film.solve import solve_film

    t = 2 * np.pi * np.arange(24) / 24
    curve = np.column_stack([np.cos(t), np.sin(t), np.zeros(24)])
    boundary = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "curves": [curve.tolist()]})
    clock = Clock()

    def ticking() -> float:     # every look at the clock is ten seconds on: a line per step
        clock.now += 10.0
        return clock.now

    stream = io.StringIO()
    shown = solve_film(boundary, volume=1.0, edge_length=0.3, progress=Progress(3, stream=stream, clock=ticking))
    silent = solve_film(boundary, volume=1.0, edge_length=0.3)
    assert np.array_equal(shown.x, silent.x)
    steps = [line for line in stream.getvalue().splitlines() if line.startswith("[2/3]   ")]
    assert len(steps) == len(shown.continuation) > 1
    assert steps[0].startswith("[2/3]   1 steps, volume ") and " towards 1, " in steps[0]


def test_nesting_counts_the_panels_placed_and_nests_the_same():
    from fabrication.nesting import NestingOptions, make_part, nest_panels
    from test_nesting import FAST, SHEET, convex_quads

    parts = [make_part(f"P{i}", q) for i, q in enumerate(convex_quads(30))]
    clock = Clock()

    def ticking() -> float:
        clock.now += 10.0
        return clock.now

    stream = io.StringIO()
    progress = Progress(1, stream=stream, clock=ticking)
    with progress.stage("nesting"):
        shown = nest_panels(parts, SHEET, NestingOptions(**FAST), progress=progress)
    silent = nest_panels(parts, SHEET, NestingOptions(**FAST))
    assert [s.placements for s in shown.sheets] == [s.placements for s in silent.sheets]
    lines = [line for line in stream.getvalue().splitlines() if line.startswith("[1/1]   ")]
    assert lines and all("/30 panels placed, " in line and " M evaluations" in line for line in lines)
    placed = [line for line in lines if " filled, " in line]
    assert placed[-1].startswith("[1/1]   30/30 panels placed, 100 %, S")


def test_export_counts_the_solids_written_and_checked_and_writes_the_same(tmp_path):
    from fabrication.export import STAGES, ExportOptions, export_gridshell

    mesh = generate(UnduloidSpec(0.3, (8, 6), 0.1), Options(scale=10)).mesh
    clock = Clock()

    def ticking() -> float:
        clock.now += 10.0
        return clock.now

    stream = io.StringIO()
    options = ExportOptions(formats="step", preview=False)
    export_gridshell(mesh, tmp_path / "shown", options, Progress(STAGES, stream=stream, clock=ticking))
    export_gridshell(mesh, tmp_path / "silent", options)
    for name in ("gridshell.step", "schedule.csv", "types.csv", "offset-check.json"):
        assert (tmp_path / "shown" / name).read_bytes() == (tmp_path / "silent" / name).read_bytes()
    lines = stream.getvalue().splitlines()
    written = [line for line in lines if line.startswith("[4/7]   ")]
    assert written and all(" solids written, " in line for line in written)
    assert any(line.startswith("[6/7]   ") and " solids checked, " in line for line in lines)
    assert len([line for line in lines if " done in " in line]) == STAGES
