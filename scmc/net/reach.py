"""A net that reaches the wires: which of its cells are kept, which nodes lie on the film, and
the wires' gaps to the S-CMC that the boundary fit closes (:mod:`scmc.net.boundary_fit`).

The net is traced on the film and its band past the fixed wires (:mod:`scmc.net.band`). A cell
is kept when one of its corners lies on the film, or a corner of a wire lies in it (a cell
that only a wire's corner reaches); every other cell of the band is beyond the wire. The fit
then asks two things of the S-CMC: its nodes on the film lie on it, and every wire sample lies
on the plane of the S-CMC face over it (its vertical gap vanishes). Nodes beyond a wire are
only there to carry the faces the wire crosses; the S-CMC is cut at the wire's wall
(:mod:`scmc.clipping`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..clipping import Wire, WireSet, plan_distance, plan_faces, plane_gap, sample_polyline
from .band import CORNER_DEG, Band
from .distance import similarity_fit
from .quadnet import GridNet

NODE_GOAL = 0.01        # the nodes' distance to the film aimed at, over the span (the wires'
                        # goal is WireReach.tol): the weights of the placement's correction
MIRROR_PASSES = 2       # first-order corrections of the placement
WIRE_SAMPLES = 4        # wire samples per cell (at most a quarter cell apart)
WIRE_GOAL = 0.002       # the wires' default goal, over the span ...
WIRE_CELL_GOAL = 0.08   # ... or this fraction of a cell, if larger (a coarse net's faces are
                        # chords of a curved wire: they cannot follow it closer than a sagitta)
MARGIN = 0.5            # cells with a corner this many cells beyond a wire are kept too


@dataclass
class WireReach:
    """The wires of a net past them, in the film's coordinates: ``on_film`` (V,) the nodes on
    the film, ``samples`` (N, 3) the wires' sample points and ``sample_wire`` (N,) their wire."""

    wires: WireSet
    on_film: np.ndarray
    samples: np.ndarray
    sample_wire: np.ndarray
    tol: float = 0.002                  # the gap aimed at, over the span
    mirrors: list[tuple[np.ndarray, float, np.ndarray]] = field(default_factory=list)
    # per sliding side its plane (unit normal a, offset) and the net's nodes on it

    def mirror_phi(self, mesh) -> np.ndarray:
        """(V,) Φ = π on the nodes of the sliding sides (their Gauss image a great circle),
        NaN elsewhere."""
        phi = np.full(mesh.n_vertices, np.nan)
        for _, _, nodes in self.mirrors:
            phi[nodes] = np.pi
        return phi

    def inside(self, X: np.ndarray) -> np.ndarray:
        """(V,) bool: the node is on the film (in the chart) and inside the outline in plan
        (a node the fit moved past a wire's wall is cut away there)."""
        from matplotlib.path import Path

        return self.on_film & Path(self.wires.outline[:, :2]).contains_points(X[:, :2])

    def residuals(self, X: np.ndarray, quads: np.ndarray, faces: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(signed residuals, faces of the wire samples): the wires' gaps to the S-CMC's faces
        (over those ``faces`` when given), then the sliding sides' nodes' offsets from their
        planes. Both want to vanish; their goal is :attr:`tol` of the span."""
        if faces is None:
            faces, gap = self.gaps(X, quads)
        else:
            gap = plane_gap(X, quads[faces], self.samples)
        off = [X[n] @ a - o for a, o, n in self.mirrors]
        return np.concatenate([gap] + off), faces

    def gaps(self, X: np.ndarray, quads: np.ndarray, over: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """(face over each sample, its vertical gap to that face's plane); a sample that no
        face covers takes the nearest face in plan (its plane extended), so the fit still pulls
        the S-CMC towards it. ``over``: the faces over the samples (:func:`plan_faces`), when
        known."""
        f = (plan_faces(X, quads, self.samples) if over is None else over).copy()
        miss = f < 0
        if miss.any():
            centre = X[quads][:, :, :2].mean(axis=1)
            f[miss] = cKDTree(centre).query(self.samples[miss, :2])[1]
        return f, plane_gap(X, quads[f], self.samples)

    def report(self, X: np.ndarray, quads: np.ndarray, span: float) -> list[dict]:
        """Per wire the largest and rms gap of its samples to the S-CMC, and how many samples no
        face covers (the S-CMC does not reach them)."""
        f = plan_faces(X, quads, self.samples)
        _, gap = self.gaps(X, quads, f)
        # a sample off the S-CMC's plan by less than the gap allowed (the end of a wire on a
        # mirror plane, which the S-CMC's mirror side meets within the fit) counts as reached
        off = np.zeros(len(f))
        off[f < 0] = plan_distance(X, quads, self.samples[f < 0])
        out = []
        for k, w in enumerate(self.wires.wires):
            s = self.sample_wire == k
            out.append({"name": w.name, "max": float(np.abs(gap[s]).max()),
                        "rms": float(np.sqrt(np.mean(gap[s] ** 2))),
                        "max_over_span": float(np.abs(gap[s]).max() / span),
                        "uncovered_samples": int(np.sum(off[s] > self.tol * span))})
        return out


def place_on(X: np.ndarray, target: np.ndarray, on: np.ndarray, reach: WireReach | None = None,
             normals: np.ndarray | None = None, quads: np.ndarray | None = None) -> np.ndarray:
    """X placed by :func:`placement`."""
    s, rot, tr = placement(X, target, on, reach, normals, quads)
    return X @ rot.T * s + tr


def placement(X: np.ndarray, target: np.ndarray, on: np.ndarray, reach: WireReach | None = None,
              normals: np.ndarray | None = None, quads: np.ndarray | None = None
              ) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, rotation, translation): the similarity that best maps the nodes ``on`` onto
    ``target`` there (Umeyama), then, with ``reach``, corrected to first order so that the
    nodes' offsets along the film's ``normals`` and the wires' gaps to the faces ``quads`` are
    least squares together, each over its goal: the S-CMC hangs on its wires, not only near
    the film's points."""
    s, rot, tr = similarity_fit(X[on], target[on])
    if reach is None:
        return s, rot, tr
    for _ in range(MIRROR_PASSES):
        s, rot, tr = _corrected(X, s, rot, tr, target, on, reach, normals, quads)
    if len(reach.mirrors) == 1:
        rot, tr = _onto_plane(X @ rot.T * s + tr, rot, tr, *reach.mirrors[0])
    return s, rot, tr


def _onto_plane(Y: np.ndarray, rot: np.ndarray, tr: np.ndarray, a: np.ndarray, off: float,
                nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rot, tr) moved by the least rotation and translation that put the planar side
    ``nodes`` of the placed S-CMC Y exactly on the plane a · x = off: one mirror side can
    always be put on its plane, so that the S-CMC and its mirror image meet."""
    P = Y[nodes]
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c)[2][2]
    n = n if n @ a >= 0 else -n
    axis = np.cross(n, a)
    sin, cos = float(np.linalg.norm(axis)), float(n @ a)
    R = _rotation(axis / sin * np.arctan2(sin, cos)) if sin > 1e-15 else np.eye(3)
    shift = (off - float(a @ c)) * a          # c stays put under R; then onto the plane
    return R @ rot, R @ (tr - c) + c + shift


def _corrected(X, s, rot, tr, target, on, reach, normals, quads):
    """The similarity (s, rot, tr) corrected to first order (see :func:`placement`); the nodes of
    a sliding side count with the wires: the S-CMC's mirror side is planar, so a motion can put
    one of them on its plane, and the fit (:mod:`scmc.net.boundary_fit`) turns the others onto
    theirs."""
    Y = X @ rot.T * s + tr
    c = Y[on].mean(axis=0)
    N = normals[on]
    d = Y[on] - c
    rows = [np.hstack([N, np.cross(d, N), np.sum(N * d, axis=1)[:, None]]) / NODE_GOAL]
    rhs = [-np.sum(N * (Y[on] - target[on]), axis=1) / NODE_GOAL]
    f, gap = reach.gaps(Y, quads)
    n = np.cross(Y[quads[f, 2]] - Y[quads[f, 0]], Y[quads[f, 3]] - Y[quads[f, 1]])
    n /= n[:, 2:3]
    dS = reach.samples - c
    rows.append(-np.hstack([n, np.cross(dS, n), np.sum(n * dS, axis=1)[:, None]]) / reach.tol)
    rhs.append(-gap / reach.tol)
    for a, off, nodes in reach.mirrors:
        dm = Y[nodes] - c
        A = np.broadcast_to(a, dm.shape)
        rows.append(np.hstack([A, np.cross(dm, A), (dm @ a)[:, None]]) / reach.tol)
        rhs.append((off - Y[nodes] @ a) / reach.tol)
    u = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    t, omega, sigma = u[:3], u[3:6], u[6]
    R = _rotation(omega)
    return s * (1 + sigma), R @ rot, (1 + sigma) * R @ (tr - c) + c + t


def _rotation(omega: np.ndarray) -> np.ndarray:
    """The rotation by |ω| about ω (Rodrigues)."""
    a = float(np.linalg.norm(omega))
    if a == 0.0:
        return np.eye(3)
    k = omega / a
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def wire_set(band: Band) -> WireSet:
    """The band's fixed runs as wires (the film on their left in plan) and its outline."""
    X = band.surf.vertices
    wires = tuple(Wire(points=X[run], closed=closed, name=f"wire {k}")
                  for k, (run, closed) in enumerate(band.wire_runs()))
    return WireSet(wires=wires, outline=X[band.loop])


def kept_cells(grid: GridNet, points: np.ndarray, band: Band, cell: float, rings: int = 0
               ) -> np.ndarray:
    """(cells,) bool: a corner on the film or less than :data:`MARGIN` cells beyond a wire, or
    a wire's corner inside (in plan), and ``rings`` rings of cells around those. The margin
    keeps the cells whose side runs along the wire just outside it: the placed S-CMC is not
    the film, and the wire may pass beyond it; the rings are for a fit that moved the
    S-CMC's edge inside a wire all the same (at a sharp corner, or by more than the margin)."""
    on = grid.face < band.film_faces
    X = band.surf.vertices
    wire = np.vstack([sample_polyline(X[run], closed, 0.1 * cell) for run, closed in band.wire_runs()])
    near = on | (cKDTree(wire).query(points)[0] < MARGIN * cell)
    keep = near[grid.mesh.faces].any(axis=1)
    corners = _wire_corners(band)
    if len(corners):
        f = plan_faces(points, grid.mesh.faces, corners)
        keep[f[f >= 0]] = True
    return grown_cells(grid.mesh.faces, keep, rings)


def grown_cells(quads: np.ndarray, keep: np.ndarray, rings: int) -> np.ndarray:
    """(cells,) bool: ``keep`` and ``rings`` rings of the cells that share a node with it."""
    for _ in range(rings):
        node = np.zeros(int(quads.max()) + 1, bool)
        node[quads[keep].ravel()] = True
        keep = node[quads].any(axis=1)
    return keep


def _wire_corners(band: Band) -> np.ndarray:
    """(n, 3) the points of the fixed runs where they turn (by more than the band's corner
    angle), and their ends."""
    out = []
    X = band.surf.vertices
    for run, closed in band.wire_runs():
        P = X[run]
        if not closed:
            out += [P[0], P[-1]]
        Q = np.vstack([P[-1:], P, P[:1]]) if closed else P
        u = np.diff(Q, axis=0)
        u /= np.linalg.norm(u, axis=1)[:, None]
        turn = np.sum(u[:-1] * u[1:], axis=1) < np.cos(np.radians(CORNER_DEG))
        out += list(Q[1:-1][turn])
    return np.asarray(out, float).reshape(-1, 3)


def cell_length(grid: GridNet, surf) -> float:
    """The median length of the net's edges on the surface."""
    P = grid.interpolate(surf, surf.vertices)
    e = grid.mesh.edges
    return float(np.median(np.linalg.norm(P[e[:, 1]] - P[e[:, 0]], axis=1)))


def wire_reach(band: Band, grid: GridNet, cell: float, tol: float | None, span: float) -> WireReach:
    """The reach of the (kept) ``grid`` traced on ``band``: its nodes on the film and the
    wires sampled at most ``cell`` / :data:`WIRE_SAMPLES` apart; the wires' goal ``tol`` over
    the span, by default :data:`WIRE_GOAL` or :data:`WIRE_CELL_GOAL` of a cell if larger."""
    if tol is None:
        tol = max(WIRE_GOAL, WIRE_CELL_GOAL * cell / span)
    wires = wire_set(band)
    S, k = [], []
    for j, w in enumerate(wires.wires):
        pts = sample_polyline(w.points, w.closed, cell / WIRE_SAMPLES)
        S.append(pts)
        k.append(np.full(len(pts), j))
    return WireReach(wires=wires, on_film=grid.face < band.film_faces, samples=np.vstack(S),
                     sample_wire=np.concatenate(k), tol=tol, mirrors=_mirror_nodes(band, grid, span))


def _mirror_nodes(band: Band, grid: GridNet, span: float) -> list[tuple[np.ndarray, float, np.ndarray]]:
    """Per sliding side of the film its plane and the net's boundary nodes on it that the ODCP
    holds on a great circle (Φ = π), so that the S-CMC's side there is planar: the side's
    corners (in one or three cells) keep their radii held instead."""
    P = grid.interpolate(band.surf, band.surf.vertices)
    bd = np.unique(np.concatenate(grid.mesh.boundary_loops))
    indptr, _ = grid.mesh.vertex_star
    bd = bd[np.diff(indptr)[bd] == 2]
    out = []
    for a, off in band.mirrors:
        nodes = bd[np.abs(P[bd] @ a - off) < 1e-6 * span]
        if len(nodes) >= 2:
            out.append((a, off, nodes))
    return out


def wire_fit_summary(reach: WireReach, X: np.ndarray, quads: np.ndarray, span: float,
                     fit: dict | None) -> dict:
    """``meta.net.wire_fit``: per wire its gap to the S-CMC ``X`` before the fit (from the
    fit's record) and after; ``fitted`` when every wire is within the reach's goal (``tol``
    × span) and no sample lies beyond the S-CMC (:func:`refuse_unfitted` says why not)."""
    tol = reach.tol
    rows = reach.report(X, quads, span)
    before = (fit or {}).get("wire_before_per_wire") or [None] * len(rows)
    out = {"span": span, "tolerance_over_span": tol, "steps": (fit or {}).get("steps", 0),
           "wires": [{"name": r["name"], "before_max": None if b is None else b * span,
                      "after_max": r["max"], "after_rms": r["rms"],
                      "after_max_over_span": r["max_over_span"],
                      "uncovered_samples": r["uncovered_samples"]} for r, b in zip(rows, before)]}
    off = [float(np.abs(X[n] @ a - o).max()) for a, o, n in reach.mirrors]
    out["mirror_offset_max"] = max(off) if off else None
    worst = max(rows, key=lambda r: r["max_over_span"])
    out["fitted"] = bool(worst["max_over_span"] <= tol and not worst["uncovered_samples"])
    return out


def refuse_unfitted(summary: dict, hint: str = "") -> None:
    """The one-line refusal of a ``wire_fit`` summary that is not ``fitted``: the worst wire,
    its distance and what else could be tried (``hint``)."""
    if summary["fitted"]:
        return
    from ..errors import SCMCError
    worst = max(summary["wires"], key=lambda r: r["after_max_over_span"])
    n_out = worst["uncovered_samples"]
    miss = f", {n_out} of its samples beyond the S-CMC" if n_out else ""
    raise SCMCError(f"{worst['name']} could not be fitted: it lies {worst['after_max']:.4g} "
                    f"({100 * worst['after_max_over_span']:.3g} % of the span) from the S-CMC{miss}, "
                    f"above {100 * summary['tolerance_over_span']:.3g} %{hint}; "
                    "--allow-unfitted writes it anyway")
