"""``auvtrack report``: the quick report end to end (every promised file, a self-contained
HTML file, sections that quote the numbers they computed and that show the mathematics),
output-folder checks before any computation, and interruption leaving nothing behind."""

from __future__ import annotations

import base64
import contextlib
import csv
import html
import io
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("zarr")

from auvtrack.cli import main  # noqa: E402
from auvtrack.report import MARKER, REPORT_FILE, SECTIONS, write_report  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

FIGURES = ["lemma1_great_circles", "theorem1_lyapunov", "theorem1_residual", "almost_global_map",
           "almost_global_settling", "almost_global_saddles", "printed_forms", "section5_errors",
           "section5_internal_model", "actuators_limits", "actuators_bounded_tracking", "rivals_compare_flip",
           "rivals_compare_pitch90", "rivals_compare_current", "survey"]
TABLES = ["lemma1_critical_points", "theorem1", "almost_global_cells", "almost_global_saddles", "printed_forms",
          "section5", "actuators", "rivals", "survey", "numbers"]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """``auvtrack report --quick --out DIR`` once, in this process: (DIR, exit code, stderr, seconds)."""
    out = tmp_path_factory.mktemp("report") / "quick"
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(err):
        code = main(["report", "--quick", "--out", str(out)])
    return out, code, err.getvalue(), time.perf_counter() - t0


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _section_html(text: str, key: str) -> str:
    m = re.search(rf'<section id="{key}">(.*?)</section>', text, flags=re.S)
    assert m, f"section {key} missing"
    return m.group(1)


def test_quick_report_writes_every_promised_file(quick):
    out, code, err, seconds = quick
    assert code == 0, err[-3000:]
    for name in FIGURES:
        png, pdf = (out / f"{name}.png").read_bytes(), (out / f"{name}.pdf").read_bytes()
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 5000, name
        assert pdf.startswith(b"%PDF") and len(pdf) > 3000, name
    for name in TABLES:
        rows = _csv(out / f"{name}.csv")
        assert rows and all(any(v for v in r.values()) for r in rows), name
    assert (out / MARKER).is_file()
    assert not list(out.parent.glob(".quick.*"))  # no temporary folder beside the report
    assert not (out / ".work").exists()  # the study's scratch store is gone
    for i, key in enumerate(SECTIONS, 1):
        assert re.search(rf"^report: \[{i}/{len(SECTIONS)}\] .* done \(\d+\.\d s, CPU \d+\.\d s\)$", err,
                         flags=re.M), key
    print(f"quick report: {seconds:.1f} s, load {os.getloadavg()}")


def test_html_is_self_contained(quick):
    out = quick[0]
    text = (out / REPORT_FILE).read_text(encoding="utf-8")
    assert "http" not in text.lower()  # no URL, even inside the base64 of the images
    assert "<script" not in text.lower() and "<link" not in text.lower() and "@import" not in text
    refs = re.findall(r'\b(?:src|href)\s*=\s*"([^"]*)"', text)
    assert refs and all(r.startswith("data:image/png;base64,") or r.startswith("#") for r in refs)
    assert not re.search(r'(?:src|href)\s*=\s*["\']?//', text)
    assert "url(" not in text
    # every figure is embedded, and the wrapped base64 decodes to exactly the PNG file
    imgs = re.findall(r'<figure id="fig-([^"]+)"><img alt="[^"]*" src="data:image/png;base64,([^"]*)"', text)
    assert sorted(n for n, _ in imgs) == sorted(FIGURES)
    for name, data in imgs:
        assert base64.b64decode("".join(data.split())) == (out / f"{name}.png").read_bytes(), name
    # a table of each CSV is shown
    for name in TABLES[:-1]:
        assert f"<code>{name}.csv</code>" in text


def test_sections_quote_the_numbers_they_computed(quick):
    out = quick[0]
    text = (out / REPORT_FILE).read_text(encoding="utf-8")
    rows = _csv(out / "numbers.csv")
    for key in SECTIONS:
        mine = [r for r in rows if r["section"] == key]
        assert len(mine) >= 3, key
        body = _section_html(text, key)
        finding = re.search(r'<p class="finding">(.*?)</p>', body, flags=re.S).group(1)
        for r in mine:
            assert html.escape(r["printed"], quote=False) in finding, (key, r["key"], r["printed"])
    # the quoted numbers are the tables' numbers
    num = {(r["section"], r["key"]): r for r in rows}
    s5 = {r["scenario"]: r for r in _csv(out / "section5.csv")}
    assert float(num["section5", "paper_offset"]["value"]) == float(s5["current_paper"]["final position error [m]"])
    assert float(num["section5", "paper_pred"]["value"]) == float(s5["current_paper"]["predicted offset [m]"])
    cells = _csv(out / "almost_global_cells.csv")
    assert int(float(num["almost_global", "runs"]["value"])) == sum(int(c["runs"]) for c in cells) == 300
    assert "Quick report (--quick)" in text and "300 runs" in text  # the reductions are stated


