"""The ``auvtrack`` program ends without the interpreter's teardown (cli.exit_without_teardown)
and loses nothing by it: exit codes, piped output, atexit handlers, a running non-daemon
thread, and the switch that turns it off."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import auvtrack

SRC = str(Path(auvtrack.__file__).resolve().parents[1])

_CHILD = r"""
import atexit, sys, threading, time
from pathlib import Path
out = Path(sys.argv[1])
atexit.register(lambda: (out / "atexit").write_text("ran"))
if sys.argv[2] == "thread":
    def late():
        time.sleep(0.3)
        (out / "thread").write_text("joined")
    threading.Thread(target=late).start()  # not a daemon: an ordinary exit waits for it
if sys.argv[2] == "teardown":  # a signal in the interpreter's teardown, after its signal handlers are reset
    import os, signal
    class Late:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)
    late_object = Late()  # a global of __main__: destroyed with the modules, the last step of the teardown
    threading.Thread(target=time.sleep, args=(0.3,)).start()  # a non-daemon thread: the ordinary exit
if sys.argv[2].startswith("signal"):  # a signal while the exit waits for a thread (a sweep's pool)
    import os, signal
    def late():
        for _ in range(6000):  # until the command has returned and the exit waits for this thread
            if "exit_without_teardown" in getattr(signal.getsignal(signal.SIGTERM), "__qualname__", ""):
                break
            time.sleep(0.01)
        os.kill(os.getpid(), getattr(signal, sys.argv[2][6:]))
        time.sleep(60)
    threading.Thread(target=late).start()
print("x" * 100, end="")  # stays in the pipe's block buffer until an exit flushes it
from auvtrack.cli import console_main
console_main(sys.argv[3:])
"""


def _child(tmp_path, mode, *argv, env=None):
    env = dict(os.environ if env is None else env, PYTHONPATH=SRC)
    env.pop("PYTHONUNBUFFERED", None)  # block-buffered output, as in a pipe by default
    return subprocess.run([sys.executable, "-c", _CHILD, str(tmp_path), mode, *argv], capture_output=True,
                          text=True, env=env, timeout=300)


@pytest.mark.parametrize("argv, code", [(["vehicles"], 0), (["run", "no_such_file.toml"], 4),
                                        (["run", "--no-such-option"], 2)])
def test_exit_code_output_and_atexit_handlers_survive_the_fast_exit(tmp_path, argv, code):
    r = _child(tmp_path, "plain", *argv)
    assert r.returncode == code, r.stderr
    assert r.stdout.startswith("x" * 100)  # flushed
    if argv == ["vehicles"]:
        assert "bluerov2_heavy" in r.stdout  # the command's own output, after ours
    assert (tmp_path / "atexit").read_text() == "ran"


def test_a_running_thread_gets_the_ordinary_exit(tmp_path):
    r = _child(tmp_path, "thread", "vehicles")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "thread").read_text() == "joined"  # os._exit would have killed it
    assert (tmp_path / "atexit").read_text() == "ran"


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_a_signal_while_the_exit_waits_for_a_thread_ends_it_with_the_commands_code(tmp_path, sig):
    """main() has restored Python's handlers when the ordinary exit waits for a thread: a
    SIGTERM had ended the process -15, a SIGINT had raised KeyboardInterrupt in the wait
    (eighth fuzz run: `auvtrack sweep` leaves thread pools). Now: the command's code, at once."""
    import time

    t0 = time.monotonic()
    r = _child(tmp_path, "signal" + sig, "vehicles")
    assert r.returncode == 0 and "Traceback" not in r.stderr, (r.returncode, r.stderr)
    assert "bluerov2_heavy" in r.stdout and time.monotonic() - t0 < 40  # not the thread's 60 s


def test_a_signal_in_the_interpreters_teardown_changes_nothing(tmp_path):
    """The teardown of an ordinary exit resets Python-level handlers to SIG_DFL: a SIGTERM
    there had ended a finished sweep -15 (ninth fuzz run). The handlers are SIG_IGN by then."""
    r = _child(tmp_path, "teardown", "vehicles")
    assert r.returncode == 0 and "Traceback" not in r.stderr, (r.returncode, r.stderr)
    assert (tmp_path / "atexit").read_text() == "ran"


def test_the_switch_and_python_m(tmp_path):
    env = dict(os.environ, AUVTRACK_FAST_EXIT="0")
    r = _child(tmp_path, "plain", "run", "no_such_file.toml", env=env)
    assert r.returncode == 4 and "does not exist" in r.stderr
    r = subprocess.run([sys.executable, "-m", "auvtrack", "run", str(tmp_path / "missing.toml")],
                       capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=SRC), timeout=300)
    assert r.returncode == 4 and "missing.toml" in r.stderr and "Traceback" not in r.stderr


def test_the_console_script_points_at_console_main():
    import tomllib

    project = tomllib.loads((Path(SRC).parent / "pyproject.toml").read_text())
    assert project["project"]["scripts"]["auvtrack"] == "auvtrack.console:console_main"  # -> cli.console_main
    from auvtrack import console

    assert "from .cli import console_main" in Path(console.__file__).read_text()
