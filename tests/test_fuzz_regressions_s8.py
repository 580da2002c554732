"""Regressions of the session-7 third fuzz run's open findings, fixed in session 8 (issue 7):
each test fails on the code before (5264c20)."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from auvtrack.disturbances.internal_model import ConingChannel, InternalModel, InternalModelDisturbance
from auvtrack.errors import AuvtrackError, ConfigError
from auvtrack.sim.scenario import build_run, parse_scenario
from auvtrack.studies.analysis import report

from scenario_text import station_keeping_text  # tests/scenario_text.py

BASE = station_keeping_text(0.5)
BUNDLED = Path(__file__).resolve().parents[1] / "src" / "auvtrack" / "scenarios"
IM = (BUNDLED / "internal_model_rejection.toml").read_text()
TETHER = (BUNDLED / "sheared_current_tether.toml").read_text()
FLIP = (BUNDLED / "flip.toml").read_text()


def _tiny_study(name: str, runs: int, chunk_size: int) -> str:
    """A station-keeping study of 0.2 s runs with ideal actuation (the store tests' study)."""
    from scenario_text import study_head

    return study_head(name, runs, 1, chunk_size) + ('[base.simulation]\nduration = 0.2\ndt = 0.01\n'
                                                    'control_rate_hz = 100.0\n[base.actuators]\ntype = "ideal"\n')


def _error(text, exc=AuvtrackError) -> str:
    with pytest.raises(exc) as info:
        build_run(parse_scenario(text, "s.toml", folder=BUNDLED))
    return str(info.value)


# -- the internal model's bound (15) ----------------------------------------------------------
def _channel(Xi0, kappa=0.01, zeta_deg=(0.0, 2.0, 4.0)):
    return ConingChannel(P=[0.01] * 3, estimate0=[5.0, -3.0, 2.0], Xi0=Xi0, eps=0.02,
                         zeta=np.radians(zeta_deg), kappa=kappa, name="force")


@pytest.mark.parametrize("Xi0, kappa", [([0.1, 0.0, 0.2], 0.01), ([10.0, 0.0, 20.0], 0.01), ([0.0, 0.3, 0.0], 0.5),
                                        ([1.0, -1.0, 0.5], 0.0)])
def test_peak_ratio_agrees_with_the_disturbance_sampled_in_time(Xi0, kappa):
    """The vectorised closed form of peak_ratio against the disturbance's own (16) per time
    (closed_form, from_eta, ellipsoid_ratio): two implementations of the same signal."""
    ch = _channel(Xi0, kappa)
    tq = ConingChannel(P=[4.0] * 3, estimate0=[0.0, 0.0, 0.1], eps=0.02, name="torque")
    d = InternalModelDisturbance(InternalModel(ch, tq), transient_force=[0.1, 0.2, -0.1])
    T = 60.0
    r, t = ch.peak_ratio(T)
    r_tr, t_tr = ch.peak_ratio(T, [0.1, 0.2, -0.1])
    grid = np.linspace(0.0, T, 6001)
    gen = [ch.ellipsoid_ratio(ch.signal(*ch.closed_form(s))) for s in grid]
    dist = [ch.ellipsoid_ratio(d(s, None, None, None, None)[0]) for s in grid]
    # the value it reports is the signal's at the time it reports, and no sample is larger
    assert r == pytest.approx(ch.ellipsoid_ratio(ch.signal(*ch.closed_form(t))), rel=1e-12)
    assert r_tr == pytest.approx(ch.ellipsoid_ratio(d(t_tr, None, None, None, None)[0]), rel=1e-12)
    assert max(gen) <= r * (1 + 1e-12) and max(dist) <= r_tr * (1 + 1e-12)
    assert r <= max(gen) * 1.001 and r_tr <= max(dist) * 1.001  # and it is a peak of that signal


def test_peak_ratio_finds_a_peak_between_grid_points():
    """The grid alone had said 0.99691 (inside (15)) for a signal that reaches 1.00310 at t = 0.0356 s."""
    ch = ConingChannel(P=np.eye(3), estimate0=[0.2331211660681031, 0.11656058303405155, 0.0],
                       Xi0=[-3.5781907047302033, -0.8220068111816684, -0.580963033518077], eps=0.004503979303492328,
                       zeta=[27.422473716209623, -29.136362836419714, 27.170905278301163])
    r, t = ch.peak_ratio(37.0)
    assert r == pytest.approx(1.0030955, abs=1e-6) and t == pytest.approx(0.035578, abs=1e-5)
    with pytest.raises(AuvtrackError, match="peak_ratio: t1"):
        ch.peak_ratio(1e308)
    with pytest.raises(AuvtrackError, match=r"peak_ratio: t1: expected a time in \[0, 1e\+12\] s, got -1.0"):
        ch.peak_ratio(-1.0)


def test_peak_ratio_closed_case():
    """zeta = 0, kappa = 0: eta_bar decays, Xi is constant, |(I + hat(Xi)) eta| = |eta| sqrt(1 + |Xi x e|^2)."""
    ch = _channel([0.0, 0.0, 3.0], kappa=0.0, zeta_deg=(0.0, 0.0, 0.0))
    eta0 = ch.eta_bar0
    expect = np.linalg.norm(eta0 + np.cross([0.0, 0.0, 3.0], eta0))
    assert ch.peak_ratio(10.0) == pytest.approx((expect, 0.0), rel=1e-14)


def test_an_internal_model_outside_its_bound_is_refused_by_its_key():
    """Xi0 = [10, 0, 20] had run with "peak size / bound 95.1 (VIOLATED)"; 1e5 had ended "diverged"."""
    build_run(parse_scenario(IM, "s.toml", folder=BUNDLED))  # the bundled one: 0.625 of the bound
    for xi in ("[10.0, 0.0, 20.0]", "[1e5, 0.0, 2e5]", "[1e300, 0.0, 1e300]"):
        msg = _error(IM.replace("Xi0 = [0.1, 0.0, 0.2]", f"Xi0 = {xi}"), ConfigError)
        assert msg.splitlines()[1].strip().startswith("internal_model.force.Xi0: the internal model's force"), msg
        assert "leaves the declared bound (15)" in msg and "expected at most 1 over the run" in msg
    assert "reaches 95.1129 at t = 60 s" in _error(IM.replace("Xi0 = [0.1, 0.0, 0.2]", "Xi0 = [10.0, 0.0, 20.0]"))
    # the paper's rejection alone (no internal-model disturbance) uses the same model: the same check
    alone = IM.replace('type = "internal_model"\nb_amplitude = 0.3               # b(t) of (18): never changes '
                       'phi_u (b eta x eta = 0)\nb_frequency_hz = 0.05',
                       'type = "constant"\nforce = [1.0, 0.0, 0.0]')
    assert alone != IM
    assert "internal_model.torque.Xi0" in _error(alone.replace("Xi0 = [0.0, 0.1, 0.0]", "Xi0 = [0.0, 30.0, 0.0]"))


def test_a_transient_outside_the_bound_is_refused_unless_a_margin_is_set():
    text = IM.replace("b_frequency_hz = 0.05", "b_frequency_hz = 0.05\ntransient_force = [3.0, 0.0, 0.0]")
    msg = _error(text, ConfigError)
    assert "disturbance[0].transient_force: the disturbance with its transient (21) leaves the declared bound" in msg
    build_run(parse_scenario(text.replace("transient_force", "margin = 0.5\ntransient_force"), "s.toml",
                             folder=BUNDLED))  # outside on purpose


# -- tethers --------------------------------------------------------------------------------
@pytest.mark.parametrize("edit, message", [
    ("attachment = [100.0, 0.0, 0.0]", "disturbance[0].attachment: [100.0, 0.0, 0.0] m is 100 m from C_G, outside "
                                       "the vehicle (bluerov2_heavy: body size 0.249 m"),
    ("diameter = 7600.0", "disturbance[0].diameter: Input should be less than or equal to 1"),
    ("diameter = 7.6e-9", "disturbance[0].diameter: Input should be greater than or equal to 0.0001"),
    ("length = 3e-5", "disturbance[0].length: Input should be greater than or equal to 0.1"),
    ("length = 30000.0\ndiameter = 0.05\nattachment = [0.5, 0.0, 0.0]",
     "disturbance[0].attachment: the tether's drag at max_speed = 1 m/s damps the rotation at 1.23e+06 1/s"),
    ("length = 90000.0\ndiameter = 0.9\nattachment = [0.0, 0.0, 0.0]", "disturbance[0].length: the tether's drag at max_speed = 1 m/s damps the "
                                         "motion at"),
])
def test_tethers_outside_the_vehicle_or_the_step_are_named(edit, message):
    """attachment = [100, 0, 0] and diameter = 7600 had ended "diverged" at the first step, key not named;
    a tether of 30 um had changed nothing."""
    head, rest = TETHER.split('type = "tether"\n', 1)
    body, tail = rest.split("max_speed", 1)
    keys = {ln.split("=")[0].strip(): ln for ln in body.splitlines() if "=" in ln}
    for ln in edit.splitlines():
        keys[ln.split("=")[0].strip()] = ln
    text = head + 'type = "tether"\n' + "\n".join(keys.values()) + "\nmax_speed" + tail
    build_run(parse_scenario(TETHER, "s.toml", folder=BUNDLED))
    assert message in _error(text)


# -- manoeuvres and periods the run cannot show ------------------------------------------------
def test_a_flip_that_hardly_turns_within_the_run_is_refused():
    msg = _error(FLIP.replace("duration = 20.0", "duration = 2e7"), ConfigError)
    assert msg.startswith("trajectory.duration: a flip of 2e+07 s from t_start = 5 s has turned") and \
        "expected at least 1 % of the angle within the run, i.e. duration <= 246.01 s" in msg, msg
    # the bound it states is where the septic profile reaches 1 %: just inside passes, just outside fails
    build_run(parse_scenario(FLIP.replace("duration = 20.0", "duration = 246.0"), "s.toml"))
    _error(FLIP.replace("duration = 20.0", "duration = 246.02"), ConfigError)
    build_run(parse_scenario(FLIP.replace("duration = 20.0", "duration = 60.0"), "s.toml"))  # a partial flip
    assert "angle_deg: 0.00018 deg is no flip" in _error(FLIP.replace("angle_deg = 180.0", "angle_deg = 1.8e-4"))


@pytest.mark.parametrize("section, key", [
    ('[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0.0, 0.0]\nfrequency_hz = F\n',
     "disturbance[0].frequency_hz"),
    ('[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0.0, 0.0]\nfrequency_hz = 1.0\n'
     '[[disturbance]]\ntype = "sinusoid"\ntorque_amplitude = [0.0, 0.0, 0.1]\nfrequency_hz = F\n',
     "disturbance[1].frequency_hz"),
])
def test_a_period_far_longer_than_the_run_is_refused(section, key):
    """1e-9 Hz in a 0.5 s run: a 1 N sinusoid had stayed below 3e-9 N (rc 0)."""
    msg = _error(BASE + section.replace("F", "1e-9"), ConfigError)
    assert msg.startswith(f"{key}: a period of 1e+09 s is more than 1000 times the run") and \
        "expected a period <= 500 s, i.e. >= 0.002 Hz" in msg and "period = 3.1e-09 of its amplitude" in msg, msg
    build_run(parse_scenario(BASE + section.replace("F", "0.00201"), "s.toml"))
    _error(BASE + section.replace("F", "0.00199"), ConfigError)


def test_a_slow_trajectory_oscillation_is_refused():
    text = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                        'type = "figure_eight"\namplitude_x = 2.0\namplitude_y = 1.0\nperiod = 1e4')
    assert _error(text, ConfigError).startswith("trajectory.period: a period of 1e+04 s is more than 1000 times")
    # defaults are not judged: the default roll and pitch periods (50 s, 33 s) in a 0.01 s run
    build_run(parse_scenario(station_keeping_text(0.01).replace(
        'type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', 'type = "circle"\nradius = 2.0\nspeed = 0.5'), "s.toml"))
    assert "roll_frequency_hz" in _error(text.replace("period = 1e4", "period = 20.0\nroll_frequency_hz = 1e-4"))