def test_lemma1_numbers_are_the_closed_form(quick):
    rows = _csv(quick[0] / "lemma1_critical_points.csv")
    assert [r["critical point"] for r in rows] == ["I", "diag(-1,-1,1)", "diag(-1,1,-1)", "diag(1,-1,-1)"]
    for i, r in enumerate(rows):
        assert int(r["index fd"]) == int(r["index closed"]) == i  # Morse indices 0, 1, 2, 3
        assert float(r["value"]) == pytest.approx(float(r["value closed form"]), abs=1e-12)
        assert float(r["|S(Q)|"]) == 0.0
        assert float(r["max |fd - closed|"]) < 1e-6
    landings = sum(int(r["Newton landings"]) for r in rows)
    assert landings == 100 and all(int(r["Newton landings"]) > 0 for r in rows)


def test_theorem1_and_printed_forms_show_the_identity_and_the_typos(quick):
    out = quick[0]
    t1 = _csv(out / "theorem1.csv")
    for r in t1:
        if r["actuation"].startswith("ideal"):
            assert float(r["residual / max diss"]) < 1e-9  # V' = -v'L v - w'L w to rounding
            assert float(r["max V increase / V(0)"]) < 1e-6
            assert r["status"] == "converged"
        else:  # saturating, lagging thrusters break the theorem's assumption
            assert float(r["residual / max diss"]) > 1e-3 and float(r["time saturated [%]"]) > 1.0
    pf = {(r["printed form"], r["law"].split()[0]): r for r in _csv(out / "printed_forms.csv")}
    for form in ("buoyancy", "morse_sign", "nu_r0_dot"):
        assert float(pf[form, "corrected"]["median residual / dissipation"]) < 1e-9
    assert float(pf["nu_r0_dot", "printed"]["median residual / dissipation"]) > 1e-3
    assert pf["morse_sign", "printed"]["nearest critical point"] == "diag(1,-1,-1)"  # the maximum of tr(K - KQ)
    assert float(pf["morse_sign", "printed"]["final attitude error [deg]"]) > 179.0
    num = {r["key"]: float(r["value"]) for r in _csv(out / "numbers.csv") if r["section"] == "printed"
           and r["key"] in ("buoy_offset", "buoy_pred")}
    assert num["buoy_offset"] == pytest.approx(num["buoy_pred"], rel=0.02)  # |W - 2B| / N


def test_section5_and_limits_show_what_the_errata_predict(quick):
    out = quick[0]
    s5 = {r["scenario"]: r for r in _csv(out / "section5.csv")}
    assert float(s5["internal_model_rejection"]["peak |phi~| [N]"]) < 1e-12  # b eta x eta = 0
    paper = float(s5["current_paper"]["final position error [m]"])
    assert paper == pytest.approx(float(s5["current_paper"]["predicted offset [m]"]), rel=0.05)
    assert float(s5["current_observer"]["final position error [m]"]) < 0.01 * paper
    assert float(s5["gauss_markov_observer"]["final position error [m]"]) < float(
        s5["gauss_markov_mismatch"]["final position error [m]"])
    act = {r["law, actuation"]: r for r in _csv(out / "actuators.csv")}
    assert float(act["quadratic potential, thrusters"]["time saturated [%]"]) > 1.0
    assert float(act["saturated potential, thrusters"]["time saturated [%]"]) == 0.0
    assert float(act["saturated potential, thrusters"]["peak demanded |force| [N]"]) < float(
        act["quadratic potential, ideal"]["peak demanded |force| [N]"])
    rivals = _csv(out / "rivals.csv")
    assert {r["controller"] for r in rivals} == {"geometric", "euler_pid", "quaternion", "sliding_mode", "open_loop"}
    assert len(rivals) == 15
    survey = {r["variant"]: r for r in _csv(out / "survey.csv")}
    assert float(survey["with current, momentum observer"]["final position error [m]"]) < float(
        survey["with current, no compensation"]["final position error [m]"])


# -- the output folder, checked before any computation ------------------------------------------------

