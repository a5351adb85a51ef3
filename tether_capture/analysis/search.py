"""Exhaustive search for the minimum tether mass (Table 3, Figs. 5-9), local or on Dask.

The grid over (theta0, dtheta0/dt) is cut into chunks (one planet, one rate, all
angles); every grid point gets the full sizing of eqs (30)-(31). Finished chunks
are written to ``OUT/chunks/`` as they come, so that an interrupted search keeps
them and a rerun with the same parameters resumes from them.

Execution: on the compiled second-order path (the default), threads of this process on all
cores: a row is one compiled call (core/sizing.size_rigid_row) that releases the GIL, so the
threads run rows at once with no worker start-up, no pickling and one load of the compiled
code. The paths that hold the GIL (scipy, exact gravity) run in local processes; a Dask
distributed cluster (``scheduler=ADDRESS``) takes any path. All run the same ``evaluate_chunk``.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core import InputError, errors, schema
from ..core.capture import (DEFAULT_CAPTURE_CRITERION, STABLE_HILL_FRACTION, check_criterion,
                            is_captured, judge)

FIELDS = ("tether_mass_kg", "diameter_mm", "e2_min", "f_at_e2_min_deg", "tension_max_n", "tension_min_n",
          "iterations", "converged", "apoapsis_m")
ROW_PIECE = 256   # points per compiled call in a row: a stop request waits for one piece at most (~0.1 s)


class _Stopped(Exception):
    """A threaded chunk given up between two pieces of its row (the search is being stopped)."""


def releases_gil(spec: dict) -> bool:
    """Whether ``evaluate_chunk(spec)`` spends its time in compiled code that releases the GIL
    (the compiled second-order row), so that threads can run such chunks at once."""
    return spec.get("gravity", "second-order") != "exact" and spec.get("integrator", "compiled") == "compiled"


def evaluate_chunk(spec: dict, stop=None) -> dict:
    """Size the tether at every (theta0, rate) of one chunk. Runs in a worker process or, where
    ``releases_gil(spec)``, a thread; ``stop`` (a threading.Event) set by the search gives the row up
    between two of its pieces (ROW_PIECE points), raising _Stopped."""
    from .. import data
    from ..core import BODY_PAYLOAD, Material, body_elements, size_tether

    ps = data.paper_system()
    arrival = data.arrival(spec["planet"])
    system = ps.system(spec["length_m"])
    material = Material(*spec["material"]) if spec.get("material") else ps.material
    rate = math.radians(spec["rate_deg_s"])
    out = {k: np.empty(len(spec["thetas_deg"])) for k in FIELDS}
    exact = spec.get("gravity", "second-order") == "exact"
    if releases_gil(spec):
        # the row in compiled calls of ROW_PIECE points (core/sizing.size_row: size_tether's operations,
        # point by point, each point on its own: the pieces change no bit)
        from ..core.sizing import size_row
        fb = data.paper_flyby(spec["planet"], 0.0, rate, system=system, arrival_conditions=arrival)
        thetas = [math.radians(th) for th in spec["thetas_deg"]]
        pieces = []
        for start in range(0, max(len(thetas), 1), ROW_PIECE):
            if stop is not None and stop.is_set():
                raise _Stopped(spec["key"])
            pieces.append(size_row(fb, thetas[start:start + ROW_PIECE], material))
        r = pieces[0] if len(pieces) == 1 else {k: np.concatenate([q[k] for q in pieces]) for k in pieces[0]}
        out["tether_mass_kg"][:] = r["tether_mass"]
        out["diameter_mm"][:] = r["diameter"] * 1e3
        out["e2_min"][:] = r["e2_min"]
        out["f_at_e2_min_deg"][:] = [math.degrees(f) for f in r["f_at_e2_min"].tolist()]
        out["tension_max_n"][:] = r["tension_max"]
        out["tension_min_n"][:] = r["tension_min"]
        out["iterations"][:] = r["iterations"]
        out["converged"][:] = r["converged"]
        out["apoapsis_m"][:] = r["elements"][:, 4]   # the payload's apoapsis at the release point (min e2)
        return {"key": spec["key"], "arrays": out}
    for i, th in enumerate(spec["thetas_deg"]):
        fb = data.paper_flyby(spec["planet"], math.radians(th), rate, system=system, arrival_conditions=arrival)
        if exact:   # exact point-mass gravity, centre of mass free (core/exact_gravity.py)
            from ..core.exact_gravity import exact_sizing_row
            for k, v in exact_sizing_row(fb, material, spec.get("integrator", "compiled")).items():
                out[k][i] = v
            continue
        r = size_tether(fb, material, spec.get("integrator", "compiled"))
        out["tether_mass_kg"][i] = r.tether_mass
        out["diameter_mm"][i] = r.diameter * 1e3
        out["e2_min"][i] = r.e2_min
        out["f_at_e2_min_deg"][i] = math.degrees(r.f_at_e2_min)
        out["tension_max_n"][i] = r.tension_max
        out["tension_min_n"][i] = r.tension_min
        out["iterations"][i] = r.iterations
        out["converged"][i] = float(r.converged)
        # the payload's apoapsis at the release point (min e2): inf when unbound
        out["apoapsis_m"][i] = body_elements(r.solution, r.f_at_e2_min, BODY_PAYLOAD)["apoapsis_m"]
    return {"key": spec["key"], "arrays": out}


@dataclass
class Grid:
    planets: tuple
    length_m: float
    thetas_deg: np.ndarray
    rates_deg_s: np.ndarray
    integrator: str = "compiled"
    gravity: str = "second-order"

    def chunks(self):
        for planet in self.planets:
            for j, rate in enumerate(self.rates_deg_s):
                yield {"key": f"{planet}_{j:04d}", "planet": planet, "length_m": self.length_m,
                       "rate_deg_s": float(rate), "rate_index": j, "thetas_deg": [float(t) for t in self.thetas_deg],
                       "integrator": self.integrator, "gravity": self.gravity}

    @property
    def points(self) -> int:
        return len(self.planets) * len(self.thetas_deg) * len(self.rates_deg_s)

    def manifest(self) -> dict:
        return {"planets": list(self.planets), "length_m": self.length_m,
                "thetas_deg": [float(t) for t in self.thetas_deg],
                "rates_deg_s": [float(r) for r in self.rates_deg_s], "integrator": self.integrator,
                **({"gravity": self.gravity} if self.gravity != "second-order" else {})}


def _check_geometry(names, length):
    """The tether must fit every planet's flyby (shorter than its periapsis radius): refused here,
    at the boundary, not in a worker."""
    from .. import data
    for p in names:
        data.paper_flyby(p, length=length)


MAX_WORKERS = schema.ARGUMENTS["workers"].high   # core/schema.py
MAX_GRID_AXIS = 100_000
MAX_GRID_POINTS = 2_000_000


def make_grid(planets, length_km=100.0, theta_step_deg=5.0, rate_step_deg_s=0.01, rate_max_deg_s=0.40,
              rate_min_deg_s=0.0, integrator="compiled", gravity="second-order") -> Grid:
    from .. import data
    from ..core.exact_gravity import GRAVITY_MODELS, gravity_model

    gravity = GRAVITY_MODELS[gravity_model(gravity)]

    names = list(data.planet_names()) if planets in ("all", ["all"], ("all",)) else (
        [planets] if isinstance(planets, str) else list(planets))
    for p in names:
        data.arrival(p)   # unknown planet -> InputError
    length = errors.positive("length_km", length_km) * 1e3
    _check_geometry(names, length)
    th_step = schema.ARGUMENTS["theta_step_deg"].within(theta_step_deg)
    r_step = schema.ARGUMENTS["rate_step_deg_s"].within(rate_step_deg_s)
    r_max = schema.ARGUMENTS["rate_max_deg_s"].within(rate_max_deg_s)
    r_min = schema.ARGUMENTS["rate_min_deg_s"].within(rate_min_deg_s)
    if r_max < r_min:
        raise InputError("rate_max_deg_s", rate_max_deg_s, f">= rate_min_deg_s = {r_min:g} (an empty range)")
    errors.cost("theta_step_deg", theta_step_deg, 360.0 / th_step, MAX_GRID_AXIS, "grid points")
    errors.cost("rate_step_deg_s", rate_step_deg_s, (r_max - r_min) / r_step, MAX_GRID_AXIS, "grid points")
    errors.cost("theta_step_deg/rate_step_deg_s", (theta_step_deg, rate_step_deg_s),
                len(names) * (360.0 / th_step) * ((r_max - r_min) / r_step + 1), MAX_GRID_POINTS, "grid points")
    n_th = int(round(360.0 / th_step))
    thetas = np.round(np.arange(n_th) * th_step, 10)
    n_r = int(math.floor((r_max - r_min) / r_step + 1e-9)) + 1
    rates = np.round(r_min + np.arange(n_r) * r_step, 10)
    if n_th < 1 or n_r < 1:
        raise InputError("grid", (n_th, n_r), "at least one point")
    return Grid(tuple(p.lower() for p in names), length, thetas, rates, integrator, gravity)


class SearchInterrupted(Exception):
    pass


def _manifest_hash(manifest: dict) -> str:
    return hashlib.sha256(json.dumps(manifest, sort_keys=True).encode()).hexdigest()[:16]


def _prepare_out(out_dir: Path, grid: Grid, fresh: bool) -> Path:
    from ..outputs import ensure_writable_dir, write_json

    out_dir = ensure_writable_dir(out_dir, "out")
    chunk_dir = out_dir / "chunks"
    man = grid.manifest()
    man_path = out_dir / "manifest.json"
    try:
        old = json.loads(man_path.read_text()) if man_path.is_file() and not fresh else None
    except (OSError, ValueError, RecursionError):
        old = None   # a damaged manifest: every chunk is checked on its own (its spec hash) anyway
    if man_path.exists() and not man_path.is_file():
        raise InputError("out", str(out_dir), "a directory where manifest.json is not in the way")
    if isinstance(old, dict):
        if _manifest_hash(old) != _manifest_hash(man):
            raise InputError("out", str(out_dir), "a directory of a search with the same parameters "
                                                  "(or use --fresh to start over)")
    if chunk_dir.exists() and not chunk_dir.is_dir():
        raise InputError("out", str(out_dir), "a directory where chunks/ is not in the way (a file)")
    if fresh and chunk_dir.exists():
        for f in chunk_dir.glob("*.npz"):
            if f.is_file():
                f.unlink()
    chunk_dir.mkdir(exist_ok=True)
    write_json(man_path, man)
    return chunk_dir


def spec_hash(spec: dict) -> str:
    """What a chunk was computed for (planet, length, rate, thetas, integrator): stored in it, so
    that a chunk of another grid (a deleted manifest, a copied file) is never reused."""
    ident = spec["ident"] if "ident" in spec else {
        k: spec[k] for k in ("planet", "length_m", "rate_deg_s", "thetas_deg", "integrator")}
    return _manifest_hash(ident)


def _save_chunk(chunk_dir: Path, spec: dict, arrays: dict):
    import tempfile
    target = chunk_dir / f"{spec['key']}.npz"
    if target.exists() and not target.is_file():
        raise InputError("out", str(target), "a chunk path that is not a directory (something is in the way)")
    # a unique temporary name: two searches on one --out never write the same file
    fd, tmp = tempfile.mkstemp(dir=chunk_dir, prefix=f".{spec['key']}.", suffix=".tmp.npz")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, spec_hash=np.array(spec_hash(spec)), **arrays)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _load_chunk(chunk_dir: Path, spec: dict, fields=FIELDS, nan_ok: bool = False):
    """A finished chunk's arrays, or None to recompute it (missing, damaged, of another grid,
    wrong-shaped or holding NaN unless ``nan_ok``)."""
    path = chunk_dir / f"{spec['key']}.npz"
    if not path.is_file():
        return None
    n = spec["size"] if "size" in spec else len(spec["thetas_deg"])
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["spec_hash"]) != spec_hash(spec):
                return None
            arrays = {k: np.array(z[k], dtype=float) for k in fields}
    except Exception:   # noqa: BLE001 - any damage (zip, header, dtype, missing key): recompute
        return None
    if any(a.shape != (n,) or (not nan_ok and np.isnan(a).any()) for a in arrays.values()):
        return None
    return arrays


def _worker_init():
    """Workers forked from a command inherit its signal handlers (which only set a flag): give
    them the defaults back, so that terminate() ends them; Ctrl-C is the parent's to handle."""
    import signal
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _first_done(futures, timeout):
    finished, _ = wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
    return finished


