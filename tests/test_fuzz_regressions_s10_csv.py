"""Regressions of the tenth fuzz run's CSV-track finding (defect 08), fixed in session 10:
each test but the acceptance checks fails on the code before.

``CsvTrajectory`` accepted tracks whose attitude spline then sampled NaN ``domega_r`` or
raised scipy's bare ``ValueError: Found zero norm quaternions``: scipy's ``RotationSpline``
solves for its knot rates by a fixed-point iteration (10 steps) that diverges on unevenly
spaced knots with large steps (rates of 1e137 rad/s, or inf), although every knot is within
the MAX_RATE checks. The spline's knot rates are now checked at construction (at most
``min(MAX_RATE, 100 x the steepest step rate)``) and a :class:`ConfigError` names ``R_nr``,
the row and the rate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from auvtrack.errors import AuvtrackError, ConfigError
from auvtrack.trajectories import CsvTrajectory
from auvtrack.trajectories.base import MAX_RATE

# the fuzz report's two tracks (pchip, max_deviation None); attitudes as scalar-first quaternions
CASES = [
    dict(t=[-0.3496202870645603, 14.114678746473775, 145.73851316179304, 145.76699638732876, 591.7461270159374,
            592.0438595295576],
         p=[[0.0, 0.002252227708809317, 0.0], [1e-300, 9.99999999999e-07, 0.01556218171006],
            [10.283246932683534, 0.004345850176329171, 0.1358237748580471],
            [0.0, 341.0344377218889, 0.23489660819563718], [-1.4505100124666725, 0.01205704567157486, 0.0],
            [0.00783114513185898, 0.014405832643501327, 0.013434546532478168]],
         q=[[-0.43875112962918544, -0.41641214148413275, 0.3490250037799067, 0.7157373271041189],
            [0.7732026295106561, 0.3596530504033468, -0.17392041312739207, -0.4925028598403994],
            [0.9835143810264163, -0.12158225059462703, -0.13077272931767575, -0.028560670884562305],
            [-0.1672343356911047, 0.5125539167148911, -0.5884859553880453, 0.6024993275823625],
            [0.7270327911350966, 0.48444442932351783, 0.09375812507349726, -0.47743725189225106],
            [0.396789411537178, 0.6526995219159729, -0.6047840180373211, -0.22533927422727215]],
         sample=295.8471196212465),  # NaN domega_r
    dict(t=[59.13612946868338, 96.25901312226495, 195.6728069324377, 226.06474425631416, 226.66260451170047],
         p=[[0.0, 0.0, 1.000000000001e-06], [9.99999999999e-07, 0.6491535683636971, 0.28051598608762274],
            [0.0, 0.0, 732.6492960455105], [0.04000293486544132, 0.0, 0.002301738396590742],
            [0.0, 0.0, 0.0010814216845370889]],
         q=[[0.9670981728044179, 0.0002493280690413932, 0.22005806264957786, -0.1276538720790904],
            [0.5206309603865465, 0.03168198975987365, 0.7621564185475457, -0.3834804405424297],
            [0.28502840759601067, 0.8548983838780936, 0.18151121968122064, -0.39365116186255805],
            [0.20387917268075753, 0.7697316195765532, 0.15527754192708537, -0.584666915212541],
            [0.9059217966825809, 0.37972227817870924, 0.09009815455957762, 0.1643137617338669]],
         sample=226.66260451170047),  # bare ValueError: Found zero norm quaternions
]


def _R(q):
    return Rotation.from_quat(np.asarray(q, dtype=float), scalar_first=True).as_matrix()


def _finite(traj, times) -> bool:
    return all(np.all(np.isfinite(np.asarray(field))) for t in times for field in traj.sample(float(t)))


def _times(t, rng=None, k=8):
    """Knots, interval midpoints and quarter points, and (with rng) k random times per interval."""
    t = np.asarray(t, dtype=float)
    u = [0.25, 0.5, 0.75] + ([] if rng is None else list(rng.uniform(0.0, 1.0, k)))
    inner = (t[:-1, None] + np.asarray(u)[None, :] * np.diff(t)[:, None]).ravel()
    return np.concatenate([t, inner])


@pytest.mark.parametrize("interpolation", ["pchip", "cubic"])
@pytest.mark.parametrize("case", [0, 1])
def test_diverged_attitude_spline_is_refused_naming_R_nr(case, interpolation):
    c = CASES[case]
    with pytest.raises(ConfigError, match=r"^R_nr: the attitude spline's angular rate at row \d+ \(t = .* s\) is "
                                          r"(inf|nan|[0-9.e+]+) rad/s, more than .* rad/s .*did not converge"):
        CsvTrajectory(c["t"], c["p"], _R(c["q"]), interpolation=interpolation, max_deviation=None)


@pytest.mark.parametrize("case", [0, 1])
def test_diverged_attitude_spline_from_csv_is_refused_with_the_path(case, tmp_path):
    c = CASES[case]
    path = tmp_path / "track.csv"
    rows = ["t,x,y,z,qw,qx,qy,qz"] + [",".join(repr(float(v)) for v in [ti, *pi, *qi])
                                      for ti, pi, qi in zip(c["t"], c["p"], c["q"])]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"track\.csv: R_nr: the attitude spline's angular rate at row \d+"):
        CsvTrajectory.from_csv(path, interpolation="pchip", max_deviation=None)


def test_the_reported_sample_no_longer_escapes_as_a_bare_error():
    """Either refused at construction or finite: never NaN, never scipy's ValueError."""
    for c in CASES:
        try:
            traj = CsvTrajectory(c["t"], c["p"], _R(c["q"]), interpolation="pchip", max_deviation=None)
        except AuvtrackError:
            continue
        assert _finite(traj, [c["sample"]])  # refused now


