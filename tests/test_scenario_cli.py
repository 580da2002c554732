"""Scenario files (validation that names the key) and the CLI end to end."""

import numpy as np
import pytest

from auvtrack.cli import EXIT_CONFIG, EXIT_IO, EXIT_OK, main
from auvtrack.errors import ConfigError
from auvtrack.geometry import rotation_angle
from auvtrack.sim.result import SimulationResult
from auvtrack.sim.scenario import (DEFAULT_SCENARIO, build_run, bundled_scenarios, load_scenario, parse_scenario,
                                   run_scenario)

from scenario_text import station_keeping_text  # noqa: E402  (tests/scenario_text.py)

BASE = station_keeping_text(2.0)


def test_every_bundled_scenario_validates_and_builds():
    names = bundled_scenarios()
    assert DEFAULT_SCENARIO in names
    types = set()
    for n in names:
        sc = load_scenario(n)
        run = build_run(sc)
        types.add(sc.trajectory.type)
        r0 = run.trajectory.sample(0.0)
        assert np.isfinite(r0.p_n).all()
    assert types >= {"station_keeping", "line", "circle", "helix", "constant_twist", "helix_attitude",
                     "figure_eight", "flip", "thrust_schedule", "csv"}


def test_reference_frame_initial_state_is_the_initial_error():
    sc = load_scenario(DEFAULT_SCENARIO)
    run = build_run(sc)
    from auvtrack.control import tracking_errors

    err = tracking_errors(*run.initial, run.trajectory.sample(0.0))
    assert np.allclose(err.x, sc.initial.position, atol=1e-12)
    assert np.allclose(err.v, sc.initial.velocity, atol=1e-12)
    assert np.allclose(err.w, np.radians(sc.initial.angular_velocity_deg_s), atol=1e-12)
    assert np.degrees(rotation_angle(err.Q)) > 140  # a large initial attitude error


@pytest.mark.parametrize("replace, match", [
    ({"L_nu = 30.0": "L_nu = 30.0\nL_nuu = 1.0"}, r"controller\.L_nuu: unknown key; expected one of \['K', 'L_nu'"),
    ({"[simulation]": "[simulation]\nstep = 0.01"}, r"simulation\.step: unknown key"),
    ({"[scenario]": "[scenarioo]\nname='x'\n[scenario]"}, r"scenarioo: unknown key"),
    # library errors name the constructor's parameter (GeometricGains.K); the scenario, its key
    ({"K = [1.0, 1.5, 2.0]": "K = [1.0, 1.0, 2.0]"}, r"^controller\.K: expected distinct k_i"),
    ({"N = 15.0": "N = 15.0\nshaping = { kind = \"log\", scale = -1.0 }"},
     r"^controller\.shaping\.scale: expected a positive finite number.*, got -1\.0"),
    ({"N = 15.0": "N = [15.0, -1.0, 15.0]\npotential = { kind = \"saturated\", force_bound = 50.0 }"},
     r"^controller\.N: expected a positive definite matrix"),
    ({"K = [1.0, 1.5, 2.0]": "K = [1.0, 1.5]"}, r"controller\.K"),
    ({"L_nu = 30.0": "L_nu = [1.0, -1.0, 1.0]"}, r"controller\.L_nu: expected a positive definite"),
    ({"L_nu = 30.0": "L_nu = nan"}, r"controller\.L_nu"),
    ({"duration = 2.0": "duration = -1.0"}, r"simulation\.duration: Input should be greater than 0"),
    ({'type = "station_keeping"': 'type = "spiral"'}, r"trajectory\.type: expected one of \['circle'"),
    ({"position = [0.0, 0.0, 2.0]": "position = [0.0, 2.0]"}, r"trajectory\.position"),
    ({"position = [0.0, 0.0, 2.0]": "radius = 3.0"}, r"trajectory\.radius: unknown key"),
    ({"[initial]": "[initial]\nattitude_rpy_deg = [0, 0, 0]\nquaternion_wxyz = [1, 0, 0, 0]"},
     r"initial.*not both"),
    ({"[initial]": "[initial]\nquaternion_wxyz = [0, 0, 0, 0]"}, r"initial.*quaternion"),
    ({"[scenario]": "[vehicle]\nname = \"nautilus\"\n[scenario]"}, r"vehicle.name: .*bundled vehicle.*nautilus"),
    ({'name = "t"': 'name = "has space"'}, r"scenario\.name"),
    ({"duration = 2.0": "duration = 2.0\ndt = 0.003"}, r"simulation\.dt: expected a step that divides"),
    ({"duration = 2.0": "duration = 2.0\ndt = 0.5\ncontrol_rate_hz = \"continuous\""}, r"simulation\.dt: 0\.5 s is too large"),
])
def test_bad_scenarios_name_the_key(replace, match):
    text = BASE
    for old, new in replace.items():
        text = text.replace(old, new, 1)
    with pytest.raises(ConfigError, match=match):
        sc = parse_scenario(text, "test.toml")
        run_scenario(sc)


