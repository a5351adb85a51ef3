"""Reading a suite bag with rosbags' public reader, decoded with the definitions the bag carries."""
from __future__ import annotations

import json
import math
import stat
from dataclasses import dataclass
from pathlib import Path

from ..core import InputError
from . import metadata as meta
from .topics import RELEASE_TOPIC, SCENARIO_TOPIC, SCENARIO_TYPE, STATE_TOPIC, SUITE_TOPICS
from .types import MSG_PACKAGE, split_msgdef, typestore
from .writer import CRC_TABLE, rows_crc

KEEP_TOPICS = ("/tension_command", "/length_command", RELEASE_TOPIC)


@dataclass
class BagContents:
    path: Path
    counts: dict            # topic -> message count
    duration_s: float
    scenario_yaml: str
    version: str
    states: list            # decoded TetherState messages, in order
    release: object | None  # the decoded ReleaseEvent
    messages: dict          # topic -> list of (timestamp_ns, decoded message) for the small topics
    run_options: dict       # how the run was composed (see metadata.CUSTOM_RUN)
    recovered: bool = False  # read from a recording that was killed (no metadata, no footer)
    qos: dict | None = None  # topic -> offered QoS profiles as recorded (rosbag2's mappings)


class Collector:
    """What read_bag and the recovery keep of a bag's messages, in order."""

    def __init__(self, keep_topics):
        self.states, self.messages, self.counts = [], {t: [] for t in keep_topics}, {}
        self.scenario_yaml = ""
        self.t_min = self.t_max = None

    def add(self, store, topic, msgtype, ts, raw):
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic == SCENARIO_TOPIC:
            if not self.scenario_yaml:
                self.scenario_yaml = store.deserialize_cdr(raw, msgtype).data
            return
        self.t_min = ts if self.t_min is None else min(self.t_min, ts)
        self.t_max = ts if self.t_max is None else max(self.t_max, ts)
        if topic == STATE_TOPIC:
            self.states.append(store.deserialize_cdr(raw, msgtype))
        elif topic in self.messages:
            self.messages[topic].append((ts, store.deserialize_cdr(raw, msgtype)))

    @property
    def duration_s(self) -> float:
        return 0.0 if self.t_min is None else (self.t_max - self.t_min) * 1e-9

    def contents(self, path, scenario_yaml, version, run_options, counts=None, qos=None) -> BagContents:
        release = accepted_release(self.states, self.messages.get(RELEASE_TOPIC, []))
        return BagContents(path, counts if counts is not None else self.counts, self.duration_s,
                           scenario_yaml or self.scenario_yaml, version, self.states, release, self.messages,
                           run_options, qos=qos)


def read_bag(path, keep_topics=KEEP_TOPICS) -> BagContents:
    """Everything in a suite bag, decoded with the definitions the bag itself carries."""
    from .recovery import recover

    path = checked_bag_path(path)
    try:
        reader_cm = _open_reader(path)
    except Exception as exc:  # rosbags raises its own error types for unreadable bags
        if "checksum" in str(exc).lower():
            raise InputError("bag", str(path), "a bag whose chunks match their CRC (this one is damaged)") from None
        recovered = recover(path, keep_topics)
        if recovered is not None:
            return recovered
        raise InputError("bag", str(path), f"a readable rosbag2 bag ({type(exc).__name__}: {exc})") from None
    try:
        return _read_open_bag(reader_cm, path, keep_topics)
    except InputError:
        raise
    except Exception as exc:   # a crafted or damaged bag: foreign types, bad CDR, a checksum
        why = "chunks that match their CRC" if "checksum" in str(exc).lower() else "the suite's own messages"
        raise InputError("bag", str(path), f"a tether-capture bag with {why} ({type(exc).__name__})") from None
    finally:
        reader_cm.close()


