"""A damaged study store: refused naming the store and the attribute / array / chunk (ResultFileError,
``auvtrack sweep`` exit 4), or, for a finished chunk whose file is missing or truncated, computed
again to the same numbers; never a traceback, never accepted as it is (issue 7, fuzz session 7)."""

from __future__ import annotations

import json
import shutil
import textwrap

import numpy as np
import pytest

from auvtrack.cli import main
from auvtrack.errors import ConfigError, ResultFileError
from auvtrack.studies import parse_study
from auvtrack.studies.runner import run_chunk, run_saddles, run_study
from auvtrack.studies.store import open_results

from scenario_text import study_head  # tests/scenario_text.py

STUDY = study_head("dmg", 4, 5, 2) + textwrap.dedent("""
    [base.simulation]
    duration = 1.0
    dt = 0.01
    record_dt = 0.05

    [base.actuators]
    type = "ideal"

    [[vary]]
    parameter = "initial.attitude"
    distribution = "haar"

    [saddles]
    duration = 1.0
""")


def _run(study, folder):
    return run_study(study, folder, scheduler="serial", progress=False)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """(study, a finished store of it, its V_final and saddle V_final)"""
    study = parse_study(STUDY)
    res = _run(study, tmp_path_factory.mktemp("ref"))
    return study, res.store, open_results(res.store)["V_final"].values, \
        open_results(res.store, group="saddles")["V_final"].values


@pytest.fixture
def store(finished, tmp_path):
    study, ref, _, _ = finished
    shutil.copytree(ref, tmp_path / ref.name)
    return tmp_path / ref.name


def _edit(store, file, key, value, sub=None):
    """Set (value ...: remove) ``key`` of a metadata table, in the file and in .zmetadata."""
    for path, entry in ((store / file, None), (store / ".zmetadata", file)):
        table = json.loads(path.read_text())
        t = table["metadata"][entry] if entry else table
        if value is ...:
            t.pop(key)
        else:
            t[key] = value
        path.write_text(json.dumps(table))


@pytest.mark.parametrize("file, key, value, says", [
    ("done/.zarray", "dtype", "<f8", "array 'done': .zarray: dtype = '<f8', expected '|i1'"),  # had: ValueError
    ("settling_time/.zarray", "compressor", None, "array 'settling_time': .zarray: compressor = None"),
    ("V_final/.zarray", "chunks", [1], "array 'V_final': .zarray: chunks = [1], expected [2]"),  # had: resumed
    ("V_final/.zarray", "dtype", "<f4", "array 'V_final': .zarray: dtype = '<f4', expected '<f8'"),
    ("V_final/.zarray", "fill_value", 0.0, "array 'V_final': .zarray: fill_value = 0.0, expected the string 'NaN'"),
    ("saddles/V_final/.zarray", "shape", [4], "array 'saddles/V_final': .zarray: shape = [4], expected [3]"),
])
def test_damaged_array_metadata_is_refused_naming_the_array(finished, store, file, key, value, says):
    study = finished[0]
    _edit(store, file, key, value)
    with pytest.raises(ResultFileError, match="the store is damaged") as info:
        _run(study, store.parent)
    assert says in str(info.value) and str(store) in str(info.value)
    with pytest.raises(ResultFileError) as info:
        open_results(store)
    assert says in str(info.value)


def test_a_zarray_that_differs_from_its_consolidated_copy_is_refused(finished, store):
    z = json.loads((store / "V_final" / ".zarray").read_text())
    (store / "V_final" / ".zarray").write_text(json.dumps({**z, "dtype": "<f4"}))  # the writer reads this one
    with pytest.raises(ResultFileError, match="array 'V_final': .zarray: dtype = '<f4'"):
        _run(finished[0], store.parent)
    (store / "V_final" / ".zarray").write_text(json.dumps(z))
    _edit(store, "V_final/.zarray", "dtype", "<f8")  # the same table again: accepted
    meta = json.loads((store / ".zmetadata").read_text())
    meta["metadata"]["V_final/.zarray"]["chunks"] = [1]  # xarray reads this one
    (store / ".zmetadata").write_text(json.dumps(meta))
    with pytest.raises(ResultFileError, match="array 'V_final': .zarray and its copy in .zmetadata differ"):
        open_results(store)


def test_an_empty_layout_is_exit_4(finished, store, capsys):
    (store / ".layout.json").write_text("{}")  # had: KeyError: ''
    argv = ["sweep", "x", "--out", str(store.parent), "--scheduler", "serial", "-q", "--no-figure"]
    (store.parent / "x.toml").write_text(STUDY)
    argv[1] = str(store.parent / "x.toml")
    assert main(argv) == 4
    err = capsys.readouterr().err
    assert "damaged .layout.json (no root group)" in err and "Traceback" not in err


