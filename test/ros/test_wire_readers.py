"""The hot path's readers (ros/wire.py): the fields a node takes from a serialized message
without decoding it are the fields rclpy's deserialize_message gives for the same bytes, and
bytes they do not know (another frame_id, another length, not a message) are left to rclpy."""
import dataclasses

from rclpy.serialization import deserialize_message, serialize_message

from suite_helpers import scenario
from tether_capture.ros import environment  # noqa: F401
from tether_capture_msgs.msg import StepAck, TensionCommand, TetherState


def _messages():
    from tether_capture.incore import make_stepper
    from tether_capture.ros import wire
    from tether_capture.ros.convert import stamp

    st = make_stepper(scenario("table4_case1"))
    for _ in range(30):
        st.advance(2000.0)
    s = st.state()
    odd = dataclasses.replace(s, released=True, finished=True, step=2**40, sim_time=12345.678901234)
    sec, ns = wire.stamp_parts(3.5)
    return wire, stamp, [s, odd], sec, ns


def test_state_reader_gives_what_rclpy_decodes():
    wire, stamp, states, _, _ = _messages()
    read = wire.state_reader("s.step", "bool(s.released)", "bool(s.finished)", "s.true_anomaly",
                             "s.payload.eccentricity", "s.main_spacecraft.velocity[2]")
    for s in states:
        raw = wire.state_bytes(s)
        m = deserialize_message(raw, TetherState)
        want = (m.header.stamp.sec, m.header.stamp.nanosec, m.step, m.released, m.finished, m.true_anomaly,
                m.payload.eccentricity, m.main_spacecraft.velocity.z)
        got = read(raw)
        assert got == want and got[3] == s.released and got[4] == s.finished
        assert read(raw + bytes(3)) == want              # a transport's padding to 4 bytes
        m.header.frame_id = "another_frame"              # not the suite's layout: decoded instead
        assert read(serialize_message(m)) is None
    assert read(b"\x00\x01\x00\x00" + bytes(10)) is None and read(b"") is None


def test_read_state_gives_the_state_rclpy_decodes_and_the_laws_tension_to_the_bit():
    """The controller's reader: every field of the core state read from the bytes is the decoded
    message's (the message written from it compares equal to rclpy's), and the tension law gives
    the same bits on it as on the decoded message."""
    from tether_capture.ros.convert import state_msg
    from tether_capture.scenario import load_scenario
    from tether_capture.core.control import LengthRateLaw
    from suite_helpers import SCENARIOS

    wire, stamp, states, _, _ = _messages()
    scen = load_scenario(SCENARIOS / "table4_case1.yaml")
    law = LengthRateLaw.from_values(scen.flyby().params(), scen.values)
    for s in states:
        raw = wire.state_bytes(s)
        m = deserialize_message(raw, TetherState)
        sec, nanosec, got = wire.read_state(raw)
        assert (sec, nanosec) == (m.header.stamp.sec, m.header.stamp.nanosec)
        assert state_msg(got) == m
        assert wire.read_state(raw + bytes(3)) is not None          # a transport's padding to 4 bytes
        assert law.command(got, 1.01 * m.nominal_length) == law.command(m, 1.01 * m.nominal_length)
        m.header.frame_id = "another_frame"                         # not the suite's layout: decoded instead
        assert wire.read_state(serialize_message(m)) is None
    assert wire.read_state(b"\x00\x01\x00\x00" + bytes(10)) is None and wire.read_state(b"") is None


def test_ack_and_tension_fields_give_what_rclpy_decodes():
    wire, stamp, _, sec, ns = _messages()
    for name in ("/ns/release_monitor", "/a/b/c_é", ""):
        raw = wire.ack_bytes(sec, ns, 99, wire.cdr_string(name))
        m = deserialize_message(raw, StepAck)
        assert wire.ack_fields(raw) == (m.step, m.participant) == (99, name)
    assert wire.ack_fields(raw[:-1]) is None                    # cut short
    other = StepAck(step=3, participant="/x")
    other.header.stamp, other.header.frame_id = stamp(3.5), "another_frame"
    assert wire.ack_fields(serialize_message(other)) is None

    raw = wire.tension_bytes(sec, ns, 5, 1.5, True, -3.0, 1e5, 100.0, 10.0, 1.0, 1e5)
    m = deserialize_message(raw, TensionCommand)
    assert wire.tension_fields(raw) == (m.step, m.tension, m.saturated, m.length_command) == (5, 1.5, True, 1e5)
    m.header.frame_id = "another_frame"
    assert wire.tension_fields(serialize_message(m)) is None
    assert wire.tension_fields(b"\x00\x01\x00\x00") is None
