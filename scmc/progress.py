"""Per-stage progress lines on stderr for long CLI steps (the library itself stays silent).

``Progress.stage(label)`` prints ``[k/n] label ... done in 1.23 s``. Inside a long stage,
``Progress.bar(total, unit)`` gives a :class:`Bar` whose ``advance(n)`` counts the work done
(``total`` ``None`` when it is not known beforehand: a count, no share). On a terminal
(``stream.isatty()``) the stage's line is redrawn in place with ``\\r``, at most every
``TTY_EVERY`` seconds (and at each new note), and "done in" overwrites the bar. In a log,
plain lines come instead (``[k/n]   12/96 panels placed, 12 %, …``, led by the stage's tag):
none before the stage has run ``LOG_AFTER`` seconds, then one when another tenth of the total
is done or ``LOG_EVERY`` seconds have passed, never two within ``LOG_GAP`` seconds; the
stage's line is then repeated whole with its "done in" once it ends. A disabled ``Progress``
writes nothing.

Drawn here rather than with tqdm: the bar continues the stage's own line (its ``[k/n]``
prefix, its end), which tqdm would draw on a line of its own, the log mode must stay as
sparse as the stage lines, and it costs no dependency.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterator, TextIO


# Whether a stage line was begun and not yet ended: a signal can land between its label and
# the ``try`` below, where no " failed" is written; the command's error line then ends it first.
_LINE = {"open": False}

TTY_EVERY = 0.1   # s between two redraws of a bar on a terminal
LOG_AFTER = 1.0   # s a stage runs before its first progress line in a log
LOG_EVERY = 5.0   # s after which a log gets a line even without another tenth done
LOG_GAP = 1.0     # s at least between two progress lines in a log
BAR_WIDTH = 20


def end_open_line(stream=None) -> None:
    """End a stage line left open, so that the next message starts a line of its own."""
    if _LINE["open"]:
        _LINE["open"] = False
        print(file=stream or sys.stderr, flush=True)


@dataclass
class _Line:
    """The line of the running stage: its text so far, the width of a bar drawn after it
    (terminal), whether progress lines were logged below it (log)."""

    head: str
    tag: str = ""    # the stage's ``[k/n]``, which leads its progress lines in a log
    drawn: int = 0
    broken: bool = False


def _is_tty(stream: TextIO) -> bool:
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if isatty is not None else False
    except (OSError, ValueError):   # a closed or detached stream
        return False


class Progress:
    """Prints ``[k/n] stage ... done in 1.23 s`` lines; ``enabled=False`` makes it a no-op.
    ``clock`` gives the seconds the lines and bars report (``time.perf_counter``)."""

    def __init__(self, total: int, enabled: bool = True, stream=None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.total = total
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.count = 0
        self.clock = clock
        self.line: _Line | None = None

    @contextmanager
    def stage(self, label: str) -> Iterator[None]:
        self.count += 1
        start = self.clock()
        tag = f"[{self.count}/{self.total}]"
        line = _Line(f"{tag} {label} ...", tag)
        try:
            # inside the try: an interrupt that lands just after the line is out (the reader
            # woken by it may signal before this process runs on) still ends the line
            if self.enabled:
                _LINE["open"] = True
                self.line = line
                print(line.head, end="", file=self.stream, flush=True)
            yield
        except BaseException:
            if self.enabled:
                self._end(line, " failed")
            raise
        if self.enabled:
            self._end(line, f" done in {self.clock() - start:.2f} s")

    def again(self, stages: int, reason: str) -> None:
        """Say that ``stages`` more stages run (some again) and why, in one line; the count
        [k/n] grows by them."""
        self.total += stages
        if self.enabled:
            print(f"{reason}: {stages} stages more", file=self.stream, flush=True)

    def bar(self, total: int | None, unit: str) -> Bar:
        """A progress bar of ``total`` ``unit`` inside the running stage."""
        return Bar(self, total, unit)

    def _end(self, line: _Line, text: str) -> None:
        self.line = None
        if line.broken:      # progress lines came between: the stage's line again, whole
            text = line.head + text
        elif line.drawn:     # a bar drawn after the label: overwritten
            text = "\r" + line.head + text + " " * max(0, line.drawn - len(text))
        print(text, file=self.stream, flush=True)
        _LINE["open"] = False

    def _write(self, text: str) -> None:
        print(text, end="", file=self.stream, flush=True)


class Bar:
    """Work done in one stage of a :class:`Progress` (see the module docstring)."""

    def __init__(self, progress: Progress, total: int | None, unit: str) -> None:
        self.progress = progress
        self.total = total
        self.unit = unit
        self.done = 0
        self.note = ""
        self.live = progress.enabled and _is_tty(progress.stream)
        self.start = self.last = progress.clock()
        self.tenths = 0          # tenths of the total done at the last logged line
        self.first = True        # nothing drawn yet (terminal)

    def advance(self, n: int = 1, note: str | None = None) -> None:
        """Count ``n`` more units done; ``note`` (kept until replaced) follows the count."""
        self.done += n
        renamed = note is not None and note != self.note
        if note is not None:
            self.note = note
        if not self.progress.enabled:
            return
        now = self.progress.clock()
        if self.live:
            self._draw(now, renamed)
        else:
            self._log(now)

    def count(self) -> str:
        """``12/96 panels`` (``12 steps`` without a total)."""
        return f"{self.done}/{self.total} {self.unit}" if self.total else f"{self.done} {self.unit}"

    def share(self) -> float | None:
        return min(self.done / self.total, 1.0) if self.total else None

    def _draw(self, now: float, renamed: bool) -> None:
        """Redraw the stage's line: label, count, bar, share, note, cut to the terminal; a
        new note is drawn at once (notes change seldom, and may then stay for long)."""
        finished = self.total is not None and self.done >= self.total
        if not (self.first or renamed or finished or now - self.last >= TTY_EVERY):
            return
        self.first, self.last = False, now
        line = self.progress.line
        head = line.head if line is not None else ""
        room = shutil.get_terminal_size((80, 24)).columns - 1 - len(head)
        if room < 10:    # the label fills the line: a redraw would wrap
            return
        tail = " " + self.count()
        share = self.share()
        if share is not None:
            full = int(share * BAR_WIDTH)
            tail += f" |{'#' * full}{' ' * (BAR_WIDTH - full)}| {100 * share:.0f} %"
        if self.note:
            tail += f", {self.note}"
        tail = tail[:room]
        drawn = line.drawn if line is not None else 0
        self.progress._write("\r" + head + tail + " " * max(0, drawn - len(tail)))
        if line is not None:
            line.drawn = max(drawn, len(tail))

    def _log(self, now: float) -> None:
        tenths = self.done * 10 // self.total if self.total else 0
        due = tenths > self.tenths or now - self.last >= LOG_EVERY
        if not due or now - self.start < LOG_AFTER or now - self.last < LOG_GAP:
            return
        self.tenths, self.last = tenths, now
        line = self.progress.line
        lead = ""
        if line is not None and not line.broken:
            line.broken = True
            _LINE["open"] = False
            lead = "\n"    # the stage's label ends its line
        tag = line.tag if line is not None else ""
        parts = [self.count()]
        share = self.share()
        if share is not None:
            parts.append(f"{100 * share:.0f} %")
        if self.note:
            parts.append(self.note)
        parts.append(f"{now - self.start:.1f} s")
        self.progress._write(f"{lead}{tag}   {', '.join(parts)}\n")
