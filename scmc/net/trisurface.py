"""A triangulated input surface: reading, validation and the discrete operators on it.

The input of the mesh route (Tellier et al., AAG 2018, Sec. 3: "triangulated inputs", e.g. a
Kangaroo2 soap film) is any oriented manifold triangle mesh. :func:`read_surface` accepts PLY,
OBJ, STL and OFF through trimesh, merges coincident vertices (STL stores none shared; within
a millionth of the median edge), drops the triangles that collapse (:func:`merge_coincident`),
subtracts the centroid (:func:`local_origin`: site coordinates) and :func:`validate_surface`
refuses, with one line naming the place, what the later stages cannot
use: no faces, non-finite coordinates, degenerate triangles, non-manifold edges or vertices, a
non-orientable or disconnected mesh. An orientable mesh with inconsistently ordered faces is
re-oriented (breadth-first over the faces), not refused.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..errors import SCMCError
from ..validation import regular_file

SUFFIXES = (".ply", ".obj", ".stl", ".off")
UNIT_NAMES = {"m": "m", "meter": "m", "meters": "m", "metre": "m", "metres": "m",
              "mm": "mm", "millimeter": "mm", "millimeters": "mm", "millimetre": "mm",
              "millimetres": "mm"}
MERGE_EDGES = 1e-6          # vertices closer than this × the median edge are one vertex
SINGLE_PRECISION_EDGES = 1e-4   # a float32 coordinate step above this × the median edge: refused


def unit_name(name: str | None, source: str = "surface") -> str | None:
    """The scmc-mesh unit ("m" or "mm") of a unit name from a file or the command line."""
    if name is None:
        return None
    unit = UNIT_NAMES.get(str(name).strip().lower())
    if unit is None:
        raise SCMCError(f"{source}: units {name!r} are not supported; use m or mm (--units)")
    return unit


@dataclass
class TriSurface:
    """Vertices (V, 3) and CCW triangles (F, 3) of an oriented manifold mesh."""

    vertices: np.ndarray
    faces: np.ndarray
    units: str | None = None
    source: str = ""
    info: dict = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Unique undirected edges (E, 2) and, per half-edge (3F,), its edge index.

        Half-edge ``3 f + k`` runs from ``faces[f, k]`` to ``faces[f, k + 1]``."""
        a = self.faces.ravel()
        b = np.roll(self.faces, -1, axis=1).ravel()
        key = np.minimum(a, b) * self.n_vertices + np.maximum(a, b)
        uniq, inv = np.unique(key, return_inverse=True)
        return np.stack([uniq // self.n_vertices, uniq % self.n_vertices], axis=1), inv

    @cached_property
    def edge_faces(self) -> np.ndarray:
        """(E, 2) the faces on each side of an edge, -1 on the boundary."""
        e, he_edge = self.edges
        out = np.full((len(e), 2), -1, np.int64)
        h = np.arange(3 * self.n_faces)
        order = np.argsort(he_edge, kind="stable")
        first = np.ones(len(h), bool)
        first[1:] = he_edge[order][1:] != he_edge[order][:-1]
        out[he_edge[order][first], 0] = order[first] // 3
        out[he_edge[order][~first], 1] = order[~first] // 3
        return out

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """Directed boundary half-edges (B, 2), in the direction of their face."""
        _, he_edge = self.edges
        count = np.bincount(he_edge)
        h = np.nonzero(count[he_edge] == 1)[0]
        a = self.faces.ravel()[h]
        b = np.roll(self.faces, -1, axis=1).ravel()[h]
        return np.stack([a, b], axis=1)

    @cached_property
    def boundary_loops(self) -> list[np.ndarray]:
        """Vertex loops of the boundary, each following its faces' orientation."""
        be = self.boundary_edges
        nxt = dict(zip(be[:, 0].tolist(), be[:, 1].tolist()))
        seen: set[int] = set()
        loops = []
        for start in be[:, 0].tolist():
            if start in seen:
                continue
            loop, v = [], start
            while v not in seen:
                seen.add(v)
                loop.append(v)
                v = nxt[v]
            loops.append(np.array(loop, np.int64))
        return loops

    @cached_property
    def is_boundary_vertex(self) -> np.ndarray:
        out = np.zeros(self.n_vertices, bool)
        out[self.boundary_edges.ravel()] = True
        return out

    @cached_property
    def face_normals_unnormalised(self) -> np.ndarray:
        """(F, 3) twice the area times the unit normal of each triangle."""
        X, f = self.vertices, self.faces
        return np.cross(X[f[:, 1]] - X[f[:, 0]], X[f[:, 2]] - X[f[:, 0]])

    @cached_property
    def face_areas(self) -> np.ndarray:
        return 0.5 * np.linalg.norm(self.face_normals_unnormalised, axis=1)

    @cached_property
    def face_normals(self) -> np.ndarray:
        return self.face_normals_unnormalised / (2.0 * self.face_areas[:, None])

    @cached_property
    def area_normals(self) -> np.ndarray:
        """(V, 3) unit area gradients of the vertex stars' volume: the paper's mesh normal
        (Sec. 3, the area-weighted sum of the incident face normals)."""
        n = np.zeros((self.n_vertices, 3))
        for k in range(3):
            np.add.at(n, self.faces[:, k], self.face_normals_unnormalised)
        return n / np.linalg.norm(n, axis=1)[:, None]

    @cached_property
    def adjacency(self) -> sp.csr_matrix:
        """(V, V) vertex adjacency (symmetric, no diagonal)."""
        e, _ = self.edges
        V = self.n_vertices
        A = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                          shape=(V, V))
        return A.tocsr()

    @property
    def span(self) -> float:
        return float(np.ptp(self.vertices, axis=0).max())

    def gradient_operator(self) -> sp.csr_matrix:
        """(3F, V) per-face gradient of a piecewise-linear function, rows (f, xyz) flattened.

        ∇φ on face f = Σ_i φ_i (N × e_i)/(2A), e_i the edge opposite corner i (CCW)."""
        X, f = self.vertices, self.faces
        N = self.face_normals
        twoA = 2.0 * self.face_areas
        rows, cols, vals = [], [], []
        for i in range(3):
            e = X[f[:, (i + 2) % 3]] - X[f[:, (i + 1) % 3]]
            g = np.cross(N, e) / twoA[:, None]
            for c in range(3):
                rows.append(3 * np.arange(len(f)) + c)
                cols.append(f[:, i])
                vals.append(g[:, c])
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(3 * len(f), self.n_vertices))


