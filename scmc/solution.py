"""What every route of :mod:`scmc.routes` returns: the S-CMC mesh, the packing and layout
it came from, the record of its stages and the diagnostics that ``meta`` records — one type
for every route, with the route's own typed diagnostics in ``route``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .discrete import Branch
from .layout import SphereLayout
from .scmc_mesh import SCMCMesh
from .odcp import ODCPResult

if TYPE_CHECKING:
    from .surfaces import CurvatureNet

METHOD = "S-CMC (Tellier, Hauswirth, Douthe, Baverel, AAG 2018)"


@dataclass
class Solution:
    """One solved S-CMC surface and how it was obtained.

    ``odcp`` and ``layout`` are the packing that was solved and its placement on S² (for an
    n-noid: those of the fundamental piece, which ``route.symmetry`` maps onto the whole
    surface). ``diagnostics`` holds the route's own entries of ``meta`` (solver figures, end
    planes…), in file order; :meth:`to_meta` assembles ``meta`` from the fields. ``timings``
    is the record of the stages (seconds by key, in the order they ran); ``spec`` the route's
    input and ``route`` its typed diagnostics (:class:`scmc.routes.noid.NoidDiagnostics`,
    :class:`scmc.routes.mesh.MeshDiagnostics`; None for the unduloid, whose ``net`` is all).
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
    spec: Any = None                                 # the route's frozen input
    route: Any = None                                # the route's typed diagnostics

    @property
    def success(self) -> bool:
        """Whether the packing converged (a returned solution always has; failures raise)."""
        return bool(self.odcp.success)

    @property
    def message(self) -> str:
        """The solver's own account of how it ended."""
        return self.odcp.message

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