def test_a_truncated_chunk_is_computed_again_to_the_same_numbers(finished, store):
    study, _, v_final, _ = finished
    (store / "V_final" / "1").write_bytes((store / "V_final" / "1").read_bytes()[:7])  # had: blosc RuntimeError
    with pytest.raises(ResultFileError, match=r"chunk file V_final/1 is damaged \(7 bytes, shorter than a Blosc"):
        open_results(store)
    with pytest.warns(UserWarning, match="chunk 1 is marked done but V_final/1 is damaged"):
        res = _run(study, store.parent)
    assert res.computed == 2 and res.resumed == 2
    assert np.array_equal(open_results(store)["V_final"].values.view(np.uint8), v_final.view(np.uint8))


def test_a_chunk_of_another_size_is_damaged():
    from auvtrack.studies.integrity import chunk_problem
    import numcodecs

    codec = numcodecs.Blosc(cname="lz4")
    blob = codec.encode(np.arange(4.0).tobytes())
    assert chunk_problem.__doc__
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "0"
        f.write_bytes(blob)
        assert chunk_problem(f, 32, codec) is None
        assert "expected 24" in chunk_problem(f, 24, codec)  # encodes 32 bytes, not 24
        f.write_bytes(blob + b"x")
        assert f"{len(blob) + 1} bytes, its Blosc header says {len(blob)}" in chunk_problem(f, 32, codec)
        zlib = numcodecs.Zlib()
        f.write_bytes(zlib.encode(np.arange(4.0).tobytes()))
        assert chunk_problem(f, 32, zlib) is None and "decodes to 32 bytes" in chunk_problem(f, 16, zlib)


def test_a_removed_saddle_chunk_is_computed_again(finished, store):
    study, _, _, sad = finished
    (store / "saddles" / "V_final" / "0").unlink()  # had: resumed, NaN kept
    with pytest.raises(ResultFileError, match="chunk file saddles/V_final/0 is missing"):
        open_results(store, group="saddles")
    with pytest.warns(UserWarning, match="the saddle runs are marked done but saddles/V_final/0 is missing"):
        res = _run(study, store.parent)
    assert res.computed == 0
    assert np.array_equal(open_results(store, group="saddles")["V_final"].values.view(np.uint8), sad.view(np.uint8))


def test_a_chunk_file_that_is_a_folder_is_named_and_nothing_is_rewritten(finished, store):
    study = finished[0]
    (store / ".progress" / "chunk-000001.done").unlink()  # chunk 1 to compute again ...
    (store / "V_final" / "1").unlink()
    (store / "V_final" / "1").mkdir()  # ... onto a folder
    before = {p.name: p.stat().st_mtime_ns for p in store.glob("*/1")}
    with pytest.raises(ResultFileError) as info:
        _run(study, store.parent)
    msg = str(info.value)
    assert "chunk file V_final/1 is a folder" in msg and ".tmp" not in msg and str(store) in msg
    assert {p.name: p.stat().st_mtime_ns for p in store.glob("*/1")} == before  # no array rewritten


def test_the_writer_checks_every_destination_before_moving_a_file(finished, store):
    from auvtrack.studies.store import StudyStore

    st = StudyStore(store)
    (store / "V_initial" / "1").unlink()
    (store / "V_initial" / "1").mkdir()
    before = (store / "V_final" / "1").read_bytes()
    with pytest.raises(ResultFileError, match=r"chunk file V_initial/1 is a folder; nothing of chunk-000001"):
        st.write("chunk-000001", "", 2, {"V_final": np.zeros(2), "V_initial": np.zeros(2)})
    assert (store / "V_final" / "1").read_bytes() == before


def _set_attr(store, key, value):
    _edit(store, ".zattrs", key, value)


def test_attributes_contradicting_the_fingerprint_are_damage(finished, store):
    study = finished[0]
    _set_attr(store, "study_fingerprint", "0" * 16)  # had: exit 2 "--chunk-size: 2, but ... chunk_size 2"
    with pytest.raises(ResultFileError, match="attribute study_fingerprint = '0000000000000000' contradicts"):
        _run(study, store.parent)
    _set_attr(store, "study_fingerprint", ...)
    with pytest.raises(ResultFileError, match="attribute study_fingerprint is missing"):
        _run(study, store.parent)
    with pytest.raises(ResultFileError, match="attribute study_fingerprint is missing"):
        open_results(store)
    _set_attr(store, "study_fingerprint", study.fingerprint())
    assert _run(study, store.parent).resumed == 4  # repaired: resumed
    with pytest.raises(ConfigError) as info:  # the user's chunk size did change: exit 2, and says so
        run_study(study, store.parent, chunk_size=1, scheduler="serial", progress=False)
    assert "chunk_size: 1, but the store" in str(info.value) and "with chunk_size 2;" in str(info.value)


