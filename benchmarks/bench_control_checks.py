"""Cost of the argument checks of the control layer (issue 7, session 7): the Controller
protocol's checked ``demand`` against its unchecked body, per controller, and a 10 s
``simulate`` of each law, in one run (compare only within it). With ``--baseline SRC``
(the ``src`` folder of a checkout before the checks, e.g. a worktree of d1bc958) the same
simulations run in a subprocess on that code, interleaved, for a before/after in the same
conditions.

    python benchmarks/bench_control_checks.py [--baseline /path/to/old/src]
"""

import argparse
import os
import subprocess
import sys
import time
import timeit

SIM = r"""
import time, numpy as np, auvtrack as A
from auvtrack.trajectories import StationKeeping
from auvtrack.control.baselines import EulerPIDController
veh = A.load_vehicle("bluerov2_heavy")
ctrls = [A.GeometricController(veh, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20)),
         EulerPIDController.default_gains(veh)]
st = A.VehicleState.make(p_n=[1.0, 0, 0])
out = []
for c in ctrls:
    best = 1e9
    for _ in range(3):
        t0 = time.perf_counter(); A.simulate(veh, c, StationKeeping(np.zeros(3)), st, 10.0)
        best = min(best, time.perf_counter() - t0)
    out.append(best)
print(" ".join(f"{x:.4f}" for x in out))
"""


def _sims(src: str) -> list[float]:
    env = dict(os.environ, PYTHONPATH=src)
    p = subprocess.run([sys.executable, "-c", SIM], env=env, capture_output=True, text=True, check=True)
    return [float(x) for x in p.stdout.split()]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", help="src folder of the code before the checks")
    args = ap.parse_args()
    import numpy as np

    import auvtrack as A
    from auvtrack.control import checks
    from auvtrack.control.baselines import EulerPIDController
    from auvtrack.control.errors import _tracking_errors
    from auvtrack.control.geometric import _geometric_control
    from auvtrack.trajectories import StationKeeping

    print("load average", os.getloadavg())
    veh = A.load_vehicle("bluerov2_heavy")
    geo = A.GeometricController(veh, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    ref = StationKeeping(np.zeros(3)).sample(0.0)
    meas = A.VehicleState.make(p_n=[1.0, 0, 0])
    xi = np.zeros(0)
    n = 20000

    def best(f):
        return min(timeit.repeat(f, number=n, repeat=7)) / n * 1e6

    call = best(lambda: checks.check_protocol_call("x", 0.0, meas, ref, xi, 0))
    checked = best(lambda: geo.demand(0.0, meas, ref, xi))
    bare = best(lambda: _geometric_control(_tracking_errors(*meas, ref), meas[1], meas[2], meas[3], ref,
                                           geo.params, geo.gains, None, None, printed=geo.printed))
    print(f"check_protocol_call {call:.2f} us; GeometricController.demand {checked:.2f} us checked, "
          f"{bare:.2f} us unchecked body (checks {checked - bare:.2f} us, target < 3 us)")
    pid = EulerPIDController.default_gains(veh)
    xi6 = np.zeros(6)
    print(f"EulerPIDController.demand {best(lambda: pid.demand(0.0, meas, ref, xi6)):.2f} us, "
          f"derivative {best(lambda: pid.derivative(0.0, meas, ref, xi6)):.2f} us")
    src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    for k in range(2):
        now = _sims(src)
        line = f"simulate 10 s: geometric {now[0]:.3f} s, euler_pid {now[1]:.3f} s (this code)"
        if args.baseline:
            old = _sims(args.baseline)
            line += f"; baseline {old[0]:.3f} s, {old[1]:.3f} s"
        print(line, flush=True)
        time.sleep(0.5)


if __name__ == "__main__":
    main()
