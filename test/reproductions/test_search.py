"""Optimum tether configurations: Table 3 by search, sweeps, maps, Dask, resume, bad input."""
import json
import math

import numpy as np
import pytest

from suite_helpers import TABLE3
from tether_capture import cli
from tether_capture.analysis import maps, search as S


@pytest.fixture(scope="module")
def table3_search(tmp_path_factory):
    grid = S.make_grid("all")
    out = tmp_path_factory.mktemp("search")
    tables = S.run_search(grid, out)
    return grid, tables, {r["planet"]: r for r in S.summary(grid, tables)}


@pytest.mark.parametrize("planet", list(TABLE3))
def test_table3_by_exhaustive_search(table3_search, planet):
    grid, tables, rows = table3_search
    th, rate, d_mm, mt, saving = TABLE3[planet]
    r = rows[planet]
    assert r["rate0_deg_s"] == pytest.approx(rate, abs=1e-9)
    assert r["tether_mass_kg"] == pytest.approx(mt, rel=5e-3)
    assert r["diameter_mm"] == pytest.approx(d_mm, rel=2e-3)
    # theta0 equal, or a true tie (the symmetric optimum 180 deg away, to 1e-4: Saturn 25/205, Uranus
    # 225/45); Mars alone is a documented near-tie (5 vs 25 deg at 0.40 deg/s) within 0.2 %
    j = int(np.argmin(abs(grid.rates_deg_s - rate)))
    i = int(np.argmin(abs(grid.thetas_deg - th)))
    assert S.feasible(tables[planet])[j, i]
    rel = tables[planet]["tether_mass_kg"][j, i] / r["tether_mass_kg"] - 1.0
    if r["theta0_deg"] != th:
        assert rel <= (2e-3 if planet == "mars" else 1e-4), (r["theta0_deg"], rel)
    if planet in ("saturn", "uranus"):
        assert r["theta0_deg"] in (th, (th + 180.0) % 360.0)
    assert r["mass_saving_pct"] == pytest.approx(saving, abs=0.5)


def test_search_json_contract(tmp_path, capsys):
    code = cli.main(["search", "--planet", "venus", "--theta-step-deg", "15", "--rate-step-deg-s", "0.04",
                     "--out", str(tmp_path / "s"), "--no-progress", "--json"])
    assert code == 0
    obj = json.loads(capsys.readouterr().out)
    row = obj["results"][0]
    assert set(row) >= {"planet", "theta0_deg", "rate0_deg_s", "diameter_mm", "tether_mass_kg", "mass_saving_pct"}
    with np.load(obj["grid_file"]) as z:
        assert z["venus__tether_mass_kg"].shape == (11, 24)


def test_optimal_rate_at_135_km(tmp_path):
    # Venus: "the initial spin rate can be halved from 0.16 to 0.08 deg/s ... from 100 to 135 km"
    grid = S.make_grid("venus", 135.0)
    row = S.summary(grid, S.run_search(grid, tmp_path))[0]
    assert row["rate0_deg_s"] == pytest.approx(0.08, abs=0.01)


@pytest.mark.slow
def test_mass_insensitive_to_length(tmp_path):
    # Fig. 6: optimum masses are "relatively insensitive" to length over 100-140 km
    res = maps.sweep_length("all", [100.0, 120.0, 140.0], tmp_path)
    by = {}
    for r in res["rows"]:
        by.setdefault(r["planet"], []).append(r["tether_mass_kg"])
    for planet, masses in by.items():
        assert max(masses) / min(masses) < 1.10, planet
    # Fig. 8: the required rate falls as the tether grows
    for planet in by:
        rates = [r["rate0_deg_s"] for r in res["rows"] if r["planet"] == planet]
        assert rates[-1] < rates[0], planet


