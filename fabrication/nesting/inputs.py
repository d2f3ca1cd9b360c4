"""Panel outlines from an export folder (``panels/P*.dxf``), a CSV or an scmc-mesh file."""

from __future__ import annotations

import csv
import os
import re
from pathlib import Path

import numpy as np

from scmc.errors import SCMCError
from scmc.validation import regular_file

from .geometry import make_part
from .model import Part

# Chord tolerance (mm) when an outline has arcs (bulges): far below cutting accuracy.
_ARC_TOL = 0.05
# From this many panel files on, two processes read them.
SPLIT_READ_FILES = 64
# Largest extent (mm) of an outline with arcs: a 1 km panel, far beyond any stock sheet.
_MAX_EXTENT_MM = 1e6


def read_parts(source: str | os.PathLike, joint: float | None = None) -> list[Part]:
    """Parts from an export folder, a folder of DXFs, a ``.csv`` or an scmc-mesh ``.json``."""
    path = Path(source)
    if path.is_dir():
        return read_panel_folder(path)
    if not path.exists():
        raise SCMCError(f"{path}: no such file or folder")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return read_outline_csv(path)
    if suffix == ".json":
        return parts_from_mesh(path, joint=joint)
    raise SCMCError(f"{path}: expected an export folder, a mesh .json or an outline .csv")


def panel_folder(folder: str | os.PathLike) -> Path:
    """The folder whose ``P*.dxf`` are read: ``folder/panels`` if there is one, else ``folder``."""
    folder = Path(folder)
    return folder / "panels" if (folder / "panels").is_dir() else folder


def input_paths(source: str | os.PathLike) -> list[Path]:
    """What reading ``source`` reads: the file, or the folder of panel files (an output folder
    holding either would delete what it is made from)."""
    path = Path(source)
    return [path, panel_folder(path)] if path.is_dir() else [path]


def read_panel_folder(folder: str | os.PathLike) -> list[Part]:
    """Every ``P*.dxf`` of ``folder/panels`` (or of ``folder`` itself), sorted by face number."""
    folder = Path(folder)
    where = panel_folder(folder)
    files = sorted(where.glob("P*.dxf"), key=_natural_key)
    if not files:
        raise SCMCError(f"{folder}: no panels/P*.dxf outlines found")
    if len(files) < SPLIT_READ_FILES:
        return [read_outline_dxf(f) for f in files]
    # ezdxf loads each file as a whole document (slow per panel): a forked process
    # reads the second half meanwhile. Each half stops at its first bad file and the first
    # half's error is raised first, so the error is the one a reading in order meets.
    from ..processes import fork_call

    half = len(files) // 2
    second = fork_call(_read_dxfs, files[half:])
    try:
        first = [read_outline_dxf(f) for f in files[:half]]
    except BaseException:
        second.stop()
        raise
    rest = second.result("reading the panel outlines")
    if isinstance(rest, str):   # the second half's first bad file
        raise SCMCError(rest)
    return first + rest


def _read_dxfs(files: list[Path]) -> list[Part] | str:
    """The outlines of ``files`` in order, or the one-line error of the first bad one."""
    try:
        return [read_outline_dxf(f) for f in files]
    except SCMCError as exc:
        return str(exc)


def _natural_key(path: Path) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.stem))


def read_outline_dxf(path: str | os.PathLike, layer: str = "CUT") -> Part:
    """The one closed LWPOLYLINE on ``layer`` of a DXF, in millimetres, named by the file stem."""
    import ezdxf
    from ezdxf import units

    path = regular_file(path, "DXF file")   # a FIFO among the panels would block the reader
    try:
        doc = ezdxf.readfile(path)
    except OSError as exc:
        if exc.strerror is None:   # ezdxf's own "is not a DXF file", not the system's
            raise SCMCError(f"{path}: not a readable DXF (no DXF header)") from None
        raise SCMCError(f"{path}: cannot read ({exc.strerror})") from None
    except Exception as exc:  # ezdxf's parser fails on broken files with any exception type
        reason = str(exc).splitlines()[0][:120] if str(exc) else exc.__class__.__name__
        raise SCMCError(f"{path}: not a readable DXF ({reason})") from None
    polys = doc.modelspace().query(f'LWPOLYLINE[layer=="{layer}"]')
    if len(polys) != 1:
        raise SCMCError(f"{path}: expected one LWPOLYLINE on layer {layer}, found {len(polys)}")
    poly = polys[0]
    try:
        points = _polyline_points(poly)
    except (ValueError, ArithmeticError) as exc:   # ezdxf refuses degenerate arcs, too
        raise SCMCError(f"{path}: the {layer} outline cannot be used ({exc})") from None
    closed = poly.closed or (len(points) > 2 and np.allclose(points[0], points[-1]))
    if not closed:
        raise SCMCError(f"{path}: the {layer} outline is not closed")
    code = doc.header.get("$INSUNITS", 4)
    factor = units.conversion_factor(code, units.MM) if code not in (0, 4) else 1.0
    return make_part(path.stem, points * factor, where=str(path))


