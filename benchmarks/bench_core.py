"""Core speed: one Venus flyby and one sizing, compiled against scipy, and the compile cost.

The global extremum search (core/extrema.py: every step of the dense output examined) is
timed beside the step-point search it replaced (the best step point refined between its
neighbours, emulated here with the same primitives: the samples are the step points, and
only the sub-intervals next to the best one are refined).

The right-hand side called through its address (core/jitarg.py's RightHandSide: one compiled
integrator for every model) is timed beside the same right-hand side inlined into an integrator
specialised to it (a CompiledFunction), on the paths that run it most: the rigid Venus flyby
(integration, and with its summary's searches), the node suite's 1-s steps of the held-tension
stepper and the closed loop's integration between the length law's nodes (``--rhs-only``: that
part alone). The specialised integrators compile in this process first.

Timings are CPU time of the benchmark process (time.process_time), fastest of several runs.

Run: .venv/bin/python benchmarks/bench_core.py [--no-compile-cost] [--rhs-only]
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


def rhs_call_cost(fb):
    """Each right-hand side through its address against inlined: (label, address s, inlined s) per path."""
    from tether_capture.core import LengthControl, ode, solve, summarize
    from tether_capture.core import kernels as K
    from tether_capture.core.control import integrate_between_nodes
    from tether_capture.core.flyby import DEFAULT_TOLERANCE as TOL, MAX_STEPS
    from tether_capture.core.jitarg import CompiledFunction

    address = {"rigid": K.RHS_RIGID, "held": K.RHS_HELD_TENSION, "law": K.RHS_LENGTH_LAW}
    inlined = {name: CompiledFunction(fun.fn) for name, fun in address.items()}
    rows = []

    def timed(label, run, repeat, number):
        run(address), run(inlined)   # compile (or load) both before timing
        # the two interleaved, repeat after repeat: the load on the other core changes what a CPU
        # second buys from one moment to the next, alike for both
        t_addr = t_inl = math.inf
        for _ in range(repeat):
            t_addr = min(t_addr, best_of(lambda: run(address), repeat=1, number=number))
            t_inl = min(t_inl, best_of(lambda: run(inlined), repeat=1, number=number))
        rows.append((label, t_addr, t_inl))

    def flyby(funs, summary=False):
        # solve() integrates with K.rhs_for(p): K.RHS_RIGID, swapped for the one timed
        K.RHS_RIGID = funs["rigid"]
        try:
            sol = solve(fb, "compiled")
            return summarize(sol) if summary else sol
        finally:
            K.RHS_RIGID = address["rigid"]

    timed("rigid Venus flyby, integration", flyby, 40, 50)
    timed("rigid Venus flyby, with its summary", lambda funs: flyby(funs, True), 40, 25)

    # the held-tension stepper's 1-s steps (the node suite's controlled run), 200 spans one by one
    p = fb.params()
    K.set_held_tension(p, 40.0)
    args = (p, *fb.nodes())
    t0 = fb.conic.time_from_periapsis(fb.f_start)
    fs = [fb.conic.true_anomaly_at(t0 + k) for k in range(201)]

    def held(funs):
        y, h = fb.initial_state(), 0.0
        for k in range(200):
            _, ys, _, _, h = ode.integrate_span("compiled", funs["held"], fs[k], fs[k + 1], y, args, TOL, TOL, h)
            y = ys[-1]

    timed("held-tension stepper, 200 steps of 1 s", held, 40, 2)

    # the closed loop's integration between the nodes (Table 4's gains, a length profile)
    law = fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, [1.0, 1.01, 1.0]))
    pl, (nf, nl), y0 = law.params(), law.nodes(), law.initial_state()

    def loop(funs):
        integrate_between_nodes(funs["law"], law.f_start, law.f_end, y0, pl, nf, nl, TOL, TOL, MAX_STEPS)

    timed("closed loop's integration (length law)", loop, 40, 20)
    return rows


def print_rhs_call_cost(fb):
    print("right-hand side through its address (one integrator) against inlined (specialised), CPU:")
    for label, t_addr, t_inl in rhs_call_cost(fb):
        print(f"  {label:42s} address {t_addr * 1e3:8.4f} ms   inlined {t_inl * 1e3:8.4f} ms   "
              f"ratio {t_addr / t_inl:5.3f}")


def main():
    from tether_capture import data
    from tether_capture.core import Flyby, InitialConditions, size_tether, solve, summarize

    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(tether_mass=37.1),
                          InitialConditions(math.radians(95), math.radians(0.16)), ps.asymptote_margin_rad)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if "--rhs-only" in sys.argv:
        print_rhs_call_cost(fb)
        print(f"load average {os.getloadavg()[0]:.1f} at the end")
        return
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
    print_rhs_call_cost(fb)
    if "--no-compile-cost" in sys.argv:
        return
    cold, warm = compile_cost()
    print(f"compile cost: first process with an empty cache {cold:.1f} s; "
          f"next process, cache on disk {warm:.2f} s (import + one sizing)")


if __name__ == "__main__":
    main()