# -- the sweep summary -------------------------------------------------------------------------
def test_sweep_summary_prints_no_nan():
    """Runs that never settled printed "nan s"; identity starts "axis [nan, nan, nan]"."""
    nan = math.nan
    runs = [dict(run=3, settling_time=nan, initial_angle_deg=0.0, initial_axis=[nan, nan, nan], status=0,
                 converged=False),
            dict(run=1, settling_time=2.5, initial_angle_deg=30.0, initial_axis=[1.0, 0.0, 0.0], status=0,
                 converged=True)]
    summary = dict(runs=2, of=2, cells=[dict(label="cell 0", thrusters=None, runs=2, converged=1, fraction_converged=0.5,
                                             diverged=0, failed=0, compiled=0, slowest=runs,
                                             settling_percentiles=dict(p5=nan, p50=nan, p90=nan, p99=nan, max=nan))],
                   saddles=[dict(cell="cell 0", saddle=1, left=False, escape_time=nan, converged=False,
                                 settling_time=nan, final_attitude_error_deg=180.0)])
    text = report(summary)
    assert "nan" not in text.lower(), text
    assert "run 3 not settled (angle 0.0 deg)" in text and "run 1 2.50 s (angle 30.0 deg, axis [1.0, 0.0, 0.0])" in text
    assert "no run settled" in text and "attitude error >= 90 deg to the end" in text and "settled not settled" not in text


