"""Section "Lemma 1": the Morse function ``f(Q) = tr(K - KQ)`` on SO(3), its critical
points, Hessians and Morse indices, numerically beside the closed form.

Closed form (errata, Lemma 1). At ``Q_c = diag(q)``, ``q_i = +-1``, the critical points are
``I`` and the rotations by pi about ``e_1, e_2, e_3``; along ``Q_c exp(theta hat(e_j))``

    f = f(Q_c) + (1 - cos theta) sum_{l != j} k_l q_l,

so the Hessian in the body trivialisation ``eta -> f(Q_c exp(hat(eta)))`` is
``diag(sum_{l != j} k_l q_l)``, the values are ``0, 2(k1+k2), 2(k1+k3), 2(k2+k3)`` and the
indices (negative eigenvalues) ``0, 1, 2, 3`` for ``k1 < k2 < k3``. The numbers beside it
come from the functions the controller uses (``attitude_potential_argument``,
``morse_gradient``) evaluated on rotation matrices: central finite differences on SO(3)
and a Newton search for ``S(Q) = 0`` from Haar-random starts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..control.geometric import morse_gradient
from ..control.lyapunov import attitude_potential_argument
from ..geometry import exp_so3, random_rotations
from .document import Numbers, Section, Table, save_figure_files

__all__ = ["critical_points", "hessian_closed_form", "hessian_fd", "newton_critical_points", "build"]

_NAMES = ["I", "diag(-1,-1,1)", "diag(-1,1,-1)", "diag(1,-1,-1)"]
_ROTATIONS = ["identity", "pi about e3", "pi about e2", "pi about e1"]


def critical_points() -> list[NDArray[np.float64]]:
    """The four critical points of (10), ordered by value for ``k1 < k2 < k3``."""
    return [np.diag(np.array(q, dtype=float)) for q in ([1, 1, 1], [-1, -1, 1], [-1, 1, -1], [1, -1, -1])]


def hessian_closed_form(Q: NDArray, K: NDArray) -> NDArray[np.float64]:
    """``diag(sum_{l != j} k_l q_l)`` at ``Q = diag(q)`` (module docstring); shape (3, 3)."""
    q = np.diag(Q)
    return np.diag([sum(K[l] * q[l] for l in range(3) if l != j) for j in range(3)])


def hessian_fd(Q: NDArray, K: NDArray, h: float = 1e-4) -> NDArray[np.float64]:
    """Central second differences of ``eta -> tr(K - K Q exp(hat(eta)))`` at 0 (step ``h`` [rad]),
    symmetrised; shape (3, 3). Error O(h^2) + O(eps / h^2)."""
    f = lambda eta: float(attitude_potential_argument(Q @ exp_so3(eta), K))  # noqa: E731
    E = np.eye(3) * h
    H = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            H[i, j] = (f(E[i] + E[j]) - f(E[i] - E[j]) - f(-E[i] + E[j]) + f(-E[i] - E[j])) / (4 * h * h)
    return 0.5 * (H + H.T)


def newton_critical_points(K: NDArray, starts: int, rng: np.random.Generator, tol: float = 1e-10):
    """Roots of ``S(Q) = 0`` (eq. (7)) found by Newton (scipy ``root``, hybr) in the body
    trivialisation from ``starts`` Haar-random rotations.

    Returns
    -------
    counts : list of int, length 4
        Landings on each point of :func:`critical_points`.
    other : int
        Converged roots that are none of them (Lemma 1: 0).
    failed : int
        Starts where the iteration did not reach ``|S| < tol``.
    """
    from scipy.optimize import root

    crit = critical_points()
    counts, other, failed = [0, 0, 0, 0], 0, 0
    for Q0 in random_rotations(starts, rng):
        sol = root(lambda eta: morse_gradient(Q0 @ exp_so3(eta), K), np.zeros(3), method="hybr", tol=1e-14)
        Q = Q0 @ exp_so3(sol.x)
        if np.linalg.norm(morse_gradient(Q, K)) >= tol:
            failed += 1
            continue
        d = [np.abs(Q - C).max() for C in crit]
        j = int(np.argmin(d))
        if d[j] < 1e-6:
            counts[j] += 1
        else:
            other += 1
    return counts, other, failed


def _figure(K: NDArray):
    import matplotlib.pyplot as plt

    th = np.linspace(-np.pi, np.pi, 241)
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True, sharex=True)
    for ax, C, name, rot in zip(axes.flat, critical_points(), _NAMES, _ROTATIONS):
        H = np.diag(hessian_closed_form(C, K))
        f0 = float(attitude_potential_argument(C, K))
        for j in range(3):
            e = np.eye(3)[j]
            num = [float(attitude_potential_argument(C @ exp_so3(t * e), K)) for t in th]
            ax.plot(np.degrees(th), num, color=f"C{j}", label=f"Q_c exp(theta e{j + 1}^), numeric")
            ax.plot(np.degrees(th), f0 + (1 - np.cos(th)) * H[j], color="k", ls=":", lw=1.2,
                    label="closed form" if j == 0 else None)
        ax.axvline(0.0, color="0.6", lw=0.8)
        idx = int(np.sum(H < 0))
        ax.set(title=f"Q_c = {name} ({rot}): value {f0:g}, index {idx}", ylabel="tr(K - KQ)")
        ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("theta [deg] along the great circle through Q_c")
    fig.suptitle(f"tr(K - KQ) along the great circles through its four critical points, K = diag{tuple(K.tolist())}",
                 fontsize=10)
    return fig


def build(ctx) -> Section:
    """The Lemma 1 section (see the module docstring)."""
    sc = ctx.shortened("large_error_flip")
    K = np.asarray(sc.controller.K, dtype=float)
    n = Numbers("lemma1")
    crit = critical_points()
    rng = np.random.default_rng(np.random.SeedSequence(20090610))
    starts = ctx.settings.newton_starts
    counts, other, failed = newton_critical_points(K, starts, rng)
    rows, worst, idx_fd, idx_cf, values = [], 0.0, [], [], []
    for C, name, rot, hits in zip(crit, _NAMES, _ROTATIONS, counts):
        Hf = np.linalg.eigvalsh(hessian_fd(C, K))
        Hc = np.sort(np.diag(hessian_closed_form(C, K)))
        val = float(attitude_potential_argument(C, K))
        q = np.diag(C)
        closed_val = float(sum(K[i] * (1 - q[i]) for i in range(3)))  # sum k_i (1 - q_i): 2 (k_a + k_b)
        worst = max(worst, float(np.abs(Hf - Hc).max()))
        idx_fd.append(int(np.sum(Hf < 0)))
        idx_cf.append(int(np.sum(Hc < 0)))
        values.append(val)
        rows.append([name, rot, val, closed_val, float(np.linalg.norm(morse_gradient(C, K))), *Hf, *Hc,
                     float(np.abs(Hf - Hc).max()), idx_fd[-1], idx_cf[-1], hits])
    table = Table("lemma1_critical_points", f"Critical points of tr(K - KQ), K = diag{tuple(K.tolist())}: value, "
                  f"gradient |S(Q)| (eq. 7), Hessian eigenvalues by finite differences on SO(3) (h = 1e-4 rad) and in "
                  f"closed form, Morse index, landings of the Newton search from {starts} Haar-random starts",
                  ["critical point", "rotation", "value", "value closed form", "|S(Q)|", "hess fd 1", "hess fd 2",
                   "hess fd 3", "hess closed 1", "hess closed 2", "hess closed 3", "max |fd - closed|",
                   "index fd", "index closed", "Newton landings"], rows)
    found = sum(1 for c in counts if c > 0)
    agree = idx_fd == idx_cf == [0, 1, 2, 3] and other == 0 and found == 4 and worst < 1e-5
    claim = ("Lemma 1 states that tr(K - KQ) (composed with Phi) has exactly the four non-degenerate critical points "
             "(10): I and the three rotations by pi about the principal axes of K, with I the unique minimum; "
             "Theorem 1 uses that the other three are unstable (Lemma 2).")
    finding = (f"For K = diag{tuple(K.tolist())} the finite-difference Hessians on SO(3) match the closed form "
               f"diag(sum over l != j of k_l q_l) to {n('hess_err', worst, '', '.1e', 'largest |fd - closed form|')}, "
               f"with Morse indices {n('indices', ', '.join(map(str, idx_fd)), what='indices by finite differences')} "
               f"and values {n('values', ', '.join(f'{v:g}' for v in values), what='critical values')} "
               f"(0, 2(k1+k2), 2(k1+k3), 2(k2+k3)). Newton's method from "
               f"{n('starts', starts, what='Haar-random starts')} Haar-random starts converged "
               f"{n('converged', starts - failed, what='starts that converged')} times, always to one of the four "
               f"points ({n('landings', ', '.join(map(str, counts)), what='landings on I, e3, e2, e1 rotations')} "
               f"landings), and to no other root ({n('other_roots', other, what='other roots found')}). "
               + ("This agrees with the lemma; the errata note that distinct k_i suffice (no ordering needed)."
                  if agree else "This does NOT agree with the lemma as stated: see the table."))
    fig = save_figure_files(_figure(K), ctx.out, "lemma1_great_circles",
                            "tr(K - KQ) along Q_c exp(theta e_j^) through each critical point Q_c: numeric (solid) "
                            "and the closed form f(Q_c) + (1 - cos theta) H_jj (dotted); the curvature at theta = 0 is "
                            "the Hessian eigenvalue, its sign gives the index")
    return Section("lemma1", "Lemma 1: the Morse function and its critical points", claim, finding, n, [fig], [table])
