"""Output staging: every file or folder is written beside its target and renamed into place.

A failure leaves nothing half-written: the temporary paths are removed and the targets keep
their old content (or stay absent). The rules every writer follows:

- an output folder is replaced only if this tool wrote it (it carries the marker file
  :data:`OUTPUT_MARKER`), if it is empty, or with ``force``; never if it holds an input, the
  current folder or the root;
- a symbolic link given as the target stays a link: the folder it points to is replaced;
- staging names carry the owner's process id and start time (``.NAME.scmc-PID-START-XXXX.tmp``)
  and staging folders a :data:`STAGE_MARKER` file, so the next run beside them can remove
  those whose owner was killed — and only those;
- the final renames run with SIGINT/SIGTERM deferred, so an interrupt cannot fall between
  moving the old output aside and moving the new one in.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from .errors import SCMCError
from .interrupts import deferred_signals

OUTPUT_MARKER = ".scmc-fab"      # in every output folder this tool wrote
STAGE_MARKER = ".scmc-stage"     # in every staging folder while it is being written
_STAGED = re.compile(r"^\.(?P<name>.+)\.scmc-(?P<pid>\d+)-(?P<start>\d+)-[A-Za-z0-9_]+\.(?P<kind>tmp|old)$")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def default_file_mode() -> int:
    """0o666 less the process umask: what ``open()`` would have given (mkstemp gives 0o600)."""
    return 0o666 & ~_umask()


def _start_time(pid: int) -> int:
    """Start time of process ``pid`` in clock ticks since boot (0 where /proc is missing):
    with the pid it names one process, even after the pid is reused."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0
    return int(stat[stat.rindex(")") + 2:].split()[19])


def _stage_prefix(name: str) -> str:
    pid = os.getpid()
    return f".{name}.scmc-{pid}-{_start_time(pid)}-"


