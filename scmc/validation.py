"""Input validation shared by every reader: files, JSON text and the range of numbers.

Every reader of the toolchain goes through these functions before it parses anything, so a
hostile input is refused the same way everywhere, as one :class:`SCMCError` line naming the
file: only regular files are opened (a FIFO, a device or a folder would block or mislead the
reader), a trailing slash is not silently dropped, JSON integers are bounded before Python
converts them, and numbers stay inside a band where every product the checks form is finite.
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import Any

from .errors import InputRangeError, SCMCError

# Largest file a reader accepts (bytes): far above any mesh or outline set the tools write.
MAX_FILE_BYTES = 2 ** 30
# Longest JSON integer literal (digits): int64 needs 19; Python's own limit is 4,300.
MAX_INT_DIGITS = 20
# Lengths (coordinates, radii, scale) must lie within [1/MAX_MAGNITUDE, MAX_MAGNITUDE] in
# absolute value: products of up to ten of them stay finite in float64 (1e300).
MAX_MAGNITUDE = 1e30
# A member size (beam height, joint …) below this fraction of the mean edge length makes the
# solids degenerate; the same rule refuses it on the command line and in the library.
MIN_SIZE_FRACTION = 1e-6


def regular_file(path: str | os.PathLike, what: str = "file", error: type[SCMCError] = SCMCError) -> Path:
    """``path`` as a :class:`Path` once it is known to name an existing regular file.

    Looks with ``os.stat`` (which never blocks) before anything opens it; a name ending in a
    slash must be a folder, so it is refused rather than read as the file it names."""
    raw = os.fspath(path)
    if raw == "":
        raise error(f"no {what} given (empty path)")
    if raw.endswith(("/", os.sep)):
        raise error(f"{raw}: a {what} name cannot end with '/'")
    try:
        info = os.stat(raw)
    except FileNotFoundError:
        raise error(f"{raw}: no such file") from None
    except OSError as exc:
        raise error(f"{raw}: cannot read ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "a FIFO" if stat.S_ISFIFO(info.st_mode) \
            else "a device or socket"
        raise error(f"{raw}: is {kind}, not a regular file")
    if info.st_size > MAX_FILE_BYTES:
        raise error(f"{raw}: {info.st_size} bytes, more than the {MAX_FILE_BYTES} a {what} may have")
    return Path(raw)


def read_bytes(path: str | os.PathLike, what: str = "file", error: type[SCMCError] = SCMCError) -> bytes:
    """The content of the regular file ``path``; opened without blocking, re-checked after
    opening (the name may have been swapped for a FIFO in between)."""
    checked = regular_file(path, what, error)
    try:
        fd = os.open(checked, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise error(f"{checked}: cannot read ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise error(f"{checked}: not a regular file")
        try:
            return fh.read(MAX_FILE_BYTES + 1)
        except OSError as exc:
            raise error(f"{checked}: cannot read ({exc.strerror})") from None


def read_text(path: str | os.PathLike, what: str = "file", error: type[SCMCError] = SCMCError) -> str:
    """The UTF-8 text of ``path`` (a leading byte-order mark is dropped)."""
    raw = read_bytes(path, what, error)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start})") from None


def _bounded_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise _Refused(f"an integer of {digits} digits")
    return int(text)


def _no_constant(name: str) -> Any:
    raise _Refused(f"{name}, which is not a JSON number")


class _Refused(ValueError):
    """A JSON literal the decoder must not turn into a Python value."""


def parse_json(text: str, where: str, error: type[SCMCError] = SCMCError) -> Any:
    """Decode JSON text; integers beyond 64 bits, NaN and Infinity are refused."""
    try:
        return json.loads(text, parse_int=_bounded_int, parse_constant=_no_constant)
    except _Refused as exc:
        raise error(f"{where}: holds {exc}") from None
    except json.JSONDecodeError as exc:
        raise error(f"{where}: not valid JSON (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise error(f"{where}: JSON nested too deeply") from None


def magnitude_problem(values, allow_zero: bool = True) -> str | None:
    """Why the finite numbers ``values`` fall outside the band where products stay finite
    (None when they are inside): |x| ≤ MAX_MAGNITUDE, and |x| ≥ 1/MAX_MAGNITUDE unless zero."""
    import numpy as np

    a = np.abs(np.asarray(values, dtype=float).ravel())
    if a.size == 0:
        return None
    if a.max() > MAX_MAGNITUDE:
        return f"{a.max():.3g} exceeds {MAX_MAGNITUDE:g}"
    small = a[(a > 0) if allow_zero else np.ones_like(a, bool)]
    if small.size and small.min() < 1 / MAX_MAGNITUDE:
        return f"{small.min():.3g} is below {1 / MAX_MAGNITUDE:g}"
    return None


def finite_positive(value: float, name: str) -> float:
    """``value`` if it is a finite number > 0, else a one-line error naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0:
        raise SCMCError(f"{name} must be a positive finite number, got {value}")
    return float(value)


def length_for_mesh(value: float, name: str, vertices, edges, units: str) -> float:
    """``value`` as a float once it is a length the mesh (``vertices`` (V, 3), ``edges`` (E, 2))
    can carry: positive, finite, at least :data:`MIN_SIZE_FRACTION` of the mean edge length
    and at most the mesh's diagonal extent; else :class:`InputRangeError` naming ``name``.

    Library entry points taking a size call this before any arithmetic, so a size of 1e300
    is refused as a clear error instead of overflowing into a RuntimeWarning and inf
    residuals."""
    import numpy as np

    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value) or value <= 0:
        raise InputRangeError(f"{name} must be a positive finite number, got {value}")
    V = np.asarray(vertices, dtype=float)
    E = np.asarray(edges)
    lengths = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1) if len(E) else np.zeros(1)
    least = MIN_SIZE_FRACTION * float(lengths.mean())
    span = float(np.linalg.norm(np.ptp(V, axis=0))) if len(V) else 0.0
    if value < least:
        raise InputRangeError(f"{name} {value:g} {units} is too small for this mesh (minimum "
                              f"{least:.3g} {units}, 1e-6 of the mean edge length)")
    if value > span:
        raise InputRangeError(f"{name} {value:g} {units} is larger than the whole mesh "
                              f"({span:.3g} {units} across)")
    return float(value)


MAX_SCALE = 1e6   # a scale factor from H = 1 to real units, at most a thousand kilometres


def check_scale(scale: float) -> None:
    """Refuse a scale factor outside (0, MAX_SCALE]."""
    if not (0 < scale <= MAX_SCALE):
        raise SCMCError(f"scale must lie in (0, {MAX_SCALE:g}], got {scale}")
