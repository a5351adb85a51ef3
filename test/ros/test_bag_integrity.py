"""Bags you cannot trust: CRCs on chunks, forged or rejected release events, crafted contents."""
import json
import math
import struct
import zlib

import pytest

from suite_helpers import cli_recorded_bag, SCENARIOS, scenario
from tether_capture import bag as bagmod
from tether_capture import cli
from tether_capture.ros import environment  # noqa: F401
from tether_capture.ros import qos
from tether_capture.ros.bringup import run_suite
from tether_capture.ros.nodes.recorder import RecorderNode

from rclpy.node import Node
from tether_capture_msgs.msg import ReleaseEvent, TetherState


def _one_line(capsys, argv, expect):
    code = cli.main(argv + ["--json"])
    cap = capsys.readouterr()
    assert code == expect, cap.err
    lines = cap.err.strip().splitlines()
    assert len(lines) <= 1 and all(len(x) < 300 for x in lines), cap.err
    objs = cap.out.strip().splitlines()
    assert len(objs) == 1
    return json.loads(objs[0]), (lines[0] if lines else "")


def _mcap(path):
    return next(path.glob("*.mcap"))


def _chunks(data):
    """(offset of the record, body offset, body length) of every MCAP Chunk record."""
    pos = 8
    out = []
    while pos + 9 <= len(data):
        op = data[pos]
        (n,) = struct.unpack_from("<Q", data, pos + 1)
        if op == 0x06:
            out.append((pos, pos + 9, n))
        if op == 0x0F:   # footer
            break
        pos += 9 + n
    return out


@pytest.fixture(scope="module")
def captured_bag(tmp_path_factory):
    return cli_recorded_bag(tmp_path_factory.mktemp("crc") / "venus")


def test_every_chunk_carries_its_crc(captured_bag):
    data = _mcap(captured_bag).read_bytes()
    chunks = _chunks(data)
    assert chunks
    for _, body, _n in chunks:
        _, _, size, crc = struct.unpack_from("<QQQI", data, body)
        (clen,) = struct.unpack_from("<I", data, body + 28)
        comp = data[body + 32: body + 32 + clen].decode()
        (csize,) = struct.unpack_from("<Q", data, body + 32 + clen)
        records = data[body + 40 + clen: body + 40 + clen + csize]
        assert comp == "" and len(records) == size
        assert crc != 0 and crc == zlib.crc32(records)   # an independent computation of the CRC


@pytest.mark.parametrize("where", ["closed", "recovered"])
def test_a_flipped_byte_is_found(tmp_path, capsys, captured_bag, where):
    import shutil
    bag = tmp_path / "flipped"
    shutil.copytree(captured_bag, bag)
    f = _mcap(bag)
    data = bytearray(f.read_bytes())
    _, body, n = _chunks(bytes(data))[-1]
    data[body + n // 2] ^= 0x20             # one bit in the middle of a chunk's messages
    if where == "recovered":                 # as a killed recording: no metadata, no footer
        (bag / "metadata.yaml").unlink()
        data = data[:body + n]
    f.write_bytes(bytes(data))
    for argv in (["bag", "info", str(bag)], ["bag", "export", str(bag), "--csv", "--out", str(tmp_path / "c")],
                 ["replay", str(bag), "--no-progress"]):
        obj, line = _one_line(capsys, argv, 2)
        assert "CRC" in line and obj["exit_status"] == 2


class Forger(Node):
    """Publishes release events the dynamics must not act on: for other steps, with a fake orbit
    (e = 0.5, which would read "captured") and with NaN fields."""

    def __init__(self, context):
        super().__init__("forger", context=context)
        self.pub = self.create_publisher(ReleaseEvent, qos.TOPIC_RELEASE, qos.LATCHED)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)
        self.sent = 0

    def on_state(self, m):
        if m.step % 4 == 1 and not m.finished:
            ev = ReleaseEvent(step=int(m.step) + 7, reason="forged")
            ev.payload.eccentricity = 0.5
            ev.main_spacecraft.eccentricity = 0.5
            if self.sent % 2:
                ev.true_anomaly = float("nan")
                ev.tension_cm = float("nan")
                ev.payload.eccentricity = float("nan")
            self.pub.publish(ev)
            self.sent += 1