def _owner_alive(pid: int, start: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return start == 0 or _start_time(pid) in (0, start)


def clean_stale(folder: str | os.PathLike) -> list[str]:
    """Remove what killed runs of this tool left in ``folder``: staging files and folders whose
    owner process is gone (recognised by name, folders also by their marker). An old output
    moved aside and never replaced is moved back. Returns the names handled."""
    folder = Path(folder)
    handled = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return handled
    for entry in entries:
        m = _STAGED.match(entry.name)
        if not m or _owner_alive(int(m["pid"]), int(m["start"])):
            continue
        path = Path(entry.path)
        try:
            if entry.is_symlink() or entry.is_file():
                if m["kind"] == "tmp":
                    path.unlink()
            elif m["kind"] == "old":
                target = folder / m["name"]
                if target.exists() or target.is_symlink():
                    shutil.rmtree(path)
                else:
                    os.rename(path, target)   # killed between the two renames of a swap
            elif (path / STAGE_MARKER).is_file() or not any(path.iterdir()):
                shutil.rmtree(path)
            else:
                continue
        except OSError:
            continue
        handled.append(entry.name)
    return handled


def output_path(path: str | os.PathLike) -> Path:
    """Where an output file really goes: symlinks resolved; refuses folders, devices and other
    non-regular files (an atomic rename would replace them), and missing folders."""
    raw = os.fspath(path)
    if raw == "" or raw.endswith(("/", os.sep)):
        raise SCMCError(f"cannot write {raw!r}: not a file name")
    real = Path(os.path.realpath(raw))
    if real.exists() and not real.is_file():
        raise SCMCError(f"cannot write {raw}: it exists and is not a regular file")
    if not real.parent.is_dir():
        raise SCMCError(f"cannot write {raw}: folder {Path(raw).parent} does not exist")
    return real


def refuse_inputs(outputs: Sequence[str | os.PathLike], inputs: Sequence[str | os.PathLike],
                  what: str = "the input") -> None:
    """Refuse any output file that is one of ``inputs`` (after links: the same file however
    it is named), before the work: writing it would destroy what was read."""
    def identity(p):
        try:
            st = os.stat(p)
        except OSError:
            return None          # absent: its reader says so
        return st.st_dev, st.st_ino

    sources = {identity(p): p for p in inputs if identity(p) is not None}
    for out in outputs:
        source = sources.get(identity(out))
        if source is not None:
            raise SCMCError(f"cannot write {out}: it is {what} {source}; choose another output name")


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def output_folder(path: str | os.PathLike, force: bool = False,
                  inputs: Sequence[str | os.PathLike] = ()) -> Path:
    """The real folder an output folder ``path`` stands for, once it may be replaced.

    Refused: an empty name, ``.``/``..``, the root or any folder holding the current folder or
    one of ``inputs`` (even with ``force``); a non-folder; a non-empty folder without
    :data:`OUTPUT_MARKER` unless ``force``; a missing parent folder."""
    raw = os.fspath(path)
    if raw == "" or Path(raw).name in ("", ".", ".."):
        raise SCMCError(f"cannot write {raw!r}: give the output folder a name of its own")
    real = Path(os.path.realpath(raw))
    if real == real.parent or _inside(Path(os.path.realpath(os.getcwd())), real):
        raise SCMCError(f"cannot write {raw}: it holds the current folder")
    for source in inputs:
        if _inside(Path(os.path.realpath(source)), real):
            raise SCMCError(f"cannot write {raw}: it holds the input {source}")
    if not real.parent.is_dir():
        raise SCMCError(f"cannot write {raw}: folder {Path(raw).parent} does not exist")
    if real.exists() or real.is_symlink():
        if not real.is_dir():
            raise SCMCError(f"cannot write {raw}: it exists and is not a folder")
        if not force and not (real / OUTPUT_MARKER).is_file() and any(real.iterdir()):
            raise SCMCError(f"cannot write {raw}: a non-empty folder scmc-fab did not write; "
                            "use --force to replace it")
    return real


@contextmanager
def staged_outputs(*paths: str | os.PathLike) -> Iterator[list[Path]]:
    """Temporary paths beside each output; all are renamed into place when the block
    succeeds, and all are removed when it fails — nothing is left half-written."""
    finals = [output_path(p) for p in paths]
    for parent in {f.parent for f in finals}:
        clean_stale(parent)
    temps: list[Path] = []
    try:
        for final in finals:
            fd, tmp = tempfile.mkstemp(prefix=_stage_prefix(final.name), suffix=".tmp", dir=final.parent)
            os.close(fd)
            temps.append(Path(tmp))
        yield temps
        with deferred_signals():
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
def staged_folder(path: str | os.PathLike, kind: str = "output", force: bool = False,
                  inputs: Sequence[str | os.PathLike] = ()) -> Iterator[Path]:
    """A temporary folder beside ``path`` to write into; on success it replaces ``path`` (an
    existing folder is removed only after the new one is in place), on failure it is removed.

    ``path`` must pass :func:`output_folder` (with ``force`` and ``inputs``); the result
    carries :data:`OUTPUT_MARKER` naming ``kind``, so a later run may replace it."""
    out = output_folder(path, force, inputs)
    clean_stale(out.parent)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=_stage_prefix(out.name), suffix=".tmp", dir=out.parent))
    except OSError as exc:
        raise SCMCError(f"cannot write {path}: {exc.strerror}") from None
    try:
        (tmp / STAGE_MARKER).write_text(f"{os.getpid()}\n", encoding="utf-8")
        os.chmod(tmp, 0o777 & ~_umask())   # mkdtemp makes it private; the result is ordinary
        yield tmp
        (tmp / OUTPUT_MARKER).write_text(json.dumps({"written_by": "scmc-fab", "kind": kind}) + "\n",
                                         encoding="utf-8")
        (tmp / STAGE_MARKER).unlink()
        with deferred_signals():
            _swap(tmp, out)
    except OSError as exc:
        raise SCMCError(f"cannot write {path}: {exc.strerror}") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def _swap(tmp: Path, out: Path) -> None:
    """Rename ``tmp`` to ``out``; an existing ``out`` is moved aside first and removed last."""
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=_stage_prefix(out.name), suffix=".old", dir=out.parent))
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


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename."""
    with staged_outputs(path) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
