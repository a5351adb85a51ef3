"""Build the compiled code into numba's cache ahead of its first use, path by path.

``python -m tether_capture.warmup [--demo | --only NAME ...]``; prints what it built.

``PATHS`` lists each compiled path of the package (a model, a search, a loop) with the calls
that compile it; the one list that ``make`` and ``benchmarks/bench_setup.py`` (the compile
time of each path on its own) go by. The paths of ``make demo`` come first and are all that
``--demo`` builds, so that a fresh clone's first result does not wait for the optional models;
``make setup`` builds them all (what the commands and the tests use), so that nothing compiles
at test time that it compiled.

With two cores the paths go in two lanes, one process each (numba compiles on one core, and the
cache's files are written atomically, so they can share the cache directory).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

# numba's pedantic inliner check (core/jitarg.py filters it too, but its message comes wrapped in
# terminal colour codes that the filter there does not match): noise in the set-up's output
warnings.filterwarnings("ignore", message=r"(?s).*is not in scope")


def _venus_flyby():
    from . import data

    # the one builder of a paper flyby outside the core (test_architecture.py)
    return data.paper_system(), data.paper_flyby("venus", math.radians(95.0), math.radians(0.16), tether_mass=37.1)


def _length_law(fb):
    from .core import LengthControl

    return fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, [1.0, 1.01, 1.0]))


def _warm_stepper(fb, controlled: bool) -> None:
    """The node suite's stepper, a few steps (tension-controlled: with the tension law)."""
    from .core.control import LengthRateLaw
    from .core.stepper import FlybyStepper

    st = FlybyStepper(fb, 1.0, controlled)
    tl = LengthRateLaw(st.p, 100.0, 10.0, 1.0, 1e6)
    s = st.state()
    for _ in range(3):
        cmd = tl.decide(s.true_anomaly, s.nondimensional, 1.0).tension if controlled else None
        s = st.advance(cmd)


# --- the paths ---------------------------------------------------------------------------------
def demo_scenario():
    """The demo's scenario (Table 3, Venus) without ROS: the node suite's rigid stepper, its
    release and the capture check of its summary, step for step as the nodes run them."""
    from . import data
    from .incore import run_in_core
    from .scenario import load_scenario

    run_in_core(load_scenario(data.config_dir() / "scenarios" / "table3_venus.yaml"))


def stepper_held_tension():
    """The node suite's stepper with the tension commanded (the controller's runs)."""
    _warm_stepper(_venus_flyby()[1], True)


def flyby_summary():
    """One rigid flyby and its summary's searches (min e2, eq 29)."""
    from .core import solve, summarize
    from .core import kernels as K

    sol = solve(_venus_flyby()[1])
    summarize(sol)
    for q in (K.Q_PAYLOAD_ECC, K.Q_TENSION_CM):
        sol.extrema(q, fb=0.0)


def sizing():
    """The rigid sizing (eqs 30-31), one and a Table 3 row."""
    from .core import size_tether
    from .core.sizing import size_row

    ps, fb = _venus_flyby()
    size_tether(fb, ps.material)
    size_row(fb, [0.0], ps.material)


def length_law():
    """The length law's flyby (whole and span by span) and its general searches."""
    from .core import solve, summarize
    from .core import kernels as K
    from .core.control import solve_between_nodes

    law = _length_law(_venus_flyby()[1])
    sol = solve(law)
    solve_between_nodes(law)
    for q in (K.Q_REEL_RATE, K.Q_CONTROL_TENSION, K.Q_LENGTH, K.Q_PAYLOAD_ECC, K.Q_TENSION_CM):
        sol.extrema(q, fb=0.0)
    summarize(sol)


def length_law_tables():
    """The length law's solution tabulated (analysis.trajectory) and its profile read in Python
    (scenario.commanded_length_ratio): kernels' functions called one by one from Python."""
    from .core import solve
    from .analysis.trajectory import trajectory_columns
    from .scenario import commanded_length_ratio

    law = _length_law(_venus_flyby()[1])
    trajectory_columns(solve(law), samples=3)
    commanded_length_ratio(law.nodes(), law.f_start)


def closed_loop():
    """The controlled-capture optimiser's closed loop (core.control.closed_loop, as evaluate
    calls it)."""
    from .core import extrema as E
    from .core.control import closed_loop as loop
    from .core.flyby import DEFAULT_TOLERANCE, EXTREMUM_XTOL, MAX_STEPS

    law = _length_law(_venus_flyby()[1])
    nf, nl = law.nodes()
    loop(law.f_start, law.f_end, law.initial_state(), law.params(), nf, nl, DEFAULT_TOLERANCE,
         DEFAULT_TOLERANCE, MAX_STEPS, EXTREMUM_XTOL, E.BOUND_SAFETY)
    # the optimiser's reel-rate basis (analysis.control.reel_rate_basis) samples the same solution
    import numpy as np
    from .analysis.control import _reel_and_length
    from .core.control import solve_between_nodes

    # the controller node's and the in-core runner's eq 43, called from Python on a state's fields
    from .core.control import published_eq43
    published_eq43(100.0, 10.0, 1.0e5, 1.0e5, 1.0e5, 0.0, 1.0e-4, 1.0e3, 10.0)

    sol = solve_between_nodes(law)
    _reel_and_length(np.linspace(law.f_start, 0.0, 3), sol.ts, sol.ys, sol.Fs, sol.p, sol.node_f, sol.node_lambda)