def test_sensitivity_statements_of_fig12(tmp_path):
    res = maps.sensitivity("venus", 95.0, 0.16, 37.1, tmp_path, theta_step_deg=2.0, rate_step_deg_s=0.001)
    minima = res["rate_local_minima_deg_s"]
    # Fig. 12b: local minima near 0.16 (tether along the local vertical at periapsis) and near 0.225 deg/s
    assert any(abs(m - 0.16) < 0.006 for m in minima)
    assert any(abs(m - 0.225) < 0.006 for m in minima)
    # "an error of 0.01 deg/s can result in an undesirable change in final eccentricity of 0.08"
    assert 0.06 < res["max_e2_change_per_0.01_deg_s"] < 0.14
    # one capture window at 0.16 deg/s, around the optimum
    windows = res["capture_windows_deg"]
    assert len(windows) == 1 and windows[0][0] < 95.0 < windows[0][1]
    # Table 4, case 1 takes theta0 = 120 deg "from Fig. 12a": outside the window, min e2 about 1.006
    assert maps.min_eccentricity("venus", 120.0, 0.16, 37.1) == pytest.approx(1.006, abs=1e-3)
    for f in res["figures"]:
        assert f.endswith(".png")


def test_inclination_map_statements(tmp_path):
    res = maps.inclination_map("venus", 0.16, 37.1, tmp_path, theta_step_deg=10.0, phi_max_deg=16.0,
                               phi_step_deg=2.0)
    # Fig. 13: "only slight changes in orbit inclination appear to be possible" at capture
    assert res["max_inclination_deg_where_captured"] < 1.0
    # Fig. 14a: "changes in orbit inclination on the order of 1 deg are possible"
    assert 0.5 < res["history_max_payload_inclination_deg"] < 2.0
    inc, e2 = maps.release_inclination("venus", 95.0, 0.16, 13.0, 37.1)
    assert e2 < 0.995 and math.degrees(inc) < 0.5   # "0.18 deg for theta0 = 95 deg, phi0 = 13 deg"


def test_contour_map_and_propellant_chart(tmp_path):
    res = maps.contour_map("venus", 100.0, tmp_path / "c", grid_kw={"theta_step_deg": 15.0})
    assert res["feasible_points"] > 0 and res["figure"].endswith("mass_contours.png")
    rows = [{"planet": "venus", "tether_mass_kg": 37.1, "m_prop_kg": 104.7}]
    assert maps.propellant_chart(rows, tmp_path / "p")["figure"].endswith(".png")


SMALL = dict(theta_step_deg=30.0, rate_step_deg_s=0.05, rate_max_deg_s=0.2, rate_min_deg_s=0.1)


