"""The ``auvtrack`` program's entry point (the console script and ``python -m auvtrack``).

It only installs provisional SIGINT/SIGTERM handlers and then loads the command line
(:func:`auvtrack.cli.console_main`), whose own handlers replace them. Until then nothing
has been read or written, so a signal ends the process at once with the documented exit
code (130/143) and one line, instead of an import traceback. (The interpreter's own start,
~50 ms before this module runs, is Python's: a Ctrl-C there prints ``KeyboardInterrupt``.)
"""

import os
import signal
import threading

_MESSAGES = {signal.SIGINT: b"auvtrack: error: interrupted\n", signal.SIGTERM: b"auvtrack: error: terminated\n"}


def _end_at_once(signum, frame):  # pragma: no cover - runs in the signalled process
    import sys

    atomic = sys.modules.get("auvtrack.io.atomic")
    ledger = getattr(atomic, "SIGNALS", None)  # None while the module is still being imported
    if ledger is not None and ledger.first is not None:
        return  # the command has ended on an earlier signal: its exit code stands (a late one changes nothing)
    from ._signal_order import first_arrived

    signum = first_arrived(signum)  # SIGTERM then SIGINT: Python runs SIGINT's handler first
    os.write(2, _MESSAGES.get(signum, b""))
    os._exit(128 + signum)


def console_main(argv=None) -> None:
    """Install the provisional handlers, then run :func:`auvtrack.cli.console_main`."""
    if threading.current_thread() is threading.main_thread():
        from ._signal_order import arm

        arm()
        for s in _MESSAGES:
            signal.signal(s, _end_at_once)
    from .cli import console_main as run

    run(argv)
