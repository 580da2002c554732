"""Section "Section V": disturbance rejection with the paper's scheme (25)-(30) and with
the momentum observer of the errata.

Predicted offset of an unknown constant current (errata): at rest at the station the
plant's drag acts on ``nu_rel = -R^T v_c`` (eq. (2) with a current), the law cancels drag
with the ground velocity (zero), and the paper's generator estimate decays (29); the
position term balances the drag, ``N x = D(nu_rel) nu_rel`` (Q = I), so
``|x| = |N^-1 D(nu_rel) nu_rel|``.
"""

from __future__ import annotations

import numpy as np

from ..control.gains import spd_matrix
from ..models import load_vehicle
from ..models.plant import drag_force
from ..plotting import disturbance_figure
from .document import Numbers, Section, Table, save_figure_files

__all__ = ["current_offset", "build"]


def current_offset(sc, res) -> float:
    """Predicted steady position error [m] of an unknown constant current at a station
    (module docstring); ``sc`` the scenario, ``res`` its result (for R_r)."""
    veh = load_vehicle(sc.vehicle.name)
    R_r = np.asarray(res.ref_R_nr[-1])
    F = drag_force(-R_r.T @ np.asarray(sc.current.velocity, dtype=float), veh)  # D(nu_rel) nu_rel, nu_rel = -R^T v_c
    return float(np.linalg.norm(np.linalg.solve(spd_matrix("N", sc.controller.N), F)))


_NOISE = {"position_std": 0.01, "attitude_std_deg": 0.3, "velocity_std": 0.01, "angular_velocity_std_deg_s": 0.3,
          "seed": 7}


def build(ctx) -> Section:
    """The Section V section (see the module docstring)."""
    n = Numbers("section5")
    runs = _runs(ctx)
    rows = []
    by = {}
    for key, what, sc, res in runs:
        s = res.summary()
        half = res.t >= 0.5 * res.t[-1]
        pe = np.asarray(res.position_error)
        pred = current_offset(sc, res) if key == "current_paper" else None
        rows.append([key, what, s.compensator, sc.simulation.duration, sc.simulation.dt, res.metadata.get("path"),
                     s.final_position_error, float(np.sqrt(np.mean(pe[half] ** 2))), s.final_attitude_error_deg,
                     s.peak_force_comp_error, s.final_force_comp_error, s.final_torque_comp_error, pred,
                     s.peak_bound_ratio, s.bound_held])
        by[key] = (sc, res, s)
    table = Table("section5", "Disturbances and their rejection: final and late (second half, RMS) position errors, "
                  "compensation errors |phi_u - phi_u^c| and |tau_u - tau_u^c| (lumped phi_u: everything the "
                  "controller's model and the control do not explain), the predicted offset of an unknown current, "
                  "the disturbance models' declared bounds",
                  ["scenario", "case", "compensation", "duration [s]", "dt [s]", "loop", "final position error [m]",
                   "RMS position error, 2nd half [m]", "final attitude error [deg]", "peak |phi~| [N]",
                   "final |phi~| [N]", "final |tau~| [N m]", "predicted offset [m]", "peak size / declared bound",
                   "bound held"], rows)
    im, cp, co = by["internal_model_rejection"][2], by["current_paper"][2], by["current_observer"][2]
    gm, go = by["gauss_markov_mismatch"][2], by["gauss_markov_observer"][2]
    pred = current_offset(*by["current_paper"][:2])
    res_nz = by["current_observer+noise"][1]
    late = res_nz.t >= 0.5 * res_nz.t[-1]
    noise_rms = float(np.sqrt(np.mean(np.asarray(res_nz.position_error)[late] ** 2)))
    claim = ("Theorem 2 (with Proposition 1 and Corollary 1): with the disturbance-rejection inputs (25)-(30) the "
             "tracking errors converge almost globally while bounded uncertain forces and moments obeying the internal "
             "model (15)-(18) are rejected; the estimates may come from an a priori model or a state estimation "
             "scheme.")
    exact = im.peak_force_comp_error < 1e-9
    kept = cp.final_position_error > 0.5 * pred
    removed = co.final_position_error < 0.05 * cp.final_position_error
    im_comp = n("im_comp", im.peak_force_comp_error, "N", ".1e", "peak force compensation error, internal model")
    im_final = n("im_final", im.final_position_error, "m", ".1e", "final error, internal model")
    paper = n("paper_offset", cp.final_position_error, "m", ".3g", "final offset, paper scheme")
    paper_pred = n("paper_pred", pred, "m", ".3g", "predicted offset |N^-1 D(nu_rel) nu_rel|")
    obs = n("obs_final", co.final_position_error, "m", ".1e", "final error, observer")
    gm_final = n("gm_final", gm.final_position_error, "m", ".3g", "final error, no compensation")
    go_final = n("go_final", go.final_position_error, "m", ".3g", "final error, observer")
    nz = n("noise_rms", noise_rms, "m", ".2g", "RMS error of the 2nd half, noise + observer")
    finding = ("Inside the internal model the generator cancels the disturbance "
               + ("exactly" if exact else "only approximately")
               + f": |phi_u - phi_u^c| stays below {im_comp} and the error falls to {im_final}. An unknown constant "
               f"current is "
               + ("not rejected by the paper's scheme, which has no measurement" if kept else
                  "largely rejected by the paper's scheme")
               + f": an offset of {paper} remains (predicted |N^-1 D(nu_rel) nu_rel| = {paper_pred}), while the "
               f"momentum observer " + (f"removes it ({obs})" if removed else f"leaves {obs}")
               + f". With a Gauss-Markov current, 20 % model mismatch and sensor noise the error is {gm_final} without "
               f"compensation and {go_final} with the observer; sensor noise alone leaves the observer a late RMS "
               f"error of {nz}. "
               + ("So the paper's claim holds only for disturbances its generator already reproduces; with the "
                  "observer as the state estimation scheme it holds for a constant unknown current."
                  if exact and kept and removed else
                  "These numbers do not follow the errata's prediction in every case: see the table."))
    _, res_im, _ = by["internal_model_rejection"]
    figs = [_figure(ctx, runs),
            save_figure_files(disturbance_figure(res_im, title="internal_model_rejection: inside the internal model"),
                              ctx.out, "section5_internal_model",
                              "Disturbance inside the internal model: phi_u against phi_u^c (eq. 27), the "
                              "compensation errors and V, V_bar (auvtrack.plotting.disturbance_figure)")]
    return Section("section5", "Section V: disturbance rejection", claim, finding, n, figs, [table])


