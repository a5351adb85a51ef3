"""Faults and the sensor model through the node suite: each fault announced on /diagnostics and
recorded, the suite's run equal to the in-core runner's bit for bit (core/faults.py, core/sensor.py)."""
from __future__ import annotations

from suite_helpers import Probe, scenario
from tether_capture import bag as bagmod
from tether_capture.incore import run_in_core
from tether_capture.ros import qos
from tether_capture.ros.bringup import run_suite, summary_dict
from tether_capture.ros.nodes.recorder import RecorderNode
from tether_capture.topics import TOPIC_STATE_MEASURED

STEP = 10.0
# in the order they fire; the monitor decides at 5590 s (step 559), the cutter fails, the tether stays on
FAULTS = [{"kind": "release_failure", "at_s": 0.0},
          {"kind": "tension_bias", "at_s": 6000.0, "bias_n": 0.5},
          {"kind": "tension_lag", "at_s": 7000.0, "lag_s": 30.0},
          {"kind": "reel_jam", "at_s": 9000.0}]
# Table 4 case 1's optimised length profile (config/montecarlo/table4_case1_controlled.yaml): captured
PROFILE = [1.010279106981811, 1.0190351918487315, 1.0252003989626082, 1.028607285055371, 1.026965545974174,
           1.0248894305076248, 1.0229585628779236, 0.9999999917943766, 1.0, 1.0, 1.0, 1.0, 1.0]


def _listener(got):
    from diagnostic_msgs.msg import DiagnosticArray

    def make(ctx):
        p = Probe(ctx)
        p.create_subscription(DiagnosticArray, qos.TOPIC_DIAGNOSTICS, got.append, 10)
        return p
    return make


def test_each_fault_is_announced_on_diagnostics_recorded_and_listed(tmp_path):
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from diagnostic_msgs.msg import DiagnosticArray

    scen = scenario("table4_case1", step_s=STEP, length_profile=PROFILE, faults=FAULTS)
    got = []
    path = tmp_path / "faults"

    def recorder(ctx):
        return RecorderNode(path, scenario_yaml=bagmod.scenario_yaml_text(scen), run_options={"builtin_controller": True},
                            context=ctx)
    r = run_suite(scen, keep_states=True, extra_nodes=[_listener(got), recorder])
    core = run_in_core(scen, keep_states=True)
    assert [f["kind"] for f in r.faults_fired] == [f["kind"] for f in FAULTS]
    assert r.faults_fired == core.faults_fired
    assert r.states == core.states      # the in-core runner's run, bit for bit
    assert r.release_kind == "failed" and r.release is None and not r.captured
    out = summary_dict(r)
    assert out["faults_fired"] == r.faults_fired and out["release_kind"] == "failed"
    announced = [(st.name, {kv.key: kv.value for kv in st.values}) for arr in got for st in arr.status]
    assert [v["kind"] for _, v in announced] == [repr(f["kind"]) for f in FAULTS]
    assert [float(v["t_s"]) for _, v in announced] == [f["t_s"] for f in r.faults_fired]
    with open(next(path.glob("*.mcap")), "rb") as fh:
        diag = [deserialize_message(m.data, DiagnosticArray) for _, ch, m in make_reader(fh).iter_messages()
                if ch.topic == "/diagnostics"]
    assert [st.name for arr in diag for st in arr.status] == [n for n, _ in announced]


def test_zero_sensor_model_through_the_suite_is_the_truth_bit_for_bit():
    truth = run_suite(scenario("table4_case1", step_s=STEP), keep_states=True)
    measured = []

    def listener(ctx):
        from tether_capture_msgs.msg import TetherState
        p = Probe(ctx)
        p.create_subscription(TetherState, TOPIC_STATE_MEASURED, measured.append, qos.STREAM)
        return p
    r = run_suite(scenario("table4_case1", step_s=STEP, sensor={"seed": 4}), keep_states=True,
                  extra_nodes=[listener])
    assert r.states == truth.states
    assert len(measured) == len(r.states)       # what the controller read, on its own topic


def test_lost_measurements_hold_the_tension_and_never_stall_the_lockstep():
    scen = scenario("table4_case1", step_s=STEP, sensor={"drop_probability": 0.2, "seed": 9, "length_noise_m": 1.0})
    core = run_in_core(scen, keep_states=True)
    r = run_suite(scen, keep_states=True)
    assert r.dropped_measurements == core.dropped_measurements > 0
    assert r.fault == 0 and r.stale_commands == 0
    # the controller node and the in-core runner evaluate the law by one call on the measured
    # state's fields: the same run, bit for bit
    assert r.states == core.states


def test_free_run_faults_and_clock_jitter_are_announced_too():
    kinds = [{"kind": "clock_jitter", "at_s": 0.0, "sigma_s": 0.001},
             {"kind": "tension_saturation", "at_s": 100.0, "saturation_n": 1e4},
             {"kind": "tension_dropout", "at_s": 200.0},
             {"kind": "release_delay", "at_s": 300.0, "delay_s": 20.0},
             {"kind": "tether_severed", "at_s": 400.0}]
    # a busy machine may fall behind the pace: the watchdog lets every stale step through
    scen = scenario("table4_case1", step_s=STEP, mode="free_run", real_time_factor=2000.0, faults=kinds,
                    max_stale_steps=10**6)
    got = []
    r = run_suite(scen, extra_nodes=[_listener(got)])
    faults = [st for arr in got for st in arr.status if ": fault " in st.name]
    assert [st.name.rsplit(" ", 1)[-1] for st in faults] == [f["kind"] for f in kinds]
    assert [f["kind"] for f in r.faults_fired] == [f["kind"] for f in kinds]
    assert [f["step"] for f in r.faults_fired] == [0, 10, 20, 30, 40]
    assert r.release_kind == "severed" and r.release.step == 40
    assert faults[-1].level == faults[-1].ERROR and faults[1].level == faults[1].WARN
