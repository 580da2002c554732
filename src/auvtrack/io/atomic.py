"""Atomic file writes that SIGINT / SIGTERM cannot leave half done.

:func:`atomic_write` writes to a hidden temporary file ``.NAME.XXXXXXXX.part`` in the
target's folder and renames it over the target (:class:`AtomicFile` is the same in two
steps, for a file written piece by piece while a run goes on). Inside it SIGINT and SIGTERM are
*deferred* (:func:`deferred_signals`): a signal that arrives while the file is being
written is remembered, the write runs to its end (so no library lock is left held, which
used to hang the process inside xarray), then the temporary file is removed, the old
target is left as it was, and the signal is delivered: ``KeyboardInterrupt`` for SIGINT,
:class:`Terminated` for SIGTERM (the CLI exits 130 / 143).

The only global state is the process's signal handlers, replaced for the duration of the
``with`` block in the main thread and restored afterwards (in other threads signals
cannot be handled and nothing is changed).

``AUVTRACK_TEST_WRITE_DELAY`` (seconds, for tests only): sleep that long after the
temporary file is written and before the rename, so a test can aim a signal at the write.
"""

from __future__ import annotations

import contextlib
import os
import signal
import stat
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable, Iterator

from .._signal_order import drain, first_arrived

__all__ = ["Terminated", "deferred_signals", "atomic_write", "AtomicFile", "sweep_stale_temp_files",
           "raise_terminated", "raise_for_signal", "check_interrupted", "SIGNALS", "STALE_AFTER_S"]

STALE_AFTER_S = 600.0
"""A temporary file of the same target untouched for this long [s] is from a killed run."""


class Terminated(BaseException):
    """Raised on SIGTERM (like KeyboardInterrupt for SIGINT); the CLI exits 143."""


class _SignalLedger:
    """The first SIGINT / SIGTERM the process received since :meth:`reset` (signals belong
    to the process; the CLI resets this when a command starts).

    A handler's exception can be lost: raised inside a ctypes callback (llvmlite's, while
    numba loads), Python prints "Exception ignored" and goes on. The ledger keeps the
    signal anyway, so that :func:`check_interrupted` can stop at the next safe point and
    the exit code is the *first* signal's, whatever a later signal raised during cleanup."""

    __slots__ = ("first", "first_time")

    def __init__(self) -> None:
        self.first: int | None = None
        self.first_time = 0.0

    def note(self, signum: int) -> None:
        if self.first is None:  # the signal that arrived first, not the first handler Python ran
            self.first = first_arrived(int(signum))
            self.first_time = time.monotonic()

    def reset(self) -> None:
        drain()
        self.first = None
        self.first_time = 0.0


#: the process's ledger of received signals (see :class:`_SignalLedger`)
SIGNALS = _SignalLedger()


#: a signal this soon [s] after the first is part of the same burst (two signals 1 ms apart,
#: a Ctrl-C reaching every process of the group): noted, not raised, so that the first
#: one's cleanup (removing a temporary file, printing the message) is not cut short
SIGNAL_BURST_S = 0.5


def raise_for_signal(signum, frame) -> None:
    """A SIGINT / SIGTERM handler: note the signal (:data:`SIGNALS`), then raise
    ``KeyboardInterrupt`` (SIGINT) or :class:`Terminated` (SIGTERM); a second signal
    within :data:`SIGNAL_BURST_S` of the first is only noted."""
    again = SIGNALS.first is not None
    SIGNALS.note(signum)
    if again and time.monotonic() - SIGNALS.first_time < SIGNAL_BURST_S:
        return
    signum = SIGNALS.first if not again else signum  # a SIGTERM that came first, though SIGINT's handler runs first
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def raise_terminated(signum, frame) -> None:
    """A SIGTERM handler: note it and raise :class:`Terminated`."""
    SIGNALS.note(signum)
    raise Terminated(signum)


def check_interrupted() -> None:
    """Raise the exception of a signal received but not acted on (its handler's exception
    was swallowed, see :class:`_SignalLedger`): a safe point of long work."""
    if SIGNALS.first == signal.SIGINT:
        raise KeyboardInterrupt
    if SIGNALS.first == signal.SIGTERM:
        raise Terminated(signal.SIGTERM)


class _Pending:
    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum, frame) -> None:
        fresh = SIGNALS.first is None
        SIGNALS.note(signum)
        if self.signum is None:
            self.signum = SIGNALS.first if fresh else signum


