"""Core speed: one Venus flyby and one sizing, compiled against scipy, and the compile cost.

Run: .venv/bin/python benchmarks/bench_core.py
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

from _common import best_of, machine  # noqa: E402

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


def main():
    from tether_capture import data
    from tether_capture.core import Flyby, InitialConditions, size_tether, solve, summarize

    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(tether_mass=37.1),
                          InitialConditions(math.radians(95), math.radians(0.16)), ps.asymptote_margin_rad)
    print(f"machine: {machine()}")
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
    fb0 = fb.with_system(fb.system.with_tether_mass(0.0))
    t_size_c = best_of(lambda: size_tether(fb0, ps.material), repeat=7, number=50)
    t_size_s = best_of(lambda: size_tether(fb0, ps.material, "scipy"), repeat=3, number=2)
    r = size_tether(fb0, ps.material)
    print(f"one sizing ({r.iterations} iterations)  compiled {t_size_c * 1e3:8.4f} ms   scipy {t_size_s * 1e3:8.3f} ms"
          f"   ratio {t_size_s / t_size_c:6.0f}x")
    cold, warm = compile_cost()
    print(f"compile cost: first process with an empty cache {cold:.1f} s; "
          f"next process, cache on disk {warm:.2f} s (import + one sizing)")


if __name__ == "__main__":
    main()
