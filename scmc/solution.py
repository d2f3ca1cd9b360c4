"""What a generator returns: the S-CMC mesh, the packing and layout it came from, and the
diagnostics that ``meta`` records — one type for every generator (unduloid patches, n-noids).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .discrete import Branch
from .layout import SphereLayout
from .model import SCMCMesh
from .odcp import ODCPResult

if TYPE_CHECKING:
    from .boundary import BoundaryResult
    from .surfaces import CurvatureNet
    from .surfaces.noid import NoidPiece

METHOD = "S-CMC (Tellier, Hauswirth, Douthe, Baverel, AAG 2018)"


@dataclass
class Solution:
    """One solved S-CMC surface and how it was obtained.

    ``odcp`` and ``layout`` are the packing that was solved and its placement on S² (for an
    n-noid: those of the fundamental piece, which ``symmetry`` maps onto the whole surface).
    ``diagnostics`` holds the generator's own entries of ``meta`` (solver figures, end planes…),
    in file order; :meth:`to_meta` assembles ``meta`` from the fields.
    """

    mesh: SCMCMesh
    odcp: ODCPResult
    layout: SphereLayout
    source: dict[str, Any]             # the generator and its parameters
    branch: Branch                     # M+ or M−
    t: float                           # the ODCP constant
    diagnostics: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)
    deviation: np.ndarray | None = None              # per-vertex distance to the smooth surface
    deviation_summary: dict[str, float] | None = None  # its maxima, as written to meta
    net: CurvatureNet | None = None                  # the smooth input net, when there is one
    boundary: BoundaryResult | None = None           # the planar-boundary solve (n-noids)
    piece: NoidPiece | None = None                   # the fundamental piece (n-noids)
    piece_vertices: np.ndarray | None = None         # M of the piece at H = 1 (n-noids)
    symmetry: list[np.ndarray] = field(default_factory=list)  # copies of the piece (n-noids)

    def to_meta(self) -> dict[str, Any]:
        """The ``meta`` object of the scmc-mesh file (see ``docs/scmc-mesh.md``)."""
        meta: dict[str, Any] = {"software": f"scmc-fab {__version__}", "method": METHOD,
                                "source": self.source, "sheet": self.branch, "t": self.t}
        meta.update(self.diagnostics)
        meta["timings_s"] = self.timings
        if self.deviation_summary is not None:
            meta["deviation"] = self.deviation_summary
        return meta

    def record_meta(self) -> SCMCMesh:
        """Write :meth:`to_meta` into the mesh (once the timings are complete); returns it."""
        self.mesh = replace(self.mesh, meta=self.to_meta())
        return self.mesh
