"""Recording cost: the lockstep suite on the Venus flyby (1 s steps) with and without a bag.

Run: .venv/bin/python benchmarks/bench_record.py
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
os.environ.setdefault("ROS_DOMAIN_ID", "78")

from _common import machine  # noqa: E402


def bag_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main():
    from tether_capture.bag import scenario_yaml_text
    from tether_capture.ros.bringup import run_suite
    from tether_capture.ros.recorder_node import RecorderNode
    from tether_capture.scenario import load_scenario

    print(f"machine: {machine()}")
    base = load_scenario(ROOT / "config" / "scenarios" / "table3_venus.yaml")
    tmp = Path(tempfile.mkdtemp(prefix="bench_bags_"))
    for label, scen in (("rigid length", base), ("tension-controlled", base.with_values(controller=True))):
        run_suite(scen.with_values(step_s=200.0))
        plain = min((run_suite(scen) for _ in range(2)), key=lambda r: r.wall_s)
        results = []
        for storage in ("mcap", "sqlite3"):
            best = None
            for i in range(2):
                path = tmp / f"{label.split()[0]}_{storage}_{i}"
                rec = run_suite(scen, extra_nodes=[lambda ctx, p=path, s=storage: RecorderNode(
                    p, scenario_yaml=scenario_yaml_text(scen), storage=s, context=ctx)])
                if best is None or rec.wall_s < best[0].wall_s:
                    best = (rec, path)
            results.append((storage, best))
        r0 = plain.steps / plain.wall_s
        print(f"{label}: {plain.steps} steps")
        print(f"  without recording   {r0:8.0f} steps/s")
        for storage, (rec, path) in results:
            r1 = rec.steps / rec.wall_s
            print(f"  recording, {storage:7s}  {r1:8.0f} steps/s   cost {100 * (1 - r1 / r0):5.1f} % of the rate   "
                  f"bag {bag_bytes(path) / 1e6:.1f} MB")


if __name__ == "__main__":
    logging.disable(logging.INFO)
    main()
