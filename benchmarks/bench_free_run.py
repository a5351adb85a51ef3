"""Which real-time factors free run holds on this machine (docs/interfaces.md, "Free run timing").

Venus flyby at 1 s steps, rigid and tension-controlled, in free run at a ladder of target
real-time factors (one step every 1/RTF s of wall time), each for at most ``STEPS`` steps;
side by side with the lockstep rate of the same suite (the ceiling: lockstep steps as fast
as the nodes answer). For each target: the achieved real-time factor, late steps (started
more than 10 % of a period after they were due), deadline misses (a whole period or more),
steps caught up (run back to back because they were due already), the most whole periods
behind, and the lateness p50 / p99 / max, as the run's own accounting (ros/sim_control/free_run.py)
reports them against the fixed schedule (anchor + n period).
Run: .venv/bin/python benchmarks/bench_free_run.py [--steps N] [--rtf 100,200,...]
"""
from __future__ import annotations

import argparse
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
os.environ.setdefault("ROS_DOMAIN_ID", "78")

from _common import machine  # noqa: E402

STEPS = 2000
LADDER = (100, 250, 500, 1000, 2000, 4000)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=STEPS)
    ap.add_argument("--rtf", default=",".join(map(str, LADDER)))
    a = ap.parse_args()
    from tether_capture.ros.bringup import run_suite, summary_dict
    from tether_capture.scenario import load_scenario

    print(f"machine: {machine()}   (load average {os.getloadavg()[0]:.1f} at the start)")
    base = load_scenario(ROOT / "config" / "scenarios" / "table3_venus.yaml")
    for label, scen in (("rigid", base), ("tension-controlled", base.with_values(controller=True))):
        run_suite(scen.with_values(step_s=200.0))   # compiled code loaded, DDS warm
        count = {"n": 0}

        def progress(_s):
            count["n"] += 1

        def stop():
            return count["n"] > a.steps

        count["n"] = 0
        cpu = time.process_time()
        lock = run_suite(scen, progress=progress, interrupt=stop)
        cpu = (time.process_time() - cpu) / lock.steps
        lock_rate = lock.steps / lock.wall_s
        print(f"\n{label}: lockstep {lock_rate:.0f} steps/s over {lock.steps} steps (the real-time factor "
              f"ceiling at 1 s steps on this load); {1e3 * cpu:.3f} ms of CPU per step, all threads "
              f"(load-independent ceiling: about {1.0 / cpu:.0f} steps/s on one idle core)")
        print(f"  {'target RTF':>10} {'achieved':>9} {'ratio':>6} {'late':>6} {'missed':>6} {'caught up':>9} "
              f"{'behind':>6} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7}  of steps  stale  target/lockstep")
        for rtf in map(float, a.rtf.split(",")):
            count["n"] = 0
            r = run_suite(scen.with_values(mode="free_run", real_time_factor=rtf), progress=progress, interrupt=stop)
            fr = summary_dict(r)["free_run"]
            ach = fr["achieved_real_time_factor"] or 0.0
            print(f"  {rtf:10.0f} {ach:9.1f} {ach / rtf:6.3f} {fr['late_steps']:6d} {fr['deadline_misses']:6d} "
                  f"{fr['caught_up_steps']:9d} {fr['max_steps_behind']:6d} {1e3 * fr['p50_lateness_s']:7.3f} "
                  f"{1e3 * fr['p99_lateness_s']:7.2f} {1e3 * fr['max_lateness_s']:7.2f}  {fr['measured_steps']:8d}"
                  f"  {r.stale_commands:5d}   {rtf / lock_rate:6.2f}" + (f"   {r.fault_name}" if r.fault else ""))


if __name__ == "__main__":
    logging.disable(logging.INFO)
    main()
