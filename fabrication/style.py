"""Names and colours of the gridshell's parts: the one table every writer and preview reads.

A part has a *kind* (``beam-1``, ``beam-2``, ``node``, ``panel``); the kind gives its group in
the STEP assembly, its mesh name in the glTF file and its colours. Part names follow the mesh:
``B<edge>-F<family>``, ``N<vertex>``, ``P<face>``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class KindStyle:
    """How one kind of part is named and drawn."""

    group: str            # STEP sub-assembly
    mesh_name: str        # glTF mesh
    rgb: tuple[float, float, float]   # sRGB colour of the solids (STEP, glTF)
    preview: str | None   # matplotlib colour in preview.png (None: not drawn there)


KINDS: dict[str, KindStyle] = {
    "beam-1": KindStyle("beams", "beams-F1", (0.20, 0.35, 0.65), "#3359a6"),
    "beam-2": KindStyle("beams", "beams-F2", (0.80, 0.45, 0.15), "#cc7326"),
    "node": KindStyle("nodes", "nodes", (0.25, 0.25, 0.25), None),
    "panel": KindStyle("panels", "panels", (0.60, 0.85, 0.95), "#9fd9f2"),
}
GROUPS = ("beams", "nodes", "panels")   # STEP sub-assemblies, in file order
GLASS_ALPHA = 0.35                      # opacity of the glass in glTF and preview.png


def beam_kind(family: int) -> str:
    return f"beam-{family}"


def beam_name(edge: int, family: int) -> str:
    return f"B{edge}-F{family}"


def node_name(vertex: int) -> str:
    return f"N{vertex}"


def panel_name(face: int) -> str:
    return f"P{face}"


# the edge beam along a fixed wire: a kind of its own, outside KINDS so that a gridshell without
# wires is written exactly as before (every writer declares the styles of KINDS up front)
EDGE_BEAM = "edge-beam"
EDGE_BEAM_STYLE = KindStyle("edge beams", "edge-beams", (0.55, 0.15, 0.45), "#8c2673")


def kind_style(kind: str) -> KindStyle:
    """The style of a kind of part, the edge beam's included."""
    return EDGE_BEAM_STYLE if kind == EDGE_BEAM else KINDS[kind]


def edge_beam_name(segment: int) -> str:
    return f"EB{segment}"
