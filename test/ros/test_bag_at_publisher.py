"""Recording at the publisher (ros/raw_tap.py) against recording by subscription.

The suite's own publishers hand the in-process recorder the bytes they publish. A bag recorded
that way must hold what a subscription recorder (as ``ros2 bag record``) takes from DDS: the
same bytes per message in the same order, the same counts, offered QoS and type hashes; and a
publisher that joins from outside is recorded too.
"""
import threading
import time

import yaml

from suite_helpers import Probe, ScriptedController, scenario
from tether_capture import bag as bagmod
from tether_capture.ros import environment  # noqa: F401
from tether_capture.ros import guards, qos
from tether_capture.ros.bringup import run_suite
from tether_capture.ros.nodes.recorder import RecorderNode

HOT_PATH = ["/clock", "/length_command", "/release_event", "/step_ack", "/tension_command", "/tether_state"]


def _mcap_messages(path):
    """[(topic, log_time, publish_time, data), ...] in file order and {topic: channel metadata}."""
    from mcap.reader import make_reader
    with open(next(path.glob("*.mcap")), "rb") as fh:
        reader = make_reader(fh)
        out = [(c.topic, m.log_time, m.publish_time, bytes(m.data)) for _s, c, m in reader.iter_messages()]
        fh.seek(0)
        channels = {c.topic: dict(c.metadata) for c in make_reader(fh).get_summary().channels.values()}
    return out, channels


def _per_topic(messages) -> dict:
    out = {}
    for topic, *rest in messages:
        out.setdefault(topic, []).append(tuple(rest))
    return out


def _metadata_topics(path):
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: (t["message_count"], t["topic_metadata"]) for t in
            info["topics_with_message_count"]}, info["message_count"]


def test_a_publisher_side_bag_equals_a_subscription_recorded_bag_of_the_same_run(tmp_path):
    scen = scenario("table3_venus", controller=True, step_s=20.0)
    text = bagmod.scenario_yaml_text(scen)
    made = {}

    def recorder(key, at_publisher):
        def make(ctx):
            made[key] = RecorderNode(tmp_path / key, scenario_yaml=text, context=ctx, name=f"rec_{key}",
                                     at_publisher=at_publisher)
            return made[key]
        return make

    def probe(ctx):
        made["probe"] = Probe(ctx)
        return made["probe"]
    result = run_suite(scen, extra_nodes=[recorder("at_publisher", True), recorder("subscribed", False), probe])
    assert made["at_publisher"].recorded_at_publisher == HOT_PATH     # the route under test was taken
    assert made["subscribed"].recorded_at_publisher == []
    a, a_channels = _mcap_messages(tmp_path / "at_publisher")
    b, b_channels = _mcap_messages(tmp_path / "subscribed")
    # every message byte for byte, with its timestamps, in the same order on each topic; both files
    # in time order (between topics, messages of equal stamps follow the recorder's 5 ms batches)
    assert len(a) == len(b) > 4 * result.steps
    assert _per_topic(a) == _per_topic(b)
    for messages in (a, b):
        assert [m[1] for m in messages] == sorted(m[1] for m in messages)
    assert a_channels == b_channels
    assert a_channels["/release_event"]["offered_qos_profiles"].count("durability: transient_local") == 1
    assert all(c["topic_type_hash"].startswith("RIHS01_") for t, c in a_channels.items())
    # metadata.yaml: counts, types, offered QoS, type hashes per topic
    a_meta, a_total = _metadata_topics(tmp_path / "at_publisher")
    b_meta, b_total = _metadata_topics(tmp_path / "subscribed")
    assert a_meta == b_meta and a_total == b_total
    assert a_meta["/tether_state"][0] == result.steps + 1
    assert a_meta["/release_event"][1]["offered_qos_profiles"][0]["durability"] == "transient_local"
    # an in-process subscriber still hears every state, and the bag holds those bytes
    assert made["probe"].raw == [d for t, _, _, d in a if t == "/tether_state"]


