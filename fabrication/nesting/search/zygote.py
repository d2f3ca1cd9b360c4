"""A clean process that forks the solves of one nesting job.

sparrow runs parts of a solve on a thread pool (rayon's), which a process creates the first
time it solves; a fork of that process inherits the pool without its threads and hangs at its
first solve. So solves are not forked from the job's own process (a script may have solved
before): a fresh interpreter, started once per job, imports sparrow without ever solving and
forks one child per solve. Its children can be stopped at once (a guess solved ahead that the
search does not need).

Messages on the pipes are pickles prefixed by their length. The parent sends, on the
zygote's input, ``("job", job)`` first, then ``("solve", id, request)`` and ``("stop",
id)``; the zygote answers ``(id, status, value)`` per solve on a pipe of its own (not its
output, which a library could print to). When its input closes (the parent
ended, or died), the zygote stops its children and ends.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import subprocess
import sys
from typing import Any, BinaryIO

from scmc.errors import SCMCError
from scmc.interrupts import worker_setup

_HEADER = struct.Struct("<Q")
# The zygote's start (the parent's module path is its PYTHONPATH).
_BOOT = "import sys; from fabrication.nesting.search.zygote import serve; serve(int(sys.argv[1]))"


def _send(stream: BinaryIO, message: Any) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _read_exactly(fd: int, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        chunk = os.read(fd, min(n - got, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _receive(fd: int) -> Any:
    """The next message on ``fd``; ``None`` at its end."""
    head = _read_exactly(fd, _HEADER.size)
    if head is None:
        return None
    data = _read_exactly(fd, _HEADER.unpack(head)[0])
    return None if data is None else pickle.loads(data)


class Zygote:
    """The parent's handle on the zygote: start solves, stop them, collect their results."""

    def __init__(self) -> None:
        # SIGINT is the parent's to answer (it stops the zygote, which ignores it once
        # started); SIGTERM ends the zygote
        self.results, write = os.pipe()
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
        self.proc = subprocess.Popen([sys.executable, "-c", _BOOT, str(write)], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, pass_fds=(write,))
        os.close(write)
        self.closed = False

    def job(self, job: tuple) -> None:
        """What every solve shares (frame, options, budget, congruent shapes): sent once."""
        self._tell(("job", job))

    def solve(self, ident: int, request: Any) -> None:
        self._tell(("solve", ident, request))

    def stop(self, ident: int) -> None:
        self._tell(("stop", ident))

    def _tell(self, message: Any) -> None:
        try:
            _send(self.proc.stdin, message)
        except OSError:   # a broken pipe: the zygote has gone
            raise self._gone() from None

    def _gone(self) -> SCMCError:
        return SCMCError(f"the sparrow solver process ended (exit code {self.proc.wait()})")

    def result(self) -> tuple[int, Any]:
        """The next solve to end and its result (blocks until one does)."""
        message = _receive(self.results)
        if message is None:
            raise self._gone()
        ident, status, value = message
        if status != "ok":
            raise SCMCError(f"a sparrow solve failed: {value}")
        return ident, value

    def close(self) -> None:
        """End the zygote and its children: at the end of its input it stops them and ends
        (a zygote that does not is terminated, which stops them too)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(2.0)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            self.proc.wait()
        os.close(self.results)


def serve(out_fd: int) -> None:
    """The zygote's loop (in the fresh interpreter): fork a child per solve, relay results
    on ``out_fd``."""
    import spyrrow  # noqa: F401  (loaded once here, inherited by every child)

    from .strip import solve_strip

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _end)   # through the clean-up below: children go too
    stdin, stdout = sys.stdin.buffer.fileno(), os.fdopen(out_fd, "wb")
    job: tuple = ()
    children: dict[int, tuple[int, int]] = {}  # pipe fd → (solve id, child pid)
    try:
        while True:
            ready, _, _ = select.select([stdin, *children], [], [])
            # results first, the parent's message last: a "stop" read first would close a
            # child's pipe still in ``ready``, and a fork could reuse its number
            for fd in sorted(ready, key=lambda fd: fd == stdin):
                if fd != stdin:
                    ident, pid = children.pop(fd)
                    message = _receive(fd)
                    os.close(fd)
                    os.waitpid(pid, 0)
                    _send(stdout, message if message is not None else
                          (ident, "error", "the solve ended without a result"))
                    continue
                message = _receive(stdin)
                if message is None:
                    return
                if message[0] == "job":
                    job = message[1]
                elif message[0] == "solve":
                    fd, pid = _fork_solve(solve_strip, job, *message[1:],
                                          inherited=(stdin, out_fd, *children))
                    children[fd] = (message[1], pid)
                elif message[0] == "stop":
                    for fd, (ident, pid) in list(children.items()):
                        if ident == message[1]:
                            os.kill(pid, signal.SIGKILL)
                            os.waitpid(pid, 0)
                            os.close(fd)
                            del children[fd]
    finally:
        for fd, (_, pid) in children.items():
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)


def _end(signum: int, frame) -> None:
    raise SystemExit(0)


def _fork_solve(solve_strip, job: tuple, ident: int, request: tuple,
                inherited: tuple[int, ...]) -> tuple[int, int]:
    """Fork a child solving ``request``; the read end of its result pipe and its pid. The
    child closes the zygote's pipes (``inherited``): only the zygote may hold them."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: solve, write the result, end without any clean-up
        worker_setup(os.getppid())   # dies with the zygote, even if it is killed outright
        os.close(read)
        for fd in inherited:
            os.close(fd)
        try:
            frame, options, budget, shapes = job
            subset, seed, quarter, boost = request
            # the child ends right after its result: it need not wait for sparrow's thread
            run = solve_strip(subset, frame, options, budget, seed, quarter, boost,
                              shapes=shapes, abandon=True)
            message = (ident, "ok", run)
        except BaseException as exc:  # reported by the parent as one line
            message = (ident, "error", str(exc) or exc.__class__.__name__)
        with os.fdopen(write, "wb") as out:
            _send(out, message)
        os._exit(0)
    os.close(write)
    return read, pid
