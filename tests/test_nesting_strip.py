"""One solve: a set that fits is taken at sparrow's first feasible layout inside the sheet,
the same whether the call waits for the solver to end or returns at once; a set that does
not fit gets sparrow's final layout."""

from __future__ import annotations

import threading
import time

import numpy as np
from shapely.geometry import Polygon

from fabrication.nesting import NestingOptions, Sheet, make_part
from fabrication.nesting import search
from fabrication.nesting.model import Placement

SHEET = Sheet(2040.0, 2040.0, 20.0)
OPTIONS = NestingOptions(spacing=10.0)


def quads(n: int, seed: int) -> list:
    """Convex quads of 0.1–0.2 m², like flat glass panels of a quad net."""
    rng = np.random.default_rng(seed)
    parts = []
    for i in range(n):
        w, h = rng.uniform(300, 450, 2)
        skew = rng.uniform(-60, 60, 4)
        parts.append(make_part(f"p{i:02d}", [(0 + skew[0], 0), (w, skew[1]),
                                             (w + skew[2], h), (skew[3], h + skew[1])]))
    return parts


def placed(parts, trial) -> list[Polygon]:
    out = []
    for i, rotation, reflected, offset in trial.items:
        lin = Placement("", 0, rotation, reflected, 0.0, 0.0).matrix
        out.append(Polygon(parts[i].outline @ lin.T + offset))
    return out


def same_layout(a, b) -> bool:
    return a.end == b.end and len(a.trial.items) == len(b.trial.items) and all(
        x[:3] == y[:3] and np.array_equal(x[3], y[3])
        for x, y in zip(a.trial.items, b.trial.items))


def sparrow_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "sparrow"]


def frame_and_budget(evals_per_part: int):
    frame = search.Frame.of(SHEET, OPTIONS)
    frame.boxes = None
    return frame, search.Budget(evals_per_part, time.perf_counter() + 600.0)


def test_a_set_that_fits_ends_at_its_first_layout_inside_the_sheet():
    # 77 % of the sheet: sparrow reports layouts with overlaps inside the sheet before it
    # finds a feasible one there (taking those breaks the spacing check below)
    parts = quads(22, 4)
    frame, budget = frame_and_budget(40_000)   # seconds of work left after the first layout
    early = search.solve_strip(parts, frame, OPTIONS, budget, seed=3, abandon=True)
    left_running = sparrow_threads()
    waited = search.solve_strip(parts, frame, OPTIONS, budget, seed=3)
    for thread in left_running:
        thread.join()
    assert left_running, "the call returned only when sparrow had ended"
    assert early.trial is not None and early.trial.complete and not early.hit
    assert same_layout(early, waited)
    # an independent check of the layout: inside the strip, spacing kept between all parts
    polygons = placed(parts, early.trial)
    tol = 1e-6
    for poly in polygons:
        x0, y0, x1, y1 = poly.bounds
        assert x0 >= frame.margin - tol and x1 <= frame.limit + tol
        assert y0 >= frame.margin - tol and y1 <= frame.height - frame.margin + tol
    gaps = [a.distance(b) for k, a in enumerate(polygons) for b in polygons[k + 1:]]
    assert min(gaps) >= OPTIONS.spacing - tol
    assert early.end == max(poly.bounds[2] for poly in polygons)


def test_a_set_that_overflows_gets_the_final_layout_either_way():
    parts = quads(40, 6)   # about 6 m²: more than the sheet holds
    frame, budget = frame_and_budget(1_500)
    early = search.solve_strip(parts, frame, OPTIONS, budget, seed=5, abandon=True)
    assert sparrow_threads() == []   # nothing was inside the sheet: it waited for the end
    waited = search.solve_strip(parts, frame, OPTIONS, budget, seed=5)
    assert early.trial is not None and not early.trial.complete
    assert early.end > frame.limit
    assert same_layout(early, waited)
    # the parts kept are exactly those ending inside the sheet
    assert all(poly.bounds[2] <= frame.limit + 1e-9 for poly in placed(parts, early.trial))
