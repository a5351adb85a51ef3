"""Lockstep step rate of the whole node suite against the in-core run, Venus flyby at 1 s steps.

Side by side in one process, for the rigid and the tension-controlled Venus scenario: the
in-core run (the same stepper, no messages), the suite on rclpy's EventsExecutor (the default;
best of three, alternated with the in-core run so both see the same load) and, for comparison,
the suite on the SingleThreadedExecutor (10 s steps). Besides wall-clock rates it prints the
CPU time per step (every thread of this process, `time.process_time`): on a loaded machine the
wall clock counts the other processes' time too, the CPU time much less so. The targets
(10,000 rigid, 6,000 controlled steps/s) are absolute: the script says whether the measured wall
rate meets them, and what the rate would be from the CPU time per step alone (1 / CPU time,
the rate with a core to itself). The suite's cost against the in-core run is given both ways:
by the wall rates and by the CPU times per step. On a loaded machine the wall ratio moves with
whatever else runs (each rate is the best of its repeats, taken at different moments); the CPU
ratio much less, and it is the one to compare between machines and loads.
Run: .venv/bin/python benchmarks/bench_suite.py [--quick]
"""
from __future__ import annotations

import logging
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench_roslog_"))
os.environ.setdefault("ROS_DOMAIN_ID", "77")

from _common import machine  # noqa: E402

TARGETS = {"rigid": 10_000, "controlled": 6_000}   # the targets, steps/s


def timed(fn):
    """(result, wall s, CPU s) of one call."""
    c0, t0 = time.process_time(), time.perf_counter()
    r = fn()
    return r, time.perf_counter() - t0, time.process_time() - c0


def main(quick: bool = False):
    from tether_capture.incore import run_in_core
    from tether_capture.ros.bringup import run_suite
    from tether_capture.scenario import load_scenario

    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    base = load_scenario(ROOT / "config" / "scenarios" / "table3_venus.yaml")
    for kind, scen in (("rigid", base), ("controlled", base.with_values(controller=True))):
        run_suite(scen.with_values(step_s=200.0))   # load compiled code, warm up DDS
        core, suite = [], []
        for _ in range(2 if quick else 3):
            core.append(timed(lambda: run_in_core(scen)))
            suite.append(timed(lambda: run_suite(scen)))
        load = os.getloadavg()[0]
        c, c_wall, c_cpu = min(core, key=lambda t: t[1])
        s, s_wall, s_cpu = min(suite, key=lambda t: t[1])
        steps = s.steps
        assert c.steps == steps, (c.steps, steps)
        rate, core_rate = steps / s.wall_s, steps / c.wall_s
        cpu_us, core_cpu_us = s_cpu / steps * 1e6, c_cpu / steps * 1e6
        print(f"{kind}: {steps} steps (load {load:.1f} at the end of the repeats)")
        print(f"  in-core, no messages           {core_rate:8.0f} steps/s   CPU {core_cpu_us:6.1f} us/step")
        print(f"  suite, lockstep, EventsExecutor {rate:7.0f} steps/s   CPU {cpu_us:6.1f} us/step   "
              f"messaging costs {core_rate / rate:.1f}x the in-core time (wall), {cpu_us / core_cpu_us:.1f}x (CPU)")
        if not quick:
            st = run_suite(scen.with_values(step_s=10.0), executor="single")
            st_rate = st.steps / st.wall_s
            print(f"  suite, SingleThreadedExecutor   {st_rate:7.0f} steps/s   (10 s steps, {st.steps} steps)   "
                  f"EventsExecutor is {rate / st_rate:.1f}x faster")
        target = TARGETS[kind]
        print(f"  target {target:,} steps/s: wall {'met' if rate >= target else 'NOT met'} ({rate:,.0f}); "
              f"from the CPU time per step {1e6 / cpu_us:,.0f} steps/s "
              f"({'met' if 1e6 / cpu_us >= target else 'NOT met'})")


if __name__ == "__main__":
    logging.disable(logging.INFO)
    main(quick="--quick" in sys.argv)