STOP_GRACE_S = 2.0   # on a stop, how long the threads' running pieces are waited for


def _thread_runner(workers, evaluate=evaluate_chunk, grace_s=None):
    """``workers`` threads of this process, for chunks whose evaluation releases the GIL
    (releases_gil). A thread cannot be killed: on a stop the queued chunks are cancelled, the
    running ones give up at their next piece (evaluate(spec, stop=Event)) and are waited for
    STOP_GRACE_S at most; one still busy then (a first compile on a machine without the cache) is a
    daemon thread, so that it does not keep the stopped command alive (chunk files are written by
    the caller's thread only, whole)."""
    import queue
    import threading
    from concurrent.futures import Future

    grace_s = STOP_GRACE_S if grace_s is None else grace_s
    jobs = queue.SimpleQueue()
    stop = threading.Event()
    futures = []

    def work():
        while True:
            job = jobs.get()
            if job is None:
                return
            fut, spec = job
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                fut.set_result(evaluate(spec, stop=stop))
            except BaseException as exc:   # noqa: BLE001 - handed to the caller, as a pool does
                fut.set_exception(exc)

    threads = [threading.Thread(target=work, name=f"search-{i}", daemon=True) for i in range(workers)]
    for t in threads:
        t.start()

    def submit(spec):
        fut = Future()
        futures.append(fut)
        jobs.put((fut, spec))
        return fut

    def close(cancel):
        # whatever the reason (done, a signal, an error): nothing queued is wanted any more
        stop.set()
        for fut in futures:
            fut.cancel()         # the queued ones; a running one ends at its next piece
        for _ in threads:
            jobs.put(None)
        deadline = time.monotonic() + grace_s
        for t in threads:
            t.join(max(0.0, deadline - time.monotonic()) if cancel else None)

    return submit, _first_done, close


