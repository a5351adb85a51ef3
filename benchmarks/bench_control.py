"""Controlled capture: closed-loop simulations per second (compiled against scipy), and the
optimiser against its targets, over three seeds.

- closed loop: ``analysis.control.evaluate`` on Table 4 case 1 (one simulation with its release,
  J and constraints), the compiled path against the scipy reference (the same spans and
  tolerances, scipy's DOP853 with a Python right-hand side; CPU time of this process); the
  compiled one split into its one compiled call (core.control.closed_loop: integration with the
  dense samples, then the searches, loop_summary) and the Python around it.
- optimiser, each case with seeds 1, 2, 3 under a wall-time limit (the shared machine's wall
  clock: the figures scale with its load): case 1 for 15 s (targets: J <= 1.5 m/s within 5 s,
  its best, about 0.85 m/s, within 15 s), case 2 for 30 s (J <= 20 m/s within 30 s), case 2
  with the length capped at 157.7 km for 60 s (J <= 30 m/s), both as the paper poses them (a
  tension floor of 0.1 N for its T > 0, no reel-power cap). The times to a J come from the
  optimiser's history (the wall time of every improvement).

Run: .venv/bin/python benchmarks/bench_control.py [--closed-loop-only] [--skip-case2]
"""
from __future__ import annotations

import os
import sys
import time
from functools import partial
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from _common import best_of as _best_of, machine  # noqa: E402

# CPU time of this process for the closed-loop rate (the shared machine's wall clock measures the queue)
best_of = partial(_best_of, clock=time.process_time)

SEEDS = (1, 2, 3)
# Case 2's targets are for the paper's problem (T > 0, no reel-power limit), as docs/reproducing.md
# prices it: with the files' defaults (a 2-N floor, a 5-kW reel power cap) the capped case has no
# capture within the cap, and the uncapped one a higher J.
PAPERS_PROBLEM = {"tension_floor_n": 0.1, "reel_power_cap_w": 0.0}
RUNS = (  # (label, case file, changes, wall limit s, J targets (m/s, within s))
    ("case 1", "table4_case1", {}, 15.0, ((1.5, 5.0),)),
    ("case 2 (the paper's problem)", "table4_case2", PAPERS_PROBLEM, 30.0, ((20.0, 30.0),)),
    ("case 2 capped at 157.7 km (the paper's problem)", "table4_case2",
     dict(PAPERS_PROBLEM, length_cap_m=157.7e3), 60.0, ((30.0, 60.0),)),
)


def time_to(history, j):
    """Wall s at which a penalised J <= j (a capture within every constraint) was first reached."""
    return next((t for _, v, t in history if v <= j), None)


def closed_loop(C, np):
    from tether_capture.core import extrema as E, solve
    from tether_capture.core.control import closed_loop as compiled_loop, integrate_between_nodes, solve_between_nodes
    from tether_capture.core.flyby import DEFAULT_TOLERANCE as TOL, EXTREMUM_XTOL, MAX_STEPS
    from tether_capture.core.kernels import RHS_LENGTH_LAW

    case1 = C.load_case(ROOT / "config" / "control" / "table4_case1.yaml")
    x = 1.0 + 0.02 * np.sin(np.arange(13))
    C.evaluate(case1, x)
    C.evaluate(case1, x, "scipy")
    t_c = best_of(lambda: C.evaluate(case1, x, "compiled"), repeat=7, number=100)
    t_s = best_of(lambda: C.evaluate(case1, x, "scipy"), repeat=3, number=5)
    fb = case1.flyby(x)
    p, (nf, nl), y0 = fb.params(), fb.nodes(), fb.initial_state()
    args = (fb.f_start, fb.f_end, y0, p, nf, nl, TOL, TOL, MAX_STEPS, EXTREMUM_XTOL, E.BOUND_SAFETY)
    t_call = best_of(lambda: compiled_loop(*args), repeat=7, number=100)

    def integration():
        ts, ys, Fs, _, _ = integrate_between_nodes(RHS_LENGTH_LAW, fb.f_start, fb.f_end, y0, p, nf, nl, TOL, TOL,
                                                   MAX_STEPS)
        have = np.ones(len(ts) - 1, np.int8)
        return (ts, ys, Fs, have) + E.build_samples(ts, ys, Fs, have, p, nf, nl, E.SAMPLES_PER_STEP)[:2]

    t_int = best_of(integration, repeat=7, number=100)
    ts, ys, Fs, have, fs, st = integration()
    t_sum = best_of(lambda: C.loop_summary(ts, ys, Fs, have, p, nf, nl, EXTREMUM_XTOL, fs, st, E.BOUND_SAFETY),
                    repeat=7, number=100)
    sol = solve_between_nodes(fb)
    whole = solve(fb)     # before: the whole flyby as one span, every node crossed inside a step
    t_whole = best_of(lambda: solve(fb).dense_samples(), repeat=5, number=50)
    print(f"closed loop, case 1 (one simulation with release, J and constraints): compiled {1 / t_c:.0f} /s "
          f"({t_c * 1e3:.3f} ms: the compiled call {t_call * 1e3:.3f} ms, of it integration with dense samples "
          f"{t_int * 1e3:.3f} ms over {len(sol.ts) - 1} steps and {sol.nfev} right-hand sides and searches "
          f"{t_sum * 1e3:.3f} ms; Python around it {(t_c - t_call) * 1e3:.3f} ms), scipy {1 / t_s:.1f} /s, "
          f"ratio {t_s / t_c:.1f}x (CPU time); target 60x: {'met' if t_s / t_c >= 60 else 'MISSED'}")
    print(f"  before, the whole flyby as one span (every node crossed inside a step): integration "
          f"{t_whole * 1e3:.3f} ms over {len(whole.ts) - 1} steps and {whole.nfev} right-hand sides")


def main():
    import numpy as np

    from tether_capture.analysis import control as C

    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    closed_loop(C, np)
    if "--closed-loop-only" in sys.argv:
        return
    for label, name, changes, limit, targets in RUNS:
        if "--skip-case2" in sys.argv and name == "table4_case2":
            continue
        base = C.load_case(ROOT / "config" / "control" / f"{name}.yaml")
        finals = []
        for seed in SEEDS:
            case = C.case_from_dict(dict(base.values, seed=seed, time_limit_s=limit, **changes), base.source)
            res = C.optimize(case)
            j = res.best.max_reel_rate if res.best.captured and C.within_length_cap(case, res.best) else float("inf")
            finals.append(j)
            reached = "; ".join(
                f"J <= {tj:g} m/s at {'never' if time_to(res.history, tj) is None else f'{time_to(res.history, tj):.2f} s'}"
                f" (target {ts:g} s: {'met' if (time_to(res.history, tj) or 1e9) <= ts else 'MISSED'})"
                for tj, ts in targets)
            t_best = res.history[-1][2] if res.history else float("nan")
            print(f"{label}, seed {seed}: J = {j:.3f} m/s after {limit:g} s ({res.evaluations} simulations; best "
                  f"first reached at {t_best:.2f} s); {reached}")
        spread = (max(finals) - min(finals)) / min(finals)
        print(f"{label}: J over seeds {', '.join(f'{j:.3f}' for j in finals)}: spread {100 * spread:.2f} % "
              f"(target <= 2 %: {'met' if spread <= 0.02 else 'MISSED'})")
    print(f"load average after the run {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
