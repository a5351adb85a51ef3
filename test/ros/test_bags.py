"""Rosbag-recorded scenarios: recording, reading back, info/plot/export, replay, signals."""
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from suite_helpers import SCENARIOS, scenario
from tether_capture import bag as bagmod
from tether_capture import cli
from tether_capture.ros.bringup import run_suite
from tether_capture.ros.nodes.recorder import RecorderNode


def record(scen, path, storage="mcap", **kw):
    rec = []

    def make(ctx):
        rec.append(RecorderNode(path, scenario_yaml=bagmod.scenario_yaml_text(scen), storage=storage,
                                run_options={"builtin_controller": kw.get("builtin_controller", True)},
                                context=ctx))
        return rec[0]
    result = run_suite(scen, extra_nodes=[make], **kw)
    return result


@pytest.fixture(scope="module")
def controlled_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "venus_controlled"
    scen = scenario("table3_venus", controller=True, step_s=5.0)
    result = record(scen, path)
    return path, scen, result


def _published(result):
    nodes = result.extra["nodes"]
    dyn = nodes["tether_dynamics"]
    return {"/tether_state": dyn.published_states, "/clock": dyn.published_states,
            "/step_ack": nodes["release_monitor"].published_acks,
            "/release_event": 1 if nodes["release_monitor"].event is not None else 0,
            "/tension_command": nodes["tether_controller"].published_commands if "tether_controller" in nodes else 0,
            "/length_command": nodes["length_profile"].published_commands if "length_profile" in nodes else 0}


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_counts_equal_what_was_published(tmp_path, storage):
    scen = scenario("table3_venus", controller=True, step_s=20.0)
    path = tmp_path / "b"
    result = record(scen, path, storage=storage)
    contents = bagmod.read_bag(path)
    published = _published(result)
    for topic, n in published.items():
        assert contents.counts.get(topic, 0) == n, topic
    assert published["/tether_state"] == result.steps + 1
    assert [m.step for m in contents.states] == list(range(result.steps + 1))


