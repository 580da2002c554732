"""``auvtrack run``'s figure in a forked process, so that matplotlib imports while the run goes on.

Importing matplotlib takes ~0.4 s and drawing the tracking figure ~0.5 s, about half of a
default ``auvtrack run``; the run itself is sequential Python and numba. :meth:`FigureProcess.start`
forks before the run (before numba is imported): the child imports matplotlib on the other
core and waits; :meth:`FigureProcess.draw` hands it the finished results file and returns
the figure paths, or raises the error the drawing raised (the same exception, so the exit
codes are those of drawing in the process). The parent's peak memory then holds no
matplotlib either (docs/performance.md, "Memory of long runs").

Signals: the child ignores SIGINT (a Ctrl-C reaches the whole process group; the parent
decides) and turns SIGTERM into :class:`~auvtrack.io.atomic.Terminated`, so a figure being
written is removed as in one process (:class:`~auvtrack.io.atomic.AtomicFile`).
:meth:`FigureProcess.close` (always called by the parent, also on an interrupt) ends the
child: an idle child sees its request pipe close and exits; a drawing one gets SIGTERM.
The child never returns into the caller's code: it leaves through ``os._exit``.

Used only on Linux, where no other Python thread runs (a forked multi-threaded interpreter
can deadlock; numpy's BLAS threads are there, as with multiprocessing's fork) and
``AUVTRACK_FIGURE_PROCESS`` is not ``0``; else the figure is drawn in the process as
before. A child that dies or hangs without an answer (:data:`DRAW_TIMEOUT`) is stopped
and the parent draws the figure itself.
"""

from __future__ import annotations

import os
import pickle
import signal
import threading
import warnings
from pathlib import Path
from typing import Callable

__all__ = ["FigureProcess"]

#: seconds the parent waits for a child told to stop before it kills it
STOP_TIMEOUT = 10.0
#: seconds the parent waits for the figure before it draws it itself (a stuck child)
DRAW_TIMEOUT = 300.0


def _read_all(fd: int) -> bytes:  # the child's request (a few hundred bytes)
    chunks = []
    while True:
        b = os.read(fd, 1 << 16)
        if not b:
            return b"".join(chunks)
        chunks.append(b)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


