"""Reading a suite bag with rosbags' public reader, decoded with the definitions the bag carries."""
from __future__ import annotations

import json
import stat
from pathlib import Path

from ..core import InputError
from . import metadata as meta
from .contents import KEEP_TOPICS, BagContents, Collector, check_types, embedded_definitions
from .recovery import recover
from .types import typestore
from .writer import CRC_TABLE, rows_crc

def read_bag(path, keep_topics=KEEP_TOPICS) -> BagContents:
    """Everything in a suite bag, decoded with the definitions the bag itself carries."""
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