def read_surface(path: str | os.PathLike, units: str | None = None) -> TriSurface:
    """Read a triangle mesh (PLY, OBJ, STL, OFF) and validate it (:func:`validate_surface`)."""
    p = Path(path)
    if p.suffix.lower() not in SUFFIXES:
        raise SCMCError(f"{p}: unsupported surface format {p.suffix or '(none)'}; "
                        f"use one of {', '.join(s[1:].upper() for s in SUFFIXES)}")
    regular_file(p, "surface")   # the shared input rule: never open a FIFO or a folder
    import trimesh

    try:
        loaded = trimesh.load(str(p), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on malformed files
        raise SCMCError(f"{p}: cannot read the surface ({type(exc).__name__}: {exc})") from None
    X = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), float).reshape(-1, 3)
    F = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), np.int64).reshape(-1, 3)
    file_units = getattr(loaded, "units", None)
    return local_surface(X, F, unit_name(units or file_units, str(p)), str(p))


def local_surface(vertices: np.ndarray, faces: np.ndarray, units: str | None, source: str) -> TriSurface:
    """:func:`surface_from_arrays` about the vertices' centroid (:func:`local_origin`), which
    ``info["origin"]`` keeps: how every surface enters the mesh route, read or in memory."""
    X = np.asarray(vertices, float).reshape(-1, 3)
    F = np.asarray(faces, np.int64).reshape(-1, 3)
    origin = local_origin(X, F, source)
    surf = surface_from_arrays(X - origin, F, units=units, source=source)
    surf.info["origin"] = origin
    return surf


