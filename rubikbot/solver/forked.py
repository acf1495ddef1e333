"""A share of `alternatives` searched in a second process (`ForkedAlternatives`; docs/joint.md,
"joint").

The joint planner's pool of candidates grows with the solutions found per second, and the search is
pure Python. On a machine with a spare core, a forked child searches another share of the views
(`ViewShare`) and writes each solution to a pipe, a byte per move; what the pipe cannot take yet
waits in the child, which searches on. The parent reads without waiting. The child inherits the
parent's loaded tables (nothing is loaded twice), dies with the parent (`die_with_parent`), ignores
Ctrl-C (the parent's to handle) and is killed when the parent closes it or its time is up.
"""

from __future__ import annotations

import os
import select
import signal
import time

from rubikbot.cube import MOVE_INDEX, Cube
from rubikbot.solver import alternatives
from rubikbot.solver.search import ViewShare
from rubikbot.solver.tables import die_with_parent


def spare_cores() -> int:
    """The cores this process may run on beyond the one it uses (0 where that cannot be told)."""
    try:
        return max(0, len(os.sched_getaffinity(0)) - 1)
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return 0


def can_fork() -> bool:
    return hasattr(os, "fork") and spare_cores() > 0


class ForkedAlternatives:
    """`alternatives(cube, max_length, seconds, share=share)` in a forked child process; `take()`
    gives the solutions (move-index tuples) that have arrived, `close()` ends the child. A context
    manager."""

    def __init__(self, cube: Cube, max_length: int, seconds: float, share: ViewShare) -> None:
        """Start the child (OSError if the system cannot fork now)."""
        parent = os.getpid()
        read, write = os.pipe()
        try:
            pid = os.fork()
        except OSError:
            os.close(read)
            os.close(write)
            raise
        if pid == 0:                                    # the child: search, write, never return
            try:
                os.close(read)
                die_with_parent(parent)
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                # The parent reads only between its own stages: a full pipe must not stop the search,
                # so what does not fit waits in a backlog here until the pipe takes it.
                os.set_blocking(write, False)
                backlog = bytearray()
                for sol in alternatives(cube, max_length=max_length, timeout=seconds, share=share):
                    moves = tuple(MOVE_INDEX[name] for name in sol.moves)
                    backlog += bytes((len(moves),) + moves)
                    try:
                        del backlog[:os.write(write, backlog)]
                    except BlockingIOError:
                        pass
                os.set_blocking(write, True)
                while backlog:
                    del backlog[:os.write(write, backlog)]
            except BaseException:                       # a closed pipe, a kill: nothing to report
                pass
            finally:
                os._exit(0)
        os.close(write)
        self.pid: int | None = pid
        self._read: int | None = read
        self._buffer = bytearray()

    def take(self, wait: float = 0.0) -> list[tuple[int, ...]]:
        """The solutions that have arrived, waiting up to `wait` seconds for the first bytes."""
        if self._read is None:
            return []
        ready, _, _ = select.select([self._read], [], [], wait)
        while ready:
            chunk = os.read(self._read, 1 << 16)
            if not chunk:                               # the child has ended
                break
            self._buffer += chunk
            ready, _, _ = select.select([self._read], [], [], 0)
        out = []
        buf = self._buffer
        start = 0
        while start < len(buf) and start + 1 + buf[start] <= len(buf):
            n = buf[start]
            out.append(tuple(buf[start + 1:start + 1 + n]))
            start += 1 + n
        del buf[:start]
        return out

    def finished(self) -> bool:
        """Has the child ended (its search done or its time up)?"""
        if self.pid is None:
            return True
        pid, _ = os.waitpid(self.pid, os.WNOHANG)
        if pid:
            self.pid = None
            return True
        return False

    def drain(self, until: float) -> list[tuple[int, ...]]:
        """What the child sends until it ends or the clock passes `until`."""
        out = self.take()
        while not self.finished() and time.perf_counter() < until:
            out += self.take(wait=min(0.01, max(0.0, until - time.perf_counter())))
        return out + self.take()

    def close(self) -> None:
        if self.pid is not None:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:  # pragma: no cover - already gone
                pass
            os.waitpid(self.pid, 0)
            self.pid = None
        if self._read is not None:
            os.close(self._read)
            self._read = None

    def __enter__(self) -> "ForkedAlternatives":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

