"""Orthotropic edge-offset check on every node (``docs/method.md``, "Orthotropic edge offset").

For a beam height h the offset mesh M^h = M + σhG (σ = −1: beams inside, between M and M − hG,
glass outside; the distances are the same on either side) must satisfy, per edge (v, w):

* the edge lines of M and M^h lie at distance h (family 1) or t·h (family 2);
* the M edge and the G edge are parallel;
* the beam quad (M_v, M_w, M^h_w, M^h_v) is planar;
* the beam plane used for the solid (through the M edge, containing G_v + G_w) contains both
  node axes M_v → M^h_v and M_w → M^h_w, so the connectors are torsion-free.

Residuals are relative: distances to h, the parallelism as the sine of the angle.
Each node carries the maximum over its incident edges.  M is taken about its centroid, and
each property's tolerance is widened by what float64 resolves of the stored coordinates
(:func:`scmc.checks.coordinate_resolution`): nothing for a model near the origin, about
1e-8 for one in site coordinates thousands of kilometres away.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scmc.errors import SCMCError
from scmc.scmc_mesh import SCMCMesh
from scmc.validation import length_for_mesh

from .geometry import rowdot

PROPERTIES = (
    ("edge-line distance h / t·h", "distance"),
    ("M ∥ G edges", "parallel"),
    ("beam quad planarity", "planarity"),
    ("beam plane ∋ node axis", "axis"),
)


@dataclass(frozen=True)
class OffsetReport:
    """Per-edge and per-node residuals of the offset check; ``ok`` when all are ≤ ``tol``."""

    height: float
    side: int
    tol: float
    t: float
    edges: np.ndarray                       # (E, 2) vertex indices
    edge_residuals: dict[str, np.ndarray]   # property key -> (E,); inf where undefined
    node_residuals: dict[str, np.ndarray]   # property key -> (V,)
    floor: dict[str, float] = field(default_factory=dict)   # coordinate resolution, per key

    def limit(self, key: str) -> float:
        """The tolerance of property ``key``: ``tol`` plus what the coordinates resolve."""
        return self.tol + self.floor.get(key, 0.0)

    @property
    def maxima(self) -> dict[str, float]:
        return {k: float(v.max(initial=0.0)) for k, v in self.edge_residuals.items()}

    def undefined_edges(self) -> np.ndarray:
        """Edges whose residuals cannot be computed (a zero-length edge of M or of G)."""
        stack = np.stack(list(self.edge_residuals.values()))
        return np.flatnonzero(np.isinf(stack).any(axis=0))

    @property
    def ok(self) -> bool:
        return all(m <= self.limit(k) for k, m in self.maxima.items())

    def node_worst(self) -> np.ndarray:
        """Largest relative residual of each node over all properties."""
        return np.max(np.stack(list(self.node_residuals.values())), axis=0)

    def worst(self, k: int = 5) -> list[tuple[int, str, float]]:
        """The k nodes with the largest residual: (vertex, property key, residual)."""
        stack = np.stack([self.node_residuals[key] for _, key in PROPERTIES])
        worst = stack.max(axis=0)
        order = np.argsort(-worst, kind="stable")[:k]
        return [(int(v), PROPERTIES[int(np.argmax(stack[:, v]))][1], float(worst[v])) for v in order]

    def table(self) -> str:
        rows = [f"offset check, beam height {self.height:g}, beams on the "
                f"{'M - hG' if self.side < 0 else 'M + hG'} side",
                f"{'property':<30} {'max residual':>13} {'tolerance':>10}  result"]
        for name, key in PROPERTIES:
            m = self.maxima[key]
            tol = self.limit(key)
            rows.append(f"{name:<30} {m:>13.3e} {tol:>10.1e}  {'PASS' if m <= tol else 'FAIL'}")
        return "\n".join(rows)

    def summary(self) -> str:
        """One line naming the worst nodes, for error messages."""
        bad = [w for w in self.worst(3) if w[2] > self.limit(w[1])]
        items = ", ".join(f"node {v} {key} {r:.2e}" for v, key, r in bad)
        undefined = self.undefined_edges()
        if undefined.size:
            e = int(undefined[0])
            items += (f"; residuals undefined on {undefined.size} edge(s), first edge {e} "
                      f"(nodes {self.edges[e, 0]}, {self.edges[e, 1]}): zero-length M or G edge")
        return f"offset check failed (tolerance {self.tol:g}): {items}"

    def to_json_dict(self) -> dict:
        return {
            "beam_height": self.height,
            "side": "M - hG" if self.side < 0 else "M + hG",
            "t": self.t,
            "tolerance": self.tol,
            **({"tolerance_with_coordinate_resolution": {k: self.limit(k) for k in self.maxima}}
               if any(self.floor.values()) and max(self.floor.values()) > 1e-3 * self.tol else {}),
            "ok": self.ok,
            "maxima": {k: _finite(m) for k, m in self.maxima.items()},
            "undefined_edges": [int(e) for e in self.undefined_edges()],
            "worst": [{"node": v, "property": key, "residual": _finite(r)}
                      for v, key, r in self.worst(10)],
            "nodes": [{"node": v, **{key: _finite(self.node_residuals[key][v]) for _, key in PROPERTIES}}
                      for v in range(len(self.node_worst()))],
        }


def _finite(x: float) -> float | None:
    """``x`` for JSON: ``None`` (null) where the residual is undefined."""
    return float(x) if np.isfinite(x) else None


def _unit_or_nan(v: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Unit rows; NaN rows where the vector is (numerically) zero against ``scale``."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    tiny = n <= 1e-12 * scale
    return np.where(tiny, np.nan, v / np.where(tiny, 1.0, n))


def edge_residuals(mesh: SCMCMesh, h: float, side: int = -1) -> dict[str, np.ndarray]:
    """Relative residuals of the four offset properties on every edge."""
    V, G = mesh.vertices - mesh.vertices.mean(axis=0), mesh.gauss   # about the centroid
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    d = V[b] - V[a]
    u = _unit_or_nan(d, float(np.linalg.norm(d, axis=1).mean()) if len(d) else 1.0)
    target = np.where(mesh.family == 1, h, mesh.t * h)
    # distance of both offset end points from the edge line of M
    off = side * h * np.stack([G[a], G[b]], axis=1)
    perp = off - rowdot(off, u[:, None])[..., None] * u[:, None]
    dist = np.linalg.norm(perp, axis=2)
    r_dist = np.abs(dist - target[:, None]).max(axis=1) / h
    ug = _unit_or_nan(G[b] - G[a])  # G holds unit vectors: scale 1
    r_par = np.linalg.norm(np.cross(u, ug), axis=1)
    quad = np.stack([V[a], V[b], V[b] + off[:, 1], V[a] + off[:, 0]], axis=1)
    centred = quad - quad.mean(axis=1, keepdims=True)
    r_plan = np.linalg.svd(centred, compute_uv=False)[:, -1] / h
    n = _unit_or_nan(np.cross(u, G[a] + G[b]))
    r_axis = np.abs(rowdot(quad - V[a][:, None], n[:, None])).max(axis=1) / h
    out = {"distance": r_dist, "parallel": r_par, "planarity": r_plan, "axis": r_axis}
    # an undefined residual (NaN) must fail the check and sort first, so it becomes inf
    return {k: np.where(np.isnan(r), np.inf, r) for k, r in out.items()}


def check_offsets(mesh: SCMCMesh, h: float, tol: float = 1e-9, side: int = -1) -> OffsetReport:
    """Check the orthotropic edge offset M + σhG on every node and edge (σ = ``side``).

    A height the mesh cannot carry (not positive, or beyond the mesh's extent) is refused
    first (:func:`scmc.validation.length_for_mesh`), as on the command line."""
    h = length_for_mesh(h, "beam height", mesh.vertices, mesh.edges, mesh.units)
    if side not in (-1, 1):
        raise SCMCError(f"side must be -1 or +1, got {side}")
    per_edge = edge_residuals(mesh, h, side)
    floor = _resolution_floor(mesh, h)
    per_node = {}
    for key, r in per_edge.items():
        node = np.zeros(mesh.n_vertices)
        np.maximum.at(node, mesh.edges[:, 0], r)
        np.maximum.at(node, mesh.edges[:, 1], r)
        per_node[key] = node
    return OffsetReport(height=float(h), side=side, tol=float(tol), t=float(mesh.t),
                        edges=np.asarray(mesh.edges), edge_residuals=per_edge, node_residuals=per_node,
                        floor=floor)


def _resolution_floor(mesh: SCMCMesh, h: float) -> dict[str, float]:
    """Per property, the residual a coordinate error of ``delta`` (float64's resolution of the
    stored vertices) can cause: directions against the shortest edge, lengths against h."""
    from scmc.checks import coordinate_resolution

    delta = coordinate_resolution(mesh.vertices)
    d = mesh.vertices[mesh.edges[:, 1]] - mesh.vertices[mesh.edges[:, 0]]
    shortest = float(np.linalg.norm(d, axis=1).min()) if len(d) else 1.0
    direction = 4.0 * delta / shortest if shortest > 0 else 0.0
    return {"distance": direction, "parallel": direction, "planarity": 4.0 * delta / h,
            "axis": 4.0 * delta / h + direction}