@contextlib.contextmanager
def deferred_signals() -> Iterator[_Pending]:
    """Hold SIGINT and SIGTERM until the block ends; yields an object whose ``signum`` is
    the first signal received (or None), which the caller may inspect before the end.

    On exit the previous handlers are restored and a held signal is delivered:
    ``KeyboardInterrupt`` for SIGINT, :class:`Terminated` for SIGTERM (whatever the
    previous SIGTERM handler was, so that cleanup code runs)."""
    pending = _Pending()
    if threading.current_thread() is not threading.main_thread():
        yield pending
        return
    old = {s: signal.signal(s, pending) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield pending
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if pending.signum == signal.SIGINT:
            raise KeyboardInterrupt
        if pending.signum == signal.SIGTERM:
            raise Terminated(signal.SIGTERM)


def _temp_patterns(path: Path) -> list[str]:
    # current name and the one figures used before (".STEM.XXXXXXXX.SUFFIX")
    return [f".{path.name}.*.part", f".{path.name}.*.probe", f".{path.stem}.????????{path.suffix}"]


def sweep_stale_temp_files(path: str | Path, older_than_s: float = STALE_AFTER_S) -> list[Path]:
    """Remove temporary files of ``path`` left by a killed write (untouched for
    ``older_than_s`` seconds); returns those removed."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    now = time.time()
    removed = []
    for pattern in _temp_patterns(path):
        for cand in folder.glob(pattern):
            try:
                st = cand.lstat()
                if stat.S_ISREG(st.st_mode) and now - st.st_mtime >= older_than_s:
                    cand.unlink()
                    removed.append(cand)
            except OSError:
                pass
    return removed


def _new_file_mode(path: Path) -> int:
    """The mode of the file being replaced, or 0666 minus the umask for a new file."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        pass
    return 0o666 & ~_umask()


def _umask() -> int:
    try:  # Linux: read it without changing it
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere reading the umask means setting it; restored at once
    os.umask(mask)
    return mask


class AtomicFile:
    """A temporary file ``.NAME.XXXXXXXX.part`` next to ``path`` that becomes ``path`` only
    by :meth:`commit` (renamed over it, SIGINT / SIGTERM deferred over the rename) or is
    removed by :meth:`discard`. For writes that last longer than one call (a results file
    streamed while a run goes on); :func:`atomic_write` is the one-call form.

    Attributes
    ----------
    path : Path
        The target.
    tmp : Path or None
        The temporary file (None after commit or discard).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_file():  # the rename would replace a device or FIFO
            from ..errors import ResultFileError, describe

            kind = "a directory" if self.path.is_dir() else "not a regular file (a FIFO, socket or device)"
            raise ResultFileError(f"{describe(str(self.path))}: is {kind}; it is not replaced by a result")
        folder = self.path.parent if str(self.path.parent) else Path(".")
        sweep_stale_temp_files(self.path)
        self._mode = _new_file_mode(self.path)
        self.tmp: Path | None = None
        try:
            with deferred_signals():  # a signal here must not leave the new file behind
                fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".part", dir=folder)
                os.close(fd)
                self.tmp = Path(tmp)
        except BaseException:  # the held signal, raised as the block ends: no caller holds the file yet
            self.discard()  # (a check of the signal inside the block had missed one that came after it)
            raise

    def commit(self, finish: Callable[[], None] | None = None) -> Path:
        """Call ``finish()`` (e.g. close the file being written), then rename the temporary
        file over the target, both with SIGINT / SIGTERM deferred; a signal received
        meanwhile discards the temporary file, leaves the target unchanged and is then
        delivered (``KeyboardInterrupt`` / :class:`Terminated`). On any error the
        temporary file is removed too."""
        if self.tmp is None:
            raise RuntimeError(f"{self.path}: already committed or discarded")
        try:
            with deferred_signals() as pending:
                if finish is not None:
                    finish()
                delay = os.environ.get("AUVTRACK_TEST_WRITE_DELAY")
                if delay:
                    time.sleep(float(delay))
                if pending.signum is None:
                    os.chmod(self.tmp, self._mode)
                    os.replace(self.tmp, self.path)
                    self.tmp = None
        finally:
            self.discard()
        return self.path

    def discard(self) -> None:
        """Remove the temporary file (nothing to do after a commit)."""
        if self.tmp is not None:
            self.tmp.unlink(missing_ok=True)
            self.tmp = None


def atomic_write(path: str | Path, write: Callable[[str], None]) -> Path:
    """Call ``write(tmp)`` to create a temporary file next to ``path``, then rename it over
    ``path``, with SIGINT / SIGTERM deferred (see the module docstring). The new file has
    the old file's permissions, or the umask's. On any error or signal the temporary file
    is removed and ``path`` is unchanged; the exception propagates."""
    target = None
    try:
        target = AtomicFile(path)
        return target.commit(lambda: write(str(target.tmp)))
    finally:
        if target is not None:
            target.discard()