class FigureProcess:
    """A forked child that draws one figure on request (see the module docstring)."""

    def __init__(self, pid: int, request_fd: int, reply_fd: int) -> None:
        self._pid, self._request, self._reply = pid, request_fd, reply_fd
        self._drawing = False

    @classmethod
    def start(cls, draw: Callable[[Path, Path, str | None], list[Path]], *,
              allow_threads: bool = False) -> FigureProcess | None:
        """Fork the child (None where it is not used: not Linux, other Python threads
        running, unless ``allow_threads``, or ``AUVTRACK_FIGURE_PROCESS=0``).
        ``draw(results, figure, title)`` is what the child calls; it returns the paths
        written."""
        import sys

        if not sys.platform.startswith("linux") or os.environ.get("AUVTRACK_FIGURE_PROCESS", "1") == "0":
            return None  # (macOS: fork is unsafe with its system libraries)
        if threading.active_count() > 1 and not allow_threads:
            return None
        req_r, req_w = os.pipe()
        rep_r, rep_w = os.pipe()
        for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
            try:
                stream.flush()
            except Exception:  # noqa: BLE001 - a closed stream
                pass
        # SIGINT / SIGTERM blocked over the fork: the child sets its own handlers before it
        # takes any (a Ctrl-C at that instant raised inside the child's after-fork hooks)
        held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)  # 3.12+: fork with BLAS threads
                pid = os.fork()
        except BaseException:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
            raise
        if pid == 0:  # the child: never returns
            code = 0
            try:
                os.close(req_w)
                os.close(rep_r)
                _child(req_r, rep_w, draw, held)
            except BaseException:  # noqa: BLE001 - the parent reports a missing reply
                code = 1
            finally:
                os._exit(code)
        os.close(req_r)
        os.close(rep_w)
        process = cls(pid, req_w, rep_r)
        try:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)  # a signal held meanwhile arrives here
        except BaseException:
            process.close()
            raise
        return process

    def draw(self, results: Path, figure: Path, title: str | None) -> list[Path] | None:
        """Have the child draw ``figure`` from ``results``: the paths written, or the
        drawing's exception raised here; None when the child is gone or stuck without an
        answer (killed, crashed; no answer in :data:`DRAW_TIMEOUT` s): the caller then
        draws in its own process."""
        import select

        self._drawing = True
        try:
            _write_all(self._request, pickle.dumps((Path(results), Path(figure), title)))
        except OSError:  # the child is gone (BrokenPipeError)
            return None
        finally:
            os.close(self._request)
            self._request = -1
        chunks = []
        while True:
            ready, _, _ = select.select([self._reply], [], [], DRAW_TIMEOUT)
            if not ready:  # stuck: close() stops it
                return None
            b = os.read(self._reply, 1 << 16)
            if not b:
                break
            chunks.append(b)
        self._drawing = False
        self._reap(timeout=STOP_TIMEOUT)
        try:
            status, value = pickle.loads(b"".join(chunks))
        except Exception:  # noqa: BLE001 - no (or a cut) answer: the child died while drawing
            return None
        if status == "ok":
            return [Path(p) for p in value]
        raise value

    def close(self) -> None:
        """End the child (close its request pipe and send SIGTERM: it may be importing,
        waiting or drawing) and reap it; signals are held meanwhile."""
        from ..io.atomic import deferred_signals

        with deferred_signals():
            if self._request >= 0:
                os.close(self._request)
                self._request = -1
            if self._pid:
                try:
                    os.kill(self._pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            self._reap(timeout=STOP_TIMEOUT)
        if self._reply >= 0:
            os.close(self._reply)
            self._reply = -1

    def _reap(self, timeout: float) -> None:
        import time

        if not self._pid:
            return
        deadline = time.monotonic() + timeout
        while True:
            try:
                pid, _ = os.waitpid(self._pid, os.WNOHANG)
            except ChildProcessError:
                break
            if pid:
                break
            if time.monotonic() > deadline:
                os.kill(self._pid, signal.SIGKILL)
                os.waitpid(self._pid, 0)
                break
            time.sleep(0.005)
        self._pid = 0


def _child(req_r: int, rep_w: int, draw, mask=frozenset()) -> None:
    from ..io.atomic import raise_terminated

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides on an interrupt
    signal.signal(signal.SIGTERM, raise_terminated)  # a figure being written is removed
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # (blocked over the fork)
    try:  # what the drawing needs, while the parent runs
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401
        import matplotlib.ticker  # noqa: F401

        from . import figures  # noqa: F401
    except Exception:  # noqa: BLE001 - the drawing reports it
        pass
    data = _read_all(req_r)
    if not data:  # the parent closed the pipe: no figure (the run failed or was stopped)
        return
    results, figure, title = pickle.loads(data)
    from ..errors import AuvtrackError, ResultFileError

    try:
        reply = ("ok", [str(p) for p in draw(results, figure, title)])
    except ImportError as exc:  # a matplotlib that is found but does not import
        reply = ("error", AuvtrackError(f"figures need a working matplotlib ({exc}): pip install 'auvtrack[plot]', "
                                        "or run with --no-figure"))
    except Exception as exc:  # noqa: BLE001 - handed to the parent, which raises it
        reply = ("error", exc)
    try:
        payload = pickle.dumps(reply)
        pickle.loads(payload)  # an exception that does not come back as itself is sent as one that does
    except Exception:  # noqa: BLE001
        exc = reply[1]
        payload = pickle.dumps(("error", (ResultFileError if isinstance(exc, OSError) else AuvtrackError)(str(exc))))
    _write_all(rep_w, payload)
