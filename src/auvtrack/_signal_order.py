"""The order in which SIGINT and SIGTERM arrived (docs/failures.md: "the first signal decides").

When both are pending at once (two signals 1 ms apart), Python runs their handlers in
signal-number order, SIGINT (2) before SIGTERM (15), whatever the order they came in; a
SIGTERM followed by a SIGINT then ended with 130. The interpreter's C-level handler also
writes each signal's number to the wakeup file descriptor (:func:`signal.set_wakeup_fd`)
as it arrives, so a pipe set there records the true order. This module holds that pipe
(for the main thread of the CLI; imported before numpy, so kept dependency-free).
"""

from __future__ import annotations

import os
import signal
import threading

_state: dict[str, int] = {}  # "r", "w": the pipe; "old": the wakeup fd before arm()
_WATCHED = (int(signal.SIGINT), int(signal.SIGTERM))


def arm() -> bool:
    """Record arrivals from now on (main thread only; False when that is not possible)."""
    if _state or threading.current_thread() is not threading.main_thread():
        return False
    r, w = os.pipe()
    os.set_blocking(r, False)
    os.set_blocking(w, False)
    try:
        old = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except (ValueError, OSError):
        os.close(r)
        os.close(w)
        return False
    _state.update(r=r, w=w, old=old)
    return True


def disarm() -> None:
    """Give the wakeup fd back and close the pipe."""
    if not _state:
        return
    try:
        signal.set_wakeup_fd(_state["old"])
    except (ValueError, OSError):
        pass
    for k in ("r", "w"):
        try:
            os.close(_state[k])
        except OSError:
            pass
    _state.clear()


def first_arrived(default: int) -> int:
    """The earliest SIGINT/SIGTERM not yet read from the pipe, else ``default`` (the
    signal whose handler runs). Reading consumes it: call once, for the first signal."""
    if not _state:
        return default
    try:
        data = os.read(_state["r"], 4096)
    except OSError:  # nothing written (BlockingIOError), or closed
        return default
    return next((b for b in data if b in _WATCHED), default)


def drain() -> None:
    """Forget arrivals recorded so far (a command starts afresh)."""
    first_arrived(0)
