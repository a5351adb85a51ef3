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
