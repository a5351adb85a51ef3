"""Faults, the tension actuator and the sensor model in the one closed loop (core/faults.py,
core/actuator.py, core/sensor.py), flown by the in-core runner (the suite's lockstep coordinator
and stepper without ROS; test/ros/test_faults_suite.py flies the node suite)."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # test/: suite_helpers

from suite_helpers import scenario  # noqa: E402
from tether_capture.core import InputError, actuator as A  # noqa: E402
from tether_capture.core.loop import fly_sampled  # noqa: E402
from tether_capture.core.release import delay_steps  # noqa: E402
from tether_capture.incore import run_in_core  # noqa: E402
from tether_capture.scenario import make_release_monitor, make_stepper, make_tension_law, scenario_from_dict  # noqa: E402

STEP = 10.0      # s: a cheap flyby (Table 4 case 1 in 1128 steps)
# Table 4 case 1's optimised length profile (config/montecarlo/table4_case1_controlled.yaml): captured
PROFILE = [1.010279106981811, 1.0190351918487315, 1.0252003989626082, 1.028607285055371, 1.026965545974174,
           1.0248894305076248, 1.0229585628779236, 0.9999999917943766, 1.0, 1.0, 1.0, 1.0, 1.0]


def case1(**changes):
    return scenario("table4_case1", step_s=STEP, length_profile=PROFILE, **changes)


@pytest.fixture(scope="module")
def nominal():
    return run_in_core(case1(), keep_states=True)


def _two_body(r0, v0, mu, t):
    """r'' = -mu r / |r|^3 from (r0, v0) over t seconds, written from the equations."""
    def f(_t, y):
        r = y[:3]
        return np.concatenate([y[3:], -mu * r / np.linalg.norm(r) ** 3])
    sol = solve_ivp(f, (0.0, t), np.concatenate([r0, v0]), method="DOP853", rtol=1e-12, atol=1e-6)
    return sol.y[:3, -1], sol.y[3:, -1]


def test_severed_tether_bodies_fly_the_conics_of_their_states_at_the_cut(nominal):
    from tether_capture import data
    t_cut = 1000.0
    run = run_in_core(case1(faults=[{"kind": "tether_severed", "at_s": t_cut}]), keep_states=True)
    k = int(t_cut / STEP)
    assert run.faults_fired == [{"kind": "tether_severed", "t_s": t_cut, "step": k}]
    assert run.release_kind == "severed"
    cut = run.release
    assert cut.step == k and not cut.released
    # up to the cut the run is the nominal one
    assert run.states[k] == nominal.states[k]
    mu = data.arrival("venus").mu
    for later in (k + 1, k + 40, len(run.states) - 1):
        s = run.states[later]
        assert s.released
        dt = s.sim_time - cut.sim_time
        for body, at in (("payload", cut.payload), ("main_spacecraft", cut.main_spacecraft)):
            r, v = _two_body(np.array(at.position), np.array(at.velocity), mu, dt)
            got = getattr(s, body)
            assert np.linalg.norm(np.array(got.position) - r) < 1e-8 * np.linalg.norm(r), (body, later)
            assert np.linalg.norm(np.array(got.velocity) - v) < 1e-8 * np.linalg.norm(v), (body, later)
    # the payload's orbit is judged by the verdict as a release's: cut long before periapsis, unbound
    assert not run.captured and cut.payload.eccentricity > 1.0


def test_reel_jam_freezes_the_reeling_and_the_payload_is_not_captured(nominal):
    """A jam at the start keeps the length rate the tether had (zero): the tether then flies as a
    rigid tether of Table 4 case 1's length, which does not capture (Table 4 needs the reeling of
    the controlled length profile to bring e2 below the threshold at release)."""
    run = run_in_core(case1(faults=[{"kind": "reel_jam", "at_s": 0.0}]), keep_states=True)
    assert nominal.captured
    assert run.faults_fired == [{"kind": "reel_jam", "t_s": 0.0, "step": 0}]
    lengths = [s.length for s in run.states if not s.released]
    assert max(lengths) - min(lengths) < 1e-6 * lengths[0]          # no reeling at all
    assert not any(s.tension_controlled for s in run.states[1:])
    assert not run.captured
    e2 = min(s.payload.eccentricity for s in run.states if not s.released)
    assert e2 > nominal.release.payload.eccentricity


def test_actuator_dropout_holds_the_last_tension_and_the_tether_pays_out(nominal):
    """A dropout at the start holds the tension of step 0 (what holds the length there): near
    periapsis the gravity gradient pulls far harder than that (eq 29's tension grows as 1/r^3),
    so the tether pays out well past the profile's lengths (at most 1.03 L), and the payload's
    e2 never comes down to the threshold: no release, not captured."""
    run = run_in_core(case1(faults=[{"kind": "tension_dropout", "at_s": 0.0}]), keep_states=True)
    assert run.faults_fired == [{"kind": "tension_dropout", "t_s": 0.0, "step": 0}]
    held = {s.control_tension for s in run.states[1:] if not s.released}
    assert held == {run.states[0].control_tension}
    L = run.states[0].nominal_length
    longest = max(s.length for s in run.states if not s.released)
    assert longest > 1.01 * L
    assert max(s.length for s in nominal.states if not s.released) < 1.03 * L
    assert nominal.captured and not run.captured and run.release is None and run.fault == 0


def test_release_delay_and_failure(nominal):
    k = nominal.release.step
    late = run_in_core(case1(faults=[{"kind": "release_delay", "at_s": 0.0, "delay_s": 3 * STEP}]))
    assert late.release_kind == "delayed" and late.release.step == k + 3
    same = run_in_core(case1(release_time_s=3 * STEP))
    assert same.release.step == k + 3 and same.release == late.release
    never = run_in_core(case1(faults=[{"kind": "release_failure", "at_s": 0.0}]), keep_states=True)
    assert never.release_kind == "failed" and never.release is None and not never.captured
    assert not any(s.released for s in never.states)
    assert nominal.release_kind == "commanded" and nominal.faults_fired == []


def test_sever_on_a_tension_condition_fires_at_the_first_state_above_it(nominal):
    limit = 0.5 * max(s.tension_cm for s in nominal.states if not s.released)
    run = run_in_core(case1(faults=[{"kind": "tether_severed", "tension_above_n": limit}]))
    first = next(s for s in nominal.states if s.tension_cm > limit)
    assert run.faults_fired == [{"kind": "tether_severed", "t_s": first.sim_time, "step": first.step}]
    assert run.release.tension_cm > limit


def test_timed_actuator_faults_change_the_tension_from_their_time(nominal):
    t0 = 2000.0
    k0 = int(t0 / STEP)
    run = run_in_core(case1(faults=[{"kind": "tension_bias", "at_s": t0, "bias_n": 5.0}]), keep_states=True)
    assert run.states[:k0 + 1] == nominal.states[:k0 + 1]
    assert run.states[k0 + 1].control_tension != nominal.states[k0 + 1].control_tension
    sat = 0.5 * max(s.control_tension for s in nominal.states[1:] if not s.released)
    capped = run_in_core(case1(faults=[{"kind": "tension_saturation", "at_s": 0.0, "saturation_n": sat}]),
                         keep_states=True)
    assert max(s.control_tension for s in capped.states[1:] if not s.released) <= sat


def test_actuator_entries_give_the_monte_carlo_closed_loop_sample():
    """A run with the actuator's and the cutter's scenario entries is the compiled loop's sample with
    the same actuator (the Monte Carlo's path, core.loop.fly_sampled): the same release step, the
    same e2 and tension at every step."""
    scen = case1(tension_bias_n=-0.02, tension_lag_s=5.0, release_time_s=2 * STEP, tension_noise_n=0.01,
                 noise_seed=11)
    run = run_in_core(scen, keep_states=True)
    st = make_stepper(scen)
    fb = st.flyby
    law = make_tension_law(scen, st.p)
    noise = 0.01 * np.random.default_rng(11).standard_normal(st.n_steps)
    r = fly_sampled(fb, law, make_release_monitor(scen), STEP, scen.length_profile(fb), scen["rtol"], scen["atol"],
                    A.vector(-0.02, A.lag_alpha(STEP, 5.0)), noise, delay_steps(2 * STEP, STEP))
    assert run.release is not None and r.release == run.release.step
    plain = run_in_core(case1(), keep_states=True)
    assert run.release.step >= plain.release.step + 2 and run.states[5] != plain.states[5]
    for k in range(1, r.upto + 1):
        s = run.states[k]
        assert float(r.e2[k]) == pytest.approx(s.payload.eccentricity, rel=1e-12, abs=1e-15), k
        assert float(r.tension_cm[k]) == pytest.approx(s.tension_cm, rel=1e-10), k


def test_the_release_monitors_e2_noise_is_the_same_draw_in_core_and_in_the_compiled_loop(nominal):
    """release_e2_noise moves the monitor's decision (it reads e2 plus a normal draw per step from
    noise_seed): the in-core runner and the Monte Carlo's compiled loop decide on the same step."""
    scen = case1(release_e2_noise=2e-4, noise_seed=7)
    run = run_in_core(scen, keep_states=True)
    st = make_stepper(scen)
    r = fly_sampled(st.flyby, make_tension_law(scen, st.p), make_release_monitor(scen), STEP,
                    scen.length_profile(st.flyby), scen["rtol"], scen["atol"])
    assert run.release is not None and r.release == run.release.step
    assert run.release.step != nominal.release.step          # the estimate, not e2, decided
    # the draw of step k is the k-th of the seed's sequence, however the steps are fed
    whole = make_release_monitor(scen).estimate_noise(300)
    fed = make_release_monitor(scen)
    assert np.array_equal(fed.estimate_noise(5), whole[:5]) and np.array_equal(fed.estimate_noise(300), whole)
    assert np.array_equal(make_release_monitor(case1(release_e2_noise=2e-4, noise_seed=8)).estimate_noise(5) == whole[:5],
                          np.zeros(5, bool))
    assert not make_release_monitor(case1()).estimate_noise(5).any()


def test_zero_sensor_model_is_the_truth_bit_for_bit(nominal):
    run = run_in_core(case1(sensor={"seed": 5}), keep_states=True)
    assert run.states == nominal.states and run.dropped_measurements == 0


def test_sensor_delay_noise_and_drops_change_what_the_law_sees_not_the_truth_recorded(nominal):
    delayed = run_in_core(case1(sensor={"delay_steps": 2}), keep_states=True)
    assert delayed.states[0] == nominal.states[0]
    assert delayed.states[5] != nominal.states[5]          # the law answered on older states
    dropped = run_in_core(case1(sensor={"drop_probability": 0.3, "seed": 2}), keep_states=True)
    assert dropped.dropped_measurements > 0 and dropped.fault == 0
    assert dropped.steps == nominal.steps                 # a lost measurement never stalls the lockstep
    # a step whose measurement was lost goes on the tension held from the step before
    held = sum(1 for a, b in zip(dropped.states[1:], dropped.states[2:])
               if not b.released and a.control_tension == b.control_tension)
    assert held >= dropped.dropped_measurements - 1
    again = run_in_core(case1(sensor={"drop_probability": 0.3, "seed": 2}), keep_states=True)
    assert again.states == dropped.states                 # seeded


@pytest.mark.parametrize("changes, name", [
    ({"faults": [{"kind": "reel_stuck", "at_s": 1.0}]}, "faults[0].kind"),
    ({"faults": [{"kind": "reel_jam"}]}, "faults[0]"),
    ({"faults": [{"kind": "reel_jam", "at_s": -5.0}]}, "faults[0].at_s"),
    ({"faults": [{"kind": "tension_bias", "at_s": 1.0}]}, "faults[0].bias_n"),
    ({"faults": [{"kind": "reel_jam", "at_s": 1.0, "bias_n": 2.0}]}, "faults[0].bias_n"),
    ({"faults": [{"kind": "clock_jitter", "at_s": 0.0, "sigma_s": 0.01}]}, "faults[0].kind"),
    ({"faults": {"kind": "reel_jam"}}, "faults"),
    ({"sensor": {"delay_steps": -1}}, "sensor.delay_steps"),
    ({"sensor": {"drop_probability": 1.0}}, "sensor.drop_probability"),
    ({"sensor": {"lag": 1.0}}, "sensor.lag"),
    ({"tension_lag_s": -1.0}, "tension_lag_s"),
])
def test_bad_faults_and_sensor_entries_are_refused_in_one_line(changes, name):
    values = dict(case1().values, **changes)
    with pytest.raises(InputError) as exc:
        make_stepper(scenario_from_dict(values))
    assert exc.value.parameter == name
    assert "\n" not in str(exc.value) and "allowed" in str(exc.value)


def test_structured_entries_round_trip_as_the_nodes_read_them():
    """The nodes get faults: and sensor: as JSON text (a ROS parameter holds no list of mappings)."""
    from tether_capture.scenario import node_scenario, ros_parameters
    scen = case1(faults=[{"kind": "reel_jam", "at_s": 5.0}], sensor={"length_noise_m": 2.0})
    params = ros_parameters(scen.values)
    assert isinstance(params["faults"], str) and isinstance(params["sensor"], str)
    node = node_scenario("tether_dynamics", params, "test")
    assert node["faults"] == scen["faults"] and node["sensor"] == scen["sensor"]
    assert "faults" not in ros_parameters(case1().values)


def test_a_monte_carlo_sample_is_the_run_of_its_drawn_actuator_entries():
    """A Monte Carlo sample with the actuator's and the cutter's dispersions is the in-core run of
    the scenario with the drawn values in the entries of the same names, its noise from the
    sample's own ``noise_seed``: the same release step, e2 and peak tension."""
    from tether_capture.analysis import montecarlo as M
    config = Path(__file__).resolve().parents[2] / "config" / "montecarlo"
    raw = {"base": {"scenario": "../scenarios/table4_case1.yaml", "length_profile": PROFILE, "step_s": STEP},
           "dispersions": {"tension_bias_n": {"dist": "normal", "sigma": 0.01},
                           "tension_noise_n": {"dist": "normal", "sigma": 0.01},
                           "tension_lag_s": {"dist": "normal", "mean": 5.0, "sigma": 1.0, "limits": [0.0, None]},
                           "release_time_s": {"dist": "uniform", "range": [0.0, 40.0]}},
           "samples": 4, "seed": 3}
    study = M.study_from_dict(raw, "test", config)
    for i in (0, 2):                     # released (cut 7.2 s and 23.4 s after the decision: 1 and 2 steps)
        row = M.evaluate_sample(study, i)
        drawn = M.draw(study, i)
        scen = case1(tension_bias_n=drawn["tension_bias_n"], tension_lag_s=drawn["tension_lag_s"],
                     release_time_s=drawn["release_time_s"], tension_noise_n=study.dispersions["tension_noise_n"].sigma,
                     noise_seed=M.noise_seed(study.seed, i))
        run = run_in_core(scen, keep_states=True)
        assert run.release is not None and row["outcome"] in (M.OK, M.FAIL_IMPACT)
        assert row["e2_release"] == pytest.approx(run.release.payload.eccentricity, rel=1e-12)
        assert row["f_release_deg"] == pytest.approx(math.degrees(run.release.true_anomaly), rel=1e-12)
        k = run.release.step
        assert row["tension_max_n"] == pytest.approx(max(s.tension_cm for s in run.states[:k + 1]), rel=1e-10)


def test_sever_at_a_fraction_of_the_break_load(nominal):
    """The break load is sigma_ut A with A = m_t / (rho L) (config/system.yaml's material)."""
    from tether_capture import data
    raw = data.load_yaml(Path(__file__).resolve().parents[2] / "config" / "system.yaml", "system_file")
    scen = case1()
    area = scen["tether_mass_kg"] / (raw["tether_density_kg_m3"] * scen["tether_length_m"])
    load = raw["tether_strength_pa"] * area
    peak = max(s.tension_cm for s in nominal.states if not s.released)
    fraction = 0.9 * peak / load
    run = run_in_core(case1(faults=[{"kind": "tether_severed", "tension_above_break_fraction": fraction}]))
    first = next(s for s in nominal.states if s.tension_cm > fraction * load)
    assert run.faults_fired == [{"kind": "tether_severed", "t_s": first.sim_time, "step": first.step}]
    with pytest.raises(InputError) as exc:
        make_stepper(scenario("table3_venus", tether_mass_kg=0.0,
                              faults=[{"kind": "tether_severed", "tension_above_break_fraction": 0.8}]))
    assert exc.value.parameter == "faults[0].tension_above_break_fraction"
