"""Releasing LLVM's resident pages once the compiled loop is loaded (kernels/residency.py,
issue 7 item 14: a long run's peak memory): the pages leave the resident set, the loop's
numbers do not change, numba still compiles afterwards, and ``auvtrack run`` releases them
once, after its first piece."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import auvtrack
from auvtrack.kernels import residency

SRC = str(Path(auvtrack.__file__).resolve().parents[1])

_CHILD = r"""
import json, sys
import numpy as np
from auvtrack import kernels
from auvtrack.kernels import residency
from auvtrack.sim.scenario import bundled_scenario_path, parse_scenario

def llvm_resident(field="Private_Clean:"):
    # resident bytes of LLVM's mappings that no other process maps (pages another process
    # uses, e.g. the test runner's own numba, are left alone by MADV_PAGEOUT)
    total, mine = 0, False
    with open("/proc/self/smaps") as f:
        for line in f:
            p = line.split()
            if "-" in p[0] and not p[0].endswith(":"):
                mine = len(p) >= 6 and residency.COMPILER_LIBRARY in p[5]
            elif mine and p[0] == field:
                total += int(p[1]) * 1024
    return total

assert kernels.available()
text = bundled_scenario_path("helix_default").read_text().replace("duration = 60.0", "duration = 2.0")
sc = parse_scenario(text, "short.toml")
first = kernels.run_scenario_compiled(sc)
before = llvm_resident()
released = residency.release_compiler_pages()
after = llvm_resident()
again = kernels.run_scenario_compiled(sc)
same = all(np.array_equal(first.arrays[k], again.arrays[k], equal_nan=True) for k in first.arrays)
import numba
square = numba.njit(lambda x: x * x)  # LLVM still compiles, its pages read back from the file
print(json.dumps(dict(before=before, after=after, released=released, same=same, square=square(3.0),
                      mappings=len(residency.library_mappings()))))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="MADV_PAGEOUT and /proc are Linux's")
def test_llvm_pages_leave_the_resident_set_and_the_numbers_stay(compiled_kernels):
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.splitlines()[-1])
    assert got["mappings"] > 0  # numba's LLVM is a shared library mapped into the process
    assert got["same"]  # bit for bit the run before the release
    assert got["square"] == 9.0
    if got["before"] < 4 * 2**20:  # (pytest-xdist: the other workers' numba maps the same pages)
        pytest.skip("LLVM's pages are shared with other processes here: none is this process's alone to release")
    if got["released"] == 0:
        pytest.skip(f"this kernel ({os.uname().release}) does not reclaim on MADV_PAGEOUT")
    assert got["after"] < 0.25 * got["before"], got  # ~70 MiB private once the loop is loaded, when alone
    assert got["released"] > 0.9 * (got["before"] - got["after"]), got  # the process's RSS fell with it


def test_release_after_first_releases_once_after_the_first_piece(monkeypatch):
    calls = []
    monkeypatch.setattr(residency, "release_compiler_pages", lambda: calls.append(len(seen)) or 0)
    seen = []

    def pieces():
        for i in range(3):
            seen.append(i)
            yield i

    assert list(residency.release_after_first(pieces())) == [0, 1, 2]
    assert calls == [1]  # once, after the first piece was computed, before the second
    calls.clear()
    assert list(residency.release_after_first(iter(()))) == [] and calls == []


def test_auvtrack_run_releases_the_pages_of_a_compiled_run(compiled_kernels, tmp_path, monkeypatch,
                                                           minimal_scenario):
    from auvtrack import cli

    sc = tmp_path / "t.toml"
    sc.write_text(minimal_scenario)
    calls = []
    monkeypatch.setattr(residency, "release_compiler_pages", lambda: calls.append(1) or 0)
    monkeypatch.setenv("AUVTRACK_FIGURE_PROCESS", "0")
    assert cli.main(["run", str(sc), "-q", "--no-figure", "-o", str(tmp_path)]) == 0
    assert calls == [1]
    calls.clear()
    assert cli.main(["run", str(sc), "-q", "--no-figure", "-o", str(tmp_path), "--engine", "reference"]) == 0
    assert calls == []  # no numba loop, nothing to release


def test_without_proc_or_linux_nothing_happens(monkeypatch):
    monkeypatch.setattr(residency.sys, "platform", "darwin")
    assert residency.release_compiler_pages() == 0
