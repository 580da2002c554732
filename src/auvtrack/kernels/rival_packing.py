"""The packed controller of the compiled loop: the geometric law with its printed forms and
the rival laws of :mod:`auvtrack.control.baselines` (pure numpy; no numba here).

The full loop (:func:`auvtrack.kernels._loop._run_full`) reads its controller from one
float64 array ``G`` (the argument that carried the geometric gains). For the corrected
geometric law it is :func:`~auvtrack.kernels.packing.pack_gains` exactly (length
:data:`~auvtrack.kernels.packing.GAINS_SIZE` = 34); for any other controller the gains block
is followed by a controller block at :data:`BLOCK` = 34::

    G[0:34]   gains of V (12): the law's own gains (printed forms), or NEUTRAL_GAINS (rivals,
              which have no certificate: V, V' and the dissipation are recorded NaN)
    G[34]     kind: 1 printed geometric, 2 euler_pid, 3 quaternion, 4 sliding_mode, 5 open_loop
    G[35]     n_states of the controller (0, 6 or 8; the state array has STATE_SLOTS = 8)
    G[36:]    the kind's parameters (offsets relative to BLOCK; matrices row-major 3x3):

    printed     [2] buoyancy  [3] morse_sign  [4] nu_r0_dot  (1.0 = the printed form is used)
                [8:42] the gains the law is evaluated with (``morse_sign``: K and the log
                scale negated, so that Phi'(s) S(Q) flips sign exactly)
                [42:106] the model the law is evaluated with (``buoyancy``: W := 2 B, so that
                the kernel's W - B is B exactly)
    euler_pid   [2:11] kp_pos  [11:20] kd_pos  [20:29] ki_pos  [29:38] kp_att  [38:47] kd_att
                [47:56] ki_att  [56:62] integral_limit  [62] cos_pitch_min
    quaternion  [2:11] kp_pos  [11:20] kd_pos  [20:29] kp_att  [29:38] kd_att
                [38] shortest_path (1.0 / 0.0)  [39] renormalise [1/s]
    sliding     [2:11] lambda_pos  [11:20] lambda_att  [20:23] k_pos  [23:26] k_att
                [26:29] phi_pos  [29:32] phi_att  [32] switching (0 sat, 1 tanh)
    open_loop   (nothing)

The controller's model (``controller.params``) is the loop's ``Pc`` as for the geometric
law. The compiled functions are in :mod:`auvtrack.kernels._rivals`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import NotCompiledError, describe
from .packing import GAINS_SIZE, PARAMS_SIZE, pack_gains, pack_params

__all__ = ["BLOCK", "STATE_SLOTS", "KIND_GEOMETRIC", "KIND_PRINTED", "KIND_EULER_PID", "KIND_QUATERNION",
           "KIND_SLIDING_MODE", "KIND_OPEN_LOOP", "FIRST_UNCERTIFIED", "PRINTED_GAINS", "PRINTED_MODEL",
           "NEUTRAL_GAINS", "pack_controller", "controller_kind"]

BLOCK = GAINS_SIZE  # where the controller block starts
STATE_SLOTS = 8  # length of the loop's controller-state array (the largest n_states, the quaternion law's)

KIND_GEOMETRIC, KIND_PRINTED, KIND_EULER_PID, KIND_QUATERNION, KIND_SLIDING_MODE, KIND_OPEN_LOOP = range(6)
#: kinds >= this have no Lyapunov certificate (interfaces.Controller: V, V', dissipation NaN)
FIRST_UNCERTIFIED = KIND_EULER_PID

# offsets inside the printed block
PRINTED_GAINS, PRINTED_MODEL = 8, 42
_BLOCK_SIZE = {KIND_PRINTED: PRINTED_MODEL + PARAMS_SIZE, KIND_EULER_PID: 63, KIND_QUATERNION: 40, KIND_SLIDING_MODE: 33,
               KIND_OPEN_LOOP: 2}

#: the gains block of a rival law: only read for V, which is then replaced by NaN (scales 1, no 0/0)
NEUTRAL_GAINS = np.zeros(GAINS_SIZE)
NEUTRAL_GAINS[[31, 33]] = 1.0
NEUTRAL_GAINS.setflags(write=False)

def _classes() -> dict:
    """class -> kind of the compiled controllers (exact types: a subclass is not compiled)."""
    from ..control.baselines import EulerPIDController, OpenLoopController, QuaternionController, \
        SlidingModeController
    from ..control.geometric import GeometricController

    return {GeometricController: KIND_GEOMETRIC, EulerPIDController: KIND_EULER_PID,
            QuaternionController: KIND_QUATERNION, SlidingModeController: KIND_SLIDING_MODE,
            OpenLoopController: KIND_OPEN_LOOP}


def controller_kind(controller) -> int:
    """The kind code of ``controller`` (module docstring); raises NotCompiledError for any
    other controller type."""
    classes = _classes()
    kind = classes.get(type(controller))
    if kind is None:
        raise NotCompiledError(f"kernels: controller {type(controller).__name__} is not compiled; expected one of "
                               f"{sorted(c.__name__ for c in classes)}")
    if kind == KIND_GEOMETRIC and controller.printed:
        return KIND_PRINTED
    return kind


def _m(a) -> NDArray:
    return np.asarray(a, dtype=float).reshape(3, 3).ravel()


def pack_controller(controller) -> NDArray[np.float64]:
    """The loop's controller array ``G`` (module docstring) of a GeometricController (any
    shaping, potential and printed forms) or a rival law of :mod:`auvtrack.control.baselines`.

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> from auvtrack.control.baselines import EulerPIDController
    >>> G = pack_controller(EulerPIDController.default_gains(load_vehicle("bluerov2_heavy")))
    >>> G.shape, G[BLOCK:BLOCK + 2].tolist()
    ((97,), [2.0, 6.0])
    """
    kind = controller_kind(controller)
    if kind == KIND_GEOMETRIC:
        return pack_gains(controller.gains)
    b = np.zeros(_BLOCK_SIZE[kind])
    b[0], b[1] = kind, controller.n_states
    c = controller
    if kind == KIND_PRINTED:
        gains = pack_gains(c.gains)
        law_gains, law_model = gains.copy(), pack_params(c.params)
        b[2:5] = [float(n in c.printed) for n in ("buoyancy", "morse_sign", "nu_r0_dot")]
        if "morse_sign" in c.printed:  # (9) printed: -Phi'(s) S(Q); S and s are linear in K, Phi'(s) in (s, a)
            law_gains[0:3] = -law_gains[0:3]
            law_gains[31] = -law_gains[31]
        if "buoyancy" in c.printed:  # (8) printed: -B R^T e3; the kernel forms W - B = 2B - B = B exactly
            law_model[46] = 2.0 * law_model[47]
        b[PRINTED_GAINS:PRINTED_GAINS + GAINS_SIZE] = law_gains
        b[PRINTED_MODEL:PRINTED_MODEL + PARAMS_SIZE] = law_model
        return np.concatenate([gains, b])
    if kind == KIND_EULER_PID:
        for i, name in enumerate(("kp_pos", "kd_pos", "ki_pos", "kp_att", "kd_att", "ki_att")):
            b[2 + 9 * i:11 + 9 * i] = _m(getattr(c, name))
        b[56:62] = c.integral_limit
        b[62] = c.cos_pitch_min
    elif kind == KIND_QUATERNION:
        for i, name in enumerate(("kp_pos", "kd_pos", "kp_att", "kd_att")):
            b[2 + 9 * i:11 + 9 * i] = _m(getattr(c, name))
        b[38] = 1.0 if c.shortest_path else 0.0
        b[39] = c.renormalise
    elif kind == KIND_SLIDING_MODE:
        b[2:11], b[11:20] = _m(c.lambda_pos), _m(c.lambda_att)
        b[20:23], b[23:26], b[26:29], b[29:32] = c.k_pos, c.k_att, c.phi_pos, c.phi_att
        if c.switching not in ("sat", "tanh"):
            raise NotCompiledError(f"kernels: sliding-mode switching {describe(c.switching)} is not compiled; expected "
                                   "'sat' or 'tanh'")
        b[32] = 0.0 if c.switching == "sat" else 1.0
    return np.concatenate([NEUTRAL_GAINS, b])