def test_bundled_example_track_and_even_tracks_are_still_accepted():
    from pathlib import Path

    import auvtrack

    path = Path(auvtrack.__file__).parent / "scenarios" / "example_track.csv"
    for interpolation in ("cubic", "pchip"):
        traj = CsvTrajectory.from_csv(path, interpolation=interpolation, max_deviation=None)
        assert _finite(traj, _times(traj.t))
    rng = np.random.default_rng(20251)
    for _ in range(60):  # evenly spaced knots (gaps within a factor 3), steps up to just below 0.9 pi
        n = int(rng.integers(4, 10))
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(1.0, 3.0, n - 1))])
        rots = [Rotation.identity()]
        for _ in range(n - 1):
            rots.append(rots[-1] * Rotation.from_rotvec(_axis(rng) * rng.uniform(0.0, 0.9 * math.pi * (1 - 1e-6))))
        traj = CsvTrajectory(t, rng.normal(size=(n, 3)), Rotation.concatenate(rots).as_matrix(), max_deviation=None)
        assert _finite(traj, _times(t))


def _axis(rng):
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def _random_track(rng):
    """A track near the limits: knots 1e-6 s to 1e3 s apart (uneven), steps up to just below
    0.9 pi and step rates up to MAX_RATE, positions with speeds up to MAX_RATE."""
    n = int(rng.integers(4, 9))
    gaps = 10.0 ** rng.uniform(-6.0, 3.0, n - 1) if rng.random() < 0.7 else 10.0 ** rng.uniform(-1.0, 1.0, n - 1)
    t = rng.uniform(-100.0, 100.0) + np.concatenate([[0.0], np.cumsum(gaps)])
    gaps = np.diff(t)  # as rounded
    big = rng.choice([0.5, 1.5, 2.5, 0.9 * math.pi * (1 - 1e-9)])
    rots = [Rotation.from_rotvec(_axis(rng) * rng.uniform(0.0, math.pi))]
    for g in gaps:
        angle = min(rng.uniform(0.0, big), 0.999 * MAX_RATE * g)
        rots.append(rots[-1] * Rotation.from_rotvec(_axis(rng) * angle))
    steps = rng.normal(size=(n - 1, 3)) * rng.choice([1e-3, 1.0, 1e3])
    speed = np.linalg.norm(steps, axis=1) / gaps
    steps *= np.minimum(1.0, 0.999 * MAX_RATE / np.maximum(speed, 1e-300))[:, None]
    p = np.concatenate([rng.uniform(-10.0, 10.0, (1, 3)), steps]).cumsum(axis=0)
    return t, p, Rotation.concatenate(rots).as_matrix()


def test_random_tracks_near_the_limits_are_refused_by_name_or_sample_finite():
    rng = np.random.default_rng(1008)
    accepted = refused = 0
    for _ in range(300):
        t, p, R = _random_track(rng)
        interpolation = str(rng.choice(["cubic", "pchip"]))
        try:
            traj = CsvTrajectory(t, p, R, interpolation=interpolation, max_deviation=None)
        except ConfigError as exc:
            assert str(exc).split(":", 1)[0] in ("t", "p_n", "R_nr"), str(exc)
            refused += 1
            continue
        accepted += 1
        times = _times(traj.t, rng)
        assert _finite(traj, times), (t.tolist(), interpolation)
        assert np.all(np.linalg.norm([traj.sample(float(s)).omega_r for s in traj.t], axis=1) <= MAX_RATE)
    assert accepted >= 150 and refused >= 1, (accepted, refused)
