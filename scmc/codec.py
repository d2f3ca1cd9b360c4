"""Reading and writing scmc-mesh files (the core → fabrication exchange format).

The format is described in ``docs/scmc-mesh.md``: one JSON object with the S-CMC mesh M, its
discrete Gauss map G, the vertex sphere radii ρ, the edge families and the ODCP constant t.
Readers reject a file breaking the rules with a one-line :class:`MeshFormatError` naming the
field; writers are atomic (:mod:`scmc.staging`).
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from .errors import CombinatoricsError, MeshFormatError
from .scmc_mesh import UNITS, SCMCMesh
from .staging import atomic_write_text
from .validation import MAX_MAGNITUDE, magnitude_problem, parse_json, read_text

_MAX_INT = 2 ** 53   # indices and families: exact in float64, far beyond any mesh

FORMAT = "scmc-mesh"
VERSION = 1


def mesh_to_json_dict(mesh: SCMCMesh) -> dict[str, Any]:
    """The scmc-mesh JSON object of ``mesh`` (plain lists, in the field order of the format)."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "units": mesh.units,
        "t": float(mesh.t),
        "scale": float(mesh.scale),
        "vertices": np.asarray(mesh.vertices, float).tolist(),
        "faces": np.asarray(mesh.faces, int).tolist(),
        "edges": np.column_stack([mesh.edges, mesh.family]).astype(int).tolist(),
        "gauss": np.asarray(mesh.gauss, float).tolist(),
        "sphere_radius": np.asarray(mesh.sphere_radius, float).tolist(),
        "curvature_sign": np.asarray(mesh.curvature_sign, int).tolist(),
        "meta": mesh.meta,
    }


def mesh_json_text(mesh: SCMCMesh) -> str:
    """The scmc-mesh JSON document of ``mesh`` (compact, floats round-trip exactly)."""
    return json.dumps(mesh_to_json_dict(mesh), separators=(",", ":"), allow_nan=False) + "\n"


def write_scmc_mesh(mesh: SCMCMesh, path: str | os.PathLike) -> None:
    """Write ``mesh`` as an scmc-mesh JSON file, atomically."""
    atomic_write_text(path, mesh_json_text(mesh))


def _array(data: dict, name: str, cols: int | None, dtype: type, n: int | None = None) -> np.ndarray:
    if name not in data:
        raise MeshFormatError(f"field '{name}' is missing")
    value = data[name]
    if not isinstance(value, list):
        raise MeshFormatError(f"field '{name}' must be a list")
    if cols is not None:
        bad = next((i for i, row in enumerate(value) if not isinstance(row, list) or len(row) != cols), -1)
        if bad >= 0:
            raise MeshFormatError(f"field '{name}' row {bad} must have {cols} entries")
    # JSON numbers only: no strings, booleans or nulls (numpy would quietly convert them).
    ok_types = (int,) if dtype is int else (int, float)
    rows = value if cols is not None else [[x] for x in value]
    bad = next((i for i, row in enumerate(rows) if any(type(x) not in ok_types for x in row)), -1)
    if bad >= 0:
        kind = "integers" if dtype is int else "numbers"
        raise MeshFormatError(f"field '{name}' row {bad} must hold only {kind}")
    if dtype is int:   # before numpy casts them: 2**63 would wrap with a RuntimeWarning
        bad = next((i for i, row in enumerate(rows) if any(abs(x) > _MAX_INT for x in row)), -1)
        if bad >= 0:
            raise MeshFormatError(f"field '{name}' row {bad} holds an integer beyond ±2^53")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise MeshFormatError(f"field '{name}' must hold only finite numbers") from None
    if cols is None and arr.ndim != 1:
        raise MeshFormatError(f"field '{name}' must be a flat list of numbers")
    if cols is not None and len(value) == 0:
        arr = np.zeros((0, cols))
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise MeshFormatError(f"field '{name}' row {bad} is not finite (NaN or infinity)")
    if n is not None and len(arr) != n:
        raise MeshFormatError(f"field '{name}' has {len(arr)} rows, expected {n} (one per vertex)")
    _in_band(arr, name)
    if dtype is int:
        if not np.all(arr == np.round(arr)):
            raise MeshFormatError(f"field '{name}' must hold integers")
        return arr.astype(np.int64)
    return arr


def _in_band(arr: np.ndarray, name: str) -> None:
    """Numbers beyond the magnitude band (``scmc.validation``) make the checks overflow or
    divide by denormals; the file is refused, naming the first such row."""
    problem = magnitude_problem(arr)
    if problem is None:
        return
    where = f"field '{name}'"
    if arr.ndim:
        flat = np.abs(arr.reshape(len(arr), -1))
        out = (flat > MAX_MAGNITUDE) | ((flat > 0) & (flat < 1 / MAX_MAGNITUDE))
        where += f" row {int(np.argwhere(out.any(axis=1))[0][0])}"
    raise MeshFormatError(f"{where}: magnitude {problem}")


def _number(data: dict, name: str) -> float:
    if name not in data:
        raise MeshFormatError(f"field '{name}' is missing")
    v = data[name]
    try:
        if type(v) not in (int, float) or not math.isfinite(v):
            raise OverflowError
        value = float(v)
    except OverflowError:
        raise MeshFormatError(f"field '{name}' must be a finite number") from None
    _in_band(np.array(value), name)
    return value