def _local_runner(workers, evaluate=evaluate_chunk, mp_context=None):
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init, mp_context=mp_context)

    def submit(spec):
        return pool.submit(evaluate, spec)

    done = _first_done

    def close(cancel):
        if cancel:
            # a signal: the chunks being computed are lost anyway (the finished ones are on disk),
            # so stop the workers now instead of waiting for their chunk to end
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()
        pool.shutdown(wait=not cancel, cancel_futures=cancel)

    return submit, done, close


def _dask_runner(address, evaluate=evaluate_chunk):
    try:
        from distributed import Client, wait as dwait
    except ImportError:
        raise InputError("scheduler", address, "available only with the 'distributed' package installed") from None
    try:
        client = address if hasattr(address, "submit") else Client(address, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError("scheduler", address, f"a reachable Dask scheduler ({type(exc).__name__})") from None

    def submit(spec):
        return client.submit(evaluate, spec, pure=False)

    def done(futures, timeout):
        try:
            res = dwait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except Exception:   # distributed raises its own TimeoutError subclass
            return set()
        return set(res.done)

    def close(cancel):
        if cancel:
            for f in list(getattr(client, "futures", {}).values()):
                f.cancel()
        if not hasattr(address, "submit"):
            client.close()

    return submit, done, close


def run_search(grid: Grid, out_dir, *, scheduler=None, workers=None, progress=None, interrupt=None,
               fresh: bool = False, threads: bool | None = None) -> dict:
    """Evaluate every chunk not yet on disk; returns {planet: {field: 2-D array [rate, theta]}}.

    Locally, ``workers`` (default: the number of cores) chunks are computed at once: by threads of
    this process where every chunk releases the GIL (the compiled second-order rows; ``threads``
    None decides so, False forces processes), else by as many processes."""
    if workers is not None:
        errors.integer_at_least("workers", workers, 1)
        errors.cost("workers", workers, workers, MAX_WORKERS, "processes")
    chunk_dir = _prepare_out(Path(out_dir), grid, fresh)
    # the costly rows first (a row's cost grows with the spin rate, measured: 2-5x from 0 to 0.40 deg/s),
    # so that the last ones to finish are short and the workers end together
    specs = sorted(grid.chunks(), key=lambda s: -abs(s["rate_deg_s"]))
    if threads is None:
        threads = all(releases_gil(s) for s in specs)
    results = run_chunks(specs, chunk_dir, evaluate_chunk, FIELDS, scheduler=scheduler, workers=workers,
                         progress=progress, interrupt=interrupt, threads=threads)
    return assemble(grid, results)


def run_chunks(specs: list, chunk_dir: Path, evaluate, fields, *, nan_ok: bool = False, scheduler=None,
               workers=None, progress=None, interrupt=None, threads: bool = False, mp_context=None) -> dict:
    """The resumable chunk loop: {key: arrays} for every spec, computing (locally or on Dask) only
    the chunks not yet in ``chunk_dir`` (checked as _load_chunk does). ``evaluate(spec)`` returns
    {"key", "arrays"}; a spec may carry "ident" (what its hash is of) and "size" (its length).
    Locally ``workers`` processes run the chunks, or with ``threads`` (for an ``evaluate`` that
    releases the GIL and takes ``stop=threading.Event``) that many threads of this process;
    ``mp_context``: the processes' multiprocessing context (default: the platform's)."""
    results = {}
    todo = []
    for spec in specs:
        arrays = _load_chunk(chunk_dir, spec, fields, nan_ok)
        if arrays is None:
            todo.append(spec)
        else:
            results[spec["key"]] = arrays
    if progress:
        progress(len(specs) - len(todo), len(specs), resumed=True)
    if todo:
        if scheduler is not None:
            submit, done, close = _dask_runner(scheduler, evaluate)
        else:
            n = workers or os.cpu_count() or 1
            submit, done, close = _thread_runner(n, evaluate) if threads else _local_runner(n, evaluate, mp_context)
        pending = {}
        queue = list(todo)
        limit = 4 * (workers or os.cpu_count() or 1) if scheduler is None else len(queue)
        cancelled = False
        try:
            while queue or pending:
                while queue and len(pending) < limit:
                    spec = queue.pop(0)
                    pending[submit(spec)] = spec
                finished = done(set(pending), 0.2)
                while True:
                    # asked after every chunk kept (and every 0.2 s): a stop keeps no more than it must
                    if interrupt is not None and interrupt():
                        cancelled = True
                        raise SearchInterrupted(f"{len(results)} of {len(specs)} chunks finished and kept")
                    if not finished:
                        break
                    fut = finished.pop()
                    spec = pending.pop(fut)
                    res = fut.result()
                    _save_chunk(chunk_dir, spec, res["arrays"])
                    results[res["key"]] = res["arrays"]
                    if progress:
                        progress(len(results), len(specs))
        except KeyboardInterrupt:
            cancelled = True
            raise SearchInterrupted(f"{len(results)} of {len(specs)} chunks finished and kept") from None
        finally:
            close(cancelled)
    return results


def assemble(grid: Grid, results: dict) -> dict:
    out = {}
    for planet in grid.planets:
        tables = {k: np.empty((len(grid.rates_deg_s), len(grid.thetas_deg))) for k in FIELDS}
        for j in range(len(grid.rates_deg_s)):
            arrays = results[f"{planet}_{j:04d}"]
            for k in FIELDS:
                tables[k][j] = arrays[k]
        out[planet] = tables
    return out


def feasible(tables: dict, capture: str = DEFAULT_CAPTURE_CRITERION, hill_radius: float | None = None,
             k: float = STABLE_HILL_FRACTION, planet: str | None = None, length_m: float | None = None) -> np.ndarray:
    """Eq (38)'s constraints with the chosen capture rule (core/capture.py; default min e2 < 0.995)
    and min T > 0 (the strength one is the sizing); with ``planet`` (and the grid's ``length_m``),
    core.capture.judge's whole verdict at every point (the payload's orbit clear of the planet too:
    the grid's flyby itself was checked at the boundary, make_grid)."""
    capture = check_criterion(capture)
    if capture == "stable":
        if hill_radius is None:
            raise InputError("hill_radius_m", None, "given for --capture stable")
        ratio = tables["apoapsis_m"] / hill_radius
    else:
        ratio = np.full_like(tables["e2_min"], math.inf)
    if planet is None:
        rule = np.frompyfunc(lambda e, q: is_captured(capture, float(e), float(q), k), 2, 1)
        return rule(tables["e2_min"], ratio).astype(bool) & (tables["tension_min_n"] > 0.0)
    from .. import data
    from ..core.flyby import run_validity
    from ..core.hill import periapsis_radius

    helio = data.heliocentric(planet)
    fb = data.paper_flyby(planet, length=length_m)

    def point(e, q, tmin, apo, f_deg):
        e, apo = float(e), float(apo)
        v = run_validity(fb, math.radians(float(f_deg)), helio, float(tmin), periapsis_radius(apo, e))
        return judge(capture, e, v, float(q), k).captured and float(tmin) > 0.0

    rule = np.frompyfunc(point, 5, 1)
    return rule(tables["e2_min"], ratio, tables["tension_min_n"], tables["apoapsis_m"],
                tables["f_at_e2_min_deg"]).astype(bool)


# --capture survives: the grid's stable, valid points are the candidates (a payload that survives
# cannot escape, and the Hill criterion is what decides escape: docs/beyond_the_paper.md). The Sun's
# tide, which drives the periapsis of the eccentric ones into the planet, grows with the apoapsis, so
# the search first bisects the candidates ordered by apoapsis / r_H for the largest that survives
# (each test a three-body propagation, analysis.survival.survives_at), then tries those at or below
# that apoapsis lightest first, at most MAX_SURVIVAL_CANDIDATES. The result is propagated and
# survives; that none lighter does rests on survival falling with the apoapsis (the lightest
# stable points, e2 -> 1, all fail).
SURVIVAL_PREFILTER = "stable"
MAX_SURVIVAL_CANDIDATES = 40


def optimum(grid: Grid, tables: dict, capture: str = DEFAULT_CAPTURE_CRITERION,
            hill_radius: float | None = None, k: float = STABLE_HILL_FRACTION, planet: str | None = None,
            survival_orbits: float | None = None, tried: list | None = None):
    """(rate index, theta index) of the least tether mass among feasible points, or None. Under
    ``survives`` the feasible points are the stable ones, tried lightest first by propagation
    (``tried`` collects (theta0, rate, mass, survives, orientations propagated); see
    MAX_SURVIVAL_CANDIDATES)."""
    rule = SURVIVAL_PREFILTER if capture == "survives" else capture
    mass = np.where(feasible(tables, rule, hill_radius, k, planet, grid.length_m), tables["tether_mass_kg"],
                    np.inf)
    if not np.isfinite(mass).any():
        return None
    if capture != "survives":
        j, i = np.unravel_index(int(np.argmin(mass)), mass.shape)
        return int(j), int(i)
    if planet is None:
        raise InputError("planet", None, "given for --capture survives")
    from .survival import survives_at
    from ..core.threebody import DEFAULT_ORBITS

    orbits = DEFAULT_ORBITS if survival_orbits is None else survival_orbits
    tried = [] if tried is None else tried
    seen = {}

    def test(flat):
        if flat not in seen:
            j, i = np.unravel_index(int(flat), mass.shape)
            th, rate = float(grid.thetas_deg[i]), float(grid.rates_deg_s[j])
            ok, n = survives_at(planet, th, rate, grid.length_m, orbits)
            seen[flat] = ok
            tried.append((th, rate, float(mass[j, i]), ok, n))
        return seen[flat]

    ok_mask = np.isfinite(mass)
    apo = np.where(ok_mask, tables["apoapsis_m"], np.inf)
    by_apo = [int(f) for f in np.argsort(apo, axis=None, kind="stable") if ok_mask.flat[int(f)]]
    if not test(by_apo[0]):
        return None   # not even the least eccentric stable point survives
    lo, hi = 0, len(by_apo) - 1          # by_apo[lo] survives; find the last that does
    if test(by_apo[hi]):
        lo = hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if test(by_apo[mid]) else (lo, mid)
    limit = apo.flat[by_apo[lo]]
    light = [int(f) for f in np.argsort(np.where(apo <= limit, mass, np.inf), axis=None, kind="stable")
             if apo.flat[int(f)] <= limit][:MAX_SURVIVAL_CANDIDATES]
    for flat in light:
        if test(flat):
            j, i = np.unravel_index(flat, mass.shape)
            return int(j), int(i)
    return None


def summary(grid: Grid, planet_tables: dict, capture: str = DEFAULT_CAPTURE_CRITERION,
            k: float = STABLE_HILL_FRACTION, survival_orbits: float | None = None) -> list:
    from .. import data

    ps = data.paper_system()
    rows = []
    rule = SURVIVAL_PREFILTER if capture == "survives" else capture   # survives: its candidates
    for planet, tables in planet_tables.items():
        hill = data.hill_radius(planet)
        tried = []
        opt = optimum(grid, tables, capture, hill, k, planet, survival_orbits, tried)
        arr = data.arrival(planet)
        m_prop = arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)
        if opt is None:
            rows.append({"planet": planet, "theta0_deg": None, "rate0_deg_s": None, "diameter_mm": None,
                         "tether_mass_kg": None, "mass_saving_pct": None, "m_prop_kg": m_prop,
                         "feasible_points": int(feasible(tables, rule, hill, k, planet, grid.length_m).sum()),
                         "capture": capture, "hill_radius_m": hill,
                         "apoapsis_hill": None, "length_km": grid.length_m / 1e3,
                         **_survival_fields(capture, tried, survival_orbits)})
            continue
        j, i = opt
        mt = float(tables["tether_mass_kg"][j, i])
        rows.append({"planet": planet, "theta0_deg": float(grid.thetas_deg[i]),
                     "rate0_deg_s": float(grid.rates_deg_s[j]), "diameter_mm": float(tables["diameter_mm"][j, i]),
                     "tether_mass_kg": mt, "mass_saving_pct": 100.0 * (m_prop - mt) / m_prop,
                     "e2_min": float(tables["e2_min"][j, i]), "m_prop_kg": m_prop,
                     "feasible_points": int(feasible(tables, rule, hill, k, planet, grid.length_m).sum()),
                     "length_km": grid.length_m / 1e3, "capture": capture, "hill_radius_m": hill,
                     "apoapsis_hill": apoapsis_hill_json(float(tables["apoapsis_m"][j, i]), hill),
                     **_survival_fields(capture, tried, survival_orbits)})
    return rows


