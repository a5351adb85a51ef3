"""Lockstep step rate of the whole node suite, Venus flyby at 1 s steps (about 11,000 steps).

Side by side: the suite on rclpy's EventsExecutor (the default), the same suite on the
SingleThreadedExecutor, and the in-core run of the same scenario (no messages).
Run: .venv/bin/python benchmarks/bench_suite.py
"""
from __future__ import annotations

import logging
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench_roslog_"))
os.environ.setdefault("ROS_DOMAIN_ID", "77")

from _common import machine  # noqa: E402


def main():
    from tether_capture.incore import run_in_core
    from tether_capture.ros.bringup import run_suite
    from tether_capture.scenario import load_scenario

    print(f"machine: {machine()}")
    base = load_scenario(ROOT / "config" / "scenarios" / "table3_venus.yaml")
    for label, scen in (("rigid length (no controller)", base),
                        ("tension-controlled (controller + length profile)", base.with_values(controller=True))):
        run_suite(scen.with_values(step_s=200.0))   # load compiled code, warm up DDS
        core = run_in_core(scen)
        ev = min((run_suite(scen) for _ in range(2)), key=lambda r: r.wall_s)   # best of two: shared machine
        st = run_suite(scen.with_values(step_s=10.0), executor="single")
        st_rate = st.steps / st.wall_s
        print(f"{label}: {ev.steps} steps")
        print(f"  suite, EventsExecutor        {ev.steps / ev.wall_s:8.0f} steps/s   ({ev.wall_s:.2f} s)")
        print(f"  suite, SingleThreadedExecutor {st_rate:7.0f} steps/s   (10 s steps, {st.steps} steps)   "
              f"EventsExecutor is {ev.steps / ev.wall_s / st_rate:.1f}x faster")
        print(f"  in-core, no messages         {core.steps / core.wall_s:8.0f} steps/s   "
              f"messaging costs {core.wall_s and (ev.wall_s / core.wall_s):.1f}x")
        print(f"  target 3000 steps/s: {'met' if ev.steps / ev.wall_s >= 3000 else 'NOT met'}")


if __name__ == "__main__":
    logging.disable(logging.INFO)
    main()
