"""Steel and the solid rectangular sections of the gridshell beams, in SI units.

A beam of edge e has height H_e (h on family 1, t·h on family 2) measured in its beam plane,
perpendicular to the edge, and width b normal to that plane (``fabrication.geometry``). In the
frame element's axes (x along the edge, y in the beam plane, z along the beam-plane normal) the
strong axis is z: I_zz = b H³/12, I_yy = H b³/12.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmc.errors import SCMCError

E_STEEL = 210e9           # Pa, EN 1993-1-1 3.2.6
NU_STEEL = 0.3
G_STEEL = E_STEEL / (2 * (1 + NU_STEEL))   # 80.8 GPa
RHO_STEEL = 7850.0        # kg/m³
GRAVITY = 9.81            # m/s²
SHEAR_FACTOR = 5.0 / 6.0  # Timoshenko shear coefficient of a solid rectangle
# Nominal yield strength f_y for thicknesses up to 40 mm, EN 10025-2 (EN 1993-1-1 Table 3.1).
YIELD = {"S235": 235e6, "S275": 275e6, "S355": 355e6, "S420": 420e6, "S460": 460e6}


@dataclass(frozen=True)
class Sections:
    """Per-member section properties (M,) in SI units; y is the height, z the width direction."""

    height: np.ndarray   # H (m), along local y
    width: np.ndarray    # b (m), along local z
    # the share of the member in the model: ½ for a member lying in a mirror plane, whose
    # other half belongs to the mirrored part; every property below is scaled by it
    share: np.ndarray | float = 1.0

    @property
    def area(self) -> np.ndarray:
        return self.share * self.height * self.width

    @property
    def izz(self) -> np.ndarray:
        """Strong-axis second moment ∫y² dA = b H³/12."""
        return self.share * self.width * self.height ** 3 / 12

    @property
    def iyy(self) -> np.ndarray:
        """Weak-axis second moment ∫z² dA = H b³/12."""
        return self.share * self.height * self.width ** 3 / 12

    @property
    def torsion(self) -> np.ndarray:
        """Saint-Venant torsion constant of a solid rectangle a ≥ c (Timoshenko & Goodier,
        *Theory of Elasticity*, §109): J = a c³/3 [1 − (192/π⁵)(c/a) Σ_{n odd} tanh(nπa/2c)/n⁵],
        the series summed to n = 19 (its terms fall as n⁻⁵)."""
        a = np.maximum(self.height, self.width)[:, None]
        c = np.minimum(self.height, self.width)[:, None]
        n = np.arange(1, 20, 2)[None, :]
        series = (np.tanh(n * np.pi * a / (2 * c)) / n ** 5).sum(axis=1, keepdims=True)
        return self.share * (a * c ** 3 / 3 * (1 - 192 / np.pi ** 5 * (c / a) * series))[:, 0]

    @property
    def wz(self) -> np.ndarray:
        """Elastic section modulus about z (strong): b H²/6."""
        return self.share * self.width * self.height ** 2 / 6

    @property
    def wy(self) -> np.ndarray:
        """Elastic section modulus about y (weak): H b²/6."""
        return self.share * self.height * self.width ** 2 / 6


def rectangles(height: np.ndarray, width: np.ndarray, share: np.ndarray | float = 1.0) -> Sections:
    """Sections of the given heights and widths (m); a zero or negative size is refused."""
    height = np.asarray(height, float)
    width = np.broadcast_to(np.asarray(width, float), height.shape).copy()
    bad = np.flatnonzero(~(height > 0) | ~(width > 0) | ~np.isfinite(height) | ~np.isfinite(width))
    if bad.size:
        m = int(bad[0])
        raise SCMCError(f"member {m} has a zero section ({height[m]:g} x {width[m]:g} m): "
                        "every beam needs a positive height and width")
    return Sections(height=height, width=width, share=np.broadcast_to(share, height.shape).copy())


def yield_strength(grade: str) -> float:
    """f_y of a steel grade name (S235 … S460)."""
    try:
        return YIELD[grade.upper()]
    except KeyError:
        raise SCMCError(f"unknown steel grade {grade!r}: expected one of "
                        f"{', '.join(YIELD)}") from None