def test_dask_local_cluster_gives_the_local_result(tmp_path):
    distributed = pytest.importorskip("distributed")
    grid = S.make_grid(["venus", "mars"], **SMALL)
    local = S.run_search(grid, tmp_path / "local", workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = S.run_search(grid, tmp_path / "dask", scheduler=cluster.scheduler_address)
    for planet in grid.planets:
        for k in S.FIELDS:
            assert np.array_equal(local[planet][k], remote[planet][k]), (planet, k)


def test_threads_give_the_processes_grid_bit_for_bit(tmp_path):
    """The compiled rows in threads of this process (the default) and in worker processes (how the
    search ran before): every field of every point the same bits, on two planets."""
    grid = S.make_grid(["venus", "mars"], **SMALL)
    assert all(S.releases_gil(s) for s in grid.chunks())
    threads = S.run_search(grid, tmp_path / "threads", workers=2)
    procs = S.run_search(grid, tmp_path / "procs", workers=2, threads=False)
    for planet in grid.planets:
        for k in S.FIELDS:
            assert np.array_equal(threads[planet][k], procs[planet][k], equal_nan=True), (planet, k)
    # the paths that hold the GIL are not threaded
    assert not S.releases_gil(dict(next(grid.chunks()), integrator="scipy"))
    assert not S.releases_gil(dict(next(grid.chunks()), gravity="exact"))


def test_a_threaded_row_stops_between_its_pieces(monkeypatch):
    """A thread cannot be killed: a stop request is honoured at the next piece of the row, and cutting a
    row into pieces changes no bit."""
    import threading

    from tether_capture.core import sizing

    spec = next(S.make_grid("venus", theta_step_deg=60.0, rate_min_deg_s=0.16, rate_max_deg_s=0.16).chunks())
    whole = S.evaluate_chunk(spec)["arrays"]
    monkeypatch.setattr(S, "ROW_PIECE", 2)       # 6 points: 3 pieces
    calls = []
    real = sizing.size_row

    def counted(*a, **kw):
        calls.append(len(a[1]))
        return real(*a, **kw)
    monkeypatch.setattr(sizing, "size_row", counted)
    pieces = S.evaluate_chunk(spec, stop=threading.Event())["arrays"]
    assert calls == [2, 2, 2]
    for k in S.FIELDS:
        assert np.array_equal(pieces[k], whole[k], equal_nan=True), k
    calls.clear()
    stop = threading.Event()

    def stopping(*a, **kw):
        stop.set()                                  # the request arrives while the first piece runs
        return counted(*a, **kw)
    monkeypatch.setattr(sizing, "size_row", stopping)
    with pytest.raises(S._Stopped):
        S.evaluate_chunk(spec, stop=stop)
    assert calls == [2]


def test_a_stop_does_not_wait_for_a_thread_that_cannot_stop(tmp_path, monkeypatch):
    """A thread busy where no stop reaches it (a first compile without the cache, here a wait on an
    event) does not hold a stopped search: the search returns after the grace period, with the finished
    chunks kept, and the thread is a daemon, so it cannot keep the command alive either."""
    import threading

    grid = S.make_grid("venus", **SMALL)
    release = threading.Event()
    stuck = []
    real = S.evaluate_chunk

    def evaluate(spec, stop=None):
        if spec["rate_index"] == 0:
            stuck.append(threading.current_thread())
            release.wait(120)          # released by the test below, once the search has returned
            raise S._Stopped(spec["key"])
        return real(spec, stop=stop)
    monkeypatch.setattr(S, "evaluate_chunk", evaluate)
    monkeypatch.setattr(S, "STOP_GRACE_S", 0.0)
    kept = []
    try:
        with pytest.raises(S.SearchInterrupted):
            S.run_search(grid, tmp_path / "s", workers=2, progress=lambda d, t, resumed=False: kept.append(d),
                         interrupt=lambda: len(kept) >= 3 and bool(stuck))   # two chunks kept, one thread stuck
        assert not release.is_set() and stuck and stuck[0].is_alive() and stuck[0].daemon
        assert len(list((tmp_path / "s" / "chunks").glob("*.npz"))) == 2
    finally:
        release.set()
    stuck[0].join(60)
    assert not stuck[0].is_alive()


@pytest.mark.parametrize("threads", [True, False], ids=["threads", "processes"])
def test_interrupted_search_resumes_to_the_uninterrupted_result(tmp_path, threads):
    grid = S.make_grid(["venus", "earth"], **SMALL)
    whole = S.run_search(grid, tmp_path / "whole", workers=2, threads=threads)
    seen = []

    def progress(done, total, resumed=False):
        seen.append(done)

    with pytest.raises(S.SearchInterrupted):
        S.run_search(grid, tmp_path / "part", workers=2, progress=progress, interrupt=lambda: len(seen) >= 3,
                     threads=threads)
    kept = len(list((tmp_path / "part" / "chunks").glob("*.npz")))
    assert 0 < kept < 6
    resumed_from = []
    again = S.run_search(grid, tmp_path / "part", workers=2, threads=threads,
                         progress=lambda d, t, resumed=False: resumed_from.append((d, resumed)))
    assert resumed_from[0] == (kept, True)
    for planet in grid.planets:
        for k in S.FIELDS:
            assert np.array_equal(whole[planet][k], again[planet][k])


@pytest.mark.parametrize("argv,name", [
    (["search", "--theta-step-deg", "0"], "theta_step_deg"),
    (["search", "--rate-step-deg-s", "-0.01"], "rate_step_deg_s"),
    (["search", "--rate-max-deg-s", "-1"], "rate_max_deg_s"),
    (["search", "--planet", "pluto"], "planet"),
    (["search", "--workers", "0"], "workers"),
    (["search", "--planet", "venus", "--scheduler", "tcp://127.0.0.1:1"], "scheduler"),
    (["sweep-length", "--lengths-km", "140:100:5"], "lengths_km"),
    (["search", "--length-km", "nan"], "length_km"),
])
def test_bad_search_input(tmp_path, capsys, argv, name):
    code = cli.main(argv + ["--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and name in err[0]