# -- library messages name the keyword, the command line its option ----------------------------
def test_library_names_its_keyword_and_the_cli_its_option(tmp_path, capsys):
    """with_overrides(chunk_size=0) had said "--chunk-size", a flag the library caller never typed."""
    from auvtrack.cli import main
    from auvtrack.sim.compare import compare_controllers
    from auvtrack.studies import load_study

    st = load_study("almost_global")
    for kw, lead in ((dict(runs=0), "runs: expected an integer >= 1"),
                     (dict(chunk_size=0), "chunk_size: expected an integer >= 1")):
        with pytest.raises(ConfigError) as info:
            st.with_overrides(**kw)
        assert str(info.value).startswith(lead), info.value
    scenario = BUNDLED / "station_keeping.toml"
    with pytest.raises(ConfigError, match=r"^controllers: each controller once"):
        compare_controllers(parse_scenario(scenario.read_text(), "s.toml"), ["geometric", "geometric"])
    assert main(["compare", str(scenario), "--controllers", "geometric,geometric", "--no-figure",
                 "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "auvtrack: error: --controllers: each controller once" in err, err
    assert not list(tmp_path.iterdir())
    from auvtrack.cli import _as_options  # the store's "started with another chunk size", read by the CLI

    assert _as_options("chunk_size: 1, but the store 'x' was started with chunk_size 2") == \
        "--chunk-size: 1, but the store 'x' was started with chunk_size 2"
    assert _as_options("scheduler 'tcp://x': cannot connect") == "--scheduler 'tcp://x': cannot connect"
    assert _as_options("runsheet: x") == "runsheet: x" and _as_options("simulation.dt: x") == "simulation.dt: x"


# -- the fourth run (session 8) ------------------------------------------------------------------
CIRCLE = (BUNDLED / "circle.toml").read_text().replace("duration = 40.0", "duration = 1.0")


@pytest.mark.parametrize("extra, lead", [
    ('[[disturbance]]\ntype = "constant"\nforce = [1e7, 0.0, 0.0]\n', "disturbance[0].force: its peak force 1e+07 N, the largest part,"),
    ('[[disturbance]]\ntype = "constant"\ntorque = [0.0, 0.0, 1e6]\n', "disturbance[0].torque: its peak torque 1e+06 N m"),
    ('[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0.0, 0.0]\nfrequency_hz = 1.0\n'
     '[[disturbance]]\ntype = "steps"\nsteps = [{t = 0.5, force = [0.0, 5e6, 0.0]}]\n', "disturbance[1].steps: its peak force 5e+06 N"),
    ('[current]\ntype = "constant"\nvelocity = [1e3, 0.0, 0.0]\n', "current: the current's speed 1000 m/s, the largest part,"),
])
def test_disturbances_and_currents_too_strong_for_the_step_are_named(extra, lead):
    """A constant force of 1e7 N and a current of 1e3 m/s had ended "diverged" at the first step, unnamed."""
    assert "duration = 1.0" in CIRCLE
    msg = _error(CIRCLE + extra)
    assert msg.startswith(lead) and "makes the run's speed scale" in msg and "expected a" in msg, msg
    # the bound it states is accepted (force and current cases), and the bundled scenarios all build (test above)
    if "current" in lead or "force 1e+07" in lead:
        want = float(msg.split("at most ")[1].split(" ")[0])
        ok = extra.replace("1e7", repr(0.9 * want)).replace("1e3", repr(0.9 * want))
        build_run(parse_scenario(CIRCLE + ok, "s.toml"))


def test_internal_model_margin_and_transient_too_strong_are_named():
    """margin = 1e5 (within its documented 1e6) and transient_force = 1e5 with a margin had diverged unnamed."""
    im = IM.replace("duration = 60.0", "duration = 1.0")
    msg = _error(im.replace("b_frequency_hz = 0.05", "b_frequency_hz = 0.05\nmargin = 1e5"))
    assert msg.startswith("disturbance[0].margin: its peak"), msg
    msg = _error(im.replace("b_frequency_hz = 0.05", "b_frequency_hz = 0.05\nmargin = 0.1\ntransient_force = [1e5, 0, 0]"))
    assert msg.startswith("disturbance[0].transient_force: its peak"), msg
    build_run(parse_scenario(im.replace("b_frequency_hz = 0.05", "b_frequency_hz = 0.05\nmargin = 0.5"), "s.toml"))


def test_a_tether_bound_below_the_reference_speed_is_refused():
    """max_speed = 1e-6 on a 0.3 m/s line: "bound 9e10 (VIOLATED)", exit 0; 1e-9 had diverged unnamed."""
    for v in ("1e-6", "1e-9", "0.29"):
        msg = _error(TETHER.replace("max_speed = 1.0", f"max_speed = {v}"), ConfigError)
        assert msg.startswith("disturbance[0].max_speed:") and "below the speed of the attachment point on the " \
            "reference, 0.3 m/s" in msg and "expected max_speed >= 0.3 m/s" in msg, msg
    build_run(parse_scenario(TETHER.replace("max_speed = 1.0", "max_speed = 0.31"), "s.toml", folder=BUNDLED))


def _vehicle_file(tmp_path, old, new, vehicle="bluerov2_heavy"):
    """A bundled vehicle file with ``old`` replaced by ``new`` as tmp_path/v.toml, and a scenario using it."""
    text = (BUNDLED.parent / "models" / "vehicles" / f"{vehicle}.toml").read_text()
    assert old in text, old
    (tmp_path / "v.toml").write_text(text.replace(old, new, 1))
    return BASE.replace("[trajectory]", '[vehicle]\nname = "v.toml"\n[trajectory]')


@pytest.mark.parametrize("old, new, message", [
    ("value = 0.0134", "value = 1e6", "parameters.volume / mass: 1000000.0 m^3 displaced by 13.5 kg is a buoyancy B/W"),
    ("value = 13.5", "value = 1e-6", "B/W = rho volume / mass = 1.34e+07; expected 0.1 to 10"),
    ("position_m = [0.156, 0.111, 0.085]", "position_m = [100.0, 0.111, 0.085]",
     "thrusters[0].position_m: [100.0, 0.111, 0.085] m is 100 m from C_G; expected a thruster on the body"),
    ("value = [0.0, 0.0, -0.01]", "value = [0.0, 0.0, -10.0]", "r_B: [0.0, 0.0, -10.0] m is 10 m from C_G"),
])
def test_vehicles_no_submersible_is_are_refused(tmp_path, old, new, message):
    """volume = 1e6 m^3 on 13.5 kg had diverged unnamed; a mass of 1e-6 kg and a thruster 100 m away had run."""
    text = _vehicle_file(tmp_path, old, new)
    with pytest.raises(AuvtrackError) as info:
        build_run(parse_scenario(text, "s.toml", folder=tmp_path))
    assert "v.toml" in str(info.value) and message in str(info.value), info.value


def test_oscillations_set_and_ignored_are_refused():
    helix = (BUNDLED / "helix.toml").read_text()
    base = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                        'type = "helix_attitude"\nradius = 3.0\nspeed = 0.4\nclimb_rate = 0.05')
    assert "helix" in helix
    msg = _error(base.replace("climb_rate = 0.05", "climb_rate = 0.05\nroll_amplitude_deg = 30.0\nroll_frequency_hz = 0.0"),
                 ConfigError)
    assert "trajectory.roll_frequency_hz: 0 keeps the roll at amplitude * sin(0) = 0" in msg, msg
    msg = _error(base.replace("climb_rate = 0.05", "climb_rate = 0.05\npitch_amplitude_deg = 0.0\npitch_frequency_hz = 0.5"),
                 ConfigError)
    assert "trajectory.pitch_frequency_hz: 0.5 Hz with pitch_amplitude_deg = 0 changes nothing" in msg, msg
    build_run(parse_scenario(base.replace("climb_rate = 0.05", "climb_rate = 0.05\nroll_amplitude_deg = 0.0"), "s.toml"))
    build_run(parse_scenario(base.replace("climb_rate = 0.05", "climb_rate = 0.05\nroll_frequency_hz = 0.0"), "s.toml"))
    sinus = BASE + '[[disturbance]]\ntype = "sinusoid"\nbias_force = [1.0, 0.0, 0.0]\nfrequency_hz = 1.0\n'
    assert "force_amplitude / torque_amplitude: both 0" in _error(sinus, ConfigError)


def test_gauss_markov_step_resolves_the_correlation_time():
    gm = BASE + ('[current]\ntype = "gauss_markov"\nseed = 1\nstep = STEP\n[current.speed]\nmean = 0.2\n'
                 'sigma = 0.05\nmu = 10.0\nmin = 0.0\nmax = 0.5\n')
    assert _error(gm.replace("STEP", "0.2"), ConfigError).startswith(
        "current.step: 0.2 s is longer than the correlation time 1/mu = 0.1 s of current.speed")
    build_run(parse_scenario(gm.replace("STEP", "0.1"), "s.toml"))


def test_messages_blame_the_right_key():
    """kappa = 1e4 had been blamed on Xi0; a wrong vehicle name on "vehicle"."""
    msg = _error(IM.replace("kappa = 0.01                    # 1/s", "kappa = 1e4"), ConfigError)
    assert "internal_model.force.kappa: the internal model's force" in msg, msg
    bad = BASE.replace("[trajectory]", '[vehicle]\nname = "nautilus"\n[trajectory]')
    assert _error(bad, ConfigError).startswith("vehicle.name: expected a bundled vehicle")
    osc = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                       'type = "helix_attitude"\nradius = 3.0\nspeed = 0.4\nroll_frequency_hz = 1e-6')
    msg = _error(osc, ConfigError)
    assert msg.startswith("trajectory.roll_frequency_hz:") and "constant wrench" not in msg, msg


