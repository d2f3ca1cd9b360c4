"""The size of a film, known before it is meshed: edge length against the boundary.

A quality Delaunay mesh of a domain of area ``A`` whose triangles are at most the equilateral
one of side ``h`` has about ``A / (0.65 sqrt(3)/4 h^2)`` triangles (triangle's quality meshes
average about 65 % of the area bound), plus about two per boundary point, where the wire's
own points grade it finer.  That count bounds the memory and time of
everything after (the sparse Hessian has about 7 entries per vertex), so it is checked
against a limit the user can raise before ``triangle`` runs.  The edge length is also bounded
above: a quarter of the boundary's size leaves a film with no vertex to move.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SCMCError
from .wires import Boundary, best_fit_plane
from .polygon import polygon_area_2d

DEFAULT_MAX_TRIANGLES = 200_000
# mean triangle area of a quality mesh, as a fraction of its area bound
AREA_FILL = 0.65
# coarsest edge length, as a fraction of the boundary's size (its bounding-box diagonal)
MAX_EDGE_FRACTION = 0.25
# shortest wire segment accepted, as a fraction of the edge length: shorter ones make slivers
MIN_SEGMENT_FRACTION = 1e-3


class FilmTooLarge(SCMCError):
    """The film asked for would exceed the triangle limit (raise it, or coarsen the mesh)."""


def domain_area(b: Boundary) -> float:
    """An upper estimate of the area the initial mesh covers: the curves' areas on their
    best-fit plane (outer curve plus holes), or a tube's side for two curves apart."""
    c, frame = best_fit_plane(b.points)
    flat = sum(abs(polygon_area_2d((p - c) @ frame[:2].T)) for p in b.curves)
    if len(b.curves) == 2:
        sep = float(np.linalg.norm(b.curves[0].mean(axis=0) - b.curves[1].mean(axis=0)))
        ring = max(float(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum()) for p in b.curves)
        flat = max(flat, sep * ring)
    return flat


def estimated_triangles(b: Boundary, h: float) -> float:
    """Triangles of the initial mesh at edge length ``h`` (see the module docstring)."""
    segments = 0.0
    for p in b.curves:
        lengths = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        segments += float(np.maximum(1.0, np.ceil(lengths / h)).sum())
    return domain_area(b) / (AREA_FILL * math.sqrt(3) / 4 * h * h) + 2.0 * segments


def check_edge_length(b: Boundary, h: float, max_triangles: int = DEFAULT_MAX_TRIANGLES) -> None:
    """Refuse an edge length too coarse for the boundary, one whose film would exceed
    ``max_triangles``, and wire segments so short against it that slivers would follow."""
    size, units = b.size, b.units
    if not (math.isfinite(h) and h > 0):
        raise SCMCError(f"the edge length must be a positive finite number, got {h}")
    if h > MAX_EDGE_FRACTION * size:
        raise SCMCError(f"edge length {h:g} {units} is too coarse for this boundary ({size:.4g} "
                        f"{units} across): at most {MAX_EDGE_FRACTION * size:.4g} {units}, a "
                        f"quarter of its size")
    n = estimated_triangles(b, h)
    if n > max_triangles:
        raise FilmTooLarge(f"edge length {h:g} {units} would make about {n:.3g} triangles on "
                           f"this boundary, beyond the limit of {max_triangles:,}: use a larger "
                           f"--edge-length or raise --max-triangles")
    for k, p in enumerate(b.curves):
        lengths = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        i = int(np.argmin(lengths))
        if lengths[i] < MIN_SEGMENT_FRACTION * h:
            raise SCMCError(f"{b.source}: curve {k} points {i} and {(i + 1) % len(p)} are "
                            f"{lengths[i]:.3g} {units} apart, less than {MIN_SEGMENT_FRACTION:g} "
                            f"of the edge length {h:.4g} {units}: the film's triangles there "
                            f"would be slivers (merge the points, or use --edge-length "
                            f"{lengths[i] / MIN_SEGMENT_FRACTION:.3g} or less)")