def test_info_reports_only_the_release_the_dynamics_accepted(tmp_path, capsys):
    # step 500 s: this run never releases (the policy never meets e2 < 0.995 on its coarse steps)
    scen = scenario("table3_venus", step_s=500.0)
    path = tmp_path / "forged"
    forger = []
    r = run_suite(scen, extra_nodes=[
        lambda ctx: forger.append(Forger(ctx)) or forger[0],
        lambda ctx: RecorderNode(path, scenario_yaml=bagmod.scenario_yaml_text(scen), context=ctx)])
    assert forger[0].sent >= 2 and r.release is None and not r.captured
    contents = bagmod.read_bag(path)
    assert len(contents.messages["/release_event"]) >= 2      # the forged claims are recorded ...
    assert contents.release is None                            # ... and not believed
    obj, _ = _one_line(capsys, ["bag", "info", str(path)], 0)
    assert obj["release"] is None and obj["captured"] is False


def test_info_of_a_real_release(captured_bag, capsys):
    obj, _ = _one_line(capsys, ["bag", "info", str(captured_bag)], 0)
    assert obj["captured"] is True
    states = bagmod.read_bag(captured_bag).states
    first = next(m for m in states if m.released)
    assert obj["release"]["step"] == first.step - 1
    assert obj["release"]["payload"]["e"] == pytest.approx(states[first.step - 1].payload.eccentricity, rel=1e-12)


def _crafted(tmp_path, name, scenario_yaml=None, run_options=None, topics=None, payload=None):
    path = tmp_path / name
    w = bagmod.BagWriter(path, "mcap", scenario_yaml if scenario_yaml is not None else
                         bagmod.scenario_yaml_text(scenario("table3_venus")), topics=topics, run_options=run_options)
    if payload is not None:
        w.write(*payload)
    w.close()
    return path


def test_crafted_bags_exit_2_with_one_line(tmp_path, capsys, captured_bag):
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    raw = store.serialize_cdr(String(data="not a state"), "std_msgs/msg/String")
    bags = {
        "scenario_not_a_mapping": _crafted(tmp_path, "s", scenario_yaml="- 1\n- 2\n"),
        "run_options_not_an_object": _crafted(tmp_path, "r", run_options=[1, 2, 3]),
        "foreign_type_on_tether_state": _crafted(tmp_path, "f", topics=dict(bagmod.SUITE_TOPICS, **{
            "/tether_state": "std_msgs/msg/String"}), payload=("/tether_state", 1, raw)),
    }
    for name, path in bags.items():
        for argv in (["bag", "info", str(path)], ["bag", "plot", str(path), "--out", str(tmp_path / "p")],
                     ["bag", "export", str(path), "--csv", "--out", str(tmp_path / "e")],
                     ["replay", str(path), "--no-progress"]):
            if name == "scenario_not_a_mapping" and argv[0] == "bag":
                continue   # info/plot/export need no scenario: the bag's states are enough
            obj, line = _one_line(capsys, argv, 2)
            assert "bag" in line, (name, line)


def test_nan_in_a_bag_does_not_break_json(tmp_path, capsys, captured_bag):
    out = cli._json_safe({"a": float("nan"), "b": [float("inf"), 1.0], "c": {"d": -float("inf")}})
    assert json.loads(json.dumps(out, allow_nan=False)) == {"a": "nan", "b": ["inf", 1.0], "c": {"d": "-inf"}}
    assert not math.isnan(1.0)


@pytest.fixture(scope="module")
def sqlite_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("crc_sqlite") / "venus_db3"
    scen = scenario("table3_venus", step_s=100.0)
    run_suite(scen, extra_nodes=[lambda ctx: RecorderNode(path, scenario_yaml=bagmod.scenario_yaml_text(scen),
                                                          storage="sqlite3", context=ctx)])
    return path


