"""Bad values anywhere in a scenario give a ConfigError (or a run that ends with a status),
never a bare traceback: every leaf of the bundled scenarios is replaced by bad values."""

import copy
import random
import tomllib
import warnings

import pytest

from auvtrack.errors import AuvtrackError
from auvtrack.sim.scenario import bundled_scenario_path, run_scenario, scenario_from_dict

BAD = [float("nan"), float("inf"), -1.0, 0.0, "x", [1.0], [[1, 2], [3]], True, 1e300, [], {"a": 1}]


def leaves(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from leaves(v, prefix + (k,))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for i, e in enumerate(v):
                yield from leaves(e, prefix + (k, i))
        else:
            yield prefix + (k,)


def cases(names, n, seed):
    out = []
    for name in names:
        data = tomllib.loads(bundled_scenario_path(name).read_text())
        out += [(name, data, p, bad) for p in leaves(data) for bad in BAD]
    random.Random(seed).shuffle(out)
    return out[:n]


@pytest.mark.parametrize("name, data, path, bad", cases(
    ["helix_default", "gauss_markov_observer", "internal_model_rejection", "sheared_current_tether",
     "thrust_schedule", "csv_track"], 160, 11))
def test_bad_value_is_a_config_error_or_a_finished_run(name, data, path, bad):
    d = copy.deepcopy(data)
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = bad
    if path != ("simulation", "duration"):
        d["simulation"]["duration"] = 0.1
    d["simulation"].pop("record_dt", None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            res = run_scenario(scenario_from_dict(d, name))
        except AuvtrackError as exc:
            assert str(exc)  # a message, naming the section
            return
    assert res.status in ("completed", "diverged")


# -- the CLI against bad files: encodings, formats, paths, types, huge and deep inputs -------------
# Each case builds a folder and the argv; the run must exit 0, 2, 3 or 4 without a traceback,
# a case with names must fail and its message name the key or the file, and a failed run
# leaves no output or temporary file.

import os  # noqa: E402

from auvtrack.cli import main  # noqa: E402

from scenario_text import station_keeping_text  # noqa: E402  (tests/scenario_text.py)

CLI_BASE = station_keeping_text(0.1, name="f", description="fuzz", initial=None)
CSV_TRAJ = 'type = "csv"\nfile = "{f}"'
TRACK = "t,x,y,z,qw,qx,qy,qz\n" + "".join(f"{0.5 * i},{0.1 * i},0,2,1,0,0,0\n" for i in range(6))
PROFILE = "depth,north,east,down\n0,0.1,0,0\n10,0.2,0,0\n"


def _with_traj(traj: str) -> str:
    return CLI_BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', traj)


def _encoding_cases():
    text = CLI_BASE.replace("fuzz", "caf\u00e9 \u00e0 la mer")
    yield "latin-1 scenario", {"s.toml": text.encode("latin-1")}, ["s.toml"], []
    yield "utf-16 scenario", {"s.toml": text.encode("utf-16")}, ["s.toml"], []
    yield "utf-8 BOM scenario", {"s.toml": text.encode("utf-8-sig")}, [], []
    yield "random bytes", {"s.toml": random.Random(5).randbytes(4000)}, ["s.toml"], []
    yield "NUL bytes", {"s.toml": CLI_BASE.encode() + b"\x00\x00"}, ["s.toml"], []
    yield "cp1252 track", {"s.toml": _with_traj(CSV_TRAJ.format(f="tr.csv")).encode(),
                           "tr.csv": ("# \u20ac\n" + TRACK).encode("cp1252")}, ["tr.csv"], []
    yield "utf-16 vehicle", {"s.toml": ('[vehicle]\nname = "v.toml"\n' + CLI_BASE).encode(),
                             "v.toml": "[parameters]\n".encode("utf-16")}, ["v.toml"], []
    yield "latin-1 profile", {"s.toml": (CLI_BASE + '[current]\ntype = "depth_profile"\nfile = "p.csv"\n').encode(),
                              "p.csv": ("# \u00e9\n" + PROFILE).encode("latin-1")}, ["p.csv"], []


def _format_cases():
    for suffix, ok in ((".xyz", False), (".txt", False), (".nc", False), ("", False), (".svg", True)):
        yield f"figure {suffix or 'no suffix'}", {"s.toml": CLI_BASE.encode()}, [] if ok else ["fig"], \
            ["--figure", "{d}/fig" + suffix]
    yield "figure = results", {"s.toml": CLI_BASE.encode()}, ["r.nc"], ["--figure", "{d}/r.nc", "--results", "{d}/r.nc"]
    yield "scenario figure = results", {"s.toml": (CLI_BASE + '[output]\nresults = "x.png"\nfigure = "x.png"\n').encode()}, \
        ["x.png"], []


def _path_cases():
    yield "missing scenario", {}, ["nope.toml"], ["{d}/nope.toml"]
    yield "scenario is a folder", {"sub/": None}, ["sub"], ["{d}/sub"]
    yield "scenario is a FIFO", {"fifo": "fifo"}, ["fifo"], ["{d}/fifo"]
    yield "scenario is a device", {}, ["/dev/null"], ["/dev/null"]
    for f in ("mydata/example_track.csv", "../nope.csv", "", "sub", "/dev/null", "helix.toml"):
        yield f"track {f!r}", {"s.toml": _with_traj(CSV_TRAJ.format(f=f)).encode(), "sub/": None}, \
            ["trajectory.file"], []
    for v in ("vehicles/helix.toml", "helix.toml", "sub/x.toml", "example_track.csv"):
        yield f"vehicle {v!r}", {"s.toml": (f'[vehicle]\nname = "{v}"\n' + CLI_BASE).encode(), "sub/": None}, \
            ["vehicle"], []
    yield "results folder missing", {"s.toml": CLI_BASE.encode()}, ["missing"], ["--results", "{d}/missing/r.nc"]
    yield "-o is a file", {"s.toml": CLI_BASE.encode(), "afile": b""}, ["afile"], ["-o", "{d}/afile"]


def _type_cases():
    for old, new, key in (("duration = 0.1", "duration = true", "simulation.duration"),
                          ("duration = 0.1", 'duration = "1.0"', "simulation.duration"),
                          ("duration = 0.1", "duration = [0.1]", "simulation.duration"),
                          ("duration = 0.1", "duration = 0.1\nrecord_dt = true", "simulation.record_dt"),
                          ("duration = 0.1", "duration = 0.1\ndt = \"0.01\"", "simulation.dt"),
                          ("L_omega = 1.5", "L_omega = false", "controller.L_omega"),
                          ("K = [1.0, 1.5, 2.0]", 'K = ["1", 1.5, 2.0]', "controller.K"),
                          ('name = "f"', "name = 1", "scenario.name"),
                          ('position = [0.0, 0.0, 2.0]', 'position = [0.0, 0.0, 2.0]\nattitude_rpy_deg = [0, "0", 0]',
                           "trajectory.attitude_rpy_deg")):
        yield f"type {new!r}", {"s.toml": CLI_BASE.replace(old, new, 1).encode()}, [key], []
    yield "clockwise yes", {"s.toml": _with_traj('type = "circle"\nradius = 2.0\nspeed = 0.2\nclockwise = "yes"').encode()}, \
        ["trajectory.clockwise"], []
    yield "seed 1.5", {"s.toml": (CLI_BASE + "[noise]\nseed = 1.5\n").encode()}, ["noise.seed"], []


def _huge_cases():
    yield "2 MB of comments", {"s.toml": (CLI_BASE + "#" * 99 + "\n") .encode() * 1 + b"#" * (2 << 20)}, ["s.toml"], []
    yield "1000 nested arrays", {"s.toml": (CLI_BASE + "x = " + "[" * 1000 + "]" * 1000 + "\n").encode()}, ["s.toml"], []
    yield "200 nested tables", {"s.toml": (CLI_BASE + "x = " + "{a = " * 200 + "1" + "}" * 200 + "\n").encode()}, \
        ["s.toml"], []
    yield "100001-row track", {"s.toml": _with_traj(CSV_TRAJ.format(f="big.csv")).encode(),
                               "big.csv": ("t,x,y,z,qw,qx,qy,qz\n" + "0,0,0,2,1,0,0,0\n" * 100_001).encode()}, \
        ["big.csv"], []
    yield "huge number", {"s.toml": CLI_BASE.replace("duration = 0.1", "duration = 1" + "0" * 400).encode()}, \
        ["simulation.duration"], []


def _nonsense_cases():
    """Values that ran and meant nothing, or failed with the wrong name (session 6)."""
    yield "1 MHz disturbance", {"s.toml": (CLI_BASE + '[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [5.0, 0, 0]'
                                           '\nfrequency_hz = 1e6\n').encode()}, ["disturbance[0].frequency_hz"], []
    yield "flip in 1 us", {"s.toml": _with_traj('type = "flip"\nduration = 1e-6').encode()}, ["trajectory.duration"], []
    yield "attitude 1e308 deg", {"s.toml": CLI_BASE.replace("[simulation]", "[initial]\nattitude_rpy_deg = [1e308, 0, 0]"
                                                            "\n[simulation]").encode()}, ["initial.attitude_rpy_deg"], []
    yield "results empty", {"s.toml": (CLI_BASE + '[output]\nresults = ""\n').encode()}, ["output.results"], []
    yield "allocation, ideal", {"s.toml": (CLI_BASE + '[actuators]\ntype = "ideal"\nforce_weight = 2.0\n').encode()}, \
        ["actuators.force_weight"], []
    yield "segments t = 0.1", {"s.toml": _with_traj('type = "thrust_schedule"\n[[trajectory.segments]]\nt = 0.1')
                               .encode()}, ["trajectory.segments[0].t"], []
    yield "speed 1e308", {"s.toml": _with_traj('type = "line"\nspeed = 1e308').encode()}, ["trajectory.speed"], []
    yield "position 1e308", {"s.toml": CLI_BASE.replace("position = [0.0, 0.0, 2.0]", "position = [1e308, 0.0, 2.0]")
                             .encode()}, ["trajectory.position"], []
    yield "rate 1e308 deg/s", {"s.toml": CLI_BASE.replace("[simulation]", "[initial]\nangular_velocity_deg_s = "
                                                          "[1e308, 0, 0]\n[simulation]").encode()},\
        ["initial.angular_velocity_deg_s"], []
    yield "bound below the wrench", {"s.toml": (CLI_BASE + '[[disturbance]]\ntype = "constant"\nforce = [10.0, 0, 0]\n'
                                                'max_force = 1.0\n').encode()}, ["max_force"], []
    yield "noise seed only", {"s.toml": (CLI_BASE + "[noise]\nseed = 3\n").encode()}, ["noise"], []
    yield "mismatch seed only", {"s.toml": (CLI_BASE + "[mismatch]\nseed = 3\n").encode()}, ["mismatch"], []
    yield "results r.nc/", {"s.toml": CLI_BASE.encode()}, ["trailing slash"], ["--results", "{d}/r.nc/"]
    yield "100 KB track name", {"s.toml": _with_traj(CSV_TRAJ.format(f="x" * 100_000 + ".csv")).encode()}, \
        ["trajectory.file"], []
    yield "100 KB results name", {"s.toml": (CLI_BASE + f'[output]\nresults = "{"x" * 100_000}.nc"\n').encode()}, \
        ["at most 255 bytes"], []
    yield "figure and no figure", {"s.toml": CLI_BASE.encode()}, ["--no-figure"], ["--figure", "{d}/f.png", "--no-figure"]
    yield "scenario/", {"s.toml": CLI_BASE.encode()}, ["trailing slash"], ["{d}/../s.toml/"]
    yield "results not UTF-8", {"s.toml": CLI_BASE.encode()}, ["UTF-8"], ["--results", "{d}/\udcff.nc"]


CLI_CASES = [c for gen in (_encoding_cases, _format_cases, _path_cases, _type_cases, _huge_cases, _nonsense_cases)
             for c in gen()]


@pytest.mark.parametrize("label, files, names, extra", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_fuzz_bad_files(tmp_path, capsys, label, files, names, extra):
    for rel, content in files.items():
        p = tmp_path / rel.rstrip("/")
        if rel.endswith("/"):
            p.mkdir()
        elif content == "fifo":
            os.mkfifo(p)
        else:
            p.write_bytes(content)
    out = tmp_path / "out"
    out.mkdir()
    before = sorted(os.listdir(tmp_path))
    extra = [a.format(d=out) for a in extra]
    scenario = [] if extra and not extra[0].startswith("-") else [str(tmp_path / "s.toml")]
    argv = ["run", *scenario, *extra, "-q"] + ([] if "-o" in extra else ["-o", str(out)])
    argv = [a.replace(str(out) + "/afile", str(tmp_path / "afile")) for a in argv]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # none may reach the user
        code = main(argv)
    cap = capsys.readouterr()
    assert code in {0, 2, 3, 4}, cap.err
    assert "Traceback" not in cap.err
    assert (code != 0) == bool(names), (code, cap.err)  # a case naming a key or file must fail
    if code != 0:
        assert any(n in cap.err for n in names), (names, cap.err)
        assert sorted(os.listdir(tmp_path)) == before
        assert os.listdir(out) == [], os.listdir(out)  # no output, no temporary file
    else:
        assert not [n for n in os.listdir(out) if n.startswith(".")]