def checked_bag_path(path) -> Path:
    """``path`` as a Path, once it is an existing bag of regular files whose sqlite3 rows match their CRCs."""
    path = Path(path)
    if not path.exists():
        raise InputError("bag", str(path), "an existing rosbag2 directory or file")
    check_bag_files(path)
    check_sqlite3_crcs(path)
    return path


def _open_reader(path: Path):
    """rosbags' AnyReader on ``path``, opened (rosbags' own errors for an unreadable bag)."""
    from rosbags.highlevel import AnyReader
    reader = AnyReader([path])
    reader.open()
    return reader


def raw_messages(path, topics=None):
    """A bag's messages as recorded, for playing them back: ({topic: (type, [offered QoS mappings])},
    [(timestamp_ns, topic, CDR bytes), ...] in the bag's order). ``topics``: only these (None: all)."""
    path = checked_bag_path(path)
    try:
        reader = _open_reader(path)
    except Exception as exc:  # rosbags raises its own error types for unreadable bags
        raise InputError("bag", str(path), f"a readable rosbag2 bag ({type(exc).__name__}: {exc})") from None
    try:
        check_types(path, [(c.topic, c.msgtype) for c in reader.connections])
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        missing = sorted(set(topics or ()) - {c.topic for c in conns})
        if missing:
            raise InputError("topics", " ".join(missing), "topics the bag has: "
                             + " ".join(sorted({c.topic for c in reader.connections})))
        info = {}
        for c in conns:
            info.setdefault(c.topic, (c.msgtype, [_qos_mapping(q) for q in getattr(c.ext, "offered_qos_profiles", [])]))
        messages = [(ts, conn.topic, bytes(raw)) for conn, ts, raw in reader.messages(connections=conns)] if conns else []
        return info, messages
    finally:
        reader.close()


def check_bag_files(path: Path):
    """A bag is a directory or a regular file: never read a FIFO or a device (it would block or
    never end)."""
    for p in ([path] + (sorted(path.iterdir()) if path.is_dir() else [])):
        try:
            mode = p.stat().st_mode
        except OSError as exc:
            raise InputError("bag", str(p), f"a readable rosbag2 bag ({exc.strerror})") from None
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            inside = "" if p == path else f" ({p.name} in it is not one)"
            raise InputError("bag", str(path), f"a rosbag2 directory of regular files{inside}")


def check_sqlite3_crcs(path: Path) -> int:
    """Check every message row of the bag's .db3 files against the CRCs the writer kept (one per
    batch of consecutive rows); bags of other writers have no CRC table: nothing to check.
    Returns the rows checked."""
    import sqlite3

    files = [path] if path.suffix == ".db3" else sorted(path.glob("*.db3")) if path.is_dir() else []
    checked = 0
    for f in files:
        try:
            conn = sqlite3.connect(f"file:{f}?mode=ro", uri=True)
        except sqlite3.Error:
            continue   # the reader names the problem
        try:
            if conn.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?",
                            (CRC_TABLE,)).fetchone():
                checked += _check_crc_ranges(path, conn)
        except sqlite3.Error as exc:
            raise InputError("bag", str(path), f"a readable sqlite3 bag (damaged: {exc})") from None
        finally:
            conn.close()
    return checked


def _check_crc_ranges(path, conn) -> int:
    def damaged(where):
        return InputError("bag", str(path), f"a bag whose messages match their CRC ({where} does not: "
                                            "this one is damaged)")
    ranges = iter(conn.execute(f"SELECT first_id, last_id, crc32 FROM {CRC_TABLE} ORDER BY first_id").fetchall())
    current, crc, n, expect = None, 0, 0, None
    for mid, tid, ts, data in conn.execute("SELECT id, topic_id, timestamp, data FROM messages ORDER BY id"):
        if current is None:
            current = next(ranges, None)
            if current is None or current[0] != mid:
                raise damaged(f"message row {mid}")
            crc, expect = 0, current[0]
        if mid != expect:
            raise damaged(f"message rows {current[0]}-{current[1]}")
        crc = rows_crc(((tid, ts, data),), crc)
        n += 1
        expect += 1
        if mid == current[1]:
            if crc != current[2]:
                raise damaged(f"message rows {current[0]}-{current[1]}")
            current = None
    if current is not None or next(ranges, None) is not None:
        raise damaged("the last message rows")
    return n