@pytest.mark.parametrize("key, value, says", [
    ("seed", 1, "attribute seed = 1 contradicts study_toml (seed = 5)"),  # had: resumed, exit 0
    ("runs", 8, "attribute runs = 8 contradicts .layout.json (4 runs)"),
    ("chunk_size", 4, "attribute chunk_size = 4 contradicts .layout.json (2 runs per chunk)"),
    ("study_name", "other", "attribute study_name = 'other' contradicts study_toml"),
    ("position_tolerance", 0.5, "attribute position_tolerance = 0.5 contradicts study_toml"),
    ("position_tolerance", "nan", "attribute position_tolerance = 'nan': expected a finite number > 0"),
    ("runs", "80", "attribute runs = '80': expected an integer"),
])
def test_contradicting_attributes_are_refused_naming_them(finished, store, key, value, says):
    _set_attr(store, key, value)
    with pytest.raises(ResultFileError) as info:
        _run(finished[0], store.parent)
    assert says in str(info.value)
    with pytest.raises(ResultFileError) as info:
        open_results(store)
    assert says in str(info.value)


def test_an_attribute_the_fingerprint_vouches_for_is_checked_against_the_study(finished, store):
    _set_attr(store, "study_toml", "")  # no text to compare with (a study from a dict)
    _set_attr(store, "seed", 6)
    open_results(store)  # nothing says the seed is wrong here
    with pytest.raises(ResultFileError, match="attribute seed = 6 contradicts its study_fingerprint"):
        _run(finished[0], store.parent)  # the study, whose fingerprint the store has, says 5


def test_a_store_without_its_format_is_not_read(store):
    _set_attr(store, "auvtrack_study_format", ...)  # had: open_results opened it
    with pytest.raises(ResultFileError, match="no attribute auvtrack_study_format"):
        open_results(store)
    _set_attr(store, "auvtrack_study_format", 9)
    with pytest.raises(ResultFileError, match=r"auvtrack_study_format = 9 \(a newer auvtrack\?\)"):
        open_results(store)


def test_library_calls_with_bad_arguments_raise_auvtrack_errors(finished):
    study, ref, _, _ = finished
    with pytest.raises(ConfigError, match="run_saddles: study: expected a Study"):
        run_saddles(None)  # had: AttributeError
    with pytest.raises(ConfigError, match=r"run_chunk: study.base: expected a table .* got 'x'"):
        run_chunk(study.model_copy(update={"base": "x"}), 0, 1)  # model_copy skips validation
    with pytest.raises(ConfigError, match=r"run_saddles: study: has no \[saddles\]"):
        run_saddles(study.model_copy(update={"saddles": None}))
    with pytest.raises(ConfigError, match=r"group: expected None or one of \('saddles',\), got array"):
        open_results(ref, group=np.ones(2))  # had: "truth value ... is ambiguous"
    res = run_study(study, ref.parent, scheduler="serial", progress=False)
    with pytest.raises(ConfigError, match="group: expected None or one of"):
        res.dataset(group=np.ones(2))


@pytest.mark.parametrize("name", [".zattrs", ".layout.json", ".zmetadata"])
def test_a_store_metadata_file_nested_too_deep_or_a_device_is_refused(store, name):
    """Sixteenth fuzz run: a bare RecursionError, and a link to /dev/zero read until the memory
    ran out (.zattrs must be a file to be a store at all: its link is refused as no store)."""
    (store / name).write_text("[" * 200_000 + "]" * 200_000)
    with pytest.raises(ResultFileError, match="nested too deeply"):
        open_results(store)
    (store / name).unlink()
    (store / name).symlink_to("/dev/zero")
    with pytest.raises(ResultFileError, match="not a regular file" if name != ".zattrs" else "no .zattrs"):
        open_results(store)


def test_an_oversized_chunk_file_is_refused_unread(store):
    """A 2 GB sparse chunk had been read whole (2 GB of memory) before it was refused."""
    chunk = store / "V_final" / "0"
    assert chunk.is_file()
    with open(chunk, "r+b") as fh:
        fh.truncate(1 << 30)  # sparse: no disk used
    with pytest.raises(ResultFileError, match="more than any encoding"):
        open_results(store)
