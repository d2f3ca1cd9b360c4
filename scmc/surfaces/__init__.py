"""Analytic CMC input surfaces (Sec. 3), sampled as isothermic curvature-line nets."""

from .curvature_net import CurvatureNet
from .unduloid import Unduloid, unduloid_patch

__all__ = ["CurvatureNet", "Unduloid", "unduloid_patch"]