def check_types(path, connections):
    """Each suite topic carries the suite's type (a foreign type on /tether_state is refused)."""
    for topic, msgtype in connections:
        want = SUITE_TOPICS.get(topic) or (SCENARIO_TYPE if topic == SCENARIO_TOPIC else None)
        if want is not None and msgtype != want:
            raise InputError("bag", str(path), f"{topic} of type {want} (it has {msgtype})")


def embedded_definitions(pairs) -> dict:
    """{type: .msg text} of the suite's own types in the (msgtype, definition text) pairs a bag carries."""
    defs = {}
    for msgtype, text in pairs:
        if msgtype.startswith(MSG_PACKAGE + "/") and text:
            defs.update(split_msgdef(msgtype, text))
    return defs


def _read_open_bag(reader_cm, path, keep_topics):
    check_types(path, [(c.topic, c.msgtype) for c in reader_cm.connections])
    defs = embedded_definitions((c.msgtype, c.msgdef.data if c.msgdef else "") for c in reader_cm.connections)
    store = typestore(defs or None)
    counts, qos = {}, {}
    for c in reader_cm.connections:
        counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        qos[c.topic] = [_qos_mapping(q) for q in getattr(c.ext, "offered_qos_profiles", [])]
    custom = meta.custom_data(path)
    scenario_yaml = custom.get(meta.CUSTOM_SCENARIO, "")
    version = custom.get(meta.CUSTOM_VERSION, "")
    try:
        run_options = json.loads(custom.get(meta.CUSTOM_RUN, "{}"))
    except (TypeError, ValueError, RecursionError):
        run_options = None
    if not isinstance(run_options, dict):
        raise InputError("bag", str(path), "run options (tether_capture.run) that are a JSON object")
    if not isinstance(scenario_yaml, str):
        raise InputError("bag", str(path), "an embedded scenario that is text")
    col = Collector(keep_topics)
    for conn, ts, raw in reader_cm.messages():
        col.add(store, conn.topic, conn.msgtype, ts, raw)
    return col.contents(path, scenario_yaml, version, run_options, counts=counts, qos=qos)


def _qos_mapping(q) -> dict:
    """rosbags' Qos object as rosbag2's mapping (the form bag/metadata.py writes)."""
    def dur(d):
        return {"sec": int(d.sec), "nsec": int(d.nsec)}
    return {"history": q.history.name.lower(), "depth": int(q.depth), "reliability": q.reliability.name.lower(),
            "durability": q.durability.name.lower(), "deadline": dur(q.deadline), "lifespan": dur(q.lifespan),
            "liveliness": q.liveliness.name.lower(), "liveliness_lease_duration": dur(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)}


def accepted_release(states, events):
    """The release event the dynamics acted on, or None.

    A recorded ReleaseEvent is only a claim (anybody can publish one, forged or rejected); the
    dynamics' own states say what happened: the tether is cut after step k when state k is not
    released and state k + 1 is. The event for step k, with the payload orbit of state k, is
    the release; any other event is ignored.
    """
    by_step = {int(m.step): m for m in states}
    first = next((m for m in states if m.released), None)
    if first is None or int(first.step) - 1 not in by_step:
        return None
    before = by_step[int(first.step) - 1]
    if before.released:
        return None
    for _, ev in events:
        if int(ev.step) != int(before.step):
            continue
        a, b = float(ev.payload.eccentricity), float(before.payload.eccentricity)
        if math.isfinite(a) and abs(a - b) <= 1e-9 * max(1.0, abs(b)):
            return ev
    return None
