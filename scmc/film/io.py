"""Film outputs: binary PLY (or OBJ) with per-vertex normals, the figures JSON, all staged."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..errors import SCMCError


def ply_bytes(x: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> bytes:
    """Binary little-endian PLY: double positions and normals, int32 triangle indices."""
    header = ("ply\nformat binary_little_endian 1.0\ncomment scmc-fab film\n"
              f"element vertex {len(x)}\n"
              "property double x\nproperty double y\nproperty double z\n"
              "property double nx\nproperty double ny\nproperty double nz\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    vert = np.hstack([x, normals]).astype("<f8")
    face = np.zeros(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    face["n"] = 3
    face["v"] = faces
    return header.encode("ascii") + vert.tobytes() + face.tobytes()


def obj_text(x: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> str:
    lines = ["# scmc-fab film"]
    lines += [f"v {p[0]!r} {p[1]!r} {p[2]!r}" for p in x.tolist()]
    lines += [f"vn {p[0]!r} {p[1]!r} {p[2]!r}" for p in normals.tolist()]
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in (faces + 1).tolist()]
    return "\n".join(lines) + "\n"


def mesh_kind(path: str | os.PathLike) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in (".ply", ".obj"):
        raise SCMCError(f"output {path}: the film is written as .ply or .obj, not {suffix or 'no extension'!r}")
    return suffix[1:]


def write_mesh(path: Path, kind: str, x, faces, normals) -> None:
    if kind == "ply":
        path.write_bytes(ply_bytes(x, faces, normals))
    else:
        path.write_text(obj_text(x, faces, normals), encoding="utf-8")


def figures_text(figures: dict) -> str:
    return json.dumps(figures, indent=2, sort_keys=False) + "\n"


def film_outputs(output: str | os.PathLike) -> tuple[Path, Path, Path]:
    """``film.ply`` -> (``film.ply``, ``film.json``, ``film.png``) side by side."""
    out = Path(output)
    return out, out.with_suffix(".json"), out.with_suffix(".png")


def write_film(result, output: str | os.PathLike, boundary_curves, preview: bool = True) -> list[Path]:
    """Write the mesh, its figures and (optionally) the picture together: all are staged to
    temporary files and renamed into place only when every one is written."""
    from ..staging import staged_outputs
    from .figure import film_png

    kind = mesh_kind(output)
    mesh_path, json_path, png_path = film_outputs(output)
    paths = [mesh_path, json_path] + ([png_path] if preview else [])
    with staged_outputs(*paths) as tmp:
        write_mesh(tmp[0], kind, result.x, result.faces, result.normals)
        tmp[1].write_text(figures_text(result.figures()), encoding="utf-8")
        if preview:
            film_png(tmp[2], result.x, result.faces, boundary_curves,
                     f"H = {result.mean_curvature:.6g} {result.units}^-1, V = {result.volume:.6g}, "
                     f"{len(result.faces)} triangles, residual {result.residual:.1e}")
    return paths
