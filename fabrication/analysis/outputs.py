"""What ``scmc-fab analyse`` writes: ``analysis.json``, ``members.csv``, ``nodes.csv``, three
pictures and ``report.html`` (deformed shape, utilisation colours, first buckling mode).

Figures carry no time stamps and the JSON no wall-clock field outside ``timings_s``, so the
same input gives the same files apart from those times.
"""

from __future__ import annotations

import csv
import html
import json
from pathlib import Path

import numpy as np

from ..style import beam_name
from ..writers.report import CSP, STYLE, _image, _table
from .model import DOF, FrameModel
from .run import Result

KN = 1e-3


def member_names(model: FrameModel, family: np.ndarray) -> list[str]:
    """Every member's name: its frame's own (a frame cut at the wires) or ``B<edge>-F<family>``."""
    if "members" in model.labels:
        return list(model.labels["members"])
    return [beam_name(e, int(family[e])) for e in range(len(model.members))]


def summary(r: Result, family: np.ndarray, model: FrameModel | None = None) -> dict:
    """The figures of one result that the report and the JSON give."""
    d = r.deflection
    worst = int(np.argmax(r.utilisation))
    name = (model.labels["members"][worst] if model is not None and "members" in model.labels
            else beam_name(worst, int(family[worst])))
    out = {"name": r.name, "kind": r.kind, "factors": r.factors,
           "max_displacement_m": float(d.max()), "max_displacement_node": int(np.argmax(d)),
           "max_vertical_m": float(np.abs(r.u.reshape(-1, DOF)[:, 2]).max()),
           "max_utilisation": float(r.utilisation.max()),
           "max_utilisation_member": name,
           "load_kN": (r.load.reshape(-1, DOF)[:, :3].sum(axis=0) * KN).tolist(),
           "reactions_kN": (r.reactions[:, :3].sum(axis=0) * KN).tolist(),
           "equilibrium": r.equilibrium()}
    if r.kind != "SLS":
        out["buckling_factors"] = [float(x) for x in r.buckling]
    return out


def member_rows(model: FrameModel, family: np.ndarray, results: list[Result]) -> list[dict]:
    """One row per member: its section, every result's utilisation, the forces of the
    governing ULS combination at the worse end."""
    uls = [r for r in results if r.kind == "ULS"] or results
    util = np.stack([r.utilisation for r in uls])
    gov = np.argmax(util, axis=0)
    L, s = model.lengths(), model.sections
    names, what = member_names(model, family), model.labels.get("member_what")
    rows = []
    for e in range(len(model.members)):
        r = uls[gov[e]]
        f = r.forces[e]
        end = 0 if abs(f[5]) + abs(f[4]) >= abs(f[11]) + abs(f[10]) else 1
        row = {"member": names[e], **({"what": what[e]} if what else {}), "node_a": int(model.members[e, 0]),
               "node_b": int(model.members[e, 1]), "length_m": float(L[e]),
               "height_m": float(s.height[e]), "width_m": float(s.width[e])}
        row.update({f"U {x.name}": float(x.utilisation[e]) for x in results})
        row.update({"governing": r.name, "N_kN": float(f[6] if end else -f[0]) * KN,
                    "Vy_kN": float(f[6 * end + 1]) * KN, "Vz_kN": float(f[6 * end + 2]) * KN,
                    "T_kNm": float(f[6 * end + 3]) * KN, "My_kNm": float(f[6 * end + 4]) * KN,
                    "Mz_kNm": float(f[6 * end + 5]) * KN})
        rows.append(row)
    return rows


def node_rows(model: FrameModel, results: list[Result]) -> list[dict]:
    """One row per result and node: displacements (mm, mrad), reactions (kN, kN·m; zero off
    the supports) and the first buckling mode, scaled to a largest translation of 1."""
    rows, what = [], model.labels.get("node_what")
    for r in results:
        u = r.u.reshape(-1, DOF)
        R = np.zeros_like(r.reactions)   # off the supports K u − f is the solve's round-off
        held = list(model.restraints)
        R[held] = r.reactions[held] * KN
        mode = None
        if r.mode is not None:
            mode = r.mode.reshape(-1, DOF)[:, :3]
            mode = mode / np.linalg.norm(mode, axis=1).max()
        for v in range(model.n_nodes):
            row = {"result": r.name, "node": v, **({"what": what[v]} if what else {}),
                   "supported": int(v in model.restraints)}
            row.update({f"{k}_mm": 1e3 * float(u[v, i]) for i, k in enumerate(("ux", "uy", "uz"))})
            row.update({f"{k}_mrad": 1e3 * float(u[v, 3 + i]) for i, k in enumerate(("rx", "ry", "rz"))})
            row.update({f"R{k}_kN": float(R[v, i]) for i, k in enumerate("xyz")})
            row.update({f"M{k}_kNm": float(R[v, 3 + i]) for i, k in enumerate("xyz")})
            row.update({f"mode_{k}": (float(mode[v, i]) if mode is not None else "")
                        for i, k in enumerate("xyz")})
            rows.append(row)
    return rows


def write_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()})


def _axes(title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(8, 6.4), dpi=120)
    ax = fig.add_subplot(projection="3d")
    ax.set_title(title)
    return fig, ax


def _finish(fig, ax, X: np.ndarray, path: Path) -> None:
    import matplotlib.pyplot as plt

    from scmc.preview import equal_axes_3d

    equal_axes_3d(ax, X)
    ax.view_init(elev=28, azim=-60)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    fig.savefig(path, format="png", metadata={"Software": None})
    plt.close(fig)


