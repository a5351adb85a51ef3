"""A Monte Carlo study's samples in chunks, locally (processes) or on a Dask cluster: chunks of
samples go through ``analysis.search.run_chunks`` (finished chunks on disk, a rerun resumes).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...core import errors
from .dispersions import Study, variants
from .sample import FIELDS, evaluate_sample


def evaluate_chunk(spec: dict) -> dict:
    """Samples [start, stop) of one variant (scale vector). Runs in a worker process."""
    study = spec["study"]
    indices = range(spec["start"], spec["stop"])
    rows = [evaluate_sample(study, i, spec["scales"]) for i in indices]
    return {"key": spec["key"], "arrays": {k: np.array([r[k] for r in rows], float) for k in FIELDS}}


def chunk_specs(study: Study) -> list:
    from ..search import _manifest_hash

    specs = []
    what = _manifest_hash(study.manifest())
    for label, scales, n in variants(study):
        for start in range(0, n, study.chunk):
            stop = min(n, start + study.chunk)
            specs.append({"key": f"{label}_{start:08d}_{stop:08d}", "variant": label, "scales": scales,
                          "start": start, "stop": stop, "study": study, "size": stop - start,
                          # what the chunk's stored hash is of (search.spec_hash): never reused for another study
                          "ident": {"study": what, "variant": label, "scales": scales, "start": start,
                                    "stop": stop}})
    return specs


class Progress:
    """tqdm over samples (stderr), with ETA."""

    def __init__(self, specs: list, label: str = "montecarlo"):
        self.total = sum(s["stop"] - s["start"] for s in specs)
        self.per_chunk = self.total / max(1, len(specs))
        self.label = label
        self.bar = None

    def __call__(self, done, total, resumed=False):
        import sys

        from tqdm import tqdm
        n = min(self.total, int(round(done * self.per_chunk)))
        if self.bar is None:
            self.bar = tqdm(total=self.total, unit="sample", file=sys.stderr, desc=self.label, mininterval=0.5,
                            dynamic_ncols=True, initial=n)
            return
        self.bar.update(n - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def check_workers(workers) -> None:
    """``workers`` None (the default) or a process count in range (search.MAX_WORKERS)."""
    from .. import search as S
    if workers is not None:
        errors.integer_at_least("workers", workers, 1)
        errors.cost("workers", workers, workers, S.MAX_WORKERS, "processes")


@dataclass
class Result:
    study: Study
    table: dict                       # FIELDS -> array over the main run's samples
    scale_tables: dict = field(default_factory=dict)   # variant -> table
    wall_s: float = 0.0


def run(study: Study, out_dir, *, scheduler=None, workers=None, progress=None, interrupt=None,
        fresh: bool = False) -> Result:
    """Every chunk not yet on disk, locally (processes) or on Dask; then the assembled tables."""
    from .. import search as S

    t0 = time.perf_counter()
    check_workers(workers)
    out_dir = Path(out_dir)
    chunk_dir = S._prepare_out(out_dir, study, fresh)
    specs = chunk_specs(study)
    res = S.run_chunks(specs, chunk_dir, evaluate_chunk, FIELDS, nan_ok=True, scheduler=scheduler,
                       workers=workers, progress=progress, interrupt=interrupt)
    tables = {}
    for label, _, n in variants(study):
        parts = [res[s["key"]] for s in specs if s["variant"] == label]
        tables[label] = {k: np.concatenate([p[k] for p in parts]) for k in FIELDS}
    main = tables.pop("main")
    return Result(study, main, tables, time.perf_counter() - t0)
