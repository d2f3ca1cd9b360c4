"""Output staging: every file or folder is written beside its target and renamed into place.

A failure leaves nothing half-written: the temporary paths are removed and the targets keep
their old content (or stay absent).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import SCMCError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def default_file_mode() -> int:
    """0o666 less the process umask: what ``open()`` would have given (mkstemp gives 0o600)."""
    return 0o666 & ~_umask()


def output_path(path: str | os.PathLike) -> Path:
    """Where an output really goes: symlinks resolved; refuses folders, devices and other
    non-regular files (an atomic rename would replace them), and missing folders."""
    path = Path(path)
    real = Path(os.path.realpath(path))
    if real.exists() and not real.is_file():
        raise SCMCError(f"cannot write {path}: it exists and is not a regular file")
    if not real.parent.is_dir():
        raise SCMCError(f"cannot write {path}: folder {path.parent} does not exist")
    return real


@contextmanager
def staged_outputs(*paths: str | os.PathLike) -> Iterator[list[Path]]:
    """Temporary paths beside each output; all are renamed into place when the block
    succeeds, and all are removed when it fails — nothing is left half-written."""
    finals = [output_path(p) for p in paths]
    temps: list[Path] = []
    try:
        for final in finals:
            fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
            os.close(fd)
            temps.append(Path(tmp))
        yield temps
        for tmp, final in zip(temps, finals):
            os.chmod(tmp, default_file_mode())
            os.replace(tmp, final)
    except OSError as exc:
        raise SCMCError(f"cannot write {exc.filename or finals[0]}: {exc.strerror}") from None
    finally:
        for tmp in temps:
            if tmp.exists():
                tmp.unlink()


@contextmanager
def staged_folder(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary folder beside ``path`` to write into; on success it replaces ``path`` (an
    existing folder is removed only after the new one is in place), on failure it is removed."""
    out = Path(path)
    if not out.parent.is_dir():
        raise SCMCError(f"cannot write {out}: folder {out.parent} does not exist")
    if out.exists() and not out.is_dir():
        raise SCMCError(f"cannot write {out}: it exists and is not a folder")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    except OSError as exc:
        raise SCMCError(f"cannot write {out}: {exc.strerror}") from None
    try:
        os.chmod(tmp, 0o777 & ~_umask())   # mkdtemp makes it private; the result is ordinary
        yield tmp
        old = None
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            os.rmdir(old)
            os.rename(out, old)
        try:
            os.rename(tmp, out)
        except OSError:
            if old is not None:
                os.rename(old, out)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        raise SCMCError(f"cannot write {out}: {exc.strerror}") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename."""
    with staged_outputs(path) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