def _figure(ctx, runs):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.3), constrained_layout=True)
    for i, (key, what, sc, res) in enumerate(runs):
        pe = np.asarray(res.position_error)
        axes[0].semilogy(res.t, np.where(pe > 0, pe, np.nan), color=f"C{i}", lw=1, label=key)
        pt = np.linalg.norm(res.phi_tilde, axis=1)
        axes[1].semilogy(res.t, np.where(pt > 0, pt, np.nan), color=f"C{i}", lw=1, label=key)
    axes[0].set(xlabel="t [s]", ylabel="|x| [m]", title="Position error")
    axes[1].set(xlabel="t [s]", ylabel="|phi_u - phi_u^c| [N]", title="Force compensation error (lumped phi_u)")
    for ax in axes:
        ax.legend(fontsize=7)
    return save_figure_files(fig, ctx.out, "section5_errors",
                             "Position error and force compensation error of the Section V runs")


def _runs(ctx):
    gm = ctx.shortened("gauss_markov_mismatch", cap=60.0)
    noise = dict(gm.noise.model_dump()) if gm.noise is not None else _NOISE
    cases = [
        ("internal_model_rejection", "disturbance inside the internal model (16)-(18)", 20.0, {}),
        ("current_paper", "unknown constant current, paper's scheme (generator estimates)", 30.0, {}),
        ("current_observer", "unknown constant current, momentum observer", 30.0, {}),
        ("gauss_markov_mismatch", "Gauss-Markov current, 20 % model mismatch, sensor noise; no compensation", 60.0, {}),
        ("gauss_markov_observer", "as above, momentum observer", 60.0, {}),
        ("current_observer", "sensor noise (that of gauss_markov_mismatch) with the observer", 30.0,
         {"noise": noise}),
    ]
    out = []
    for name, what, cap, extra in cases:
        sc = ctx.shortened(name, cap=cap, **extra)
        key = name + ("+noise" if extra else "")
        out.append((key, what, sc, ctx.run(key, sc)))
    return out
