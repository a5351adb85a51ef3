"""Shared helpers for the benchmarks: machine description and timing."""
from __future__ import annotations

import os
import platform
import time


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def best_of(fn, repeat: int, number: int = 1, clock=time.perf_counter) -> float:
    """Fastest over ``repeat`` runs of the mean time of ``number`` calls (s).

    The minimum, not the median: on a shared 2-core machine the noise is all
    on the slow side. ``clock=time.process_time`` counts this process's CPU time
    only (the time it waited for a core under load is left out).
    """
    times = []
    for _ in range(repeat):
        t0 = clock()
        for _ in range(number):
            fn()
        times.append((clock() - t0) / number)
    return min(times)


def ros_environment(domain_id: int) -> "Path":
    """For a benchmark that starts ROS: the repository on sys.path (its root and test/, for the
    suite's helpers), a log directory of its own and ``domain_id`` unless the caller set them.
    Returns the repository's root."""
    import sys
    import tempfile
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    for p in (root / "test", root):
        if str(p) not in sys.path:
            sys.path.insert(0, str(p))
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench_roslog_"))
    os.environ.setdefault("ROS_DOMAIN_ID", str(int(domain_id)))
    return root