def _survival_fields(capture: str, tried: list, orbits) -> dict:
    """What --capture survives tried, lightest first: each candidate and whether it survived."""
    if capture != "survives":
        return {}
    from ..core.threebody import DEFAULT_ORBITS
    return {"survival_orbits": DEFAULT_ORBITS if orbits is None else orbits,
            "survival_candidates": [{"theta0_deg": th, "rate0_deg_s": r, "tether_mass_kg": m, "survives": ok,
                                     "orientations_propagated": n} for th, r, m, ok, n in tried]}


def write_grid(out_dir: Path, grid: Grid, planet_tables: dict) -> Path:
    arrays = {"thetas_deg": grid.thetas_deg, "rates_deg_s": grid.rates_deg_s}
    for planet, tables in planet_tables.items():
        for k, v in tables.items():
            arrays[f"{planet}__{k}"] = v
    path = Path(out_dir) / "grid.npz"
    tmp = Path(out_dir) / ".grid.tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
    return path


def table_text(rows: list) -> str:
    lines = [f"{'planet':8s} {'L km':>5s} {'θ0 deg':>7s} {'θ̇0 deg/s':>9s} {'d mm':>7s} {'mt kg':>7s} "
             f"{'saving %':>8s} {'m_prop kg':>9s} {'apo/R_H':>8s}"]
    for r in rows:
        if r["tether_mass_kg"] is None:
            tried = r.get("survival_candidates")
            extra = (f", {len(tried)} of {r['feasible_points']} stable points propagated"
                     if tried is not None else "")
            lines.append(f"{r['planet']:8s}  no feasible point on this grid (capture rule: {r.get('capture', 'margin')}"
                         f"{extra})")
            continue
        lines.append(f"{r['planet']:8s} {r['length_km']:5.0f} {r['theta0_deg']:7.0f} {r['rate0_deg_s']:9.2f} "
                     f"{r['diameter_mm']:7.4f} {r['tether_mass_kg']:7.1f} {r['mass_saving_pct']:8.1f} "
                     f"{r['m_prop_kg']:9.1f} {_ratio_text(r.get('apoapsis_hill')):>8s}")
    return "\n".join(lines)


def apoapsis_hill_json(apoapsis: float, hill: float):
    """apoapsis / r_H as a JSON-safe number (None when the orbit is unbound)."""
    from ..core.hill import apoapsis_over_hill
    q = apoapsis_over_hill(apoapsis, hill)
    return q if math.isfinite(q) else None


def _ratio_text(q) -> str:
    return "unbound" if q is None else f"{q:.3f}"


class Progress:
    """A tqdm bar over chunks, with ETA."""

    def __init__(self, total_points_per_chunk: int, label: str = "search"):
        self.bar = None
        self.per_chunk = total_points_per_chunk
        self.label = label

    def __call__(self, done, total, resumed=False):
        import sys

        from tqdm import tqdm
        if self.bar is None:
            self.bar = tqdm(total=total * self.per_chunk, unit="pt", file=sys.stderr, desc=self.label,
                            mininterval=0.5, dynamic_ncols=True, initial=done * self.per_chunk)
            return
        self.bar.update(done * self.per_chunk - self.bar.n)   # update() honours mininterval

    def close(self):
        if self.bar is not None:
            self.bar.close()
