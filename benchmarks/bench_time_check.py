"""Cost of the per-call time guard of references and disturbances (trajectories.base
check_sample_time): StationKeeping.sample against its unguarded body, and
ConstantWrench.__call__, in one run (compare only within it).

    python benchmarks/bench_time_check.py
"""

import os
import timeit

import auvtrack.disturbances as D
import auvtrack.trajectories as T


def main() -> None:
    print("load average", os.getloadavg())
    ref = T.StationKeeping([0, 0, 0])
    raw = T.StationKeeping.sample.__wrapped__
    n = 20000
    guarded = min(timeit.repeat(lambda: ref.sample(1.5), number=n, repeat=7)) / n
    bare = min(timeit.repeat(lambda: raw(ref, 1.5), number=n, repeat=7)) / n
    w = D.ConstantWrench([1.0, 0, 0])
    call = min(timeit.repeat(lambda: w(1.5, None, None, None, None), number=n, repeat=7)) / n
    print(f"StationKeeping.sample guarded {guarded * 1e6:.2f} us, unguarded {bare * 1e6:.2f} us, "
          f"guard {1e6 * (guarded - bare):.2f} us (target < 1 us)")
    print(f"ConstantWrench.__call__ {call * 1e6:.2f} us (target < 2 us)")


if __name__ == "__main__":
    main()