def exact_gravity():
    """The exact-gravity flyby, its summary and its invariants; the reeled tether under the length
    law with exact and with second-order gravity (reeled_gravity.controlled_summary)."""
    from .core import schema
    from .core.exact_gravity import invariants, simulate_exact, solve_exact
    from .core.reeled_gravity import controlled_summary

    fb = _venus_flyby()[1]
    simulate_exact(fb)
    s = solve_exact(fb, gravity="exact")
    invariants(s.state(0.0), s.q, s.glx, s.glw)
    law = _length_law(fb)
    for gravity in reversed(schema.GRAVITY_MODELS):
        controlled_summary(law, gravity)


def elastic():
    """The elastic tether's flyby and its summary."""
    from .core.elastic import simulate_elastic

    ps, fb = _venus_flyby()
    simulate_elastic(fb, ps.material)


def lumped():
    """The lumped-mass chain's right-hand side (a chain of two segments)."""
    from .core.lumped import simulate_lumped

    ps, fb = _venus_flyby()
    simulate_lumped(fb, ps.material, segments=2)


def threebody():
    """The three-body propagation (its right-hand side's integrator, the events stepped one by one)."""
    from . import data
    from .core.threebody import propagate

    arrival = data.arrival("venus")
    rp = arrival.periapsis_radius
    propagate([rp, 0.0, 0.0], [0.0, 1.2 * math.sqrt(arrival.mu / rp), 0.0], arrival.mu, data.heliocentric("venus"),
              orbits=0.01)


def _montecarlo_sample(name: str):
    from . import data
    from .analysis import montecarlo as M

    M.evaluate_sample(M.load_study(data.config_dir() / "montecarlo" / name), 0)


def montecarlo_rigid():
    """A Monte Carlo sample of the rigid tether (the sizing and summary, compiled end to end)."""
    _montecarlo_sample("venus_optimum_realistic.yaml")


def montecarlo_controlled():
    """A Monte Carlo sample of the controlled capture (its compiled loop)."""
    _montecarlo_sample("table4_case1_controlled.yaml")


DEMO = "demo"     # compiled before the demo runs (make demo)
SETUP = "setup"   # compiled by make setup, after the demo's
# name: (function, group, lane). Paths that share compiled functions (the flyby's searches; the
# length law's) share a lane, so that two processes do not compile the same function at once;
# the one integrator that every right-hand side runs on (core/jitarg.py's RightHandSide) is
# needed by the first path of both (both build it at once: the one duplicate). The lanes are of
# about the same length: with an empty cache (CPU s, AMD EPYC 2 cores, load 2.5-3.7) demo 34.3,
# flyby summary 48.0, sizing 35.7, held tension 2.4, Monte Carlo rigid 2.0, lumped 4.0,
# three-body 1.1, Monte Carlo controlled 21.7 (149 in all); length law 81.7, its tables 2.6,
# closed loop 59.4, elastic 2.0, exact gravity 7.5 (153).
PATHS = {
    "demo-scenario": (demo_scenario, DEMO, 0),
    "flyby-summary": (flyby_summary, SETUP, 0),
    "sizing": (sizing, SETUP, 0),
    "stepper-held-tension": (stepper_held_tension, SETUP, 0),
    "montecarlo-rigid": (montecarlo_rigid, SETUP, 0),
    "lumped": (lumped, SETUP, 0),
    "threebody": (threebody, SETUP, 0),
    "montecarlo-controlled": (montecarlo_controlled, SETUP, 0),
    "length-law": (length_law, SETUP, 1),
    "length-law-tables": (length_law_tables, SETUP, 1),
    "closed-loop": (closed_loop, SETUP, 1),
    "elastic": (elastic, SETUP, 1),
    "exact-gravity": (exact_gravity, SETUP, 1),
}


def _timed(names) -> float:
    """Build the paths one after the other in this process, printing each one's time."""
    t0 = time.perf_counter()
    for name in names:
        t = time.perf_counter()
        c = time.process_time()
        PATHS[name][0]()
        print(f"  {name}: {time.perf_counter() - t:.1f} s ({time.process_time() - c:.1f} s CPU)", file=sys.stderr)
    return time.perf_counter() - t0


def warm(names) -> float:
    """Build ``names``, each lane in its order: the lanes in two processes at once when the
    machine has two cores and both lanes have paths to build."""
    t0 = time.perf_counter()
    lanes = [[n for n in names if PATHS[n][2] == lane] for lane in (0, 1)]
    if (os.cpu_count() or 1) < 2 or not all(lanes):
        _timed(lanes[0] + lanes[1])
        return time.perf_counter() - t0
    import multiprocessing

    # spawn: the child starts from a clean interpreter (no numba state forked mid-compile)
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        other = pool.apply_async(_timed, (lanes[1],))
        _timed(lanes[0])
        other.get()
    return time.perf_counter() - t0


def main(argv=None):
    from .core import _numba_cache

    ap = argparse.ArgumentParser(prog="python -m tether_capture.warmup", description=__doc__.splitlines()[0])
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--demo", action="store_true", help="only the paths of `make demo`")
    which.add_argument("--only", nargs="+", choices=list(PATHS), metavar="PATH",
                       help=f"these paths only (of: {', '.join(PATHS)})")
    args = ap.parse_args(argv)
    names = args.only or [n for n, (_, group, _) in PATHS.items() if group == DEMO or not args.demo]
    wall = warm(names)
    print(f"compiled code ready in {_numba_cache.CACHE_DIR} ({wall:.1f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
