"""Build the compiled core into numba's cache (``make setup`` runs this), so that the first
demo run does not compile. ``python -m tether_capture.core.warmup``; prints what it built.

The two halves (the length law's flyby, its searches and the closed loop; the rigid sizing,
the summary's searches and the suite's stepper) compile in two
processes at once when the machine has two cores: numba compiles on one core, and the cache's
files are written atomically, so the halves can share the cache directory. Each half prints
its time."""
from __future__ import annotations

import math
import os
import sys
import time


def _venus_flyby():
    from .. import data
    from . import Flyby, InitialConditions

    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(tether_mass=37.1),
                          InitialConditions(math.radians(95.0), math.radians(0.16)), ps.asymptote_margin_rad)
    return ps, fb


def _warm_stepper(fb, controlled: bool) -> None:
    """The node suite's stepper, a few steps (tension-controlled: with the tension law)."""
    from .control import TensionLaw
    from .stepper import FlybyStepper

    st = FlybyStepper(fb, 1.0, controlled)
    tl = TensionLaw(st.p, 100.0, 10.0, 1.0, 1e6)
    s = st.state()
    for _ in range(3):
        cmd = tl.decide(s.true_anomaly, s.nondimensional, 1.0).tension if controlled else None
        s = st.advance(cmd)


# The halves share the flyby summary's searches (min e2, eq 29). Each process compiles what it
# calls unless the other has already cached it, so the length-law half does what is its own
# first (about 150 s) and the shared searches last, by when the sizing half has cached them.
def warm_law() -> None:
    """The length law's flyby (whole and span by span) and its general searches, the
    controlled-capture optimiser's closed loop (core.control.closed_loop, as evaluate calls it),
    then the flyby summary's searches."""
    from . import LengthControl, solve, summarize
    from . import extrema as E
    from . import kernels as K
    from .control import closed_loop, solve_between_nodes
    from .flyby import DEFAULT_TOLERANCE, EXTREMUM_XTOL, MAX_STEPS

    _, fb = _venus_flyby()
    law = fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, [1.0, 1.01, 1.0]))
    sol = solve(law)
    solve_between_nodes(law)
    for q in (K.Q_REEL_RATE, K.Q_CONTROL_TENSION, K.Q_LENGTH):
        sol.extrema(q, fb=0.0)
    nf, nl = law.nodes()
    closed_loop(law.f_start, law.f_end, law.initial_state(), law.params(), nf, nl, DEFAULT_TOLERANCE,
                DEFAULT_TOLERANCE, MAX_STEPS, EXTREMUM_XTOL, E.BOUND_SAFETY)
    summarize(sol)
    for q in (K.Q_PAYLOAD_ECC, K.Q_TENSION_CM):
        sol.extrema(q, fb=0.0)


def warm_sizing_and_stepper() -> None:
    """The rigid flyby's sizing (one and a Table 3 row), then the node suite's stepper, rigid and
    tension-controlled."""
    from . import size_tether
    from .sizing import size_row

    ps, fb = _venus_flyby()
    size_tether(fb, ps.material)
    size_row(fb, [0.0], ps.material)   # the Table 3 search's compiled row
    _warm_stepper(fb, False)
    _warm_stepper(fb, True)


def _timed(half) -> float:
    t0 = time.perf_counter()
    half()
    wall = time.perf_counter() - t0
    print(f"  {half.__name__}: {wall:.1f} s", file=sys.stderr)
    return wall


def warm() -> float:
    t0 = time.perf_counter()
    if (os.cpu_count() or 1) < 2:
        _timed(warm_sizing_and_stepper)
        _timed(warm_law)
        return time.perf_counter() - t0
    import multiprocessing

    # spawn: the child starts from a clean interpreter (no numba state forked mid-compile)
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        other = pool.apply_async(_timed, (warm_sizing_and_stepper,))
        _timed(warm_law)
        other.get()
    return time.perf_counter() - t0


def main():
    from . import _numba_cache

    wall = warm()
    print(f"compiled core ready in {_numba_cache.CACHE_DIR} ({wall:.1f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