def scale_for(model: FrameModel, u: np.ndarray, fraction: float = 0.08) -> float:
    """Scale that draws the largest translation as ``fraction`` of the frame's extent."""
    d = np.linalg.norm(u.reshape(-1, DOF)[:, :3], axis=1).max()
    return fraction * float(np.ptp(model.nodes, axis=0).max()) / d if d > 0 else 0.0


def plot_shape(model: FrameModel, u: np.ndarray, title: str, path, unit: float = 1e3,
               label: str = "displacement [mm]") -> None:
    """Undeformed frame in grey, the shape ``X + k u`` coloured by the members' mean
    translation times ``unit``."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    X = model.nodes
    k = scale_for(model, u)
    Y = X + k * u.reshape(-1, DOF)[:, :3]
    fig, ax = _axes(f"{title} (×{k:.3g})")
    ax.add_collection3d(Line3DCollection(X[model.members], colors="#b8bec6", linewidths=0.6))
    d = np.linalg.norm(u.reshape(-1, DOF)[:, :3], axis=1)
    lines = Line3DCollection(Y[model.members], array=unit * d[model.members].mean(axis=1),
                             cmap="viridis", linewidths=1.4)
    ax.add_collection3d(lines)
    fig.colorbar(lines, ax=ax, shrink=0.6, label=label)
    _finish(fig, ax, np.vstack([X, Y]), path)


def plot_utilisation(model: FrameModel, util: np.ndarray, title: str, path) -> None:
    """Members coloured by utilisation, 0 to max(1, U_max), red above 1."""
    from matplotlib.colors import LinearSegmentedColormap
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    cmap = LinearSegmentedColormap.from_list("u", ["#2c7bb6", "#abd9e9", "#fdae61", "#d7191c"])
    fig, ax = _axes(title)
    lines = Line3DCollection(model.nodes[model.members], array=util, cmap=cmap, linewidths=1.6)
    lines.set_clim(0.0, max(float(util.max()), 1e-12))
    ax.add_collection3d(lines)
    fig.colorbar(lines, ax=ax, shrink=0.6, label="utilisation U")
    _finish(fig, ax, model.nodes, path)


def results_html(meta: dict, pictures: list[tuple[bytes, str]], level: int = 2) -> str:
    """The analysis as HTML headings (``<h{level}>``), tables and pictures: the body of
    ``report.html`` and a section another page can take whole (:func:`report_section`)."""
    h = f"h{level}"
    rows = [(r["name"], r["max_displacement_m"] * 1e3, r["max_vertical_m"] * 1e3,
             r["max_utilisation"], r["max_utilisation_member"],
             r["buckling_factors"][0] if r.get("buckling_factors") else "-", r["equilibrium"])
            for r in meta["results"]]
    table = _table(("load", "max |u| [mm]", "max |u_z| [mm]", "max U", "member", "λ₁",
                    "equilibrium"), rows)
    given = dict(meta["inputs"])
    given["loads"] = ", ".join(k if k == "self" else f"{k} {v:g} kN/m²" for k, v in given["loads"].items())
    given.update({f"model: {k.replace('_', ' ')}": (f"{v:,.0f}" if isinstance(v, float) else v)
                  for k, v in meta["model"].items()})
    if meta.get("frame"):
        given["frame"] = f"{meta['frame']}: " + ", ".join(f"{v} {k}" for k, v in meta["frame_counts"].items())
    if meta.get("check"):
        given["check: independent assembly, max relative difference"] = (
            f"displacements {meta['check']['displacement']:.1e}, λ₁ {meta['check']['buckling']:.1e}")
    inputs = "".join(f"<tr><td>{html.escape(k.replace('_', ' '))}</td><td>{html.escape(str(v))}</td></tr>"
                     for k, v in given.items() if v is not None)
    figs = "".join(_image(png, cap) for png, cap in pictures)
    return (f"<p class=muted>{html.escape(meta['method'])}</p><{h}>Inputs</{h}><table>{inputs}</table>"
            f"<{h}>Results</{h}>{table}<p class=muted>{html.escape(meta['code'])}</p>"
            + (f"<{h}>Pictures</{h}>{figs}" if figs else ""))


def report_page(meta: dict, pictures: list[tuple[bytes, str]]) -> str:
    """``report.html``: inputs, the stated checks, the result table and the pictures."""
    return (f"<!doctype html><html><head><meta charset=utf-8>"
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
            f"<title>Structural analysis</title><style>{STYLE}</style></head><body>"
            f"<h1>Structural analysis</h1>{results_html(meta, pictures)}</body></html>")


def report_section(folder: Path) -> str:
    """An analysis folder (``scmc-fab analyse`` output) as one ``<h2>`` section of another
    page, e.g. the export's ``report.html``: its figures read back from ``analysis.json``, its
    pictures from their PNG files."""
    meta = json.loads((folder / "analysis.json").read_text(encoding="utf-8"))
    pictures = [((folder / p["file"]).read_bytes(), p["caption"]) for p in meta.get("pictures", [])
                if (folder / p["file"]).is_file()]
    return f"<h2>Structural analysis</h2>{results_html(meta, pictures, level=3)}"


def write_json(data: dict, path: Path) -> None:
    path.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n", encoding="utf-8")