def mesh_from_json_dict(data: Any) -> SCMCMesh:
    """Validate a decoded scmc-mesh object and build an :class:`SCMCMesh` from it.

    Besides the field rules, the combinatorics must carry an S-CMC net (one consistent
    orientation, manifold, families alternating around every face, no unused vertex)."""
    if not isinstance(data, dict):
        raise MeshFormatError("top level must be a JSON object")
    if data.get("format") != FORMAT:
        raise MeshFormatError(f"field 'format' must be \"{FORMAT}\"")
    if type(data.get("version")) is not int or data["version"] != VERSION:
        raise MeshFormatError(f"field 'version' must be {VERSION}")
    units = data.get("units")
    if units not in UNITS:
        raise MeshFormatError(f"field 'units' must be one of {', '.join(UNITS)}")
    t = _number(data, "t")
    if t < 1:
        raise MeshFormatError(f"field 't' must be >= 1 (got {t})")
    scale = _number(data, "scale")
    if scale <= 0:
        raise MeshFormatError(f"field 'scale' must be > 0 (got {scale})")
    vertices = _array(data, "vertices", 3, float)
    nv = len(vertices)
    if nv == 0:
        raise MeshFormatError("field 'vertices' is empty")
    faces = _array(data, "faces", 4, int)
    if len(faces) == 0:
        raise MeshFormatError("field 'faces' is empty")
    edges_f = _array(data, "edges", 3, int)
    gauss = _array(data, "gauss", 3, float, nv)
    rho = _array(data, "sphere_radius", None, float, nv)
    sign = _array(data, "curvature_sign", None, int, nv)
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise MeshFormatError("field 'meta' must be an object")
    for name, arr in (("faces", faces), ("edges", edges_f[:, :2])):
        if arr.size and (arr.min() < 0 or arr.max() >= nv):
            row = int(np.argwhere((arr < 0) | (arr >= nv))[0][0])
            raise MeshFormatError(f"field '{name}' row {row} has a vertex index outside 0..{nv - 1}")
    if np.any(~np.isin(edges_f[:, 2], (1, 2))):
        row = int(np.argwhere(~np.isin(edges_f[:, 2], (1, 2)))[0][0])
        raise MeshFormatError(f"field 'edges' row {row}: family must be 1 or 2")
    if np.any(~np.isin(sign, (-1, 1))):
        row = int(np.argwhere(~np.isin(sign, (-1, 1)))[0][0])
        raise MeshFormatError(f"field 'curvature_sign' row {row} must be +1 or -1")
    if np.any(rho == 0):
        raise MeshFormatError("field 'sphere_radius' has a zero radius")
    _check_edge_set(faces, edges_f[:, :2])
    mesh = SCMCMesh(vertices=vertices, faces=faces, edges=edges_f[:, :2], family=edges_f[:, 2],
                    gauss=gauss, sphere_radius=rho, curvature_sign=sign, t=t, scale=scale,
                    units=units, meta=meta)
    try:
        mesh.combinatorics  # validated here once, then cached for every later use
    except CombinatoricsError as exc:
        field_name = "edges" if "famil" in str(exc) else "faces"
        raise MeshFormatError(f"field '{field_name}': {exc}") from None
    return mesh


def _check_edge_set(faces: np.ndarray, edges: np.ndarray) -> None:
    """Every face side must be an edge listed exactly once, and every edge a face side."""
    if np.any(faces == np.roll(faces, -1, axis=1)):
        row = int(np.argwhere(np.any(faces == np.roll(faces, -1, axis=1), axis=1))[0][0])
        raise MeshFormatError(f"field 'faces' row {row} repeats a vertex")
    if np.any(edges[:, 0] == edges[:, 1]):
        raise MeshFormatError(f"field 'edges' row {int(np.argmax(edges[:, 0] == edges[:, 1]))} is a loop")
    keys = np.sort(edges, axis=1)
    uniq, counts = np.unique(keys, axis=0, return_counts=True)
    if np.any(counts > 1):
        raise MeshFormatError(f"field 'edges' lists edge {uniq[counts > 1][0].tolist()} more than once")
    sides = np.sort(np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    side_set = np.unique(sides, axis=0)
    missing = ~_rows_in(side_set, uniq)
    if np.any(missing):
        raise MeshFormatError(f"field 'edges' lacks face side {side_set[missing][0].tolist()} "
                              "(every edge needs a family)")
    unused = ~_rows_in(uniq, side_set)
    if np.any(unused):
        raise MeshFormatError(f"field 'edges' lists {uniq[unused][0].tolist()}, which is no face side")


def _rows_in(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Boolean mask: which rows of integer array ``a`` (n, 2) occur in ``b`` (m, 2)."""
    big = int(max(a.max(initial=0), b.max(initial=0))) + 1
    return np.isin(a[:, 0] * big + a[:, 1], b[:, 0] * big + b[:, 1])


def read_scmc_mesh(path: str | os.PathLike) -> SCMCMesh:
    """Read and validate an scmc-mesh file; a broken file raises :class:`MeshFormatError`."""
    text = read_text(path, "mesh file", MeshFormatError)   # regular files only, never blocks
    data = parse_json(text, os.fspath(path), MeshFormatError)
    try:
        return mesh_from_json_dict(data)
    except MeshFormatError as exc:
        raise MeshFormatError(f"{path}: {exc}") from None