def local_origin(X: np.ndarray, F: np.ndarray, source: str) -> np.ndarray:
    """The centroid of the used vertices, subtracted on reading and added back when the net
    is placed: a film in site coordinates (10⁵–10⁶ m from the origin) is computed like the
    same film at the origin. Refuses coordinates that the file kept in single precision too
    coarsely for its edges (a binary STL, a PLY of floats): that input is already damaged."""
    used = np.unique(F[(F >= 0) & (F < len(X))]) if F.size else np.zeros(0, np.int64)
    P = X[used]
    if len(P) == 0 or not np.isfinite(P).all():
        return np.zeros(3)                      # surface_from_arrays names what is wrong
    far = float(np.max(np.abs(P)))
    if far > 0 and np.array_equal(P, P.astype(np.float32).astype(float)):
        ulp = float(np.spacing(np.float32(far)))
        e = X[F[:, [1, 2, 0]]] - X[F] if F.size else np.zeros((0, 3, 3))
        length = np.linalg.norm(e, axis=-1)
        h = float(np.median(length[length > 0])) if np.any(length > 0) else 0.0
        if ulp > SINGLE_PRECISION_EDGES * h:
            raise SCMCError(f"{source}: coordinates up to {far:.3g} are stored in single "
                            f"precision (steps of {ulp:.2g}), too coarse for edges of {h:.2g}; "
                            "write the mesh in double precision or nearer the origin")
    return P.mean(axis=0)


def surface_from_arrays(vertices: np.ndarray, faces: np.ndarray, units: str | None = None,
                        source: str = "surface") -> TriSurface:
    """Merge coincident vertices, validate, orient consistently; the one place arrays enter."""
    X = np.asarray(vertices, float)
    F = np.asarray(faces)
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise SCMCError(f"{source}: the mesh has no triangles")
    if X.ndim != 2 or X.shape[1] != 3:
        raise SCMCError(f"{source}: vertices must be (V, 3)")
    F = F.astype(np.int64)
    if F.min() < 0 or F.max() >= len(X):
        raise SCMCError(f"{source}: a face refers to a vertex outside 0..{len(X) - 1}")
    bad = ~np.isfinite(X).all(axis=1)
    used = np.zeros(len(X), bool)
    used[F.ravel()] = True
    if np.any(bad & used):
        raise SCMCError(f"{source}: vertex {int(np.argmax(bad & used))} has a non-finite coordinate")
    # merge exact duplicates, drop unused vertices
    keep = np.nonzero(used)[0]
    uniq, inv = np.unique(X[keep], axis=0, return_inverse=True)
    remap = np.full(len(X), -1, np.int64)
    remap[keep] = inv.ravel()
    uniq, F, merged, dropped = merge_coincident(uniq, remap[F])
    if len(F) == 0:
        raise SCMCError(f"{source}: every triangle repeats a vertex (the mesh has no area)")
    surf = TriSurface(uniq, F, units=units, source=source)
    if merged or dropped:
        surf.info.update(merged_vertices=merged, collapsed_triangles=dropped)
    validate_surface(surf)
    return surf


