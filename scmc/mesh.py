"""Quad-mesh combinatorics for S-CMC nets: faces, edge families, stars, boundary loops.

A :class:`QuadMesh` is cheap to construct (it validates, nothing more); derived data —
half-edge twins, CCW vertex stars, boundary loops — is computed lazily and cached.

Conventions (``docs/method.md``, "Combinatorics and edge families"): faces are quads with one
consistent orientation; a *corner* ``c = 4 f + k`` is vertex ``faces[f, k]`` of face ``f`` and
also names the half-edge ``faces[f, k] → faces[f, k + 1]``. Every edge has family 1 (higher
curvature direction) or 2, and around every face the families alternate, so at every corner one
incident face side is of family 1 and the other of family 2 — which is what lets the ODCP split
each vertex–face incidence into two right spherical triangles (Sec. 4.2). Interior vertices may
have any even valence (4 regular, 4 + 2m at an umbilic).
"""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .errors import CombinatoricsError

if TYPE_CHECKING:
    from .graph import BFSTree


class FaceEdgeCounts:
    """``n_faces`` and ``n_edges`` of an object holding ``faces`` and ``edges`` arrays."""

    faces: np.ndarray
    edges: np.ndarray

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def n_edges(self) -> int:
        return len(self.edges)


class QuadMesh(FaceEdgeCounts):
    """Combinatorics of a quad net with an edge family per edge.

    Parameters
    ----------
    n_vertices : number of vertices V.
    faces : (F, 4) vertex indices, consistently oriented.
    edges : (E, 2) vertex indices, every face side exactly once.
    family : (E,) edge family, 1 or 2.
    """

    def __init__(self, n_vertices: int, faces: np.ndarray, edges: np.ndarray,
                 family: np.ndarray) -> None:
        self.n_vertices = int(n_vertices)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.edges = np.ascontiguousarray(edges, dtype=np.int64)
        self.family = np.ascontiguousarray(family, dtype=np.int64)
        self._validate()

    # ------------------------------------------------------------------ sizes
    @property
    def n_corners(self) -> int:
        return 4 * len(self.faces)

    # ------------------------------------------------------------- validation
    def _validate(self) -> None:
        f, e, V = self.faces, self.edges, self.n_vertices
        if f.ndim != 2 or f.shape[1] != 4 or len(f) == 0:
            raise CombinatoricsError("faces must be a non-empty (F, 4) array of quads")
        if e.ndim != 2 or e.shape[1] != 2 or self.family.shape != (len(e),):
            raise CombinatoricsError("edges must be (E, 2) with one family per edge")
        if f.min() < 0 or f.max() >= V or e.min() < 0 or e.max() >= V:
            raise CombinatoricsError(f"a vertex index is outside 0..{V - 1}")
        if not np.all(np.isin(self.family, (1, 2))):
            raise CombinatoricsError("edge families must be 1 or 2")
        if np.any(f == np.roll(f, -1, axis=1)) or np.any(f[:, 0] == f[:, 2]) \
                or np.any(f[:, 1] == f[:, 3]):
            bad = int(np.argwhere((f[:, :, None] == f[:, None, :]).sum(axis=(1, 2)) > 4)[0][0])
            raise CombinatoricsError(f"face {bad} repeats a vertex")
        keys = self.he_origin * V + self.he_target
        uniq, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
        if np.any(counts > 1):
            h = int(np.argmax(counts[inverse] > 1))
            raise CombinatoricsError(
                f"half-edge {self.he_origin[h]}->{self.he_target[h]} occurs twice: faces are not "
                "consistently oriented or the mesh is not manifold")
        _ = self.corner_edge  # checks the edge list against the face sides
        fam = self.family[self.corner_edge]
        fam_prev = fam.reshape(-1, 4)[:, [3, 0, 1, 2]].ravel()
        if np.any(fam == fam_prev):
            c = int(np.argmax(fam == fam_prev))
            raise CombinatoricsError(
                f"edge families do not alternate around face {c // 4} (at vertex {self.faces.flat[c]})")
        used = np.zeros(V, bool)
        used[f.ravel()] = True
        if not used.all():
            raise CombinatoricsError(f"vertex {int(np.argmin(used))} belongs to no face")
        _ = self.vertex_star  # checks that every vertex star is one fan

    # ------------------------------------------------------------- half-edges
    @cached_property
    def he_origin(self) -> np.ndarray:
        """(4F,) origin vertex of half-edge / corner c."""
        return self.faces.ravel()

    @cached_property
    def he_target(self) -> np.ndarray:
        """(4F,) target vertex of half-edge c (the next vertex of the face)."""
        return np.roll(self.faces, -1, axis=1).ravel()

    @cached_property
    def corner_prev(self) -> np.ndarray:
        """(4F,) previous corner in the same face (its half-edge ends at this corner's vertex)."""
        c = np.arange(self.n_corners)
        return 4 * (c // 4) + (c + 3) % 4

    @cached_property
    def corner_next(self) -> np.ndarray:
        """(4F,) next corner in the same face."""
        c = np.arange(self.n_corners)
        return 4 * (c // 4) + (c + 1) % 4

    @cached_property
    def twin(self) -> np.ndarray:
        """(4F,) opposite half-edge, -1 on the boundary."""
        V = self.n_vertices
        keys = self.he_origin * V + self.he_target
        rev = self.he_target * V + self.he_origin
        order = np.argsort(keys)
        pos = np.searchsorted(keys[order], rev)
        pos = np.minimum(pos, len(keys) - 1)
        found = keys[order][pos] == rev
        return np.where(found, order[pos], -1)

    @cached_property
    def corner_edge(self) -> np.ndarray:
        """(4F,) index into ``edges`` of half-edge c."""
        V = self.n_vertices
        ekeys = np.minimum(self.edges[:, 0], self.edges[:, 1]) * V \
            + np.maximum(self.edges[:, 0], self.edges[:, 1])
        hkeys = np.minimum(self.he_origin, self.he_target) * V \
            + np.maximum(self.he_origin, self.he_target)
        order = np.argsort(ekeys)
        if np.any(np.diff(ekeys[order]) == 0):
            raise CombinatoricsError("an edge is listed more than once")
        pos = np.minimum(np.searchsorted(ekeys[order], hkeys), len(ekeys) - 1)
        found = ekeys[order][pos] == hkeys
        if not found.all():
            h = int(np.argmin(found))
            raise CombinatoricsError(
                f"face side {self.he_origin[h]}-{self.he_target[h]} has no edge (no family)")
        idx = order[pos]
        if len(np.unique(idx)) != len(self.edges):
            raise CombinatoricsError("an edge is not a side of any face")
        return idx

    @cached_property
    def corner_family_next(self) -> np.ndarray:
        """(4F,) family of the face side leaving corner c."""
        return self.family[self.corner_edge]

    @cached_property
    def edge_faces(self) -> np.ndarray:
        """(E, 2) the faces on either side of each edge (-1 on the boundary)."""
        out = np.full((self.n_edges, 2), -1, dtype=np.int64)
        c = np.arange(self.n_corners)
        first = self.he_origin < self.he_target
        out[self.corner_edge[first], 0] = c[first] // 4
        out[self.corner_edge[~first], 1] = c[~first] // 4
        return out

    # ------------------------------------------------------------- vertex stars
    @cached_property
    def vertex_star(self) -> tuple[np.ndarray, np.ndarray]:
        """CCW corners around each vertex, CSR-style ``(indptr, corners)``.

        Going counter-clockwise around vertex v (w.r.t. the face orientation) from corner c,
        one meets the side leaving c, the face of c, the side entering c, then the next corner
        — the one whose leaving side is the twin of that entering side. Boundary stars start at
        the corner whose leaving side is on the boundary.
        """
        V, nc = self.n_vertices, self.n_corners
        nxt = self.twin[self.corner_prev]            # next corner CCW around the vertex
        is_start = self.twin == -1                   # leaving side on the boundary
        counts = np.bincount(self.he_origin, minlength=V)
        indptr = np.concatenate([[0], np.cumsum(counts)])
        corners = np.empty(nc, dtype=np.int64)
        start = np.full(V, -1, dtype=np.int64)
        if np.any(np.bincount(self.he_origin[is_start], minlength=V) > 1):
            v = int(np.argmax(np.bincount(self.he_origin[is_start], minlength=V) > 1))
            raise CombinatoricsError(f"vertex {v} is not manifold (two boundary fans)")
        start[self.he_origin[is_start]] = np.nonzero(is_start)[0]
        interior = start < 0
        first_corner = np.full(V, -1, dtype=np.int64)
        first_corner[self.he_origin[::-1]] = np.arange(nc)[::-1]
        start[interior] = first_corner[interior]
        nxt_l, start_l, indptr_l = nxt.tolist(), start.tolist(), indptr.tolist()
        out = corners
        for v in range(V):
            c = start_l[v]
            lo, hi = indptr_l[v], indptr_l[v + 1]
            i = lo
            while True:
                out[i] = c
                i += 1
                c = nxt_l[c]
                if c < 0 or c == start_l[v] or i == hi:
                    break
            if i != hi or (c >= 0 and c != start_l[v]):
                raise CombinatoricsError(f"vertex {v} is not manifold (its faces form several fans)")
        return indptr, corners

    @cached_property
    def valence(self) -> np.ndarray:
        """(V,) number of incident edges."""
        return np.bincount(self.edges.ravel(), minlength=self.n_vertices)

    @cached_property
    def is_boundary_vertex(self) -> np.ndarray:
        out = np.zeros(self.n_vertices, bool)
        out[self.he_origin[self.twin == -1]] = True
        return out

    @cached_property
    def is_boundary_edge(self) -> np.ndarray:
        return np.any(self.edge_faces < 0, axis=1)

    @cached_property
    def boundary_loops(self) -> list[np.ndarray]:
        """Boundary vertex loops, each in the direction of its boundary half-edges."""
        bd = np.nonzero(self.twin == -1)[0]
        nxt_he = {int(self.he_origin[h]): int(h) for h in bd}
        seen: set[int] = set()
        loops = []
        for h in bd.tolist():
            if h in seen:
                continue
            loop = []
            while h not in seen:
                seen.add(h)
                loop.append(int(self.he_origin[h]))
                h = nxt_he[int(self.he_target[h])]
            loops.append(np.array(loop, dtype=np.int64))
        return loops

    def incidence_tree(self, root: int) -> BFSTree:
        """Breadth-first tree of the vertex–face incidences from ``root`` (nodes: the vertices,
        then the faces numbered from V; one link per corner), cached per root: the layout of
        every Newton and continuation step on one net walks the same tree."""
        trees = self.__dict__.setdefault("_incidence_trees", {})
        if root not in trees:
            from .graph import bfs_tree     # scipy.sparse: not for every reader of a mesh

            faces = np.arange(self.n_corners) // 4 + self.n_vertices
            trees[root] = bfs_tree(self.n_vertices + self.n_faces, self.he_origin, faces, root)
        return trees[root]

    def star_neighbours(self, v: int) -> np.ndarray:
        """Neighbours of v in CCW order (for a boundary vertex: first to last boundary side)."""
        indptr, corners = self.vertex_star
        cs = corners[indptr[v]:indptr[v + 1]]
        nb = self.he_target[cs]
        if self.is_boundary_vertex[v]:
            nb = np.append(nb, self.he_origin[self.corner_prev[cs[-1]]])
        return nb