def test_every_sqlite3_row_carries_its_crc(sqlite_bag):
    import sqlite3
    conn = sqlite3.connect(next(sqlite_bag.glob("*.db3")))
    rows = {i: (tid, ts, data) for i, tid, ts, data in conn.execute(
        "SELECT id, topic_id, timestamp, data FROM messages")}
    ranges = conn.execute(f"SELECT first_id, last_id, crc32 FROM {bagmod.writer.CRC_TABLE} ORDER BY first_id").fetchall()
    conn.close()
    assert len(rows) > 100
    covered = []
    for first, last, crc in ranges:     # an independent computation of each batch's CRC
        data = b"".join(struct.pack("<qq", *rows[i][:2]) + rows[i][2] for i in range(first, last + 1))
        assert crc == zlib.crc32(data)
        covered += range(first, last + 1)
    assert covered == sorted(rows)       # every row, once
    assert bagmod.reader.check_sqlite3_crcs(sqlite_bag) == len(rows)


@pytest.mark.parametrize("where", ["closed", "recovered"])
def test_a_flipped_byte_in_a_sqlite3_bag_is_found(tmp_path, capsys, sqlite_bag, where):
    import shutil
    import sqlite3
    bag = tmp_path / "flipped"
    shutil.copytree(sqlite_bag, bag)
    f = next(bag.glob("*.db3"))
    conn = sqlite3.connect(f)
    state_topic = conn.execute("SELECT id FROM topics WHERE name = '/tether_state'").fetchone()[0]
    blob = conn.execute("SELECT data FROM messages WHERE topic_id = ? LIMIT 1 OFFSET 7", (state_topic,)).fetchone()[0]
    conn.close()
    data = bytearray(f.read_bytes())
    at = bytes(data).find(blob)
    assert at > 0
    data[at + 200] ^= 0x20                  # one bit of a state's payload, in the file itself
    f.write_bytes(bytes(data))
    if where == "recovered":                # as a killed recording: no metadata.yaml
        (bag / "metadata.yaml").unlink()
    for argv in (["bag", "info", str(bag)], ["bag", "export", str(bag), "--csv", "--out", str(tmp_path / "c")],
                 ["replay", str(bag), "--no-progress"]):
        obj, line = _one_line(capsys, argv, 2)
        assert "CRC" in line and obj["exit_status"] == 2


def test_a_killed_sqlite3_recording_is_recovered(tmp_path, sqlite_bag):
    import shutil
    bag = tmp_path / "killed"
    shutil.copytree(sqlite_bag, bag)
    (bag / "metadata.yaml").unlink()        # what a SIGKILL leaves: the committed rows, no metadata
    whole, recovered = bagmod.read_bag(sqlite_bag), bagmod.read_bag(bag)
    assert recovered.recovered and not whole.recovered
    assert [m.step for m in recovered.states] == [m.step for m in whole.states]
    assert recovered.scenario_yaml == whole.scenario_yaml and recovered.release is not None


def test_a_full_disk_leaves_a_readable_truncated_bag(tmp_path, capsys):
    """`run --record` under a 500-kB file-size limit (``ulimit -f 500``): one error line naming
    the bag and exit 2, stdout only the JSON object; what reached the disk reads back as the
    first states of the run, and `replay` says the bag is truncated and that those states agree."""
    import resource
    import subprocess
    import sys

    limit = 500 * 1024
    bag = tmp_path / "full"

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    run = subprocess.run([sys.executable, "-m", "tether_capture.cli", "run", str(SCENARIOS / "table3_venus.yaml"),
                          "--record", str(bag), "--json", "--no-progress"],
                         preexec_fn=limited, capture_output=True, text=True, timeout=1800)
    assert run.returncode == 2, run.stderr
    ours = [line for line in run.stderr.splitlines() if line.startswith("tether-capture")
            or "Traceback" in line or "Error occurred" in line]
    assert [line for line in ours if "error" in line] == ours and len(ours) == 1, run.stderr
    assert "record = " in ours[0] and "full" in ours[0]
    assert json.loads(run.stdout)["exit_status"] == 2      # one object, nothing of Fast DDS before it
    assert _mcap(bag).stat().st_size <= limit

    info, _ = _one_line(capsys, ["bag", "info", str(bag)], 0)
    held = bagmod.read_bag(bag)
    assert held.recovered and info["steps"] == len(held.states) > 100
    assert [s.step for s in held.states] == list(range(len(held.states)))

    out, _ = _one_line(capsys, ["replay", str(bag), "--no-progress"], 0)
    assert out["truncated"] and out["identical_within_tolerance"]
    assert out["states_recorded"] == len(held.states) < out["states_replayed"]