def merge_coincident(X: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(vertices, triangles, merged vertices, dropped triangles): vertices closer than
    MERGE_EDGES × the median edge are one vertex (the first of them keeps its position), and
    the triangles that repeat a vertex, in the file or after merging, are dropped. They have
    no area: an exporter that writes a vertex twice with rounded coordinates, or a point
    inserted on an existing vertex (a vertex exactly on a symmetry axis) and its collapsed
    fan. A triangle of three distinct vertices and no area is not dropped but refused."""
    e = np.linalg.norm(X[F[:, [1, 2, 0]]] - X[F], axis=-1)
    positive = e[e > 0]
    merged = 0
    if len(positive):
        r = MERGE_EDGES * float(np.median(positive))
        pairs = cKDTree(X).query_pairs(r, output_type="ndarray")
        if len(pairs):
            G = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(X),) * 2)
            _, label = sp.csgraph.connected_components(G, directed=False)
            first = np.full(label.max() + 1, len(X), np.int64)
            np.minimum.at(first, label, np.arange(len(X)))
            used, remap = np.unique(first[label], return_inverse=True)
            X, F, merged = X[used], remap.ravel()[F], len(X) - len(used)
    collapsed = (F == np.roll(F, 1, axis=1)).any(axis=1)
    F = F[~collapsed]
    used, F = np.unique(F, return_inverse=True)            # vertices only collapsed triangles used
    return X[used], F.reshape(-1, 3), merged, int(collapsed.sum())


def validate_surface(surf: TriSurface) -> None:
    """Refuse what the net construction cannot use; re-orient an orientable mesh in place."""
    src, F = surf.source, surf.faces
    if np.any(F == np.roll(F, 1, axis=1)):
        f = int(np.argmax(np.any(F == np.roll(F, 1, axis=1), axis=1)))
        raise SCMCError(f"{src}: triangle {f} repeats a vertex")
    area = surf.face_areas
    tiny = area <= 1e-14 * max(surf.span, 1e-300) ** 2
    if np.any(tiny):
        f = int(np.argmax(tiny))
        a, b, c = F[f].tolist()
        raise SCMCError(f"{src}: triangle {f} (vertices {a}, {b}, {c}) has zero area: its "
                        "corners are distinct but collinear")
    _, he_edge = surf.edges
    count = np.bincount(he_edge)
    if count.max() > 2:
        e = surf.edges[0][int(np.argmax(count))]
        raise SCMCError(f"{src}: non-manifold edge {e[0]}-{e[1]} shared by {count.max()} triangles")
    _orient(surf)
    _check_vertex_fans(surf)
    n_comp = sp.csgraph.connected_components(surf.adjacency, directed=False)[0]
    if n_comp > 1:
        raise SCMCError(f"{src}: the mesh has {n_comp} separate pieces; give one connected surface")


def _orient(surf: TriSurface) -> None:
    """Make the faces consistently oriented, or refuse a non-orientable mesh (a Möbius band)."""
    F = surf.faces
    inner = np.nonzero(surf.edge_faces[:, 1] >= 0)[0]
    if len(inner) == 0:
        return
    _, he_edge = surf.edges
    # the two half-edges of every inner edge; equal directions mean the faces disagree
    order = np.argsort(he_edge, kind="stable")
    start = np.searchsorted(he_edge[order], inner)
    h0, h1 = order[start], order[start + 1]
    a = F.ravel()
    same = a[h0] == a[h1]
    flip = _orientation_flips(len(F), h0 // 3, h1 // 3, same, surf.source)
    if flip.any():
        F[flip] = F[flip][:, ::-1]
        surf.info["reoriented_faces"] = int(flip.sum())
        for key in ("edges", "edge_faces", "boundary_edges", "boundary_loops",
                    "is_boundary_vertex", "face_normals_unnormalised", "face_normals",
                    "area_normals"):
            surf.__dict__.pop(key, None)


def _orientation_flips(n: int, f: np.ndarray, g: np.ndarray, same: np.ndarray, source: str
                       ) -> np.ndarray:
    """(n,) bool: the faces to reverse so that every neighbour pair (f, g) agrees; ``same``
    marks the pairs that disagree now. On the double cover (every face twice, once per
    orientation; f⁺ joined to g⁺ where they agree, to g⁻ where not) the mesh is orientable
    iff no face meets its own reverse; the lowest face of each piece keeps its orientation."""
    s = same.astype(np.int64)
    rows = np.r_[f, f + n]
    cols = np.r_[g + n * s, g + n * (1 - s)]
    G = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * n, 2 * n))
    _, label = sp.csgraph.connected_components(G, directed=False)
    plus, minus = label[:n], label[n:]
    twisted = np.nonzero(plus == minus)[0]
    if len(twisted):
        raise SCMCError(f"{source}: the mesh is not orientable (triangle {int(twisted[0])} "
                        "meets itself reversed around a loop of triangles)")
    piece = np.minimum(plus, minus)             # one id per connected piece of the mesh
    root = np.full(piece.max() + 1, n, np.int64)
    np.minimum.at(root, piece, np.arange(n))
    return plus != plus[root[piece]]


def _check_vertex_fans(surf: TriSurface) -> None:
    """Every vertex star must be one fan (a disk or a half-disk): faces = edges − boundary."""
    V = surf.n_vertices
    e, _ = surf.edges
    n_faces = np.bincount(surf.faces.ravel(), minlength=V)
    n_edges = np.bincount(e.ravel(), minlength=V)
    n_bd = np.bincount(surf.boundary_edges.ravel(), minlength=V)
    # one fan: interior  F = E, boundary  F = E − 1 with exactly two boundary edges
    ok = np.where(n_bd == 0, n_faces == n_edges, (n_bd == 2) & (n_faces == n_edges - 1))
    if not ok.all():
        v = int(np.argmin(ok))
        raise SCMCError(f"{surf.source}: non-manifold vertex {v} (its triangles form several fans)")