def test_not_toml_and_missing_sections():
    with pytest.raises(ConfigError, match="not valid TOML"):
        parse_scenario("[scenario\nname=1")
    with pytest.raises(ConfigError, match=r"controller: missing required key"):
        parse_scenario(BASE.replace("[controller]\nK = [1.0, 1.5, 2.0]\nL_nu = 30.0\nL_omega = 1.5\nN = 15.0\n", ""))


def test_thrust_schedule_segment_after_the_run_names_the_scenario_keys():
    from auvtrack.sim.scenario import bundled_scenario_path

    text = bundled_scenario_path("thrust_schedule").read_text().replace("duration = 40.0", "duration = 20.0")
    with pytest.raises(ConfigError, match=r"^trajectory\.segments\[2\]\.t: expected a switch time below "
                                          r"simulation\.duration = 20 s by at least 1e-06 s, got 25\.0"):
        build_run(parse_scenario(text, "t.toml"))


def test_scenario_run_stores_the_scenario_text():
    res = run_scenario(parse_scenario(BASE, "t.toml"))
    assert res.metadata["scenario_toml"] == BASE
    assert res.status == "completed" and res.t[-1] == pytest.approx(2.0)


# -- CLI ------------------------------------------------------------------------------

def test_cli_default_run_end_to_end(tmp_path, capsys):
    code = main(["run", "-q", "-o", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == EXIT_OK, out
    assert (tmp_path / "helix_default.nc").is_file() and (tmp_path / "helix_default.png").is_file()
    assert "position error final / RMS / peak" in out and "settling time" in out and "peak force" in out
    res = SimulationResult.load(tmp_path / "helix_default.nc")
    s = res.summary()
    assert s.final_position_error < 1e-3 and s.final_attitude_error_deg < 0.1  # converged
    assert s.peak_attitude_error_deg > 140  # from a large initial error
    # with 100 Hz ZOH and the T200s' 0.1 s lag V stays small (ideal actuation: < 1e-5, docs/theory.md)
    assert res.V[res.t > 25.0].max() < 1e-3
    use = s.thrusters
    assert use is not None and np.all(res.thrust <= res.thrusters["thrust_max"] + 1e-9)
    assert np.all(res.thrust >= res.thrusters["thrust_min"] - 1e-9)
    assert "helix_default" in res.metadata["scenario_name"]
    # redraw from the file
    assert main(["plot", str(tmp_path / "helix_default.nc"), "-o", str(tmp_path / "again.png")]) == EXIT_OK
    assert (tmp_path / "again.png").stat().st_size > 10_000


def test_cli_announces_a_cold_kernel_cache(tmp_path, capsys, monkeypatch, compiled_kernels):
    """With the compiled loop not in numba's cache, auvtrack run says first that it compiles
    (once, 1-2 minutes); with -q, with the reference engine, or with a warm cache it says nothing."""
    from auvtrack import kernels

    assert kernels.cache_is_warm() in (True, False)
    sc = tmp_path / "t.toml"
    sc.write_text(BASE)
    monkeypatch.setattr(kernels, "cache_is_warm", lambda: False)
    assert main(["run", str(sc), "--no-figure", "-o", str(tmp_path)]) == EXIT_OK
    assert "compiling the closed-loop kernels" in capsys.readouterr().err
    for extra in (["-q"], ["--engine", "reference"]):
        assert main(["run", str(sc), "--no-figure", "-o", str(tmp_path), *extra]) == EXIT_OK
        assert "compiling" not in capsys.readouterr().err
    monkeypatch.setattr(kernels, "cache_is_warm", lambda: True)
    assert main(["run", str(sc), "--no-figure", "-o", str(tmp_path)]) == EXIT_OK
    assert "compiling" not in capsys.readouterr().err


def test_cli_listing_commands(capsys):
    assert main(["vehicles"]) == EXIT_OK
    out = capsys.readouterr().out
    assert "bluerov2_heavy" in out and "odin_sphere" in out and "anisotropic_test_body" in out
    assert main(["vehicles", "-v"]) == EXIT_OK
    assert "source" in capsys.readouterr().out
    assert main(["scenarios"]) == EXIT_OK
    assert "helix_default" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["plot", "--help"], ["vehicles", "--help"],
                                  ["scenarios", "--help"]])
def test_cli_help_everywhere(argv, capsys):
    assert main(argv) == 0
    assert "usage" in capsys.readouterr().out


def test_cli_exit_codes(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE.replace("L_nu = 30.0", "L_nu = 30.0\nbogus = 1"))
    assert main(["run", str(bad), "-o", str(tmp_path)]) == EXIT_CONFIG
    err = capsys.readouterr().err
    assert "controller.bogus: unknown key" in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.nc"))
    assert main(["run", str(tmp_path / "missing.toml")]) == EXIT_IO  # a file that cannot be read: 4
    assert main(["plot", str(tmp_path / "missing.nc")]) == EXIT_IO
    assert main(["run", "station_keeping", "-o", str(tmp_path / "nope")]) == EXIT_IO
    assert main(["frobnicate"]) == 2
    assert main([]) == EXIT_CONFIG