def test_a_chunk_size_changed_in_the_study_file_is_named_there(tmp_path):
    from auvtrack.studies import run_study
    from auvtrack.studies.study import parse_study

    text = _tiny_study("cs", 4, 2)
    run_study(parse_study(text, "st.toml"), tmp_path, scheduler="serial", progress=False)
    changed = parse_study(text.replace("chunk_size = 2", "chunk_size = 1"), "st.toml")
    with pytest.raises(ConfigError, match=r"^study\.chunk_size: 1, but the store"):
        run_study(changed, tmp_path, scheduler="serial", progress=False)
    with pytest.raises(ConfigError, match=r"^chunk_size: 1, but the store"):  # the argument: the CLI's --chunk-size
        run_study(parse_study(text, "st.toml"), tmp_path, chunk_size=1, scheduler="serial", progress=False)


# -- results files: the thruster variables and the format attribute ------------------------------
def _rebuilt(tmp_path, src, var, data, dims, dtype, attrs=None):
    import netCDF4

    out = tmp_path / f"{var}_{np.dtype(dtype if dtype is not str else object).kind}_{len(dims)}.nc"
    with netCDF4.Dataset(src) as a, netCDF4.Dataset(out, "w") as b:
        a.set_auto_maskandscale(False)
        for k, d in a.dimensions.items():
            b.createDimension(k, len(d))
        b.setncatts({k: a.getncattr(k) for k in a.ncattrs()} | (attrs or {}))
        for k, v in a.variables.items():
            d, dm, dt = (data, dims, dtype) if k == var else (v[:], v.dimensions, v.dtype)
            for j, name in enumerate(dm):
                if name not in b.dimensions:
                    b.createDimension(name, np.shape(d)[j])
            b.createVariable(k, dt, dm)[:] = d
    return out


