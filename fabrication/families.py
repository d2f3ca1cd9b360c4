"""Part families: congruent beams, nodes and panels grouped into part types.

Two parts are of one type when a rigid motion maps one onto the other within a tolerance:
every part is a prism over a planar polygon (``geometry.py``), given by its 2n corners (base
polygon, then the top), and the motion must map corners to corners along one of the 4n
symmetries of the prism's combinatorics (n cyclic shifts × reversal of the loop × exchange of
the two caps). For each such correspondence the best proper rotation is Kabsch's (SVD of the
cross-covariance, determinant forced to +1); the deviation of a pair is the largest corner
distance after the best of these alignments, an upper bound of the true Hausdorff distance
between the two prisms. Mirror images need a reflection and so stay apart unless
``mirror=True``. A right prism is its own mirror image turned over (reflected in its mid-plane),
so mirror images differ only for a *sided* part, whose caps must not be exchanged: the glass,
whose coating faces out.

Candidates are found first by an invariant that a rigid motion or a reflection does not change,
the sorted pairwise corner distances: parts within ``tol`` of each other have invariants within
2·tol (max norm), so a search with that radius misses no congruent pair (a window of the
parts sorted by their largest corner distance, then the max norm over the window). Types are
formed greedily in part order: the lowest unassigned part founds a type and takes every
unassigned candidate within ``tol`` of it; each member is thus within ``tol`` of its type's
representative (its first member), the deviation reported per type.

Most of the 4n correspondences of a candidate cannot align within ``tol``: a rigid motion or
reflection keeps every corner's distance from the centroid and every prism edge's length, so a
correspondence under which one of these changes by more than 2·tol (edges) or tol (centroid
distances) deviates by more than ``tol`` and needs no SVD. Only the remaining ones are aligned
(about a tenth on the unduloid and trinoid parts), with the same arithmetic as all of them, so
the deviations within ``tol`` and the types are the same.

The S-CMC meshes of the generators are symmetric (the half trinoid has the 6 symmetries of its
three ends, the unduloid its rotations and translations), so their parts come in few types.
Types never mix kinds: beams of the two families (heights h and t·h) are always apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh

from .style import EDGE_BEAM, beam_name, edge_beam_name, node_name, panel_name

if TYPE_CHECKING:
    from .gridshell import Gridshell

DEFAULT_TOL_MM = 0.1


@dataclass(frozen=True)
class PartTypes:
    """Types of one kind of part (scipy ``OptimizeResult`` style diagnostics included)."""

    kind: str                 # "beam-1", "beam-2", "node", "panel"
    prefix: str               # label prefix: "BT1-", "BT2-", "NT", "PT"
    index: np.ndarray         # (K,) part ids (edge, vertex or face numbers) of this kind
    type_of: np.ndarray       # (K,) type of every part, 0-based, numbered by first member
    representative: np.ndarray  # (T,) position in ``index`` of each type's first member
    deviation: np.ndarray     # (K,) corner deviation of each part from its representative
    mirror_class: np.ndarray  # (T,) class of each type when mirror images count together
    tol: float                # in the parts' units
    mirror: bool              # True: reflections allowed inside one type
    sided: bool               # True: top and base never exchanged (coated glass)

    @property
    def n_parts(self) -> int:
        return len(self.type_of)

    @property
    def n_types(self) -> int:
        return len(self.representative)

    @property
    def n_mirror_classes(self) -> int:
        return len(np.unique(self.mirror_class))

    @property
    def counts(self) -> np.ndarray:
        return np.bincount(self.type_of, minlength=self.n_types)

    def label(self, t: int) -> str:
        """Type label, 1-based: ``PT1``, ``NT12``, ``BT2-3`` …"""
        return f"{self.prefix}{t + 1}"

    def labels(self) -> dict[int, str]:
        """Part id -> type label."""
        return {int(i): self.label(int(t)) for i, t in zip(self.index, self.type_of)}

    def members(self, t: int) -> np.ndarray:
        """Part ids of type ``t``."""
        return self.index[self.type_of == t]

    def mirror_partners(self, t: int) -> list[int]:
        """Other types that are mirror images of type ``t`` (empty when mirrors count together)."""
        return [int(u) for u in np.flatnonzero(self.mirror_class == self.mirror_class[t]) if u != t]


@lru_cache(maxsize=None)
def prism_correspondences(n: int, sided: bool = False) -> np.ndarray:
    """(4n, 2n) corner permutations of a prism over an n-gon: corners 0..n−1 the base loop,
    n..2n−1 the top; every combinatorial symmetry (shift, reversal, cap exchange), or (2n, 2n)
    without the cap exchange for a ``sided`` part."""
    i = np.arange(n)
    perms = []
    for swap in ((False,) if sided else (False, True)):
        for rev in (False, True):
            for k in range(n):
                loop = (k - i) % n if rev else (i + k) % n
                base, top = (loop + n, loop) if swap else (loop, loop + n)
                perms.append(np.concatenate([base, top]))
    return np.array(perms)


def alignment_deviation(ref: np.ndarray, parts: np.ndarray, mirror: bool = False,
                        sided: bool = False, within: float | None = None) -> np.ndarray:
    """Largest corner distance (K,) of each of ``parts`` (K, m, 3) from ``ref`` (m, 3) after the
    best rigid motion over all prism correspondences (reflections too when ``mirror``; base to
    base and top to top only when ``sided``).

    With ``within``, only correspondences that may align within that distance are aligned
    (:func:`plausible_correspondences`): values up to ``within`` are the same, a larger one
    stands for "farther than ``within``" (``inf`` when no correspondence was plausible)."""
    m = ref.shape[0]
    perms = prism_correspondences(m // 2, sided)
    a = ref - ref.mean(axis=0)
    if within is None:
        k_idx, p_idx = np.divmod(np.arange(len(parts) * len(perms)), len(perms))
    else:
        k_idx, p_idx = plausible_correspondences(ref, parts, perms, within)
    cand = parts[k_idx[:, None], perms[p_idx]]               # (N, m, 3): part k_idx, order p_idx
    cand = cand - cand.mean(axis=1, keepdims=True)
    best = np.full(len(parts), np.inf)
    for sign in ((1.0, -1.0) if mirror else (1.0,)):
        rot = kabsch(cand, a, sign)                          # (N, 3, 3): cand @ rot ≈ a
        dev = np.linalg.norm(cand @ rot - a, axis=-1).max(axis=-1)
        np.minimum.at(best, k_idx, dev)
    return best


def plausible_correspondences(ref: np.ndarray, parts: np.ndarray, perms: np.ndarray,
                              within: float) -> tuple[np.ndarray, np.ndarray]:
    """(part, correspondence) index pairs for which no invariant of a rigid motion or reflection
    rules out an alignment within ``within``: corner distances from the centroid, which move by
    at most the deviation, and prism edge lengths (base loop, top loop, the n sides), by at most
    twice the deviation. The tests get a relative slack of 1e-6 against rounding."""
    n = ref.shape[0] // 2
    i = np.arange(n)
    edges = np.concatenate([np.stack([i, (i + 1) % n], 1), np.stack([i, (i + 1) % n], 1) + n,
                            np.stack([i, i + n], 1)])
    slack = within * (1 + 1e-6)

    r_ref = np.linalg.norm(ref - ref.mean(axis=0), axis=-1)                     # (m,)
    e_ref = np.linalg.norm(ref[edges[:, 1]] - ref[edges[:, 0]], axis=-1)        # (3n,)
    r_parts = np.linalg.norm(parts - parts.mean(axis=1, keepdims=True), axis=-1)  # (K, m)
    # |r_part[perm] − r_ref| per correspondence, then the edges mapped by it
    ok = (np.abs(r_parts[:, perms] - r_ref) <= slack).all(axis=-1)             # (K, P)
    k_idx, p_idx = np.nonzero(ok)
    mapped = perms[p_idx][:, edges]                                              # (N, 3n, 2)
    pts = parts[k_idx[:, None, None], mapped]                                    # (N, 3n, 2, 3)
    e_parts = np.linalg.norm(pts[:, :, 1] - pts[:, :, 0], axis=-1)
    keep = (np.abs(e_parts - e_ref) <= 2 * slack).all(axis=-1)
    return k_idx[keep], p_idx[keep]


def kabsch(p: np.ndarray, q: np.ndarray, det_sign: float = 1.0) -> np.ndarray:
    """Orthogonal matrices R (..., 3, 3) of determinant ``det_sign`` minimising |p R − q|
    for centred point sets p (..., m, 3) and q (m, 3) (Kabsch 1976)."""
    h = np.swapaxes(p, -1, -2) @ q                           # (..., 3, 3)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(u @ vt)) * det_sign
    fix = np.ones(h.shape[:-2] + (3,))
    fix[..., 2] = d
    return (u * fix[..., None, :]) @ vt


def distance_invariant(parts: np.ndarray) -> np.ndarray:
    """Sorted pairwise corner distances (K, m(m−1)/2): unchanged by rigid motions and reflections."""
    m = parts.shape[1]
    i, j = np.triu_indices(m, 1)
    return np.sort(np.linalg.norm(parts[:, i] - parts[:, j], axis=-1), axis=1)


def group_congruent(parts: np.ndarray, tol: float, mirror: bool = False, sided: bool = False
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Greedy congruence classes of prisms ``parts`` (K, 2n, 3) (see module docstring).

    Returns (type of every part, representative of every type, deviation of every part)."""
    k = len(parts)
    type_of = np.full(k, -1)
    deviation = np.zeros(k)
    reps: list[int] = []
    if k == 0:
        return type_of, np.zeros(0, dtype=int), deviation
    inv = distance_invariant(parts)
    radius = 2 * tol * (1 + 1e-9)
    # the max-norm ball is searched in a window of the largest corner distance (each
    # coordinate of a neighbour is within the radius), widened against rounding at its ends
    key = inv[:, -1]
    order = np.argsort(key, kind="stable")
    ends = np.searchsorted(key[order], np.stack([key - 2 * radius, key + 2 * radius]), side="left")
    for i in range(k):
        if type_of[i] >= 0:
            continue
        window = order[ends[0, i]:ends[1, i] + 1]
        window = window[type_of[window] < 0]
        cand = np.sort(window[np.abs(inv[window] - inv[i]).max(axis=1) <= radius])
        dev = alignment_deviation(parts[i], parts[cand], mirror, sided, within=tol)
        take = cand[dev <= tol]
        type_of[take] = len(reps)
        deviation[take] = dev[dev <= tol]
        type_of[i], deviation[i] = len(reps), 0.0   # the founder, even if rounding disagrees
        reps.append(i)
    return type_of, np.array(reps), deviation


