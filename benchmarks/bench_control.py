"""Controlled capture: closed-loop simulations per second (compiled against scipy), and the
time to a case-1 capture with J <= 1.5 m/s and a case-2 capture with J <= 20 m/s.

Run: .venv/bin/python benchmarks/bench_control.py [--skip-case2] [--closed-loop-only]
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import time as _time  # noqa: E402
from functools import partial  # noqa: E402

from _common import best_of as _best_of, machine  # noqa: E402

# CPU time of this process for the closed-loop rate (the shared machine's wall clock measures the queue)
best_of = partial(_best_of, clock=_time.process_time)


def main():
    import numpy as np

    from tether_capture.analysis import control as C

    import os
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    case1 = C.load_case(ROOT / "config" / "control" / "table4_case1.yaml")
    x = 1.0 + 0.02 * np.sin(np.arange(13))
    C.evaluate(case1, x)
    t_c = best_of(lambda: C.evaluate(case1, x, "compiled"), repeat=5, number=50)
    t_s = best_of(lambda: C.evaluate(case1, x, "scipy"), repeat=3, number=3)
    print(f"closed loop, case 1 (one simulation with release, J and constraints): compiled {1 / t_c:.0f} /s, "
          f"scipy {1 / t_s:.1f} /s, ratio {t_s / t_c:.0f}x (CPU time)")
    if "--closed-loop-only" in sys.argv:
        return
    for name, target, skip in (("table4_case1", 1.5, False), ("table4_case2", 20.0, "--skip-case2" in sys.argv)):
        if skip:
            continue
        case = C.load_case(ROOT / "config" / "control" / f"{name}.yaml")
        case = C.case_from_dict(dict(case.values, target_reel_rate_m_s=target), case.source)
        t0 = time.perf_counter()
        res = C.optimize(case)
        wall = time.perf_counter() - t0
        print(f"{name}: target J <= {target} m/s reached: {res.best.captured and res.best.max_reel_rate <= target} "
              f"in {wall:.1f} s ({res.evaluations} simulations); J = {res.best.max_reel_rate:.3f} m/s")
        full = C.optimize(C.load_case(ROOT / "config" / "control" / f"{name}.yaml"))
        print(f"{name}: full budget J = {full.best.max_reel_rate:.3f} m/s in {full.wall_s:.1f} s "
              f"({full.evaluations} simulations)")


if __name__ == "__main__":
    main()