@pytest.fixture
def no_compute(monkeypatch):
    """Fail the test if any section were computed."""
    import auvtrack.report.build as build

    def boom():
        raise AssertionError("a section was computed although the output folder is unusable")

    monkeypatch.setattr(build, "_sections", boom)


def _run(argv, capsys):
    code = main(argv)
    return code, capsys.readouterr().err


def test_out_is_a_file(tmp_path, capsys, no_compute):
    f = tmp_path / "report"
    f.write_text("not a folder")
    code, err = _run(["report", "--quick", "--out", str(f)], capsys)
    assert code == 4 and "is a file, expected a folder" in err
    assert f.read_text() == "not a folder" and sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_out_in_a_missing_folder(tmp_path, capsys, no_compute):
    code, err = _run(["report", "--out", str(tmp_path / "nope" / "report")], capsys)
    assert code == 4 and "does not exist" in err


def test_out_holding_other_files_is_refused(tmp_path, capsys, no_compute):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "thesis.tex").write_text("keep me")
    code, err = _run(["report", "--quick", "--out", str(d)], capsys)
    assert code == 4 and "is not an auvtrack report" in err and "thesis.tex" in err
    assert (d / "thesis.tex").read_text() == "keep me"


@pytest.mark.skipif(not Path("/sys").is_dir(), reason="needs /sys (read-only even for root)")
def test_out_in_an_unwritable_folder_sys(capsys, no_compute):
    code, err = _run(["report", "--out", "/sys/auvtrack-report"], capsys)
    assert code == 4 and "is not writable" in err


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes into read-only folders")
@pytest.mark.parametrize("which", ["parent", "itself"])
def test_out_in_an_unwritable_folder_chmod(tmp_path, capsys, no_compute, which):
    ro = tmp_path / "ro"
    ro.mkdir()
    target = ro / "report" if which == "parent" else ro
    ro.chmod(0o555)
    try:
        code, err = _run(["report", "--out", str(target)], capsys)
    finally:
        ro.chmod(0o755)
    assert code == 4 and "is not writable" in err


def test_a_previous_report_is_replaced_as_a_whole(tmp_path):
    out = tmp_path / "rep"
    lines: list[str] = []
    first = write_report(out, quick=True, log=lines.append, only=["lemma1"])
    assert first.files and (out / "lemma1_great_circles.pdf").is_file()
    (out / "stale.txt").write_text("from an older report")
    with (out / MARKER).open("a") as marker:  # a file the older report wrote (its marker lists it)
        marker.write("stale.txt\n")
    second = write_report(out, quick=True, log=lines.append, only=["lemma1"])
    assert not (out / "stale.txt").exists() and (out / MARKER).is_file()
    assert set(p.name for p in out.iterdir()) == set(second.files) | {MARKER}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no temporary or old folder left
    assert any(line.startswith("report: [1/1] Lemma 1 done") for line in lines)


# -- interruption ------------------------------------------------------------------------------------

@pytest.mark.parametrize("sig, code, previous", [(signal.SIGTERM, 143, False), (signal.SIGINT, 130, True)])
def test_interrupted_report_leaves_nothing_behind(tmp_path, sig, code, previous):
    out = tmp_path / "rep"
    if previous:  # an earlier report stays exactly as it was
        out.mkdir()
        (out / MARKER).write_text("x")
        (out / REPORT_FILE).write_text("old report")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "auvtrack", "report", "--quick", "--out", str(out)],
                            stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    seen = []
    try:
        for line in proc.stderr:  # wait until it computes
            seen.append(line)
            if "[2/" in line:
                break
        proc.send_signal(sig)
        rest = proc.communicate(timeout=120)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, "".join(seen) + rest
    assert ("interrupted" if sig == signal.SIGINT else "terminated") in rest
    assert sorted(p.name for p in tmp_path.iterdir()) == (["rep"] if previous else [])
    if previous:
        assert (out / REPORT_FILE).read_text() == "old report" and sorted(p.name for p in out.iterdir()) == sorted(
            [MARKER, REPORT_FILE])


def test_base64_wrapping_never_spells_a_url_and_decodes_exactly():
    """base64 may spell 'http' by chance; the wrapped form breaks it and decodes the same."""
    from auvtrack.report.document import _b64

    raw = base64.b64decode("AAAAhttpAAAAHTTPAAhtTpAA" * 40)
    assert "http" in base64.b64encode(raw).decode().lower()
    wrapped = _b64(raw)
    assert "http" not in wrapped.lower()
    assert max(len(line) for line in wrapped.splitlines()) <= 76
    assert base64.b64decode("".join(wrapped.split())) == raw
