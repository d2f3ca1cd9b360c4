"""Rendered pictures of the gridshell's solids, off-screen (VTK with EGL or OSMesa, no display).

``render.png``: the whole gridshell seen from the glass side and a little above, beams coloured
per family, node connectors dark, glass translucent (depth peeling sorts the transparent
triangles per pixel, so the glass is blended correctly however the panels overlap on screen).
``node.png``: a close-up of one interior node from the inside of the shell with its beams, its
connector and the panels around it: the torsion-free node of Tellier et al. (AAG 2018, Fig. 4),
the fins in the beam planes, which all contain the node axis.

The triangles are those of the glTF file (``tessellation.kind_triangles``): each planar prism face is
triangulated exactly, shaded flat, with the colours of the STEP file.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from ..style import kind_style
from ..tessellation import kind_triangles, polygon_prisms, quad_prisms, star_prisms

if TYPE_CHECKING:
    from scmc.scmc_mesh import SCMCMesh

    from ..gridshell import Gridshell

GLASS_OPACITY = 0.35
BACKGROUND = ((1.0, 1.0, 1.0), (0.78, 0.84, 0.90))   # top, bottom of the gradient
SIZE = (1600, 1200)


def _window(size: tuple[int, int]):
    """An off-screen render window: EGL first (no X server needed), then OSMesa."""
    import vtkmodules.vtkRenderingOpenGL2 as gl

    for name in ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow"):
        cls = getattr(gl, name, None)
        if cls is not None:
            window = cls()
            break
    else:  # pragma: no cover - every VTK wheel for Linux has one of the two
        from vtkmodules.vtkRenderingCore import vtkRenderWindow

        window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(*size)
    window.SetAlphaBitPlanes(1)
    window.SetMultiSamples(0)   # depth peeling needs it off
    return window


def _polydata(points: np.ndarray, triangles: np.ndarray):
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData

    pts = vtkPoints()
    pts.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=float), deep=True))
    cells = vtkCellArray()
    offsets = np.arange(0, 3 * len(triangles) + 1, 3, dtype=np.int64)
    cells.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True),
                  numpy_to_vtkIdTypeArray(triangles.astype(np.int64).ravel(), deep=True))
    poly = vtkPolyData()
    poly.SetPoints(pts)
    poly.SetPolys(cells)
    return poly


def _actor(points: np.ndarray, triangles: np.ndarray, kind: str):
    from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

    mapper = vtkPolyDataMapper()
    mapper.SetInputData(_polydata(points, triangles))
    actor = vtkActor()
    actor.SetMapper(mapper)
    prop = actor.GetProperty()
    prop.SetColor(*kind_style(kind).rgb)
    prop.SetInterpolationToFlat()
    if kind == "panel":
        prop.SetOpacity(GLASS_OPACITY)
        prop.SetSpecular(0.4)
        prop.SetSpecularPower(40)
        prop.BackfaceCullingOff()
    else:
        prop.SetAmbient(0.15)
        prop.SetDiffuse(0.8)
        prop.SetSpecular(0.2)
    return actor


def _scene(kinds: dict[str, tuple[np.ndarray, np.ndarray]], size: tuple[int, int]):
    # the OpenGL module must be loaded before the first renderer, mapper or actor is made:
    # it registers the factory overrides without which they draw nothing (a black image)
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
    from vtkmodules.vtkRenderingCore import vtkLightKit, vtkRenderer

    renderer = vtkRenderer()
    renderer.GradientBackgroundOn()
    renderer.SetBackground(*BACKGROUND[1])
    renderer.SetBackground2(*BACKGROUND[0])
    renderer.SetUseDepthPeeling(1)
    renderer.SetMaximumNumberOfPeels(12)
    renderer.SetOcclusionRatio(0.0)
    renderer.SetUseFXAA(True)
    vtkLightKit().AddLightsToRenderer(renderer)
    for kind, (points, tris) in kinds.items():
        if len(tris):
            renderer.AddActor(_actor(points, tris, kind))
    window = _window(size)
    window.AddRenderer(renderer)
    return window, renderer


def _look(renderer, focal: np.ndarray, direction: np.ndarray, up: np.ndarray, distance: float,
          view_angle: float = 30.0) -> None:
    camera = renderer.GetActiveCamera()
    camera.SetViewAngle(view_angle)
    camera.SetFocalPoint(*focal.tolist())
    camera.SetPosition(*(focal + distance * direction).tolist())
    camera.SetViewUp(*up.tolist())
    renderer.ResetCameraClippingRange()


def _save(window, path: str | os.PathLike) -> None:
    from vtkmodules.vtkIOImage import vtkPNGWriter
    from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

    window.Render()
    grab = vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    grab.Update()
    writer = vtkPNGWriter()
    writer.SetFileName(str(path))
    writer.SetInputConnection(grab.GetOutputPort())
    writer.Write()
    window.Finalize()


def view_direction(mesh: SCMCMesh, elevation_deg: float = 25.0, turn_deg: float = -35.0) -> np.ndarray:
    """Unit vector from the gridshell towards the camera: the mean glass-side direction (mean G)
    turned about z by ``turn_deg`` and raised to ``elevation_deg``, as in ``preview.png``."""
    g = mesh.gauss.mean(axis=0)
    azim = np.arctan2(g[1], g[0]) + np.radians(turn_deg)
    el = np.radians(elevation_deg)
    return np.array([np.cos(el) * np.cos(azim), np.cos(el) * np.sin(azim), np.sin(el)])


def render_gridshell(mesh: SCMCMesh, shell: Gridshell, path: str | os.PathLike,
                     size: tuple[int, int] = SIZE) -> None:
    """``render.png``: every solid of the gridshell."""
    kinds = kind_triangles(mesh, shell)
    window, renderer = _scene(kinds, size)
    V = mesh.vertices
    focal = 0.5 * (V.min(axis=0) + V.max(axis=0))
    direction = view_direction(mesh)
    up = np.array([0.0, 0.0, 1.0])
    _look(renderer, focal, direction, up, fitting_distance(V - focal, direction, up, size))
    _save(window, path)


def fitting_distance(points: np.ndarray, direction: np.ndarray, up: np.ndarray,
                     size: tuple[int, int], view_angle: float = 30.0, margin: float = 1.06) -> float:
    """Smallest camera distance along ``direction`` from the focal point (the origin of
    ``points``) at which a perspective view of vertical angle ``view_angle`` (degrees) and
    aspect ``size`` shows every point: a point at depth z towards the camera and x, y across
    the view fits when |x| ≤ (d − z)·tan(h/2) and |y| ≤ (d − z)·tan(v/2)."""
    right = np.cross(-direction, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, -direction)
    tan_v = np.tan(np.radians(view_angle) / 2)
    tan_h = tan_v * size[0] / size[1]
    x, y, z = points @ right, points @ true_up, points @ direction
    need = np.maximum(z + margin * np.abs(x) / tan_h, z + margin * np.abs(y) / tan_v)
    return float(need.max())


def closeup_node(mesh: SCMCMesh, kept: np.ndarray | None = None) -> int:
    """An interior node of the highest valence nearest the middle of the gridshell (any node
    when there is none inside: a strip one cell wide); among the ``kept`` nodes (V,) bool,
    those with a connector, when given."""
    from ..geometry import incident

    vert, _, _ = incident(mesh)
    valence = np.bincount(vert, minlength=mesh.n_vertices)
    faces_at = np.bincount(mesh.faces.ravel(), minlength=mesh.n_vertices)
    inside = (faces_at == valence) if kept is None else (faces_at == valence) & kept
    interior = np.flatnonzero(inside)   # as many faces as edges: not on a boundary
    if not interior.size:
        interior = np.arange(mesh.n_vertices) if kept is None else np.flatnonzero(kept)
    common = interior[valence[interior] == np.bincount(valence[interior]).argmax()]
    centre = mesh.vertices.mean(axis=0)
    return int(common[np.argmin(np.linalg.norm(mesh.vertices[common] - centre, axis=1))])


def node_kinds(mesh: SCMCMesh, shell: Gridshell, v: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Triangles of node ``v``, its beams and the panels of its faces, per kind."""
    cut = shell.cut
    at_v = (mesh.edges == v).any(axis=1)
    edges = np.flatnonzero(at_v if cut is None else at_v & cut.beam_kept)
    faces = np.flatnonzero((mesh.faces == v).any(axis=1))
    b = shell.beams
    out = {}
    for fam in (1, 2):
        sel = edges[mesh.family[edges] == fam]
        if len(sel):
            out[f"beam-{fam}"] = quad_prisms(b.base[sel], b.offset[sel])
    out["node"] = star_prisms(shell.nodes.base[v][None], shell.nodes.offset[v][None],
                              mesh.vertices[v][None])
    if cut is None:
        out["panel"] = quad_prisms(shell.glass_base[faces], shell.glass_offset[faces])
        return out
    mine = np.flatnonzero(np.isin(cut.panel_faces, faces))
    if len(mine):
        out["panel"] = polygon_prisms([cut.glass_base[i] for i in mine], cut.glass_offset[mine],
                                      np.array([cut.glass_base[i].mean(axis=0) for i in mine]))
    return out


