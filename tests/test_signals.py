"""Signals the CLI must not lose or misreport (fuzz run of session 5): a handler's exception
swallowed by a library (a ctypes callback), a second signal raised during cleanup, an
error that an interrupt caused, the figure process's fork, and Dask's local workers."""

import signal
import sys

import pytest

from auvtrack import cli
from auvtrack.io.atomic import SIGNALS, check_interrupted


def _swallowing(signum):
    """A command that receives ``signum`` where the handler's exception is dropped (as
    ctypes does with an exception raised in a callback), then finishes normally."""

    def command(args):
        try:
            signal.raise_signal(signum)
        except BaseException:  # noqa: BLE001 - what the ctypes callback does
            pass
        return cli.EXIT_OK

    return command


@pytest.mark.parametrize("signum, code, word", [(signal.SIGINT, 130, "interrupted"),
                                                (signal.SIGTERM, 143, "terminated")])
def test_a_swallowed_signal_is_still_reported(monkeypatch, capsys, signum, code, word):
    monkeypatch.setattr(cli, "_cmd_vehicles", _swallowing(signum))
    assert cli.main(["vehicles"]) == code
    assert word in capsys.readouterr().err
    assert cli.main(["scenarios"]) == 0  # the next command starts with a clean ledger


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_swallowed_by_a_ctypes_callback_prints_no_traceback(monkeypatch, signum, code):
    """llvmlite calls back into Python through ctypes while numba loads: the handler's
    exception raised there is swallowed and had been printed by ``sys.unraisablehook`` as
    "Exception ignored on calling ctypes callback function" with a traceback (eighth fuzz
    run). Other unraisable exceptions still reach the hook."""
    import ctypes
    import sys

    printed = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: printed.append(type(u.exc_value).__name__))

    def command(args):
        ctypes.CFUNCTYPE(None)(lambda: 1 / 0)()  # not a signal's: printed as before
        ctypes.CFUNCTYPE(None)(lambda: signal.raise_signal(signum))()  # C calls the handler's frame
        return cli.EXIT_OK

    monkeypatch.setattr(cli, "_cmd_vehicles", command)
    hook = sys.unraisablehook
    assert cli.main(["vehicles"]) == code
    assert printed == ["ZeroDivisionError"]
    assert sys.unraisablehook is hook  # restored after the command


@pytest.mark.parametrize("first, second, code", [(signal.SIGINT, signal.SIGTERM, 130),
                                                 (signal.SIGTERM, signal.SIGINT, 143)])
def test_the_first_signal_decides_the_exit_code(monkeypatch, first, second, code):
    def command(args):
        try:
            signal.raise_signal(first)
        finally:  # cleanup hit by a second signal, whose exception replaces the first's
            signal.raise_signal(second)

    monkeypatch.setattr(cli, "_cmd_vehicles", command)
    assert cli.main(["vehicles"]) == code


