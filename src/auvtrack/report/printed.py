"""Section "the printed equations": each typo the errata correct, run literally
(``[controller] variant = "printed"``, ``printed = [...]``), beside the corrected law on the
same scenario with the demand applied (ideal actuation, the theorem's setting).

* ``buoyancy``: (8) cancels ``-rho g V R^T e3 = -B R^T e3`` instead of ``-(W - B) R^T e3``;
  the uncancelled ``(W - 2B) R^T e3`` is balanced by the position term, a quasi-static
  offset ``|W - 2B| / N`` along e3 (errata; N a multiple of I).
* ``morse_sign``: (9) with ``-Phi' S(Q)``: the attitude potential repels; Q goes to the
  maximum of ``tr(K - KQ)``, the rotation by pi about e1 for ``k1 < k2 < k3``.
* ``nu_r0_dot``: (8) with ``M Q^T nu_r0'`` for ``M Q^T nu_r'``: the identity of Theorem 1
  no longer holds (errata: a residual of a few per cent of the dissipation).
"""

from __future__ import annotations

import numpy as np

from ..control import PRINTED_FORMS
from ..models import load_vehicle
from .document import Numbers, Section, Table, save_figure_files
from .lemma1 import critical_points
from .runs import finite_max

__all__ = ["CASES", "relative_residual", "build"]

#: printed form -> bundled scenario it is run on
CASES = {"buoyancy": "station_keeping", "morse_sign": "station_keeping", "nu_r0_dot": "helix_default"}
QUICK_CAP = 20.0
"""Duration of these runs in quick mode [s]."""
_CRIT = ["I", "diag(-1,-1,1)", "diag(-1,1,-1)", "diag(1,-1,-1)"]


def relative_residual(res) -> float:
    """Median over the samples of ``|V' + v'L_nu v + w'L_Om w| / (v'L_nu v + w'L_Om w)``
    (samples where the dissipation exceeds 1e-6 of its peak)."""
    d = np.asarray(res.dissipation)
    r = np.abs(np.asarray(res.V_dot) + d)
    m = np.isfinite(d) & (d > 1e-6 * finite_max(d))
    return float(np.median(r[m] / d[m])) if m.any() else float("nan")


def _nearest_critical(Q) -> tuple[str, float]:
    d = [float(np.abs(Q - C).max()) for C in critical_points()]
    j = int(np.argmin(d))
    return _CRIT[j], d[j]