def part_types(kind: str, parts: list[np.ndarray], tol: float, mirror: bool = False,
               index: np.ndarray | None = None, sided: bool = False) -> PartTypes:
    """:class:`PartTypes` of prisms ``parts`` (each (2n, 3); different n never share a type),
    part ids ``index`` (default 0..K−1); types numbered by their first member."""
    k = len(parts)
    index = np.arange(k) if index is None else np.asarray(index)
    sizes = np.array([len(p) for p in parts], dtype=int)
    type_of, dev = np.full(k, -1), np.zeros(k)
    reps: list[int] = []
    mclass: list[int] = []
    for m in np.unique(sizes):
        sel = np.flatnonzero(sizes == m)
        stack = np.stack([parts[s] for s in sel])
        sub_type, sub_reps, sub_dev = group_congruent(stack, tol, mirror, sided)
        if mirror:
            sub_class = np.arange(len(sub_reps))
        else:
            sub_class = group_congruent(stack[sub_reps], tol, True, sided)[0]
        type_of[sel] = sub_type + len(reps)
        dev[sel] = sub_dev
        mclass += (sub_class + len(mclass)).tolist()
        reps += sel[sub_reps].tolist()
    # number types by their first member, mirror classes by their first type
    order = np.argsort(reps, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    _, first, mrank = np.unique(np.array(mclass, dtype=int)[order], return_index=True,
                                return_inverse=True)
    class_rank = np.argsort(np.argsort(first))
    prefix = {"beam-1": "BT1-", "beam-2": "BT2-", "node": "NT", "panel": "PT", EDGE_BEAM: "ET"}[kind]
    return PartTypes(kind=kind, prefix=prefix, index=index,
                     type_of=rank[type_of] if k else type_of,
                     representative=np.array(reps, dtype=int)[order], deviation=dev,
                     mirror_class=class_rank[mrank].astype(int), tol=tol, mirror=mirror,
                     sided=sided)


def prism_corners(base: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Corners (..., 2n, 3) of prisms: the base polygon(s), then the top."""
    return np.concatenate([base, base + offset[..., None, :]], axis=-2)


def part_name(kind: str, i: int) -> str:
    """The STEP name of part ``i`` (edge, vertex or face number) of ``kind``."""
    if kind.startswith("beam-"):
        return beam_name(i, int(kind[5:]))
    if kind == EDGE_BEAM:
        return edge_beam_name(i)
    return node_name(i) if kind == "node" else panel_name(i)


@dataclass(frozen=True)
class Families:
    """Part types of a whole gridshell: beams per family, nodes, panels."""

    kinds: dict[str, PartTypes]

    @property
    def n_types(self) -> int:
        return sum(p.n_types for p in self.kinds.values())

    def labels_by_name(self) -> dict[str, str]:
        """Part name (``B<edge>-F<family>``, ``N<vertex>``, ``P<face>``, as in the STEP) -> type."""
        out = {}
        for kind, types in self.kinds.items():
            out.update({part_name(kind, i): label for i, label in types.labels().items()})
        return out

    def summary(self) -> str:
        """``128 panel, 190 beam and 80 node types`` style count of distinct parts."""
        beams = self.kinds["beam-1"].n_types + self.kinds["beam-2"].n_types
        edge = (f", {self.kinds[EDGE_BEAM].n_types} edge-beam" if EDGE_BEAM in self.kinds else "")
        return (f"{self.n_types} distinct parts ({self.kinds['panel'].n_types} panel, {beams} beam, "
                f"{self.kinds['node'].n_types} node{edge} types)")


def gridshell_families(mesh: SCMCMesh, shell: Gridshell, tol_mm: float = DEFAULT_TOL_MM, mirror: bool = False) -> Families:
    """Types of every beam family, the nodes and the glass panels of ``shell`` (tolerance in mm)."""
    tol = tol_mm * METRES_PER_UNIT["mm"] / METRES_PER_UNIT[mesh.units]
    if shell.cut is not None:
        return cut_families(mesh, shell, tol, mirror)
    kinds: dict[str, PartTypes] = {}
    corners = prism_corners(shell.beams.base, shell.beams.offset)
    for fam in (1, 2):
        sel = np.flatnonzero(mesh.family == fam)
        kinds[f"beam-{fam}"] = part_types(f"beam-{fam}", list(corners[sel]), tol, mirror, index=sel)
    kinds["node"] = part_types("node", [prism_corners(b, o) for b, o in
                                        zip(shell.nodes.base, shell.nodes.offset)], tol, mirror)
    # the glass has a side (its coating faces out): its caps are never exchanged; beams and
    # connectors are right prisms without a marked face, each its own mirror image turned over
    kinds["panel"] = part_types("panel", list(prism_corners(shell.glass_base, shell.glass_offset)),
                                tol, mirror, sided=True)
    return Families(kinds)


def cut_families(mesh: SCMCMesh, shell: Gridshell, tol: float, mirror: bool = False) -> Families:
    """Types of the parts of a gridshell cut at its wires (tolerance ``tol`` in mesh units):
    the kept beams per family, the nodes inside, the clipping's panels (clipped ones are
    polygons of their own corner counts) and the edge-beam segments."""
    cut = shell.cut
    kinds: dict[str, PartTypes] = {}
    corners = prism_corners(shell.beams.base, shell.beams.offset)
    for fam in (1, 2):
        sel = np.flatnonzero((mesh.family == fam) & cut.beam_kept)
        kinds[f"beam-{fam}"] = part_types(f"beam-{fam}", list(corners[sel]), tol, mirror, index=sel)
    nodes = np.flatnonzero(cut.node_kept)
    kinds["node"] = part_types("node", [prism_corners(shell.nodes.base[v], shell.nodes.offset[v])
                                        for v in nodes], tol, mirror, index=nodes)
    kinds["panel"] = part_types("panel", [prism_corners(b, o) for b, o in
                                          zip(cut.glass_base, cut.glass_offset)],
                                tol, mirror, index=cut.panel_faces, sided=True)
    eb = cut.edge_beams
    kinds[EDGE_BEAM] = part_types(EDGE_BEAM, list(prism_corners(eb.base, eb.offset)), tol, mirror)
    return Families(kinds)
