"""Section "rival controllers": the geometric law against the Euler-angle PID, quaternion
feedback, sliding mode and open-loop feed-forward on the bundled ``compare_*`` scenarios
(same vehicle, reference, start, current and thrusters), with
:func:`auvtrack.sim.compare.compare_controllers` and :func:`auvtrack.plotting.comparison_figure`.
"""

from __future__ import annotations

import time

import numpy as np

from ..plotting import comparison_figure
from ..sim.compare import COLUMNS, compare_controllers
from ..sim.scenario import CONTROLLER_TYPES
from .document import Numbers, Section, Table, save_figure_files

__all__ = ["SCENARIOS", "build"]

#: bundled scenario -> duration cap in quick mode [s] (the flips end at 20 s)
SCENARIOS = {"compare_flip": 21.0, "compare_pitch90": 21.0, "compare_current": 20.0}


def build(ctx) -> Section:
    """The rival-controller section (see the module docstring)."""
    n = Numbers("rivals")
    controllers = list(CONTROLLER_TYPES)
    rows, figs, cmps, results = [], [], {}, {}
    for name, cap in SCENARIOS.items():
        sc = ctx.shortened(name, cap=cap)
        t0 = time.perf_counter()
        cmp_ = compare_controllers(sc, controllers)
        ctx.log(f"    {name}: {len(controllers)} controllers, {sc.simulation.duration:g} s at dt "
                f"{sc.simulation.dt:g} s, {time.perf_counter() - t0:.1f} s")
        cmps[name] = {r.controller: r for r in cmp_.rows}
        results[name] = cmp_.results
        for r in cmp_.rows:
            rows.append([name, sc.simulation.duration, sc.simulation.dt, r.controller, r.final_position,
                         r.rms_position, r.peak_position, r.final_attitude, r.rms_attitude, r.peak_attitude,
                         r.settling_time, r.peak_thrust, r.peak_use, r.time_saturated, r.status])
        figs.append(save_figure_files(comparison_figure(cmp_.results, title=f"{name}: {sc.scenario.description}"),
                                      ctx.out, f"rivals_{name}",
                                      f"{name}: every controller on the same scenario and thrusters "
                                      f"(auvtrack.plotting.comparison_figure)"))
    header = ["scenario", "duration [s]", "dt [s]"] + [h + (f" [{u}]" if u else "") for h, u in COLUMNS.values()]
    table = Table("rivals", "Rival controllers on the compare_* scenarios, BlueROV2 Heavy with its thrusters "
                  "(auvtrack compare): final, RMS and peak errors, settling (0.05 m, 2 deg), thrust against the limits",
                  header, rows)
    p90, fl, cu = cmps["compare_pitch90"], cmps["compare_flip"], cmps["compare_current"]
    conv_flip = [c for c, r in fl.items() if r.status == "converged"]
    conv_cur = [c for c, r in cu.items() if r.status == "converged"]
    best_cur = min(cu.values(), key=lambda r: r.final_position)
    initial = float(np.degrees(results["compare_pitch90"]["geometric"].attitude_error[0]))
    claim = ("Section III argues that local methods are unsuited to a highly manoeuvrable AUV performing large "
             "motions, and that the geometric law on TSE(3) tracks them (almost globally, without the singularities "
             "of attitude coordinates); the paper itself compares with no other controller.")
    pid, geo = p90["euler_pid"], p90["geometric"]
    pid_peak = n("pid_peak", pid.peak_attitude, "deg", ".3g", "peak attitude error, Euler PID, pitch 90")
    pid_sat = n("pid_sat", pid.time_saturated, "%", ".1f", "time saturated, Euler PID, pitch 90")
    geo_peak = n("geo_peak", geo.peak_attitude, "deg", ".3g", "peak attitude error, geometric, pitch 90")
    geo_sat = n("geo_sat", geo.time_saturated, "%", ".1f", "time saturated, geometric, pitch 90")
    at_start = abs(geo.peak_attitude - initial) < 1e-6 * max(1.0, initial)
    flip_conv = n("flip_conv", len(conv_flip), what="controllers converged in compare_flip")
    finding = (f"Through a pitch of 90 degrees (compare_pitch90) the Euler-angle PID peaks at {pid_peak} of attitude "
               f"error and saturates the thrusters {pid_sat} of the time, against {geo_peak}"
               + (" (its initial error)" if at_start else "") + f" and {geo_sat} for the geometric law. "
               f"In the roll flip {flip_conv} of {len(controllers)} controllers converge "
               f"({', '.join(conv_flip) or 'none'})")
    if fl["open_loop"].status != "converged":
        ol = n("ol_final", fl["open_loop"].final_attitude, "deg", ".3g", "final attitude error, open loop, flip")
        finding += f"; open-loop feed-forward ends {ol} off"
    cur_best = n("cur_best", best_cur.final_position, "m", ".3g", "smallest final error, compare_current")
    cur_geo = n("cur_geo", cu["geometric"].final_position, "m", ".3g", "final error, geometric, current")
    finding += (". Under the unknown current (compare_current) "
                + (f"{', '.join(conv_cur)} converge" if conv_cur else "none converges")
                + f"; the smallest final error is {best_cur.controller}'s {cur_best}, the geometric law's {cur_geo}")
    if cu["geometric"].status != "converged":
        finding += (" (it cancels drag with the ground velocity, so the unknown current acts as negative damping; "
                    "docs/seams.md): rejection needs the observer (Section V)")
    finding += "."
    return Section("rivals", "Rival controllers", claim, finding, n, figs, [table])
