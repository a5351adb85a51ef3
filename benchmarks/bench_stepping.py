"""One-step StepSimulation calls per second, from this process and from another one.

The Venus run of Table 3 (1-s steps, lockstep, the release monitor its participant) is started
paused with simulation control (``run_suite(..., sim_control=True, start_state="paused")``); a
rig (tether_capture/tools/sim_rig.py, the outside client the services are for) calls
``tether_dynamics/step_simulation`` with ``steps = 1`` again and again for ``--seconds``, each
call answered once its step is published and acknowledged, and counts the calls. The rig runs
first in a thread of this process (a context of its own), then in a process of its own against
a second suite. Beside them, for comparison in the same run: the same suite playing, the
lockstep steps per second with nobody calling (the ceiling a caller could reach).
``--quick``: 2-s runs of calls (about half a minute in all on the idle machine).
Run: .venv/bin/python benchmarks/bench_stepping.py [--quick | --seconds S]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, ros_environment  # noqa: E402

ROOT = ros_environment(79)

SECONDS = 5.0
QUICK_SECONDS = 2.0
WARMUP_CALLS = 20


def stepping_client(namespace: str, seconds: float) -> dict:
    """The rig's one-step calls for ``seconds`` (after a warm-up), then STATE_QUITTING."""
    import rclpy
    from tether_capture.tools.sim_rig import SimRig
    from tether_capture_msgs.msg import Result, SimulationState

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    rig = SimRig(context, namespace, timeout_s=60.0)
    try:
        rig.wait_for_services()
        for _ in range(WARMUP_CALLS):
            assert rig.step(1).result == Result.RESULT_OK
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            r = rig.step(1)
            if r.result != Result.RESULT_OK:
                raise RuntimeError(f"step_simulation: {r.error_message}")
            n += 1
        wall = time.perf_counter() - t0
        rig.set_state(SimulationState.STATE_QUITTING)
        return {"calls": n, "wall_s": wall, "calls_per_s": n / wall}
    finally:
        rig.executor_.shutdown()
        rig.destroy_node()
        rclpy.shutdown(context=context)


def paused_suite(namespace: str, seconds: float):
    from suite_helpers import scenario
    from tether_capture.ros.bringup import run_suite
    scen = scenario("table3_venus")
    deadline = time.monotonic() + 20 * seconds + 120
    return run_suite(scen, sim_control=True, start_state="paused", namespace=namespace,
                     interrupt=lambda: time.monotonic() > deadline)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=None, help=f"each run of calls (default {SECONDS:g} s)")
    ap.add_argument("--quick", action="store_true", help=f"{QUICK_SECONDS:g}-s runs of calls")
    ap.add_argument("--client", default=None, metavar="NS", help=argparse.SUPPRESS)   # the other process
    a = ap.parse_args()
    if a.seconds is None:
        a.seconds = QUICK_SECONDS if a.quick else SECONDS
    if a.client:
        print(json.dumps(stepping_client(a.client, a.seconds)), flush=True)
        return
    from suite_helpers import scenario
    from tether_capture.ros.bringup import run_suite

    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at the start")
    # in-process: the rig in a thread of this process
    ns = f"/bench_stepping_{os.getpid()}_in"
    got = {}
    t = threading.Thread(target=lambda: got.update(stepping_client(ns, a.seconds)), daemon=True)
    t.start()
    paused_suite(ns, a.seconds)
    t.join(60)
    print(f"one-step StepSimulation, rig in this process:    {got['calls_per_s']:8.0f} calls/s "
          f"({got['calls']} calls in {got['wall_s']:.1f} s; load {os.getloadavg()[0]:.2f})", flush=True)
    # cross-process: the rig in a process of its own
    ns = f"/bench_stepping_{os.getpid()}_out"
    proc = subprocess.Popen([sys.executable, __file__, "--client", ns, "--seconds", str(a.seconds)],
                            stdout=subprocess.PIPE, text=True, cwd=str(ROOT))
    paused_suite(ns, a.seconds)
    out = json.loads(proc.communicate(timeout=120)[0].strip().splitlines()[-1])
    print(f"one-step StepSimulation, rig in another process: {out['calls_per_s']:8.0f} calls/s "
          f"({out['calls']} calls in {out['wall_s']:.1f} s; load {os.getloadavg()[0]:.2f})", flush=True)
    # the ceiling: the same suite playing in lockstep, nobody calling
    scen = scenario("table3_venus")
    t0 = time.perf_counter()
    r = run_suite(scen)
    wall = time.perf_counter() - t0
    print(f"the same suite playing (lockstep, no calls):     {r.steps / r.wall_s:8.0f} steps/s "
          f"({r.steps} steps, {wall:.1f} s with set-up; load {os.getloadavg()[0]:.2f})")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