def build(ctx) -> Section:
    """The printed-forms section (see the module docstring)."""
    n = Numbers("printed")
    rows, pairs = [], {}
    for form, base in CASES.items():
        corr = ctx.shortened(base, cap=QUICK_CAP, actuators={"type": "ideal"})
        prin = ctx.shortened(base, cap=QUICK_CAP, actuators={"type": "ideal"},
                             controller={"variant": "printed", "printed": [form]})
        rc = ctx.run(f"{base}/ideal", corr, ideal=True)
        rp = ctx.run(f"{base}/printed:{form}", prin, ideal=True)
        pairs[form] = (corr, rc, rp)
        for label, res in (("corrected (errata)", rc), (f"printed {form}", rp)):
            s = res.summary()
            crit, dist = _nearest_critical(res.Q[-1])
            rows.append([form, base, label, corr.simulation.duration, corr.simulation.dt, relative_residual(res),
                         finite_max(np.abs(np.asarray(res.V_dot) + np.asarray(res.dissipation))),
                         s.final_position_error, float(res.x[-1][2]), s.final_attitude_error_deg, crit, dist,
                         "converged" if s.converged else s.status])
    table = Table("printed_forms", "Each printed typo run literally against the corrected law (ideal actuation): "
                  "median relative residual of V' = -v'L_nu v - w'L_Om w, final errors, the critical point of Lemma "
                  "1 nearest to the final Q",
                  ["printed form", "scenario", "law", "duration [s]", "dt [s]", "median residual / dissipation",
                   "max residual [W]", "final position error [m]", "final x_3 (down) [m]", "final attitude error [deg]",
                   "nearest critical point", "distance (max entry)", "status"], rows)
    sc, rc, rb = pairs["buoyancy"]
    veh = load_vehicle(sc.vehicle.name)
    N = float(np.max(sc.controller.N)) if np.ndim(sc.controller.N) else float(sc.controller.N)
    predicted = abs(veh.W - 2 * veh.B) / N
    _, _, rm = pairs["morse_sign"]
    crit_m, dist_m = _nearest_critical(rm.Q[-1])
    K = np.asarray(sc.controller.K, dtype=float)
    top = _CRIT[int(np.argmax([float(np.sum(K * (1 - np.diag(C)))) for C in critical_points()]))]  # max of tr(K - KQ)
    _, rh, rn = pairs["nu_r0_dot"]
    claim = ("The paper prints (2) and (8) with +rho g V R^T e3 (buoyancy along gravity, weight left out), derives "
             "(8) with nu_r0' in place of the full nu_r', and its (9) has the sign of the Morse term as printed; "
             "with them it states V' = -v'L_nu v - w'L_Om w and almost-global convergence.")
    offset = n("buoy_offset", abs(float(rb.x[-1][2])), "m", ".3g", "final depth offset, printed buoyancy")
    pred = n("buoy_pred", predicted, "m", ".3g", "predicted offset |W - 2B|/N")
    corr = n("buoy_corr", rc.summary().final_position_error, "m", ".1e", "corrected final error")
    m_final = n("morse_final", rm.summary().final_attitude_error_deg, "deg", ".4g", "final attitude error, printed")
    where = ("the maximum of tr(K - KQ)" if crit_m == top else "a critical point of Lemma 1" if dist_m < 1e-3
             else "none of the critical points: the nearest")
    nu_res = n("nu_res", 100 * relative_residual(rn), "%", ".2g", "median relative residual, printed nu_r0_dot")
    nu_corr = n("nu_res_corr", relative_residual(rh), "", ".1e", "corrected median relative residual")
    nu_final = n("nu_final", rn.summary().final_position_error, "m", ".1e", "final error, printed nu_r0_dot")
    finding = (f"Run literally, the printed buoyancy term leaves the vehicle {offset} off in depth (predicted "
               f"|W - 2B|/N = {pred}; corrected {corr}). The flipped Morse sign ends at {m_final} attitude error, at "
               f"Q = {n('morse_point', crit_m, what='critical point reached')} ({where}, within "
               f"{n('morse_dist', dist_m, '', '.1e', 'distance to it')}). With nu_r0' for nu_r' the identity of "
               f"Theorem 1 fails by a median {nu_res} of the dissipation (corrected: {nu_corr})"
               + (", though on this run it still converges" if rn.summary().converged else
                  ", and on this run it does not converge")
               + f" ({nu_final}): the proof no longer covers it.")
    notes = ["Printed forms (auvtrack.control.PRINTED_FORMS): " + "; ".join(f"`{k}`: {v}" for k, v in
                                                                          PRINTED_FORMS.items())]
    return Section("printed", "The printed equations run literally, beside the corrected ones", claim, finding, n,
                   [_figure(ctx, pairs, predicted)], [table], notes)


def _figure(ctx, pairs, predicted):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    _, rc, rp = pairs["buoyancy"]
    ax = axes[0]
    ax.plot(rc.t, rc.x[:, 2], label="corrected")
    ax.plot(rp.t, rp.x[:, 2], label="printed buoyancy")
    ax.axhline(-predicted, color="k", ls=":", lw=1, label="-|W - 2B|/N")
    ax.set(xlabel="t [s]", ylabel="x_3 (down) [m]", title="(8): buoyancy term")
    _, rc, rp = pairs["morse_sign"]
    ax = axes[1]
    ax.plot(rc.t, np.degrees(rc.attitude_error), label="corrected")
    ax.plot(rp.t, np.degrees(rp.attitude_error), label="printed Morse sign")
    ax.set(xlabel="t [s]", ylabel="attitude error [deg]", title="(9): sign of the Morse term")
    _, rc, rp = pairs["nu_r0_dot"]
    ax = axes[2]
    for res, lab in ((rc, "corrected"), (rp, "printed nu_r0'")):
        d = np.asarray(res.dissipation)
        r = np.abs(np.asarray(res.V_dot) + d) / np.where(d > 0, d, np.nan)
        ax.semilogy(res.t, np.where(r > 0, r, np.nan), lw=1, label=lab)
    ax.set(xlabel="t [s]", ylabel="|V' + diss| / diss", title="(8): nu_r' or nu_r0' (identity of Theorem 1)")
    for ax in axes:
        ax.legend(fontsize=8)
    return save_figure_files(fig, ctx.out, "printed_forms",
                             "The printed typos against the corrected law: depth error with the printed buoyancy term, "
                             "attitude error with the flipped Morse sign, relative residual of the Theorem 1 identity "
                             "with nu_r0' for nu_r'")
