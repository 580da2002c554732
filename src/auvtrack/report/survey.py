"""Section "a survey under a current": the bundled lawnmower ``survey`` (BlueROV2 Heavy,
eight thrusters) with a constant current that the controller does not know, without
compensation and with the momentum observer; the thrust check of the mission before the
run, in still water and in that current (docs/missions.md). In quick mode the survey is
smaller (two 6 m lines, 0.1 m/s^2 ramps) and the still-water run is left out.
"""

from __future__ import annotations

import numpy as np

from ..models import load_vehicle
from ..sim.scenario import build_run
from .document import Numbers, Section, Table, save_figure_files
from .runs import finite_max

__all__ = ["CURRENT", "OBSERVER", "build"]

CURRENT = {"type": "constant", "velocity": [0.1, 0.05, 0.0]}
"""The current of the survey runs (NED [m/s]), as in docs/missions.md."""
OBSERVER = {"type": "observer", "k_F": 1.0, "k_T": 2.0}
"""The momentum observer's rates [1/s] (errata)."""
_QUICK_SURVEY = {"length": 6.0, "width": 3.0, "max_acceleration": 0.1}


def _scenario(ctx, **sections):
    traj = dict(_QUICK_SURVEY) if ctx.settings.quick else {}
    sc = ctx.shortened("survey", cap=1e9, trajectory=traj, **sections)
    t_end = build_run(sc).trajectory.t_end
    cap = float(np.ceil(t_end + 10.0)) if ctx.settings.quick else None
    return ctx.shortened("survey", cap=cap, trajectory=traj, **sections)


def build(ctx) -> Section:
    """The survey section (see the module docstring)."""
    n = Numbers("survey")
    variants = {"with current, no compensation": dict(current=CURRENT),
                "with current, momentum observer": dict(current=CURRENT, rejection=OBSERVER)}
    if not ctx.settings.quick:
        variants = {"still water": {}, **variants}
    runs = {}
    for label, sections in variants.items():
        sc = _scenario(ctx, **sections)
        runs[label] = (sc, ctx.run(f"survey/{label}", sc))
    sc0 = next(iter(runs.values()))[0]
    mission = build_run(sc0).trajectory
    veh = load_vehicle(sc0.vehicle.name)
    margin = sc0.trajectory.thrust_margin
    still = mission.feasibility(veh, margin=margin)
    moving = mission.feasibility(veh, margin=margin, current=CURRENT["velocity"])
    rows = []
    for label, (sc, res) in runs.items():
        s = res.summary()
        late = np.asarray(res.position_error)[res.t > 20.0]
        rep = moving if sc.current is not None else still
        rows.append([label, None if sc.current is None else str(tuple(sc.current.velocity)), s.compensator,
                     sc.simulation.duration, sc.simulation.dt, rep.peak_ratio, s.final_position_error,
                     finite_max(late), s.final_attitude_error_deg, 100 * s.thrusters.peak_use,
                     100 * s.thrusters.saturated_fraction, "converged" if s.converged else s.status])
    table = Table("survey", f"Lawnmower survey ({mission.waypoints.shape[0] // 2} lines, {mission.length:.1f} m in "
                  f"{mission.t_end:.1f} s) with the BlueROV2's thrusters: the mission's thrust check (demand over "
                  f"reach at {100 * margin:.0f} % of the limits, before the run), then the run",
                  ["variant", "current NED [m/s]", "compensation", "duration [s]", "dt [s]",
                   "checked demand / reach", "final position error [m]", "max position error after 20 s [m]",
                   "final attitude error [deg]", "peak thruster use [%]", "time saturated [%]", "status"], rows)
    s_none = runs["with current, no compensation"][1].summary()
    r_obs = runs["with current, momentum observer"][1]
    s_obs = r_obs.summary()
    late_obs = finite_max(np.asarray(r_obs.position_error)[r_obs.t > 20.0])
    speed = float(np.linalg.norm(CURRENT["velocity"]))
    claim = ("The paper's aim is to carry open-loop-planned trajectories from a pool into the ocean, where currents "
             "act; it promises tracking with disturbance rejection, but shows no mission.")
    ratio_still = n("ratio_still", still.peak_ratio, "", ".2f", "demand/reach, still water")
    ratio_cur = n("ratio_current", moving.peak_ratio, "", ".2f", "demand/reach, in the current")
    finding = (f"Before the run the mission needs {ratio_still} of the thrusters' reach in still water and "
               f"{ratio_cur} in the {n('speed', speed, 'm/s', '.2f', 'current speed')} current (drag on the velocity "
               f"relative to the water). Without compensation the unknown current leaves "
               f"{n('none_final', s_none.final_position_error, 'm', '.3g', 'final error, no compensation')} of "
               f"final error; the momentum observer brings it to "
               f"{n('obs_final', s_obs.final_position_error, 'm', '.2g', 'final error, observer')} (at most "
               f"{n('obs_late', late_obs, 'm', '.2g', 'max error after 20 s, observer')} after the first 20 s, "
               f"peak thruster use {n('obs_use', 100 * s_obs.thrusters.peak_use, '%', '.0f', 'peak thruster use')}, "
               f"saturated {n('obs_sat', 100 * s_obs.thrusters.saturated_fraction, '%', '.1f', 'time saturated')} "
               f"of the time).")
    return Section("survey", "A survey mission under a current", claim, finding, n, [_figure(ctx, runs)], [table])


def _figure(ctx, runs):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), constrained_layout=True)
    first = next(iter(runs.values()))[1]
    axes[0].plot(first.ref_p_n[:, 1], first.ref_p_n[:, 0], color="k", ls="--", lw=1, label="reference")
    for i, (label, (sc, res)) in enumerate(runs.items()):
        axes[0].plot(res.p_n[:, 1], res.p_n[:, 0], color=f"C{i}", lw=1, label=label)
        pe = np.asarray(res.position_error)
        axes[1].semilogy(res.t, np.where(pe > 0, pe, np.nan), color=f"C{i}", lw=1, label=label)
    axes[0].set(xlabel="east [m]", ylabel="north [m]", title="Track (top view)", aspect="equal")
    axes[1].set(xlabel="t [s]", ylabel="|x| [m]", title="Position error")
    for ax in axes:
        ax.legend(fontsize=7)
    return save_figure_files(fig, ctx.out, "survey",
                             "The survey under a current: track against the reference, position error")