def test_mcap_reader_of_the_mcap_package(controlled_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path, _, result = controlled_bag
    files = list(path.glob("*.mcap"))
    assert len(files) == 1
    counts, steps = {}, []
    with open(files[0], "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/tether_state":
                steps.append(decoded.step)
    assert counts["/tether_state"] == result.steps + 1
    assert counts["/clock"] == result.steps + 1
    assert counts["/release_event"] == 1
    assert steps == list(range(result.steps + 1))


def test_bag_carries_scenario_and_version(controlled_bag):
    path, scen, _ = controlled_bag
    contents = bagmod.read_bag(path)
    assert contents.version
    assert bagmod.scenario_of(contents).values == scen.values
    # the .mcap file alone (no metadata.yaml) still says how to reproduce the run
    lone = path.parent / "lone"
    lone.mkdir()
    f = next(path.glob("*.mcap"))
    shutil.copy(f, lone / f.name)
    alone = bagmod.read_bag(lone / f.name)
    assert bagmod.scenario_of(alone).values == scen.values


def test_info_json(controlled_bag, capsys):
    path, _, result = controlled_bag
    assert cli.main(["bag", "info", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == result.steps + 1 and out["captured"] is True
    assert out["topics"]["/tether_state"] == result.steps + 1
    assert out["release"]["payload"]["e"] < 0.995 < out["release"]["main"]["e"]
    assert out["duration_s"] == pytest.approx(result.final.sim_time, abs=1e-6)


def test_replay_of_a_fresh_bag_passes(controlled_bag, capsys):
    path, _, _ = controlled_bag
    assert cli.main(["replay", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["identical_within_tolerance"] and out["states_recorded"] == out["states_replayed"]


def _rewrite(src, dst, alter_state=None, scenario_changes=None):
    """Copy a bag, changing one state message or the embedded scenario."""
    from rosbags.highlevel import AnyReader

    contents = bagmod.read_bag(src)
    scen = bagmod.scenario_of(contents)
    if scenario_changes:
        scen = scen.with_values(**scenario_changes)
    store = bagmod.typestore()
    writer = bagmod.BagWriter(dst, "mcap", bagmod.scenario_yaml_text(scen), run_options=contents.run_options)
    with AnyReader([Path(src)]) as reader:
        for conn, ts, raw in reader.messages():
            if conn.topic == bagmod.SCENARIO_TOPIC:
                continue
            if alter_state and conn.topic == "/tether_state":
                msg = store.deserialize_cdr(raw, conn.msgtype)
                if msg.step == alter_state[0]:
                    setattr(msg, alter_state[1], getattr(msg, alter_state[1]) + alter_state[2])
                    raw = store.serialize_cdr(msg, conn.msgtype)
            writer.write(conn.topic, ts, bytes(raw))
    writer.close()


def test_replay_names_an_altered_state(controlled_bag, tmp_path, capsys):
    path, _, _ = controlled_bag
    dst = tmp_path / "altered"
    _rewrite(path, dst, alter_state=(100, "theta", 1e-6))
    assert cli.main(["replay", str(dst), "--json"]) == 1
    captured = capsys.readouterr()
    div = json.loads(captured.out)["divergence"]
    assert div["step"] == 100 and div["field"] == "theta"
    assert "step 100" in captured.err and "theta" in captured.err


def test_replay_names_an_altered_scenario(controlled_bag, tmp_path, capsys):
    path, _, _ = controlled_bag
    dst = tmp_path / "altered_scenario"
    _rewrite(path, dst, scenario_changes={"theta0_deg": 95.5})
    assert cli.main(["replay", str(dst), "--json"]) == 1
    div = json.loads(capsys.readouterr().out)["divergence"]
    assert div["step"] == 0 and div["field"] == "theta"


def test_replay_tolerance_option(controlled_bag, tmp_path, capsys):
    path, _, _ = controlled_bag
    dst = tmp_path / "slightly"
    _rewrite(path, dst, alter_state=(50, "theta", 1e-7))   # theta is a few rad: 2e-8 relative
    assert cli.main(["replay", str(dst)]) == 1
    capsys.readouterr()
    assert cli.main(["replay", str(dst), "--rtol", "1e-6"]) == 0


def test_plot_writes_figures_that_say_what_the_paper_says(controlled_bag, tmp_path):
    path, _, _ = controlled_bag
    from tether_capture.analysis.bag_figures import plot_bag

    files = plot_bag(path, tmp_path / "plots")
    names = {Path(f).name for f in files}
    assert names == {"eccentricity.png", "tension.png", "length.png", "libration.png", "orientation.png"}
    for f in files:
        assert Path(f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and Path(f).stat().st_size > 20_000
    contents = bagmod.read_bag(path)
    # what the figures show: release near periapsis, and the two eccentricities moving
    # in opposite directions while the tether holds them (momentum exchange)
    assert abs(math.degrees(contents.release.true_anomaly)) < 10.0
    tethered = [m for m in contents.states if not m.released]
    e1 = np.array([m.main_spacecraft.eccentricity for m in tethered])
    e2 = np.array([m.payload.eccentricity for m in tethered])
    assert np.corrcoef(np.diff(e1), np.diff(e2))[0, 1] < -0.95


def test_export_csv(controlled_bag, tmp_path, capsys):
    path, _, result = controlled_bag
    assert cli.main(["bag", "export", str(path), "--csv", "--out", str(tmp_path / "csv"), "--json"]) == 0
    files = json.loads(capsys.readouterr().out)["files"]
    state_csv = next(f for f in files if f.endswith("tether_state.csv"))
    lines = Path(state_csv).read_text().splitlines()
    assert len(lines) == result.steps + 2
    assert "payload_eccentricity" in lines[0].split(",")


def test_open_loop_tension_replay(controlled_bag, tmp_path, capsys):
    path, scen, result = controlled_bag
    scen_file = tmp_path / "scen.yaml"
    scen_file.write_text(bagmod.scenario_yaml_text(scen))
    code = cli.main(["run", str(scen_file), "--tension-from", str(path), "--no-progress", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    # the same simulator fed the recorded commands: the same release
    assert out["release"]["payload"]["e"] == pytest.approx(result.release.payload.eccentricity, abs=1e-12)
    # a changed simulator (heavier tether) under the recorded controller still runs to the end
    changed = tmp_path / "changed.yaml"
    changed.write_text(bagmod.scenario_yaml_text(scen.with_values(tether_mass_kg=40.0)))
    code = cli.main(["run", str(changed), "--tension-from", str(path), "--length-from", str(path),
                     "--no-progress", "--json"])
    out2 = json.loads(capsys.readouterr().out)
    assert out2["steps"] == result.steps
    assert out2["release"]["payload"]["e"] != pytest.approx(result.release.payload.eccentricity, abs=1e-9)


def test_a_bag_of_an_outside_controller_with_a_sensor_model_plays_back_and_replays(tmp_path, capsys):
    """With a sensor model a controller answers tether_state/measured, and the dynamics starts only
    once the tension publisher reads it: the tension playback, standing in for the recorded
    controller (run --tension-from, and replay of a bag recorded so), reads it too."""
    scen = scenario("table3_venus", controller=True, step_s=20.0, sensor={"length_noise_m": 2.0, "seed": 5})
    first = tmp_path / "builtin"
    result = record(scen, first)
    scen_file = tmp_path / "scen.yaml"
    scen_file.write_text(bagmod.scenario_yaml_text(scen))
    second = tmp_path / "played"
    code = cli.main(["run", str(scen_file), "--tension-from", str(first), "--record", str(second),
                     "--no-progress", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["stale_commands"] == 0
    # the recorded commands, answered on the measured states: the recorded run's release exactly
    assert out["release"]["payload"]["e"] == result.release.payload.eccentricity
    assert bagmod.read_bag(second).run_options["builtin_controller"] is False
    assert cli.main(["replay", str(second), "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["identical_within_tolerance"] and replayed["states_recorded"] == result.steps + 1


def test_record_location_refused_before_the_run(tmp_path, capsys, monkeypatch):
    venus = str(SCENARIOS / "table3_venus.yaml")
    existing = tmp_path / "exists"
    existing.mkdir()
    from tether_capture.ros import bringup

    def no_run(*a, **k):
        raise AssertionError("the run started although its bag location is refused")
    monkeypatch.setattr(bringup, "run_suite", no_run)     # refused before any simulation
    for target, expect in ((existing, "does not exist yet"), (tmp_path / "no" / "dir" / "bag", "existing directory"),
                           (Path("/sys/tether_capture_bag"), "writable directory")):
        assert cli.main(["run", venus, "--record", str(target), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expect in err[0]
    # a full disk
    import shutil as sh
    monkeypatch.setattr(sh, "disk_usage", lambda p: sh._ntuple_diskusage(10**9, 10**9 - 1000, 1000))
    assert cli.main(["run", venus, "--record", str(tmp_path / "full"), "--no-progress"]) == 2
    assert "bytes free" in capsys.readouterr().err


def _child_env():
    return dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, PYTHONUNBUFFERED="1")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("delay", [0.3, 1.0])
def test_signal_leaves_a_complete_bag(tmp_path, sig, delay):
    bag = tmp_path / "sig"
    exe = Path(sys.executable).with_name("tether-capture")
    proc = subprocess.Popen([str(exe), "run", str(SCENARIOS / "table3_venus.yaml"), "--record", str(bag),
                             "--no-progress", "--json"], env=_child_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    t_end = time.monotonic() + 60
    while not bag.exists() and time.monotonic() < t_end:
        time.sleep(0.01)
    time.sleep(delay)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    contents = bagmod.read_bag(bag)
    n = len(contents.states)
    if proc.returncode == 0:
        # the run was over before the signal arrived: then the bag must be whole
        assert json.loads(out)["steps"] + 1 == n
        return
    assert proc.returncode == 128 + sig, err
    obj = json.loads(out)
    assert obj["interrupted"] is True
    # every state published before the signal is in the bag, in order, with its clock tick
    assert n == obj["steps"] + 1
    assert [m.step for m in contents.states] == list(range(n))
    assert contents.counts["/clock"] == n
    assert "closed and readable" in err


def test_a_free_run_bag_holds_its_diagnostics_on_the_simulation_time_line(tmp_path):
    """/diagnostics is in the one topic table: recorded, with the free run's final account, and
    stamped on the simulation's time line as every other message of the bag."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from diagnostic_msgs.msg import DiagnosticArray

    scen = scenario("table3_venus", step_s=200.0, mode="free_run", real_time_factor=20000.0)
    path = tmp_path / "free"
    result = record(scen, path)
    fr = result.extra["free_run"]
    with open(next(path.glob("*.mcap")), "rb") as fh:
        msgs = [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(fh).iter_messages()]
    diag = [(t, deserialize_message(d, DiagnosticArray)) for topic, t, d in msgs if topic == "/diagnostics"]
    states = [t for topic, t, _ in msgs if topic == "/tether_state"]
    assert diag, "no /diagnostics in the bag"
    assert all(states[0] <= t <= states[-1] for t, _ in diag)          # sim time, not wall time
    final = {kv.key: kv.value for kv in diag[-1][1].status[0].values}
    assert int(final["measured_steps"]) == fr["measured_steps"] == result.steps
    assert diag[-1][0] == states[-1]                                     # published with the last state


def _record_with_graph_hashes(scen, path, storage):
    """Record a run; also note the type hashes the ROS graph (rosidl's C type support, not rosbags)
    reports for the publishers of the state and the release event."""
    hashes = {}

    def probe(dyn):
        for topic, name in ((dyn.state_pub.topic_name, "/tether_state"),):
            info = dyn.get_publishers_info_by_topic(topic)
            hashes[name] = "RIHS01_" + bytes(info[0].topic_type_hash.value).hex()
    result = record(scen, path, storage=storage, on_ready=probe)
    return result, hashes


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_offered_qos_and_type_hash_are_recorded(tmp_path, storage):
    import yaml

    scen = scenario("table3_venus", step_s=100.0)
    path = tmp_path / "qos"
    result, graph_hash = _record_with_graph_hashes(scen, path, storage)
    assert result.release is not None
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    assert set(bagmod.SUITE_TOPICS) <= set(topics)
    for name, t in topics.items():
        assert t["offered_qos_profiles"], name                      # every topic says what was offered
        assert t["type_description_hash"].startswith("RIHS01_") and len(t["type_description_hash"]) == 71
    rel = topics["/release_event"]["offered_qos_profiles"]
    assert {q["durability"] for q in rel} == {"transient_local"} and {q["reliability"] for q in rel} == {"reliable"}
    assert {q["durability"] for q in topics["/tether_state"]["offered_qos_profiles"]} == {"volatile"}
    # the hash is the one the ROS graph gives the publisher's type (an independent computation)
    assert topics["/tether_state"]["type_description_hash"] == graph_hash["/tether_state"]
    # and the storage file says the same: MCAP channel metadata / the sqlite3 topics table
    if storage == "mcap":
        from mcap.reader import make_reader
        with open(next(path.glob("*.mcap")), "rb") as fh:
            summary = make_reader(fh).get_summary()
        stored = {c.topic: (c.metadata["offered_qos_profiles"], c.metadata["topic_type_hash"])
                  for c in summary.channels.values()}
    else:
        import sqlite3
        conn = sqlite3.connect(next(path.glob("*.db3")))
        stored = {n: (q, h) for n, q, h in conn.execute(
            "SELECT name, offered_qos_profiles, type_description_hash FROM topics")}
        conn.close()
    for name, t in topics.items():
        qos_text, hash_text = stored[name]
        assert yaml.safe_load(qos_text) == t["offered_qos_profiles"], name
        assert hash_text == t["type_description_hash"], name
    # rosbags' public reader hands the same profiles back
    contents = bagmod.read_bag(path)
    assert contents.qos["/release_event"] == rel


def _variant_bag(src, dst, field="test_added_field"):
    """A copy of ``src`` whose TetherState definition has one more field (as a contributor adds
    one to the .msg), filled with step / 4 in every state (also the one inside ReleaseEvent)."""
    from dataclasses import fields, is_dataclass

    from rosbags.highlevel import AnyReader

    state_type = bagmod.SUITE_TOPICS["/tether_state"]
    defs = bagmod.suite_message_definitions()
    defs[state_type] = defs[state_type] + f"\nfloat64 {field}   # a field added to a copy of TetherState\n"
    variant = bagmod.typestore(defs)
    plain = bagmod.typestore()

    def convert(m):
        if not (is_dataclass(m) and hasattr(m, "__msgtype__")):
            return m
        values = {f.name: convert(getattr(m, f.name)) for f in fields(m)
                  if not f.name.startswith("__") and "ClassVar" not in str(f.type)}
        if m.__msgtype__ == state_type:
            values[field] = m.step / 4
        return variant.types[m.__msgtype__](**values)

    contents = bagmod.read_bag(src)
    w = bagmod.BagWriter(dst, "mcap", contents.scenario_yaml, run_options=contents.run_options, definitions=defs)
    with AnyReader([Path(src)]) as reader:
        for conn, ts, raw in reader.messages():
            if conn.topic == bagmod.SCENARIO_TOPIC:
                continue
            if conn.msgtype.startswith(bagmod.MSG_PACKAGE):
                raw = variant.serialize_cdr(convert(plain.deserialize_cdr(raw, conn.msgtype)), conn.msgtype)
            w.write(conn.topic, ts, bytes(raw))
    w.close()


def test_a_field_added_to_tether_state_reaches_export_and_replay(tmp_path, capsys):
    import csv
    scen = scenario("table3_venus", step_s=100.0)
    src = tmp_path / "plain"
    record(scen, src)
    dst = tmp_path / "variant"
    _variant_bag(src, dst)
    # CSV export: a column of its own, with the values written
    assert cli.main(["bag", "export", str(dst), "--csv", "--out", str(tmp_path / "csv"), "--json"]) == 0
    files = json.loads(capsys.readouterr().out)["files"]
    with open(next(f for f in files if f.endswith("tether_state.csv"))) as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["test_added_field"]) for r in rows] == [float(r["step"]) / 4 for r in rows]
    assert "payload_eccentricity" in rows[0]
    # replay compares it too: the simulator's own states (today's definition) lack it, and replay says so
    assert cli.main(["replay", str(dst), "--json"]) == 1
    div = json.loads(capsys.readouterr().out)["divergence"]
    assert div["step"] == 0 and div["field"] == "test_added_field" and div["recorded"] == 0.0
    # between two streams that both carry it, a change in it is found like any other field's
    from tether_capture.replay import compare_rows
    recorded = bagmod.state_rows(bagmod.read_bag(dst).states)
    changed = [dict(r) for r in recorded]
    changed[3]["test_added_field"] += 1.0
    assert compare_rows(recorded, recorded, 1e-9, 1e-12) is None
    d = compare_rows(recorded, changed, 1e-9, 1e-12)
    assert d.step == 3 and d.field == "test_added_field"


def test_the_lean_mcap_writer_writes_what_the_mcap_package_writes(controlled_bag, tmp_path):
    """bag/mcap_file.py (the recorder's) against mcap.writer.Writer (the reference), the same
    messages in: both files read back alike by the mcap package's indexed reader, CRCs checked."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    path, _, _ = controlled_bag
    with AnyReader([path]) as reader:
        records = [(c.topic, ts, bytes(raw)) for c, ts, raw in reader.messages() if c.topic != bagmod.SCENARIO_TOPIC]
    contents = bagmod.read_bag(path)
    seen = {}
    for library in (False, True):
        dst = tmp_path / ("library" if library else "lean")
        w = bagmod.BagWriter(dst, "mcap", contents.scenario_yaml, mcap_library=library,
                             offered_qos=lambda topic: contents.qos[topic])
        for i in range(0, len(records), 7):
            w.write_many(records[i:i + 7])
            if i % 700 == 0:
                w.flush()                    # many chunks
        w.close()
        with open(next(dst.glob("*.mcap")), "rb") as fh:
            r = make_reader(fh, validate_crcs=True)
            summary = r.get_summary()
            msgs = [(ch.topic, m.log_time, m.publish_time, m.data) for _, ch, m in r.iter_messages(log_time_order=False)]
            meta = {m.name: {k: v.replace(dst.name, "BAG") for k, v in m.metadata.items()}   # the file names differ
                    for m in r.iter_metadata()}
        seen[library] = {
            "schemas": sorted((s.name, s.encoding, s.data) for s in summary.schemas.values()),
            "channels": sorted((c.topic, c.message_encoding, tuple(sorted(c.metadata.items())))
                               for c in summary.channels.values()),
            "counts": sorted((summary.channels[c].topic, n) for c, n in summary.statistics.channel_message_counts.items()),
            "times": (summary.statistics.message_start_time, summary.statistics.message_end_time),
            "chunks": len(summary.chunk_indexes), "messages": msgs, "metadata": meta}
        assert bagmod.read_bag(dst).states[-1].step == contents.states[-1].step
    assert seen[False] == seen[True]
    assert seen[False]["chunks"] > 3
    assert len(seen[False]["messages"]) == len(records) + 1     # and the embedded scenario