def test_an_error_caused_by_an_interrupt_reports_the_interrupt(monkeypatch, capsys):
    from auvtrack.errors import ResultFileError

    def command(args):  # animate's writer turned the KeyboardInterrupt into a write error
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            raise ResultFileError("animation 'a.gif': could not be written: list index out of range") from None

    monkeypatch.setattr(cli, "_cmd_vehicles", command)
    assert cli.main(["vehicles"]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "list index" not in err


def test_check_interrupted_raises_the_noted_signal():
    SIGNALS.reset()
    check_interrupted()  # nothing noted: nothing happens
    SIGNALS.note(signal.SIGTERM)
    SIGNALS.note(signal.SIGINT)  # the first one stays
    from auvtrack.io.atomic import Terminated

    with pytest.raises(Terminated):
        check_interrupted()
    SIGNALS.reset()


def test_the_handlers_are_restored_after_a_command(monkeypatch):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert cli.main(["scenarios"]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_gif_writer_stopped_before_its_first_frame_writes_nothing(tmp_path):
    """matplotlib's saving() calls finish() in its finally: with no frame it raised
    IndexError, which replaced the KeyboardInterrupt in flight (exit 4, not 130)."""
    import matplotlib.pyplot as plt

    from auvtrack.plotting.views import _writer

    fig = plt.figure()
    w = _writer("gif", 10)
    with pytest.raises(KeyboardInterrupt):
        with w.saving(fig, str(tmp_path / "a.gif"), 50):
            raise KeyboardInterrupt
    plt.close(fig)
    assert not (tmp_path / "a.gif").exists()


def test_the_figure_process_fork_restores_the_signal_mask():
    import sys

    from auvtrack.plotting.worker import FigureProcess

    if not sys.platform.startswith("linux"):
        pytest.skip("the figure process is Linux's")
    before = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    proc = FigureProcess.start(lambda r, f, t: [], allow_threads=True)
    try:
        assert proc is not None
        assert signal.pthread_sigmask(signal.SIG_BLOCK, []) == before  # nothing left blocked here
    finally:
        proc.close()


def test_dask_local_workers_start_with_sigint_ignored():
    from auvtrack.studies.runner import _local_cluster

    seen = []

    class FakeCluster:
        def __init__(self, **kw):
            seen.append((signal.getsignal(signal.SIGINT), kw["n_workers"]))

    before = signal.getsignal(signal.SIGINT)
    _local_cluster(FakeCluster, 2)
    assert seen == [(signal.SIG_IGN, 2)]  # what the spawned worker processes inherit
    assert signal.getsignal(signal.SIGINT) is before


_SIGNAL_DURING_IMPORT = r"""
import os, signal, sys, time
import auvtrack


class SignalDuringImport:  # a meta-path finder: the signal arrives while auvtrack.cli loads
    def find_spec(self, name, path=None, target=None):
        if name == "auvtrack.cli":
            os.kill(os.getpid(), signal.SIG{sig})
            time.sleep(0.5)
        return None


sys.meta_path.insert(0, SignalDuringImport())
from auvtrack.console import console_main

console_main(["--version"])
"""


@pytest.mark.parametrize("sig, code, word", [("INT", 130, "interrupted"), ("TERM", 143, "terminated")])
def test_a_signal_while_the_program_loads_is_the_documented_exit_without_traceback(sig, code, word):
    """A Ctrl-C in the first ~0.4 s (numpy and numba loading) printed an import traceback
    and exited 1: the console entry point now installs handlers before loading the CLI."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import auvtrack

    src = str(Path(auvtrack.__file__).resolve().parents[1])
    p = subprocess.run([sys.executable, "-c", _SIGNAL_DURING_IMPORT.replace("{sig}", sig)], capture_output=True,
                       text=True, timeout=60, env=dict(os.environ, PYTHONPATH=src))
    assert p.returncode == code, p.stderr
    assert p.stderr.strip() == f"auvtrack: error: {word}" and "Traceback" not in p.stderr


def test_the_command_line_loads_without_numpy():
    """``main`` installs its handlers before any heavy import: importing the CLI (and the
    package) must not load numpy, netCDF4, scipy or numba."""
    import subprocess
    import sys

    code = ("import sys, auvtrack, auvtrack.cli, auvtrack.io.atomic; "
            "print([m for m in ('numpy', 'scipy', 'netCDF4', 'numba', 'xarray') if m in sys.modules])")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.stdout.strip() == "[]", p.stdout + p.stderr


@pytest.mark.parametrize("first, second, code", [(signal.SIGINT, signal.SIGTERM, 130),
                                                 (signal.SIGTERM, signal.SIGINT, 143)])
def test_a_second_signal_while_the_message_is_printed_changes_nothing(monkeypatch, capsys, first, second, code):
    """Two signals 1 ms apart: the second arrived while ``_interrupted`` printed the first's
    message, raised out of ``main`` (a traceback, exit 1). Signals are ignored once the exit
    code is decided, and a signal within the burst of the first is only noted."""
    printed = []

    def command(args):
        signal.raise_signal(first)

    def err(msg):
        printed.append(msg)
        signal.raise_signal(second)  # arrives while the message is being printed

    monkeypatch.setattr(cli, "_cmd_vehicles", command)
    monkeypatch.setattr(cli, "_err", err)
    assert cli.main(["vehicles"]) == code
    assert len(printed) == 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # main restores the caller's handlers


def test_a_signal_in_the_burst_of_the_first_is_noted_not_raised():
    from auvtrack.io.atomic import SIGNAL_BURST_S, Terminated, raise_for_signal

    SIGNALS.reset()
    with pytest.raises(Terminated):
        raise_for_signal(signal.SIGTERM, None)
    raise_for_signal(signal.SIGINT, None)  # 1 ms later: noted only (the first one's cleanup goes on)
    assert SIGNALS.first == signal.SIGTERM
    SIGNALS.first_time -= 2 * SIGNAL_BURST_S  # a Ctrl-C long after: raised again
    with pytest.raises(KeyboardInterrupt):
        raise_for_signal(signal.SIGINT, None)
    SIGNALS.reset()


def test_the_signal_that_arrived_first_decides_though_python_runs_sigint_first():
    """Two signals pending at once run their handlers in signal-number order (SIGINT 2
    before SIGTERM 15): SIGTERM then SIGINT 1 ms apart ended 130 in 6 of 12 fuzz trials.
    The wakeup-fd pipe keeps the arrival order; here it is written as the C handler does."""
    import os

    from auvtrack import _signal_order
    from auvtrack.io.atomic import SIGNALS, Terminated, raise_for_signal

    assert _signal_order.arm()
    try:
        SIGNALS.reset()
        os.write(_signal_order._state["w"], bytes([signal.SIGTERM, signal.SIGINT]))
        with pytest.raises(Terminated):
            raise_for_signal(signal.SIGINT, None)  # SIGINT's handler runs first ...
        assert SIGNALS.first == signal.SIGTERM  # ... but SIGTERM came first
        raise_for_signal(signal.SIGTERM, None)  # the second, in the burst: only noted
        SIGNALS.reset()  # a new command forgets what the pipe holds
        os.write(_signal_order._state["w"], bytes([signal.SIGTERM]))
        SIGNALS.reset()
        with pytest.raises(KeyboardInterrupt):
            raise_for_signal(signal.SIGINT, None)
    finally:
        SIGNALS.reset()
        _signal_order.disarm()
    assert not _signal_order._state and signal.set_wakeup_fd(-1) == -1  # given back


def _delivered(pid: int, signum: int, timeout: float = 2.0) -> bool:
    """Wait until the kernel has delivered ``signum`` to process ``pid`` (its bit has left
    the pending masks of /proc/PID/status), or the process ended; False on timeout."""
    import time

    bit = 1 << (int(signum) - 1)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            with open(f"/proc/{pid}/status") as fh:
                masks = [int(line.split()[1], 16) for line in fh if line.startswith(("SigPnd:", "ShdPnd:"))]
        except (OSError, ValueError, IndexError):
            return True  # gone
        if not any(m & bit for m in masks):
            return True
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the pending masks in /proc")
def test_sigterm_then_sigint_one_ms_apart_exits_143(tmp_path):
    """SIGTERM, then SIGINT once the kernel has delivered it (the fuzz case: 6 of 12 exits
    were 130). ``plot`` spends its time in matplotlib's C code, where both signals wait for
    Python's handlers, which run SIGINT's first; the CLI must report the one that came first.

    The SIGINT is sent only after SIGTERM has left the process's pending masks: sent at
    once, both could be pending in the kernel together, which then keeps no order between
    them (docs/failures.md, Signals); the trials had given 130 at random on a busy machine."""
    import os
    import subprocess
    import time
    from pathlib import Path

    import numpy as np

    import auvtrack
    from auvtrack.trajectories import StationKeeping

    veh = auvtrack.load_vehicle("bluerov2_heavy")
    ctrl = auvtrack.GeometricController(veh, auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    auvtrack.simulate(veh, ctrl, StationKeeping(np.zeros(3)), auvtrack.VehicleState.make(p_n=[0.5, 0, 0]),
                      2.0).save(tmp_path / "r.nc")
    src = str(Path(auvtrack.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=src, MPLBACKEND="Agg")
    cmd = [sys.executable, "-m", "auvtrack", "plot", str(tmp_path / "r.nc"), "-o", str(tmp_path / "p.png")]
    t0 = time.monotonic()
    subprocess.run(cmd, env=env, capture_output=True, timeout=120, check=True)
    whole = time.monotonic() - t0  # the trials spread over this machine's own plot time
    codes = []
    for frac in (0.35, 0.45, 0.55, 0.65, 0.75, 0.85):
        p = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True)
        try:
            p.wait(timeout=frac * whole)
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGTERM)
            assert _delivered(p.pid, signal.SIGTERM)
            time.sleep(0.001)
            if p.poll() is None:
                os.kill(p.pid, signal.SIGINT)  # both now wait for Python's handlers
        err = p.communicate(timeout=60)[1]
        codes.append(p.returncode)
        assert "Traceback" not in err, err
    assert set(codes) <= {0, 143} and 143 in codes, codes
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".")]


_TRACE_SIGNAL = r'''
import os, signal, sys
from auvtrack import cli
sig = getattr(signal, "SIG" + os.environ["WHICH"])
code = cli._main_with_handlers.__code__
lines = open(code.co_filename).read().splitlines()
start = next(i + 1 for i in range(code.co_firstlineno, len(lines)) if lines[i - 1].strip() == "finally:")
target = start + int(os.environ["AFTER"])  # the signal at this line of the finally, or the first after
sent = []
def tracer(frame, event, arg):
    if frame.f_code is not code:
        return None
    def local(frame, event, arg):
        if event == "line" and not sent and frame.f_lineno >= target:
            sent.append(frame.f_lineno); os.kill(os.getpid(), sig)
        return local
    return local
sys.settrace(tracer)
cli.console_main(["vehicles"])
'''


@pytest.mark.parametrize("which", ["INT", "TERM"])
@pytest.mark.parametrize("after", [-1, 0, 1, 2, 3, 4])
def test_a_signal_as_the_command_returns_is_no_traceback(which, after):
    """The tenth fuzz run: a signal in ``main``'s ``finally``, once ``_main`` had returned,
    while it restored the handlers one at a time (``raise_for_signal`` still on the other),
    escaped as a traceback (-2, or exit 1 with ``Terminated: 15``). Sent at each line of
    that ``finally`` (and just before it): exit 0 or 130 / 143, no traceback."""
    import os
    import subprocess
    from pathlib import Path

    import auvtrack

    env = dict(os.environ, PYTHONPATH=str(Path(auvtrack.__file__).resolve().parents[1]), MPLBACKEND="Agg",
               WHICH=which, AFTER=str(after))
    r = subprocess.run([sys.executable, "-c", _TRACE_SIGNAL], env=env, capture_output=True, text=True, timeout=120,
                       preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode in (0, 130 if which == "INT" else 143), (r.returncode, r.stderr)


_STORE_SIGNAL = r'''
import os, signal, sys, threading
import zarr
from auvtrack import cli
orig = zarr.open_group
def wrapped(*a, **k):  # a SIGINT a few ms into zarr's store creation (its own thread writes the metadata)
    if not getattr(wrapped, "done", False):
        wrapped.done = True
        threading.Timer(float(os.environ["D"]), os.kill, (os.getpid(), signal.SIGINT)).start()
    return orig(*a, **k)
zarr.open_group = wrapped
cli.console_main(sys.argv[1:])
'''


@pytest.mark.parametrize("delay_ms", [0.0, 0.5, 1.5, 2.5, 3.5])
def test_a_sigint_while_a_sweep_creates_its_store_leaves_no_folder(tmp_path, delay_ms):
    """The thirteenth fuzz run: the creation folder ``.NAME.zarr.creating.PID`` had been left
    (zarr's thread wrote into it after it was removed; 6 of 8 trials), with zarr's exit-time
    traceback in some. The zarr calls now hold the signal: exit 130, one line, nothing left."""
    import os
    import subprocess
    from pathlib import Path

    import auvtrack
    from scenario_text import study_head

    study = tmp_path / "small.toml"
    study.write_text(study_head("small", 4, 1, 2) + '[base.simulation]\nduration = 0.2\ndt = 0.01\n'
                     'control_rate_hz = 100.0\n[base.actuators]\ntype = "ideal"\n')
    out = tmp_path / "out"
    out.mkdir()
    env = dict(os.environ, PYTHONPATH=str(Path(auvtrack.__file__).resolve().parents[1]), MPLBACKEND="Agg",
               D=str(delay_ms / 1000.0))
    r = subprocess.run([sys.executable, "-c", _STORE_SIGNAL, "sweep", str(study), "-o", str(out), "--scheduler",
                        "serial", "-q"], env=env, capture_output=True, text=True, timeout=120, cwd=str(out),
                       preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode in (0, 130), (r.returncode, r.stderr)
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