def _polyline_points(poly) -> np.ndarray:
    """Vertices of an LWPOLYLINE; arcs (bulges) are flattened to chords."""
    from ezdxf import path as dxfpath

    raw = np.array([(x, y) for x, y, *_ in poly.get_points("xyb")], float)
    bulges = np.array([b for *_, b in poly.get_points("xyb")], float)
    if raw.size and not np.isfinite(raw).all():
        raise ValueError("non-finite coordinates")
    if not bulges.any():
        return raw
    if np.abs(raw).max() > _MAX_EXTENT_MM:   # before any chord length overflows
        raise ValueError(f"coordinates reach {np.abs(raw).max():.3g} mm, beyond {_MAX_EXTENT_MM:g} mm")
    # An arc's sagitta is |bulge| x chord / 2: bound the extent before flattening, which would
    # otherwise make millions of chords (a bulge of 1e9 on a 100 mm side is a 1e10 mm arc).
    chords = np.linalg.norm(np.roll(raw, -1, axis=0) - raw, axis=1)
    extent = np.abs(raw).max() + float((np.abs(bulges) * chords).max()) / 2
    if not extent <= _MAX_EXTENT_MM:
        raise ValueError(f"its arcs reach {extent:.3g} mm, beyond {_MAX_EXTENT_MM:g} mm")
    flat = dxfpath.make_path(poly).flattening(_ARC_TOL)
    return np.array([(v.x, v.y) for v in flat], float)


def read_outline_csv(path: str | os.PathLike) -> list[Part]:
    """Outlines from a CSV with columns ``panel,x_mm,y_mm``: one row per vertex, in order,
    the rows of a panel together (a panel whose rows are split by another's is refused: two
    panels of one name would otherwise merge into one outline). UTF-8, with or without a
    byte-order mark."""
    path = regular_file(path, "outline CSV")
    rows: dict[str, list[tuple[float, float]]] = {}
    lines: dict[str, tuple[int, int]] = {}  # first and last line of each panel's rows
    line = 1
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            missing = {"panel", "x_mm", "y_mm"} - set(reader.fieldnames or [])
            if missing:
                raise SCMCError(f"{path}: missing column(s) {', '.join(sorted(missing))}")
            previous = None
            for line, row in enumerate(reader, start=2):
                name = (row["panel"] or "").strip()
                if not name:
                    raise SCMCError(f"{path}:{line}: empty panel name")
                if name != previous and name in rows:
                    first, last = lines[name]
                    raise SCMCError(f"{path}:{line}: panel {_clip(name)} appears again "
                                    f"(its rows were lines {first}-{last}): two panels of one "
                                    f"name, or rows out of order")
                try:
                    xy = (float(row["x_mm"]), float(row["y_mm"]))
                except (TypeError, ValueError):
                    raise SCMCError(f"{path}:{line}: x_mm, y_mm must be numbers") from None
                rows.setdefault(name, []).append(xy)
                lines[name] = (lines.get(name, (line, line))[0], line)
                previous = name
    except OSError as exc:
        raise SCMCError(f"{path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise SCMCError(f"{path}: not UTF-8 text ({exc.reason} after line {line})") from None
    except csv.Error as exc:
        raise SCMCError(f"{path}:{line + 1}: not a readable CSV ({exc})") from None
    if not rows:
        raise SCMCError(f"{path}: no outline rows")
    return [make_part(n, pts, where=f"{path}:{lines[n][0]}") for n, pts in rows.items()]


def _clip(name: str, length: int = 40) -> str:
    """A name short enough for a one-line message."""
    return name if len(name) <= length else f"{name[:length]}… ({len(name)} characters)"


def parts_from_mesh(path: str | os.PathLike, joint: float | None = None) -> list[Part]:
    """Panel outlines of an scmc-mesh, exported on the fly (joint in the mesh's units;
    ``None``: 0.02 m in those units)."""
    from scmc.codec import read_scmc_mesh

    try:
        from fabrication.cut import clipped_panel_outlines
        from fabrication.panels import panel_outlines
    except ImportError as exc:
        raise SCMCError(f"{path}: panel outlines need fabrication.panels ({exc})") from None
    mesh = read_scmc_mesh(path)
    from fabrication.export import check_size_scale

    check_size_scale(mesh, {})   # zero-length edges give no panel planes: refused, as by export
    # a mesh cut at its fixed wires has the clipped panels the export writes
    outlines = clipped_panel_outlines(mesh, joint=joint)
    return [make_part(p.name, p.outline_mm, where=f"{path}, face {p.face}")
            for p in (panel_outlines(mesh, joint=joint) if outlines is None else outlines)]
