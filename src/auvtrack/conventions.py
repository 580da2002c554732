"""Frames, units and the symbol table linking code names to the paper and to Fossen.

Frames
------
* World ``n``: North-East-Down (NED), inertial; ``E3 = (0, 0, 1)`` points down, along
  gravity.
* Body ``b``: Forward-Right-Down (FRD), origin at the centre of gravity C_G (the paper's
  assumption, Section II).
* Reference ``r``: the frame of the reference trajectory, ``(p_nr, R_nr)`` = the paper's
  ``(b_r, R_r)``.

Units are SI inside the package (m, s, kg, N, N m, rad). Degrees are accepted only at the
edges: scenario keys ending in ``_deg`` or ``_deg_s``, CLI output and figure axes.

Symbol table (code name -> paper -> Fossen/SNAME)
-------------------------------------------------
=============  =================  ==========================================
code           paper              meaning
=============  =================  ==========================================
``p_n``        ``b``              position of C_G in NED [m]
``R_nb``       ``R``              attitude, body FRD -> world NED
``nu_b``       ``nu``             body linear velocity (u, v, w) [m/s]
``omega_b``    ``Omega``          body angular velocity (p, q, r) [rad/s]
``M``          ``M``              m I + added mass (-X_udot, -Y_vdot, -Z_wdot) [kg]
``J``          ``J``              I_g + added inertia (-K_pdot, ...) [kg m^2]
``W``          ``m g``            weight [N]
``B``          ``rho g V``        buoyancy [N]
``r_B``        ``r_CB``           C_G -> C_B in body frame [m]
``x``          ``x``              position error in reference frame, eq. (4)
``Q``          ``Q``              attitude error ``R_r^T R``, eq. (4)
``v``, ``w``   ``v``, ``omega``   velocity errors, eq. (4)
=============  =================  ==========================================
"""

from __future__ import annotations

import numpy as np

E3 = np.array([0.0, 0.0, 1.0])
"""Unit vector along gravity in NED (the paper's ``e_3``)."""

G_STANDARD = 9.80665
"""Standard gravity [m/s^2] (used when a vehicle file gives none)."""

NOT_NUMBERS = (bool, np.bool_, np.timedelta64, np.datetime64)
"""Types that Python or numpy count as numbers, or that compare with them, but that are no
value of a physical quantity here: booleans, and numpy's time types (``np.timedelta64``
subclasses ``np.signedinteger``, so ``numbers.Real``; as a time it had raised numpy's
UFuncTypeError inside ``sample``). Tested with ``isinstance`` before ``numbers.Real``."""

STATE_SIZE = 18
"""Length of the flat state vector ``[p_n (3), R_nb row-major (9), nu_b (3), omega_b (3)]``."""
