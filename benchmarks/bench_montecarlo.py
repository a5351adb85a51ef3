"""Monte Carlo throughput: 10,000 rigid-length samples and 1,000 closed-loop controlled samples.

Side by side in one run:
- the Monte Carlo on all cores (wall time from a fresh output directory, worker start-up
  included, the shipped dispersion files without their scale study);
- per sample in one process, as CPU seconds (the steadier figure on a shared machine):
  ``montecarlo.evaluate_sample`` (rigid: core.size_tether, compiled end to end, then
  core.summarize; controlled: the compiled closed loop) against the scipy sizing / the Python
  step loop of the node suite (``incore.run_in_core``).
The idle estimate for N samples on W cores is N x (CPU s per sample) / W + start-up.
Targets: at most 5 s and 15 s on a 2-core machine.
Run: .venv/bin/python benchmarks/bench_montecarlo.py
"""
from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _common import machine  # noqa: E402


def wall_of(study, workers, repeat):
    from tether_capture.analysis import montecarlo as M

    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = M.run(study, tempfile.mkdtemp(prefix="bench_mc_"), workers=workers)
        w = time.perf_counter() - t0
        best = w if best is None else min(best, w)
    return best, res


def per_sample(fn, n):
    """(wall, CPU) seconds per call: on a shared machine the CPU time is the steadier figure."""
    w0, c0 = time.perf_counter(), time.process_time()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - w0) / n, (time.process_time() - c0) / n


def main():
    import os

    from tether_capture import data
    from tether_capture.analysis import montecarlo as M
    from tether_capture.core import size_tether
    from tether_capture.incore import run_in_core
    from tether_capture.scenario import scenario_from_dict

    workers = os.cpu_count() or 1
    print(f"machine: {machine()}; {workers} worker processes; load average {os.getloadavg()[0]:.1f} before the run "
          "(other jobs share the cores: wall times scale with it)")
    cfg = data.config_dir() / "montecarlo"

    # --- rigid length: the Venus optimum with every dispersion of the report -------------------
    rigid = replace(M.load_study(cfg / "venus_optimum_realistic.yaml"), samples=10_000, scale_samples=0)
    M.evaluate_sample(rigid, 0)      # compiled code loaded here; the workers fork from this process
    wall, res = wall_of(rigid, workers, 3)
    st = M.statistics(res)
    print(f"rigid, 10,000 samples (8 dispersions, sizing per sample): {wall:.2f} s wall "
          f"({10_000 / wall:,.0f} samples/s); target <= 5 s: {'met' if wall <= 5.0 else 'MISSED'}; "
          f"captured {100 * st['captured_fraction']:.1f} %")
    # per sample, one process
    idx = list(range(1000, 1600))
    c0 = time.process_time()
    for i in idx:
        M.evaluate_sample(rigid, i)
    cpu_fast = (time.process_time() - c0) / len(idx)
    print(f"  one process, CPU per sample: {cpu_fast * 1e3:.3f} ms; idle estimate for 10,000 on {workers} cores: "
          f"{10_000 * cpu_fast / workers:.1f} s + start-up")
    # reference: the same samples' sizing on the scipy path
    m = 10
    t0 = time.perf_counter()
    for i in range(m):
        drawn = M.draw(rigid, i)
        vals = M._si_values(rigid, drawn)
        strength = vals.pop("strength_pa")
        size_tether(M.base_flyby(rigid.base, vals), M._material(rigid.base, strength), integrator="scipy")
    t_ref = (time.perf_counter() - t0) / m
    print(f"  scipy reference sizing {t_ref * 1e3:.1f} ms/sample wall; ratio to the batch {t_ref / cpu_fast:.0f}x")

    # --- controlled: Table 4 case 1's optimised profile, actuator errors, sampled closed loop ------
    ctl = replace(M.load_study(cfg / "table4_case1_controlled.yaml"), samples=1000, scale_samples=0)
    M.evaluate_sample(ctl, 0)
    wall, res = wall_of(ctl, workers, 2)
    st = M.statistics(res)
    step = ctl.base["scenario"]["step_s"]
    print(f"controlled, 1,000 samples at the suite's {step:g}-s step: {wall:.2f} s wall ({1000 / wall:,.0f} samples/s); "
          f"target <= 15 s: {'met' if wall <= 15.0 else 'MISSED'}; captured {100 * st['captured_fraction']:.1f} %")
    t_fast, cpu = per_sample(lambda i: M.evaluate_sample(ctl, i), 40)
    scen = scenario_from_dict(ctl.base["scenario"])
    t0 = time.perf_counter()
    for _ in range(3):
        run_in_core(scen)
    t_ref = (time.perf_counter() - t0) / 3
    print(f"  one process: {t_fast * 1e3:.1f} ms/sample wall, {cpu * 1e3:.1f} ms CPU (compiled loop, stops after the "
          f"release; 1,000 on {workers} idle cores: about {1000 * cpu / workers:.1f} s); run_in_core (Python step loop, "
          f"whole flyby) {t_ref * 1e3:.0f} ms; ratio {t_ref / t_fast:.0f}x; "
          f"{int((res.table['outcome'] == M.OK).sum())} of 1,000 released (the others fly the whole flyby)")
    for coarse in (2.0, 5.0):
        sc = dict(ctl.base["scenario"], step_s=coarse)
        study = replace(ctl, base=dict(ctl.base, scenario=sc))
        wall, res = wall_of(study, workers, 1)
        st = M.statistics(res)
        _, cpu = per_sample(lambda i: M.evaluate_sample(study, i), 40)
        print(f"controlled, 1,000 samples with a {coarse:g}-s control step (base: step_s: {coarse:g}): {wall:.2f} s wall "
              f"({cpu * 1e3:.1f} ms CPU per sample; target <= 15 s: {'met' if wall <= 15.0 else 'MISSED'}); "
              f"captured {100 * st['captured_fraction']:.1f} %")
    print(f"load average after the run {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