def test_thruster_variables_of_the_wrong_type_are_refused_by_every_reader(tmp_path):
    """Names stored as integers, NaN or 2-D, and thrust_max as integers, had been read; strings split the readers."""
    from auvtrack.errors import ResultFileError
    from auvtrack.io import read_result
    from auvtrack.sim import SimulationResult
    from auvtrack.sim.scenario import run_scenario

    src = run_scenario(parse_scenario((BUNDLED / "helix_default.toml").read_text().replace(
        "duration = 60.0", "duration = 0.2"), "s.toml")).save(tmp_path / "good.nc")
    n = len(read_result(src)["thrusters"]["names"])
    cases = [("thruster", np.arange(n), ("thruster",), "i4", "variable 'thruster': expected one name"),
             ("thruster", np.full(n, np.nan), ("thruster",), "f8", "variable 'thruster': expected one name"),
             ("thruster", np.array([["a", "b"]] * n, dtype=object), ("thruster", "two"), str, "variable 'thruster'"),
             ("thrust_max", np.full(n, 51, dtype="i4"), ("thruster",), "i4", "variable 'thrust_max': expected"),
             ("thrust_max", np.array(["51.5"] * n, dtype=object), ("thruster",), str, "variable 'thrust_max'")]
    for var, data, dims, dtype, message in cases:
        bad = _rebuilt(tmp_path, src, var, data, dims, dtype)
        for read in (read_result, SimulationResult.load):
            with pytest.raises(ResultFileError, match=re.escape(message)):
                read(bad)
    bad = _rebuilt(tmp_path, src, "p_n", read_result(src)["arrays"]["p_n"], ("time", "xyz"), "f8")
    with pytest.raises(ResultFileError, match=r"p_n over \('time', 'xyz'\)"):
        read_result(bad)
    bad = _rebuilt(tmp_path, src, "time", read_result(src)["t"], ("time",), "f8",
                   attrs={"auvtrack_format": np.array([1, 2])})
    with pytest.raises(ResultFileError, match=r"expected auvtrack_format = 'auvtrack-result-1', got array\(\[1, 2\]\)"):
        read_result(bad)


