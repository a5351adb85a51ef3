"""Build the compiled core into numba's cache (``make setup`` runs this), so that the first
demo run does not compile. ``python -m tether_capture.core.warmup``; prints what it built."""
from __future__ import annotations

import math
import sys
import time


def warm() -> float:
    t0 = time.perf_counter()
    from .. import data
    from . import Flyby, InitialConditions, LengthControl, size_tether, solve, summarize
    from . import kernels as K
    from .control import TensionLaw
    from .stepper import FlybyStepper

    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(tether_mass=37.1),
                          InitialConditions(math.radians(95.0), math.radians(0.16)), ps.asymptote_margin_rad)
    size_tether(fb, ps.material)
    law = fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, [1.0, 1.01, 1.0]))
    sol = solve(law)
    summarize(sol)
    for q in (K.Q_PAYLOAD_ECC, K.Q_REEL_RATE, K.Q_CONTROL_TENSION, K.Q_TENSION_CM, K.Q_LENGTH):
        sol.extrema(q, fb=0.0)
    sol.extremum_and_candidates(K.Q_TENSION_CM, 1.0, 2e-3)
    for controlled in (False, True):
        st = FlybyStepper(fb, 1.0, controlled)
        tl = TensionLaw(st.p, 100.0, 10.0, 1.0, 1e6)
        s = st.state()
        for _ in range(3):
            cmd = tl.decide(s.true_anomaly, s.nondimensional, 1.0).tension if controlled else None
            s = st.advance(cmd)
    return time.perf_counter() - t0


def main():
    from . import _numba_cache

    wall = warm()
    print(f"compiled core ready in {_numba_cache.CACHE_DIR} ({wall:.1f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
