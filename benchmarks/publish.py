"""Write a benchmark's table into docs/benchmarks.md, the one page that holds timing figures.

Seconds, megabytes and speed-ups depend on the machine and on what else it runs, so the prose
pages never quote them: each script in ``benchmarks/`` ends by calling :func:`publish` with the
table it printed, which replaces that script's section of the page (between the markers
``<!-- benchmark: NAME -->`` and ``<!-- /benchmark: NAME -->``, appended if absent) together with
the date and a one-line description of the machine, its 1-minute load average included so that
a reader sees whether it was idle.
"""

from __future__ import annotations

import io
import os
import platform
import re
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

PAGE = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
NAME = re.compile(r"[a-z0-9][a-z0-9_-]*")


def machine() -> str:
    """One line: cores, architecture, Python, and the 1-minute load average now."""
    load = os.getloadavg()[0]
    return (f"{os.cpu_count()} cores, {platform.machine()} {platform.system()}, "
            f"Python {platform.python_version()}; load average {load:.2f} (1 min) at the end")


def command(name: str) -> str:
    """How the figures were made: the script, with its arguments when it is the one running."""
    args = sys.argv[1:] if Path(sys.argv[0]).stem == name else []
    return " ".join([f"python benchmarks/{name}.py", *args])


def section(name: str, text: str, when: datetime, where: str) -> str:
    """The marked section: the markers, the date and machine line, the text as printed."""
    body = text.strip("\n")
    return (f"<!-- benchmark: {name} -->\n"
            f"Measured {when:%Y-%m-%d %H:%M} UTC on {where}; `{command(name)}`:\n\n"
            f"```text\n{body}\n```\n"
            f"<!-- /benchmark: {name} -->")


def replaced(page: str, name: str, block: str) -> str:
    """``page`` with the section ``name`` replaced by ``block``, or with ``block`` appended."""
    start, end = f"<!-- benchmark: {name} -->", f"<!-- /benchmark: {name} -->"
    i, j = page.find(start), page.find(end)
    if i < 0 and j < 0:
        head = page.rstrip("\n") + "\n\n" if page.strip() else "# Benchmarks\n\n"
        return f"{head}## `benchmarks/{name}.py`\n\n{block}\n"
    if i < 0 or j < i or page.find(start, i + 1) >= 0:
        raise ValueError(f"{name}: the benchmark markers in the page are unpaired or repeated")
    return page[:i] + block + page[j + len(end):]


def publish(name: str, text: str, path: Path | str = PAGE, *, when: datetime | None = None,
            where: str | None = None) -> Path:
    """Replace (or append) the section ``name`` of ``path`` with ``text``, atomically.

    The new page is written to a temporary file beside ``path`` and renamed over it, so a
    reader sees the old page or the new one, never half of either. ``when`` and ``where``
    default to now (UTC) and :func:`machine`."""
    if not NAME.fullmatch(name):
        raise ValueError(f"benchmark name {name!r}: use lower-case letters, digits, '_' and '-'")
    target = Path(path)
    old = target.read_text(encoding="utf-8") if target.exists() else ""
    block = section(name, text, when or datetime.now(timezone.utc), where or machine())
    new = replaced(old, name, block)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(new)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        os.unlink(tmp)
        raise
    return target


class _Tee(io.TextIOBase):
    """A text stream that writes to ``out`` and keeps a copy."""

    def __init__(self, out) -> None:
        self.out, self.copy = out, io.StringIO()

    def write(self, s: str) -> int:
        self.copy.write(s)
        return self.out.write(s)

    def flush(self) -> None:
        self.out.flush()


@contextmanager
def recording() -> Iterator[io.StringIO]:
    """Everything printed to ``sys.stdout`` inside the block, printed as usual and kept."""
    tee = _Tee(sys.stdout)
    sys.stdout = tee
    try:
        yield tee.copy
    finally:
        sys.stdout = tee.out
