"""Pictures of a sweep: each metric against the axes, the Pareto front of two metrics, and
``summary.html`` showing them with the table.

``plots/<metric>.png`` has one panel per axis: the metric against that axis, one line per
combination of the other axes (points only when there are more than eight). ``plots/pareto.png``
shows the finished variants in the plane of the two chosen metrics and joins the
non-dominated ones (no other variant is at least as good in both and better in one).
"""

from __future__ import annotations

import html
import itertools
from pathlib import Path
from typing import Any

import numpy as np

from scmc.staging import atomic_write_text, staged_folder

from .metrics import METRICS
from .spec import SweepSpec

# what a designer picks by (each drawn when kept and not constant); ``plots`` asks for others
DEFAULT_PLOTS = ("panels", "panel_types", "largest_panel_m2", "steel_mass_kg", "sheets",
                 "distance_over_span", "nodes", "check_worst")
MAX_LINES = 8
MAX_HTML_ROWS = 500


def pareto_mask(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Points not dominated when both coordinates are minimised (pairwise, vectorised)."""
    le = (x[None, :] <= x[:, None]) & (y[None, :] <= y[:, None])
    lt = (x[None, :] < x[:, None]) | (y[None, :] < y[:, None])
    return ~np.any(le & lt, axis=1)


def _numeric(rows: list[dict[str, Any]], name: str) -> np.ndarray:
    return np.array([r[name] if isinstance(r[name], (int, float)) and not isinstance(r[name], bool)
                     else np.nan for r in rows], dtype=float)


def varies(values: np.ndarray) -> bool:
    """At least two distinct finite values: a constant metric has nothing to show."""
    finite = values[np.isfinite(values)]
    return len(finite) > 1 and finite.min() != finite.max()


def _metric_figure(spec: SweepSpec, rows: list[dict[str, Any]], metric: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = [a for a in spec.axes if not np.all(np.isnan(_numeric(rows, a)))] or list(spec.axes)[:1]
    fig, panels = plt.subplots(1, max(len(axes), 1), figsize=(4.6 * max(len(axes), 1), 3.6),
                               squeeze=False)
    y = _numeric(rows, metric)
    for ax, axis in zip(panels[0], axes):
        x = _numeric(rows, axis)
        others = [a for a in spec.axes if a != axis]
        groups: dict[tuple, list[int]] = {}
        for k, r in enumerate(rows):
            groups.setdefault(tuple(r[a] for a in others), []).append(k)
        if len(groups) <= MAX_LINES:
            for label, ks in groups.items():
                ks = sorted(ks, key=lambda k: x[k])
                text = ", ".join(f"{a.split('.', 1)[1]}={v}" for a, v in zip(others, label))
                ax.plot(x[ks], y[ks], "o-", ms=4, lw=1.2, label=text if others else None)
            if others:
                ax.legend(fontsize=7)
        else:   # too many lines to tell apart: points coloured by the first other axis
            colour = _numeric(rows, others[0])
            dots = ax.scatter(x, y, c=colour if np.all(np.isfinite(colour)) else None, s=14,
                              cmap="viridis")
            if np.all(np.isfinite(colour)):
                fig.colorbar(dots, ax=ax, label=others[0])
        ax.set_xlabel(axis)
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{metric}: {METRICS[metric][1]}", fontsize=10)
    fig.subplots_adjust(left=0.22 / len(axes), right=0.92, bottom=0.15, top=0.86, wspace=0.35)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def _pareto_figure(spec: SweepSpec, rows: list[dict[str, Any]], path: Path) -> list[int]:
    """The Pareto plot; returns the indices of the non-dominated variants."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (mx, my), names = spec.pareto, [n.removeprefix("max:") for n in spec.pareto]
    x, y = _numeric(rows, names[0]), _numeric(rows, names[1])
    ok = np.isfinite(x) & np.isfinite(y)
    sx, sy = (-1.0 if mx.startswith("max:") else 1.0), (-1.0 if my.startswith("max:") else 1.0)
    idx = np.flatnonzero(ok)
    front = idx[pareto_mask(sx * x[idx], sy * y[idx])] if len(idx) else idx
    front = front[np.argsort(x[front], kind="stable")]
    fig, ax = plt.subplots(figsize=(6.0, 4.6))
    ax.plot(x[ok], y[ok], "o", ms=4, color="#9aa5b1", label="variants")
    ax.plot(x[front], y[front], "o-", ms=6, color="#c0392b", label="Pareto front")
    for k in front:
        ax.annotate(str(rows[k]["index"]), (x[k], y[k]), fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    ax.set_xlabel(mx)
    ax.set_ylabel(my)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{len(front)} non-dominated of {int(ok.sum())} finished variants", fontsize=10)
    fig.subplots_adjust(left=0.15, right=0.95, bottom=0.12, top=0.92)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
    return [int(k) for k in front]


def write_plots(spec: SweepSpec, rows: list[dict[str, Any]], outcome) -> None:
    """Every PNG into ``plots/`` (replaced as a whole) and ``summary.html`` beside the tables."""
    out = outcome.out
    pictures, front = [], []
    with staged_folder(out / "plots", "sweep-plots", force=True) as tmp:
        for metric in plotted_metrics(spec, rows):
            _metric_figure(spec, rows, metric, tmp / f"{metric}.png")
            pictures.append(f"plots/{metric}.png")
        if spec.pareto is not None:
            front = _pareto_figure(spec, rows, tmp / "pareto.png")
            pictures.insert(0, "plots/pareto.png")
    atomic_write_text(out / "summary.html", summary_html(spec, rows, outcome, pictures, front))


def plotted_metrics(spec: SweepSpec, rows: list[dict[str, Any]]) -> list[str]:
    """The SPEC's ``plots``, or the design metrics of :data:`DEFAULT_PLOTS` kept that vary."""
    if not spec.axes:
        return []
    if spec.plots is not None:
        return list(spec.plots)
    return [m for m in DEFAULT_PLOTS if m in spec.metrics and varies(_numeric(rows, m))]


def summary_html(spec: SweepSpec, rows: list[dict[str, Any]], outcome, pictures: list[str],
                 front: list[int]) -> str:
    """One page: the counts, the Pareto variants, the pictures and the table."""
    esc = html.escape
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "failed", "lost", "pending")}
    names = ["index", *spec.axes, "status", *spec.metrics, "error"]
    head = "".join(f"<th>{esc(n)}</th>" for n in names)

    def cell(v: Any) -> str:
        return "" if v is None else esc(f"{v:.6g}" if isinstance(v, float) else str(v))

    body = "\n".join("<tr" + (' class="front"' if r["index"] in front else "") + ">"
                     + "".join(f"<td>{cell(r[n])}</td>" for n in names) + "</tr>"
                     for r in itertools.islice(rows, MAX_HTML_ROWS))
    more = f"<p>… {len(rows) - MAX_HTML_ROWS} more rows in results.csv</p>" if len(rows) > MAX_HTML_ROWS else ""
    images = "\n".join(f'<figure><img src="{esc(p)}" alt="{esc(p)}"></figure>' for p in pictures)
    status = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>sweep {esc(spec.path.name)}</title>
<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}tr.front{{background:#fde2dd}}
img{{max-width:100%}}figure{{display:inline-block;margin:0.5em}}</style></head><body>
<h1>Sweep {esc(spec.path.name)}</h1>
<p>{len(rows)} variants: {esc(status)}; stages {esc(', '.join(spec.stages))}; axes
{esc(', '.join(f'{a} ({len(v)})' for a, v in spec.axes.items()))}; {outcome.ran} run this time
on {outcome.workers} worker(s) in {outcome.wall_s:.1f} s, {outcome.reused} kept from before.</p>
{f'<p>Pareto front of {esc(spec.pareto[0])} and {esc(spec.pareto[1])}: variants {esc(", ".join(str(rows[k]["index"]) for k in front))} (highlighted).</p>' if spec.pareto else ''}
{images}
<h2>Variants</h2><table><tr>{head}</tr>
{body}</table>{more}
</body></html>
"""
