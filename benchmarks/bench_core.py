"""Core speed: one Venus flyby and one sizing, compiled against scipy, and the compile cost.

The global extremum search (core/extrema.py: every step of the dense output examined) is
timed beside the step-point search it replaced (the best step point refined between its
neighbours, emulated here with the same primitives: the samples are the step points, and
only the sub-intervals next to the best one are refined).

Timings are CPU time of the benchmark process (time.process_time), fastest of several runs.

Run: .venv/bin/python benchmarks/bench_core.py [--no-compile-cost]
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import time  # noqa: E402
from functools import partial  # noqa: E402

from _common import best_of as _best_of, machine  # noqa: E402

# CPU time of this process: on the shared machine the wall clock mostly measures the queue
best_of = partial(_best_of, clock=time.process_time)

PROBE = """
import math, time
t0 = time.perf_counter()
from tether_capture import data
from tether_capture.core import Flyby, InitialConditions, size_tether
ps = data.paper_system()
fb = Flyby.hyperbolic(data.arrival('venus'), ps.system(), InitialConditions(math.radians(95), math.radians(0.16)), ps.asymptote_margin_rad)
size_tether(fb, ps.material)
print(time.perf_counter() - t0)
"""


def compile_cost():
    """First call in a fresh process with an empty cache, then again with that cache filled."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = float(subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                                    check=True).stdout)
        warm = float(subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                                    check=True).stdout)
    return cold, warm


def step_point_extremum(sol, q, sign):
    """The replaced search: step points only, refined next to the best one (misses peaks inside steps)."""
    from tether_capture.core import extrema
    from tether_capture.core.flyby import EXTREMUM_XTOL

    v, f, _, _ = extrema.global_extremum(q, sign, sol.f_start, sol.f_end, sol.ts, sol.ys, sol.Fs, sol.have,
                                         sol.p, sol.node_f, sol.node_lambda, EXTREMUM_XTOL, sol.ts, sol.ys,
                                         1e-12)
    return v, f


def step_point_summary(sol):
    from tether_capture.core import kernels as K
    return (step_point_extremum(sol, K.Q_PAYLOAD_ECC, -1.0), step_point_extremum(sol, K.Q_TENSION_CM, 1.0),
            step_point_extremum(sol, K.Q_TENSION_CM, -1.0))


def step_point_sizing(fb, material):
    """The plain iteration of eqs (30)-(31) with the step-point search (as before the fix)."""
    from tether_capture.core import kernels as K, solve
    p = fb.params()
    sol = solve(fb, params=p.copy())
    area = 0.0
    for _ in range(100):
        K.set_tether_mass(p, material.density * area * fb.system.length)
        sol.p[:] = p
        new = material.area_for(step_point_extremum(sol, K.Q_TENSION_CM, 1.0)[0])
        change = abs(new - area) / new
        area = new
        if change < 1e-7:
            break
    K.set_tether_mass(p, material.density * area * fb.system.length)
    sol.p[:] = p
    step_point_summary(sol)
    return area


def random_flybys(n, seed=11):
    """All planets, theta0 0-360 deg, rates 0-0.5 deg/s, lengths 80-160 km (as the property test)."""
    import numpy as np
    from tether_capture import data
    from tether_capture.core import Flyby, InitialConditions

    rng = np.random.default_rng(seed)
    ps = data.paper_system()
    out = []
    for i in range(n):
        ic = InitialConditions(math.radians(rng.uniform(0, 360)), math.radians(rng.uniform(0, 0.5)))
        out.append(Flyby.hyperbolic(data.arrival(data.PLANETS[i % 7]), ps.system(rng.uniform(80e3, 160e3)), ic,
                                    ps.asymptote_margin_rad))
    return out


