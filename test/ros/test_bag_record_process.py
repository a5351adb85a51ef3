"""The recorder in its own process (ros/recorder_process.py, the route bench_record.py measures):
started first, waited for until matched, stopped at the end, its bag holds what the in-process
recorder's holds for the same run."""
from pathlib import Path

import pytest
import yaml

from suite_helpers import scenario
from tether_capture import bag as bagmod
from tether_capture.ros import guards
from tether_capture.ros.bringup import run_suite
from tether_capture.ros.nodes.recorder import RecorderNode
from tether_capture.ros.recorder_process import RecorderProcess

RUN_OPTIONS = {"builtin_controller": True, "tension_from": None, "length_from": None}


def _raw(path):
    from rosbags.highlevel import AnyReader
    out = {}
    with AnyReader([Path(path)]) as reader:
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts, bytes(raw)))
    return out


def _unpadded(data: bytes, n: int) -> bytes:
    """``data`` without the wire's alignment padding after its first ``n`` bytes (only zeros, to a
    multiple of 4); unchanged if the tail is anything else."""
    tail = data[n:]
    return data[:n] if len(data) % 4 == 0 and len(tail) < 4 and tail == bytes(len(tail)) else data


def _qos(path):
    meta = yaml.safe_load((Path(path) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: (t["topic_metadata"]["offered_qos_profiles"],
                                          t["topic_metadata"]["type_description_hash"])
            for t in meta["topics_with_message_count"]}


@pytest.mark.slow
def test_a_recorder_in_its_own_process_records_what_the_in_process_one_does(tmp_path):
    scen = scenario("table3_venus", controller=True, step_s=100.0)
    inside, outside = tmp_path / "inside", tmp_path / "outside"
    ns = guards.run_namespace()      # both runs in it, one after the other (a StepAck names its node)
    r_in = run_suite(scen, namespace=ns, extra_nodes=[lambda ctx: RecorderNode(
        inside, scenario_yaml=bagmod.scenario_yaml_text(scen), run_options=RUN_OPTIONS, context=ctx)])
    proc = RecorderProcess(outside, scenario=scen, namespace=ns, run_options=RUN_OPTIONS)
    try:
        r_out = run_suite(scen, namespace=ns, peers=[proc])
    finally:
        status = proc.stop()
    assert status == 0                                   # SIGINT: the bag closed, the process exited cleanly
    assert r_out.steps == r_in.steps and r_out.release is not None
    a, b = _raw(inside), _raw(outside)
    assert {t: len(m) for t, m in b.items()} == {t: len(m) for t, m in a.items()}
    assert len(b["/tether_state"]) == r_out.steps + 1   # nothing lost before step 0 or after the last
    for topic in a:
        if topic != "/diagnostics":                      # its values are wall-clock figures
            # every message byte for byte, stamps included; between processes DDS pads the serialized
            # message with zeros to a multiple of 4 bytes (as ``ros2 bag record`` receives it too)
            assert [ts for ts, _ in b[topic]] == [ts for ts, _ in a[topic]], topic
            assert [_unpadded(data, len(ref)) for (_, data), (_, ref) in zip(b[topic], a[topic])] \
                == [ref for _, ref in a[topic]], topic
    assert _qos(outside) == _qos(inside)
    c_in, c_out = bagmod.read_bag(inside), bagmod.read_bag(outside)
    assert c_out.scenario_yaml == c_in.scenario_yaml and c_out.run_options == c_in.run_options == RUN_OPTIONS


def _recorder(tmp_path, *params):
    import os
    import subprocess
    import sys
    args = [sys.executable, "-m", "tether_capture.ros.nodes.recorder", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))


def test_the_recorder_executable_closes_its_bag_on_a_signal_at_any_moment(tmp_path):
    import signal
    bag = tmp_path / "early"
    proc = _recorder(tmp_path, f"bag_path:={bag}", "announce_matches:=true",
                     "run_options:='{\"builtin_controller\": false}'")
    lines = []
    for line in proc.stdout:                 # SIGINT as soon as it says it listens (the handshake's end)
        lines.append(line.strip())
        if line.strip() == "listening":
            proc.send_signal(signal.SIGINT)
            break
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "KeyboardInterrupt" not in err and "Traceback" not in err
    assert "recording /tether_state" in lines and "recording /clock" in lines
    contents = bagmod.read_bag(bag)
    assert not contents.recovered and contents.states == []   # closed properly, nothing to hold
    assert contents.run_options == {"builtin_controller": False}


@pytest.mark.slow
def test_the_recorder_executable_refuses_run_options_that_are_not_a_json_object(tmp_path):
    proc = _recorder(tmp_path, f"bag_path:={tmp_path / 'b'}", "run_options:='[1, 2]'")
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert len(err.strip().splitlines()) == 1 and "run_options" in err