def render_node(mesh: SCMCMesh, shell: Gridshell, path: str | os.PathLike, v: int | None = None,
                size: tuple[int, int] = SIZE) -> int:
    """``node.png``: close-up of node ``v`` (default :func:`closeup_node`) seen from inside the
    shell, obliquely, so the fins, the beam ends and the glass above are all visible."""
    if v is None:
        v = closeup_node(mesh, None if shell.cut is None else shell.cut.node_kept)
    kinds = node_kinds(mesh, shell, v)
    window, renderer = _scene(kinds, size)
    axis = shell.nodes.offset[v] / np.linalg.norm(shell.nodes.offset[v])  # towards the inside
    edges = np.flatnonzero((mesh.edges == v).any(axis=1))
    other = mesh.edges[edges].sum(axis=1) - v
    along = mesh.vertices[other[0]] - mesh.vertices[v]
    along -= (along @ axis) * axis
    along /= np.linalg.norm(along)
    side = np.cross(axis, along)
    # from the inside, 40° off the axis, between two beams
    direction = np.cos(np.radians(40)) * axis + np.sin(np.radians(40)) * (along + side) / np.sqrt(2)
    reach = 2.6 * shell.sizes.clearance + 1.3 * shell.sizes.height
    focal = mesh.vertices[v] + 0.5 * shell.nodes.offset[v]
    _look(renderer, focal, direction, -axis, reach / np.tan(np.radians(15.0)))  # reach fills the height
    _save(window, path)
    return v
