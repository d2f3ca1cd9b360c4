"""From a triangulated CMC to its isothermic curvature-line net and S-CMC mesh.

Steps 1–3 of Tellier, Hauswirth, Douthe, Baverel (AAG 2018) for surfaces without equations:
:mod:`.surface` (reading, validation), :mod:`.curvature` (normals, H, the discrete Hopf field),
:mod:`.umbilics` (zeros of the Hopf field and their order), :mod:`.isothermic` (the chart
w = ∫√Q dz), :mod:`.quadnet` (the integer grid of step ε on the input) and :mod:`.pipeline`
(the S-CMC core on that net).
"""

DEFAULT_MAX_H_SPREAD = 0.08    # relative spread of the disc-averaged H on 90 % of the area:
                               # films from `inflate` ≤ 1e-3, coarse S-CMC domes ≤ 0.06
MAX_NET_CELLS = 250_000        # default limit of `generate mesh --max-cells`, checked before tracing