def test_fourth_api_run_findings():
    """exp_so3 of |w| >= 1.3e154 had been NaN; RunInfo(dt=10**400) a bare OverflowError; KernelRun and
    bundled_scenario_path(must_exist=...) unchecked; the dt/control-rate message did not give the rate."""
    import auvtrack as A
    from auvtrack.geometry import exp_se3, exp_so3, is_rotation, rot_x
    from auvtrack.kernels import KernelRun
    from auvtrack.sim.result import RunInfo
    from auvtrack.sim.scenario import bundled_scenario_path
    from auvtrack.trajectories import StationKeeping

    for a in (1e150, 1.4e154, 1e200, 1e308):
        assert is_rotation(exp_so3([a, 0.0, 0.0])) and np.allclose(exp_so3([a, 0.0, 0.0]), rot_x(a), atol=1e-12)
        batch = exp_so3(np.array([[a, 0.0, 0.0], [0.1, 0.2, 0.3]]))
        assert np.array_equal(batch[0], exp_so3([a, 0.0, 0.0])) and np.allclose(batch[1], exp_so3([0.1, 0.2, 0.3]))
        R, p = exp_se3([a, 0.0, 0.0], [1.0, 0.0, 0.0])
        assert is_rotation(R) and np.allclose(p, [1.0, 0.0, 0.0])
    w = np.array([0.3, -0.2, 0.5])
    assert np.array_equal(exp_so3(w), exp_so3(w))  # the ordinary path unchanged (golden tests hold its numbers)
    with pytest.raises(AuvtrackError, match=r"RunInfo\.dt: expected a number in the float range"):
        RunInfo(dt=10**400)
    with pytest.raises(AuvtrackError, match="must_exist: expected true or false"):
        bundled_scenario_path("line", must_exist="no")
    veh = A.load_vehicle("bluerov2_heavy")
    ctrl = A.GeometricController(veh, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    from auvtrack.kernels import run_zoh

    kr = run_zoh(veh, ctrl, StationKeeping(np.zeros(3)), A.VehicleState.make(p_n=[0.5, 0, 0]), 0.1)
    for kw, message in ((dict(summary=None), "KernelRun.summary"), (dict(summary=kr.summary[:-1]), "KernelRun.summary"),
                        (dict(status=object()), "KernelRun.status"), (dict(records=None), "KernelRun.records")):
        with pytest.raises(AuvtrackError, match=message):
            KernelRun(**{**dict(records=kr.records, summary=kr.summary, status=kr.status), **kw})
    with pytest.raises(AuvtrackError, match=r"divides the control period 0\.027027 s \(1 / the control rate 37 Hz"):
        A.simulate(veh, ctrl, StationKeeping(np.zeros(3)), A.VehicleState.make(p_n=[0.5, 0, 0]), 0.4, control_rate=37.0)


# -- the fifth run (session 8) ------------------------------------------------------------------
def test_peak_ratio_on_long_horizons_and_at_the_ends():
    """A grid capped at 1e5 times had said 0.6 for a signal reaching 1.0817 (5,000+ turns of zeta);
    a peak inside the first grid interval had been left unrefined (4e-4 low)."""
    w = 2 * math.pi * 99999 / 1e4  # the capped grid's step is exactly one turn
    ch = ConingChannel(P=np.eye(3), estimate0=[0.6, 0, 0], Xi0=[1.5, 0, 0], eps=1e-4, zeta=[0, 0, w])
    exact = ch.ellipsoid_ratio(ch.signal(*ch.closed_form(math.pi / (2 * w))))
    assert exact == pytest.approx(1.0816627, abs=1e-6)
    r, _ = ch.peak_ratio(1e4)
    assert exact <= r <= exact * (1 + 1e-5), r  # the upper bound: tight to the decay within a turn (2.5e-6)
    ch = ConingChannel(P=np.eye(3), estimate0=[0.131012331787792, -0.05049411995650224, 0.12422347776399144],
                       Xi0=[0.11272153561672686, -1.1948687619552145, -0.834223695316842], eps=0.004935576078905363,
                       zeta=[-34.59034669810512, -13.047945972678486, 5.3396475656956515])
    assert ch.peak_ratio(36.1188967886946)[0] == pytest.approx(0.33200089, abs=1e-8)
    # the decomposition the long-horizon bound uses: |d (a + (E c) x a + E e0) + E B| is the signal
    from auvtrack.geometry import exp_so3

    e0 = np.array([0.05, -0.02, 0.01])
    a, c, B = ch._parts(e0)
    t = np.linspace(0.0, 50.0, 7)
    E, d = exp_so3(t[:, None] * ch.zeta), np.exp(-ch.eps * t)[:, None]
    x = d * (a + np.cross(E @ c, a) + E @ e0) + E @ B
    assert np.allclose(np.linalg.norm(x, axis=1), ch._scaled_norm(t, e0), rtol=1e-12)


def test_coning_rates_are_bounded():
    """zeta = 1e308 had been accepted and closed_form(1.8) had returned NaN; 1e160 deg/s had been 'inf 1/s'."""
    for kw, key in ((dict(zeta=[1e308, 0, 0]), "force.zeta: expected a rate of at most 1e+12 1/s"),
                    (dict(kappa=1e300), "force.kappa: expected a rate of at most 1e+12 1/s")):
        with pytest.raises(AuvtrackError, match=re.escape(key)):
            ConingChannel(P=np.eye(3), estimate0=[0.1, 0, 0], **kw)
    msg = _error(IM.replace("zeta_deg_s = [0.0, 2.0, 4.0]", "zeta_deg_s = [0.0, 0.0, 1e160]"), ConfigError)
    assert "internal_model.force.zeta_deg_s: expected a coning rate of at most 5.73e+13 deg/s" in msg, msg


@pytest.mark.parametrize("old, new, message", [
    ('rho = { value = 1000.0', 'rho = { value = 1e30', "parameters.rho: expected 100 to 20000 kg/m^3, got 1e+30"),
    ('g = { value = 9.81', 'g = { value = 5e-324', "parameters.g: expected 0.1 to 100 m/s^2, got 5e-324"),
    ('added_mass = { value = [62.0, 62.0, 62.0]', 'added_mass = { value = [1e308, 62.0, 62.0]',
     "added_mass: its largest eigenvalue 1e+308 kg is more than 100 times the rigid body's 123.8 kg"),
    ("max_forward_N = 20.0", "max_forward_N = 1e30", "thrusters[0].max_forward_N: expected at most 1e+06 N"),
])
def test_vehicle_file_ranges_of_the_fifth_run(tmp_path, old, new, message):
    """rho = 1e30, g = 5e-324, an added mass of 1e308 kg and a 1e30 N thruster had been accepted."""
    from auvtrack.models import load_vehicle

    _vehicle_file(tmp_path, old, new, "odin_sphere")
    with pytest.raises(AuvtrackError) as info:
        load_vehicle(tmp_path / "v.toml")
    assert message in str(info.value), info.value


def test_vehicle_bodies_and_thrusters_of_the_fifth_run(tmp_path):
    """A 1e9 kg point mass had diverged unnamed; net_buoyancy messages had given the derived volume;
    a thruster time constant of 1e6 s had run with 0 % saturation."""
    from auvtrack.models import load_vehicle

    veh = load_vehicle("anisotropic_test_body")
    with pytest.raises(AuvtrackError, match=r"radius of gyration of .* expected at least 0\.01 of the size"):
        veh.replace(mass=1e9, volume=1e9 / veh.rho)
    text = (BUNDLED.parent / "models" / "vehicles" / "anisotropic_test_body.toml").read_text()
    nb = [ln for ln in text.splitlines() if ln.startswith("net_buoyancy")][0]
    (tmp_path / "v.toml").write_text(text.replace(nb, 'net_buoyancy = { value = -1e6, unit = "N", source = "x" }'
                                                  if "source" not in nb else nb.split("value")[0] +
                                                  "value = -1e6, " + nb.split(",", 1)[1]))
    with pytest.raises(AuvtrackError, match=r"parameters\.net_buoyancy: -1e\+06 N \(B - W\) .* expected B/W in 0\.1 "
                                            r"to 10, i\.e\. net_buoyancy in \["):
        load_vehicle(tmp_path / "v.toml")
    from auvtrack.models.params import Thruster

    with pytest.raises(AuvtrackError, match=r"Thruster\.time_constant_s: expected at most 10 s"):
        Thruster("T1", (0.1, 0, 0), (1, 0, 0), 10.0, 10.0, time_constant_s=1e6)
    # the restoring moment enters the step check (the vehicle's own pendulum mode)
    from auvtrack.sim.simulate import closed_loop_rate_bound, restoring_rate

    w = restoring_rate(veh)
    assert w == pytest.approx(math.sqrt(veh.B * np.linalg.norm(veh.r_B) / np.linalg.eigvalsh(veh.J)[0]), rel=1e-14)
    import auvtrack as A

    ctrl = A.GeometricController(veh, A.GeometricGains(K=[1, 1.5, 2], L_nu=30, L_omega=1.5, N=15))
    assert closed_loop_rate_bound(veh, ctrl, 0.0) >= w


def test_scenario_findings_of_the_fifth_run():
    """A thrust schedule of 1e10 N had integrated for 93 s; b_amplitude with frequency 0 was ignored;
    dt above the duration blamed control_rate_hz with an empty range; speed messages contradicted themselves."""
    ts = (BUNDLED / "thrust_schedule.toml").read_text()
    seg = [ln for ln in ts.splitlines() if "force" in ln and ln.strip().startswith(("{", "segments", "force"))]
    assert seg, ts
    import time as _time

    t0 = _time.perf_counter()
    text = re.sub(r"force = \[[^\]]*\]", "force = [1e10, 0.0, -0.98]", ts, count=1)
    msg = _error(text, ConfigError)
    assert re.search(r"trajectory\.segments\[\d+\]\.force: .* would drive the reference up to .* expected at most "
                     r"1000 m/s", msg), msg
    assert _time.perf_counter() - t0 < 10.0
    im = IM.replace("b_frequency_hz = 0.05", "b_frequency_hz = 0.0")
    assert "disturbance[0].b_frequency_hz: 0 keeps b(t)" in _error(im, ConfigError)
    short = BASE.replace("duration = 0.5", "duration = 0.5\ndt = 1.0")
    msg = _error(short, ConfigError)
    assert "simulation.dt: 1.0 s is longer than the run" in msg and "[2, 1]" not in msg, msg
    eight = CIRCLE + '[[disturbance]]\ntype = "constant"\nforce = [400.0, 0.0, 0.0]\n' * 8
    msg = _error(eight)
    assert "the terminal speed under the disturbances' summed peak force 3200 N" in msg and \
        "expected a summed peak force of at most" in msg, msg
    bias = CIRCLE + ('[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0.0, 0.0]\nfrequency_hz = 1.0\n'
                     'bias_torque = [1e4, 0.0, 0.0]\n')
    assert _error(bias).startswith("disturbance[0].bias_torque: its peak torque 1e+04 N m")


def test_store_and_results_findings_of_the_fifth_run(tmp_path):
    """An undecodable chunk had been a numcodecs traceback (exit 1); a FIFO chunk hung; a marker
    chunk--00001.done counted as the last chunk; a renamed thruster dimension said "0 thrusters"."""
    import os

    from auvtrack.errors import ResultFileError
    from auvtrack.studies import open_results, run_study
    from auvtrack.studies.analysis import summarize
    from auvtrack.studies.study import parse_study

    text = _tiny_study("st", 8, 4)
    study = parse_study(text, "st.toml")
    run_study(study, tmp_path, scheduler="serial", progress=False)
    store = tmp_path / "st.zarr"
    (store / ".progress" / "chunk--00001.done").write_text("")
    assert run_study(study, tmp_path, scheduler="serial", progress=False).resumed == 8
    chunk = store / "settling_time" / "0"
    b = chunk.read_bytes()
    chunk.write_bytes(b[:12] + (len(b) + 16).to_bytes(4, "little") + b[16:] + b"\0" * 16)  # header kept consistent
    with pytest.raises(ResultFileError, match=r"chunk file settling_time/0 is damaged \(does not decode"):
        open_results(store)  # every chunk is decoded when the store is checked (sixth run: V_final had passed)
    import xarray as xr

    with pytest.raises(ResultFileError, match=r"variable 'settling_time' cannot be read \(RuntimeError"):
        summarize(xr.open_zarr(store, consolidated=False))  # a dataset opened without the checks: named too
    res = run_study(study, tmp_path, scheduler="serial", progress=False)  # resume: the chunk is computed again
    assert res.computed == 4 and res.resumed == 4
    chunk.write_bytes(b[:12] + (len(b) + 16).to_bytes(4, "little") + b[16:] + b"\0" * 16)
    chunk.unlink()
    os.mkfifo(chunk)
    with pytest.raises(ResultFileError, match=r"chunk file settling_time/0 is not a regular file"):
        open_results(store)


def test_sixth_run_messages():
    """Gauss-Markov angle messages had given radians under *_deg keys; the speed message had cited
    dt * rate <= 2 when the control period was what it broke; dt = 2.0000001 had printed as 2 s > 2 s."""
    gm = BASE + ('[current]\ntype = "gauss_markov"\nseed = 1\nstep = 0.05\n[current.speed]\nmean = 0.2\n'
                 'sigma = 0.05\nmu = 0.1\nmin = 0.0\nmax = 0.5\n[current.horizontal_angle_deg]\nmean = 30.0\n'
                 'sigma = -3.0\nmu = 0.1\nmin = 0.0\nmax = 60.0\n')
    assert "current.horizontal_angle_deg.sigma: expected a non-negative finite number, got -3.0" in _error(gm)
    eight = CIRCLE + '[[disturbance]]\ntype = "constant"\nforce = [211.25, 0.0, 0.0]\n' * 8
    msg = _error(eight)
    assert "too fast for the control period 1/simulation.control_rate_hz = 0.01 s (period * rate = " in msg, msg
    assert "dt * rate" not in msg
    msg = _error(BASE.replace("duration = 0.5", "duration = 2.0\ndt = 2.0000001"), ConfigError)
    assert "simulation.dt: 2.0000001 s is longer than the run (simulation.duration = 2.0 s)" in msg, msg


def test_sixth_api_run_findings():
    """peak_ratio had refined late turns and missed the first (slow decay: 5.6e-5 low); exp_se3 had
    returned p = v for 5.6e102 <= |omega| < 1.3e154; closed_form had lost digits at eps t ~ 1e-12;
    closed_loop_rate_bound had returned NaN for a NaN speed; a point-mass inertia blamed added_inertia."""
    from auvtrack.geometry import exp_se3
    from auvtrack.models import load_vehicle
    from auvtrack.sim.simulate import closed_loop_rate_bound, restoring_rate

    ch = ConingChannel(P=np.eye(3), estimate0=[0.3, 0.1, 0.0], Xi0=[0.4, -0.8, 0.3], eps=2e-6,
                       zeta=[0.0, 0.0, 2 * math.pi / 1.5], kappa=0.0)
    T = 3750.0
    dense = np.linspace(0.0, 2.0, 200001)
    exact = max(ch._scaled_norm(dense, None))  # the first turns hold the peak (d is largest there)
    r, _ = ch.peak_ratio(T)
    assert r >= exact * (1 - 1e-9), (r, exact)
    for a in (6e102, 1e120, 1e150):
        R, p = exp_se3([a, 0.0, 0.0], [1.0, 2.0, 3.0])
        assert np.allclose(p, [1.0, 0.0, 0.0], atol=1e-12), (a, p)
    slow = ConingChannel(P=np.eye(3), estimate0=[0.3, 0.0, 0.0], Xi0=[0.0, 0.27, 0.0], eps=1e-12, kappa=1.0)
    eta, _ = slow.closed_form(2.0)  # eta_y = -kappa (1 - e^{-eps t}) / eps * Xi0_y -> -0.27 * 2.0 * ... exact below
    exact_y = -1.0 * (-math.expm1(-1e-12 * 2.0)) / 1e-12 * 0.27
    assert eta[1] == pytest.approx(exact_y, rel=1e-12)
    veh = load_vehicle("bluerov2_heavy")
    for bad in (float("nan"), -1.0, "x"):
        with pytest.raises(AuvtrackError, match="closed_loop_rate_bound: speed_scale"):
            closed_loop_rate_bound(veh, None, bad)
    with pytest.raises(AuvtrackError, match="restoring_rate: plant: expected a VehicleParams"):
        restoring_rate(None)
    with pytest.raises(AuvtrackError, match=r"VehicleParams\.mass / inertia_cg: .* radius of gyration"):
        veh.replace(inertia_cg=np.eye(3) * 1e-6)


def test_seventh_run_findings():
    """A pitch amplitude of 1e-9 deg had run; zeta_deg_s's step message had given 1/s under a
    "simulation:" prefix; a Gauss-Markov min above max had blamed mean."""
    base = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                        'type = "helix_attitude"\nradius = 3.0\nspeed = 0.4\nclimb_rate = 0.05')
    msg = _error(base.replace("climb_rate = 0.05", "climb_rate = 0.05\npitch_amplitude_deg = 1e-9"), ConfigError)
    assert "trajectory.pitch_amplitude_deg: 1e-09 deg is below an attitude sensor's resolution" in msg, msg
    from auvtrack.sim.scenario import run_scenario

    fast = IM.replace("zeta_deg_s = [0.0, 2.0, 4.0]", "zeta_deg_s = [0.0, 0.0, 5760.0]").replace(
        "duration = 60.0", "duration = 0.2")
    with pytest.raises(AuvtrackError) as info:
        run_scenario(parse_scenario(fast, "s.toml", folder=BUNDLED))
    assert str(info.value).startswith("internal_model.force.zeta_deg_s: 5760 deg/s is too fast for the control "
                                      "period 0.01 s") and "a rate <= 5730 deg/s" in str(info.value), info.value
    gm = BASE + ('[current]\ntype = "gauss_markov"\nseed = 1\nstep = 0.05\n[current.speed]\nmean = 0.2\n'
                 'sigma = 0.05\nmu = 0.1\nmin = 0.0\nmax = 0.5\n[current.horizontal_angle_deg]\nmean = 30.0\n'
                 'sigma = 3.0\nmu = 0.1\nmin = 70.0\nmax = 60.0\n')
    assert "current.horizontal_angle_deg.min: expected min <= mean <= max" in _error(gm)


def test_seventh_run_store_findings(tmp_path):
    """An array named only in .zmetadata had opened as an all-NaN variable (and resumed exit 0); a
    JSON NaN fill value had been refused as "fill_value = nan, expected nan"."""
    import json

    from auvtrack.errors import ResultFileError
    from auvtrack.studies import open_results, run_study
    from auvtrack.studies.study import parse_study

    text = _tiny_study("gh", 4, 2)
    run_study(parse_study(text, "st.toml"), tmp_path, scheduler="serial", progress=False)
    meta_file = tmp_path / "gh.zarr" / ".zmetadata"
    meta = json.loads(meta_file.read_text())
    meta["metadata"]["ghost/.zarray"] = meta["metadata"]["V_final/.zarray"]
    meta_file.write_text(json.dumps(meta))
    with pytest.raises(ResultFileError, match=r"\.zmetadata names 'ghost/\.zarray', which the store's layout"):
        open_results(tmp_path / "gh.zarr")
