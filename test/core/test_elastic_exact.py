"""The elastic tether under exact point-mass gravity (core/elastic.py, gravity="exact") against an
independent model written here from the equations: point masses joined by elastic segments, each
mass pulled by the planet's inverse-square field, integrated by scipy's solve_ivp."""
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from tether_capture.core.elastic import Elasticity, simulate_elastic
from suite_helpers import VENUS_SIZED_MT as MT, material, venus  # noqa: F401  (fixtures)

SEGMENTS = 4


def chain_min_e2(fb, young_pa, density, rest_length, damping_ratio, n=SEGMENTS):
    """min e2 of the payload on an n-segment chain under exact gravity, from the flyby's start.

    Nodes 0..n on a straight line at the start's libration angle, spinning rigidly with the tether;
    node 0 carries m1 and half a segment's tether mass, node n m2 and half, the inner nodes a
    segment's each. Segment i pulls nodes i and i+1 together with T = k_s (d - l0/n) + c_s d',
    k_s = n EA / l0, never pushing. The start is each segment's quasi-static balance: segment i
    holds the centripetal and tidal pull kappa x on the nodes beyond it."""
    s = fb.system
    m1, m2, mt, L = s.main_mass, s.payload_mass, MT, s.length
    mu = fb.conic.mu
    ea = young_pa * mt / (density * L)
    m = m1 + m2 + mt
    mstar = (m1 + mt / 2) * (m2 + mt / 2) / m - mt / 6        # the paper's eq (7)
    ks = n * ea / rest_length
    cs = n * 2.0 * damping_ratio * math.sqrt(ea / rest_length * mstar)
    masses = np.full(n + 1, mt / n)
    masses[0] += m1 - mt / (2 * n)
    masses[-1] += m2 - mt / (2 * n)
    f0 = fb.f_start
    R0, V0 = fb.conic.state(f0)
    theta, rate = fb.initial.theta, fb.initial.theta_rate
    spin = fb.conic.anomaly_rate(f0) + rate
    alpha = f0 + theta
    u = np.array([math.cos(alpha), math.sin(alpha), 0.0])
    perp = np.array([-math.sin(alpha), math.cos(alpha), 0.0])
    r0 = np.linalg.norm(R0)
    kappa = spin ** 2 + mu / r0 ** 3 * (3.0 * (u @ (R0 / r0)) ** 2 - 1.0)
    x = np.linspace(0.0, rest_length, n + 1)
    for _ in range(500):
        xc = x - masses @ x / m
        T = np.array([masses[i + 1:] @ (kappa * xc[i + 1:]) for i in range(n)])
        new = np.concatenate([[0.0], np.cumsum(rest_length / n + T / ks)])
        if np.max(np.abs(new - x)) < 1e-10:
            break
        x = new
    xc = x - masses @ x / m
    pos = R0[None, :] + xc[:, None] * u[None, :]
    vel = V0[None, :] + xc[:, None] * spin * perp[None, :]
    l0s = rest_length / n

    def rhs(t, y):
        p = y[:3 * (n + 1)].reshape(n + 1, 3)
        v = y[3 * (n + 1):].reshape(n + 1, 3)
        r = np.linalg.norm(p, axis=1)
        acc = -mu * p / r[:, None] ** 3
        d = p[1:] - p[:-1]
        dl = np.linalg.norm(d, axis=1)
        e = d / dl[:, None]
        tension = np.maximum(ks * (dl - l0s) + cs * np.sum((v[1:] - v[:-1]) * e, axis=1), 0.0)
        tension[dl <= l0s] = 0.0
        f = tension[:, None] * e
        acc[:-1] += f / masses[:-1, None]
        acc[1:] -= f / masses[1:, None]
        return np.concatenate([v.ravel(), acc.ravel()])

    t0 = fb.conic.time_from_periapsis(f0)
    t1 = fb.conic.time_from_periapsis(fb.f_end)
    y0 = np.concatenate([pos.ravel(), vel.ravel()])
    atol = np.concatenate([np.full(3 * (n + 1), 1e-5), np.full(3 * (n + 1), 1e-8)])
    sol = solve_ivp(rhs, (t0, t1), y0, method="DOP853", rtol=1e-11, atol=atol, dense_output=True)
    assert sol.success

    def e2(t):
        y = sol.sol(t)
        rp, vp = y[3 * n:3 * n + 3], y[6 * n + 3:6 * n + 6]
        ev = ((vp @ vp - mu / np.linalg.norm(rp)) * rp - (rp @ vp) * vp) / mu
        return float(np.linalg.norm(ev))

    ts = sol.t
    es = np.array([e2(t) for t in ts])
    i = int(np.argmin(es))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
    best = minimize_scalar(e2, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return min(best.fun, es[i])


@pytest.mark.parametrize("young_gpa", [50, 100, 150])
def test_exact_gravity_elastic_tether_is_the_independent_chain(venus, material, young_gpa):
    """min e2 within 1e-5 of the chain; the paper's gravity is not (the difference the exact model is
    for: some 2.6e-4 at the Venus optimum, far above the agreement asked of the two exact models)."""
    el = Elasticity(young_gpa * 1e9)
    exact = simulate_elastic(venus, material, el, tether_mass=MT, gravity="exact")
    second = simulate_elastic(venus, material, el, tether_mass=MT)
    assert exact.rest_length == second.rest_length         # one rest length, one settled start
    chain = chain_min_e2(venus, el.young_pa, material.density, exact.rest_length, el.damping_ratio)
    assert abs(exact.e2_min - chain) < 1e-5
    assert abs(second.e2_min - chain) > 1e-4
    assert exact.strain_max == pytest.approx(second.strain_max, rel=0.05)   # the same tether, stretched alike


def test_exact_gravity_keeps_the_margin_the_papers_gravity_loses_at_50_gpa(capsys):
    """At 50 GPa the paper's gravity puts min e2 above 0.995 (margin gone); exact gravity below it:
    the one verdict says captured, and the output names the model it flew."""
    from tether_capture import cli

    args = ["elastic", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16", "--young-gpa", "50",
            "--tether-mass-kg", str(MT), "--json"]
    assert cli.main(args) == 0                  # not captured, a valid run: not a failure of the physics
    second = json.loads(capsys.readouterr().out)
    assert cli.main(args + ["--gravity", "exact"]) == 0
    exact = json.loads(capsys.readouterr().out)
    assert second["e2_min"] > 0.995 and not second["captured"] and second["verdict"].startswith("not captured: e2")
    assert exact["e2_min"] < 0.995 and exact["captured"] and exact["gravity"] == "exact"
    assert exact["physically_valid"]


def test_the_exact_elastic_command_refuses_a_chain_it_has_no_gravity_for(capsys):
    from tether_capture import cli

    assert cli.main(["elastic", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16",
                     "--gravity", "exact", "--segments", "4", "--tether-mass-kg", str(MT)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tether-capture: error: segments = 4 is invalid: allowed 0")


def test_scenario_runs_the_elastic_tether_under_exact_gravity(venus, material):
    """tether_model: elastic with gravity: exact in the in-core runner (the node suite's stepper): the
    release at 1-s steps is the dense solution's minimum, stretched, and captured at 50 GPa."""
    from suite_helpers import scenario
    from tether_capture.incore import run_in_core

    scen = scenario("table3_venus", tether_mass_kg=MT, tether_model="elastic", gravity="exact",
                    young_modulus_pa=50e9)
    r = run_in_core(scen)
    d = simulate_elastic(venus, material, Elasticity(50e9), tether_mass=MT, gravity="exact")
    assert r.captured and r.fault == 0
    assert r.release.payload.eccentricity == pytest.approx(d.e2_min, abs=2e-6)   # 1-s steps vs dense minimum
    assert r.release.length > d.rest_length