def test_a_publisher_that_joins_from_outside_is_recorded_too(tmp_path):
    """A second publisher joins /tether_state (recorded at the dynamics node's publisher) while the
    run is paused at step 0: the recorder notices it in the graph and records its messages from a
    reader of its own, told apart by GID: every state once, and every outside message."""
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from tether_capture_msgs.msg import SimulationState, TetherState
    from tether_capture.tools.sim_rig import SimRig

    scen = scenario("table3_venus", step_s=200.0)
    ns = guards.run_namespace()
    made, outside, failure = {}, [], []

    def make(ctx):
        made["rec"] = RecorderNode(tmp_path / "b", scenario_yaml=bagmod.scenario_yaml_text(scen), context=ctx)
        return made["rec"]

    def foreign(i):
        m = TetherState()
        m.header.stamp.sec, m.header.frame_id, m.step = 0, "outside", 1_000_000 + i
        return serialize_message(m)

    def outside_publisher():
        context = rclpy.Context()
        rclpy.init(args=[], context=context)
        node = Node("outside_publisher", namespace=ns, context=context)
        rig = None
        try:
            pub = node.create_publisher(TetherState, qos.TOPIC_STATE, qos.STREAM)
            rig = SimRig(context, ns, timeout_s=60.0)
            rig.wait_for_services()
            end = time.monotonic() + 60.0

            def joined():   # the recorder's reader of others has matched us, and we every reader
                readers = [f[2] for f in made["rec"]._tap.filtered] if "rec" in made else []
                return (readers and readers[0].get_publisher_count() >= 2
                        and pub.get_subscription_count() >= node.count_subscribers(pub.topic_name))
            while not joined():
                assert time.monotonic() < end, "the recorder never subscribed to the outside publisher"
                time.sleep(0.01)
            for i in range(5):
                data = foreign(i)
                pub.publish(data)
                outside.append(data)
            assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
            rig.set_state(SimulationState.STATE_PLAYING)
            rig.spin_until(lambda: rig.raw and rig.state().finished, "the end of the run")
            rig.set_state(SimulationState.STATE_QUITTING)
        except BaseException as exc:   # noqa: BLE001 - reported by the test below
            failure.append(exc)
        finally:
            if rig is not None:
                rig.executor_.shutdown()
                rig.destroy_node()
            node.destroy_node()
            rclpy.shutdown(context=context)

    thread = threading.Thread(target=outside_publisher, daemon=True)
    thread.start()
    deadline = time.monotonic() + 120.0
    result = run_suite(scen, extra_nodes=[make], sim_control=True, start_state="paused", namespace=ns,
                       interrupt=lambda: time.monotonic() > deadline or bool(failure))
    thread.join(30)
    assert not failure, failure
    assert made["rec"].recorded_at_publisher == ["/clock", "/release_event", "/step_ack", "/tether_state"]
    states = [d for t, _, _, d in _mcap_messages(tmp_path / "b")[0] if t == "/tether_state"]
    ours = [d for d in states if d not in outside]
    assert [d for d in states if d in outside] == outside            # each outside message, once
    assert len(ours) == result.steps + 1 == made["rec"].counts["/tether_state"] - len(outside)
    assert len(set(ours)) == len(ours)                                # nothing written twice


def test_a_controller_swapped_in_is_recorded_by_subscription(tmp_path):
    """tension_command from a controller that is not one of the suite's registered publishers (as an
    outside controller, run --no-controller): recorded from a reader, every command."""
    scen = scenario("table3_venus", controller=True, step_s=50.0)
    made, sent = [], []

    def controller(ctx):
        made.append(ScriptedController(ctx, scen["k1"], scen["k2"]))
        publish = made[-1].pub.publish
        made[-1].pub.publish = lambda m: (sent.append(m), publish(m))    # what it sent, counted
        return made[-1]

    def recorder(ctx):
        made.append(RecorderNode(tmp_path / "b", scenario_yaml=bagmod.scenario_yaml_text(scen), context=ctx))
        return made[-1]
    r = run_suite(scen, builtin_controller=False, extra_nodes=[controller, recorder], start_subscribers=2)
    rec = made[1]
    assert "/tension_command" not in rec.recorded_at_publisher and "/length_command" in rec.recorded_at_publisher
    assert r.stale_commands == 0 and rec.counts["/tension_command"] == len(sent) > 50
    assert rec.counts["/tether_state"] == r.steps + 1


def test_a_publishers_gid_is_read_with_another_ros_install_first_on_the_library_path(tmp_path):
    """rclpy loads rmw from the first LD_LIBRARY_PATH entry that has it (a sourced ROS, another
    venv); the recorder's GID reader uses the copy rclpy loaded, which alone accepts its publishers."""
    import os
    import shutil
    import subprocess
    import sys
    other = tmp_path / "other_ros_lib"
    other.mkdir()
    shutil.copy(os.path.join(sys.prefix, "lib", "librmw_fastrtps_cpp.so"), other)
    script = ("import rclpy\n"
              "from rclpy.qos import QoSProfile\n"
              "from tether_capture.ros import environment\n"
              "from tether_capture.ros.raw_tap import _Gids\n"
              "from std_msgs.msg import String\n"
              "rclpy.init()\n"
              "node = rclpy.create_node('gid_probe')\n"
              "pub = node.create_publisher(String, 'gid_probe', QoSProfile(depth=1))\n"
              "gid = _Gids().of_publisher(pub)\n"
              "print(len(gid), gid != bytes(len(gid)))\n")
    env = dict(os.environ, LD_LIBRARY_PATH=os.pathsep.join(
        [str(other), os.path.join(sys.prefix, "lib"), os.environ.get("LD_LIBRARY_PATH", "")]))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-2:] == ["16", "True"]