def main():
    from tether_capture import data
    from tether_capture.core import Flyby, InitialConditions, size_tether, solve, summarize

    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(tether_mass=37.1),
                          InitialConditions(math.radians(95), math.radians(0.16)), ps.asymptote_margin_rad)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    summarize(solve(fb, "compiled"))  # load the compiled code
    # integration alone (what the integrator costs) and integration + extrema (a summary)
    t_int_c = best_of(lambda: solve(fb, "compiled"), repeat=7, number=200)
    t_int_s = best_of(lambda: solve(fb, "scipy"), repeat=5, number=3)
    t_sum_c = best_of(lambda: summarize(solve(fb, "compiled")), repeat=7, number=100)
    t_sum_s = best_of(lambda: summarize(solve(fb, "scipy")), repeat=5, number=3)
    a = summarize(solve(fb, "compiled"))
    b = summarize(solve(fb, "scipy"))
    print("one Venus flyby, fixed length, rtol = atol = 1e-9")
    print(f"  integration        compiled {t_int_c * 1e3:8.4f} ms   scipy {t_int_s * 1e3:8.3f} ms   "
          f"ratio {t_int_s / t_int_c:6.0f}x")
    print(f"  with min e2, Tmax  compiled {t_sum_c * 1e3:8.4f} ms   scipy {t_sum_s * 1e3:8.3f} ms   "
          f"ratio {t_sum_s / t_sum_c:6.0f}x")
    print(f"  accuracy: |d e2_min| = {abs(a.e2_min - b.e2_min):.1e}, "
          f"|d Tmax|/Tmax = {abs(a.tension_max - b.tension_max) / b.tension_max:.1e}, "
          f"steps {a.steps} vs {b.steps}, rhs evaluations {a.rhs_evaluations} vs {b.rhs_evaluations}")
    t_old = best_of(lambda: step_point_summary(solve(fb, "compiled")), repeat=7, number=100)
    print(f"  step points only (the replaced search) compiled {t_old * 1e3:8.4f} ms: every step examined costs "
          f"{(t_sum_c - t_int_c) * 1e3:.4f} ms per flyby beyond the integration, against {(t_old - t_int_c) * 1e3:.4f}")
    fb0 = fb.with_system(fb.system.with_tether_mass(0.0))
    t_size_c = best_of(lambda: size_tether(fb0, ps.material), repeat=7, number=50)
    t_size_s = best_of(lambda: size_tether(fb0, ps.material, "scipy"), repeat=3, number=2)
    t_size_old = best_of(lambda: step_point_sizing(fb0, ps.material), repeat=7, number=50)
    r = size_tether(fb0, ps.material)
    print(f"one sizing ({r.iterations} iterations)  compiled {t_size_c * 1e3:8.4f} ms   scipy {t_size_s * 1e3:8.3f} ms"
          f"   ratio {t_size_s / t_size_c:6.0f}x   (step points only: {t_size_old * 1e3:.4f} ms)")
    fbs = random_flybys(140)
    for f in fbs[:7]:
        size_tether(f, ps.material)
        step_point_sizing(f, ps.material)
    steps = sum(len(solve(f).ts) - 1 for f in fbs) / len(fbs)
    n = len(fbs)
    r_int = best_of(lambda: [solve(f) for f in fbs], repeat=3) / n
    r_new = best_of(lambda: [summarize(solve(f)) for f in fbs], repeat=3) / n
    r_old = best_of(lambda: [step_point_summary(solve(f)) for f in fbs], repeat=3) / n
    s_new = best_of(lambda: [size_tether(f, ps.material) for f in fbs], repeat=3) / n
    s_old = best_of(lambda: [step_point_sizing(f, ps.material) for f in fbs], repeat=3) / n
    print(f"{n} random flybys (all planets, 80-160 km, {steps:.0f} steps on average), per flyby:")
    print(f"  integration {r_int * 1e3:.4f} ms; with min e2, Tmax, Tmin: every step examined {r_new * 1e3:.4f} ms, "
          f"step points only {r_old * 1e3:.4f} ms (x{r_new / r_old:.2f})")
    print(f"  sizing: every step examined {s_new * 1e3:.4f} ms, step points only {s_old * 1e3:.4f} ms "
          f"(x{s_new / s_old:.2f})")
    if "--no-compile-cost" in sys.argv:
        return
    cold, warm = compile_cost()
    print(f"compile cost: first process with an empty cache {cold:.1f} s; "
          f"next process, cache on disk {warm:.2f} s (import + one sizing)")


if __name__ == "__main__":
    main()
