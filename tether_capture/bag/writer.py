"""Writing rosbag2 bags: MCAP through the lean writer of bag/mcap_file.py (or the ``mcap`` package's
public writer), sqlite3 through the standard library, metadata.yaml as rosbag2 9 writes it.

Each topic records, as rosbag2's own writer does, its type, the RIHS01 hash of the type
(``type_description_hash``; on an MCAP channel ``topic_type_hash``) and the QoS profiles its
publishers offered (``offered_qos_profiles``). A topic's channel is created when its first
message is written (as rosbag2 creates it when it discovers the topic) or, for a topic that
never carried a message, when the bag is closed; ``offered_qos(topic)`` is asked then.

Integrity: MCAP chunks carry the CRC-32 of their records (checked on reading). sqlite3 has no
checksum of its own, so the writer keeps one per message row in a side table
``tether_capture_message_crc``: one row per batch written (first and last message id, CRC-32 of
those rows' topic ids, timestamps and data), which ``read_bag`` checks; other readers ignore
the extra table.
"""
from __future__ import annotations

import json
import os
import shutil
import struct
import tempfile
import zlib
from pathlib import Path

from .. import __version__
from ..core import InputError, schema
from . import metadata as meta
from .topics import SCENARIO_TOPIC, SCENARIO_TYPE, SUITE_TOPICS
from .types import definition_and_hash, typestore

STORAGES = schema.BAG_STORAGES   # core/schema.py
CRC_TABLE = "tether_capture_message_crc"
CRC_KEY = struct.Struct("<qq")     # topic id, timestamp: covered by the CRC with the data


def rows_crc(rows, crc: int = 0) -> int:
    """The CRC-32 the sqlite3 side table keeps for consecutive message rows [(topic id, timestamp,
    data), ...]: over each row's topic id and timestamp (int64 LE) and data, in id order."""
    key = CRC_KEY.pack
    for topic_id, timestamp, data in rows:
        crc = zlib.crc32(data, zlib.crc32(key(topic_id, timestamp), crc))
    return crc


def zero_padded_cdr(msgtype: str):
    """``f(data)``: the CDR bytes of a ``msgtype`` message written again by the typestore, whose
    alignment padding is zero (rclpy's serialize_message leaves the heap's): what a bag holds of a
    message published as an object, whoever serialized it (ros/raw_tap.py's publisher-side taps)."""
    store = typestore()

    def rewrite(data: bytes) -> bytes:
        return bytes(store.serialize_cdr(store.deserialize_cdr(data, msgtype), msgtype))
    return rewrite


def check_output_location(path, storage: str = "mcap", expected_bytes: int = 0) -> Path:
    """Refuse, before a run starts, a bag path that cannot be written."""
    path = Path(path)
    if storage not in STORAGES:
        raise InputError("storage", storage, "mcap or sqlite3")
    if os.path.lexists(path):   # also a dangling symbolic link
        raise InputError("record", str(path), "a path that does not exist yet (a bag is a new directory)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError("record", str(path), f"a path in an existing directory ({parent} does not exist)")
    try:   # really try: permissions alone say nothing to root, nor about read-only mounts
        probe = tempfile.mkdtemp(prefix=".tether_capture_probe_", dir=parent)
        os.rmdir(probe)
    except OSError as exc:
        raise InputError("record", str(path),
                         f"a path in a writable directory ({parent}: {exc.strerror})") from None
    free = shutil.disk_usage(parent).free
    if free < max(expected_bytes, 1 << 20):
        raise InputError("record", str(path), f"a location with at least {max(expected_bytes, 1 << 20)} bytes "
                                              f"free ({free} free)")
    return path


def expected_bag_bytes(steps: int, controlled: bool) -> int:
    """A generous estimate of a bag's size: about 1.3 kB of messages per step."""
    return int((steps + 10) * (1400 if controlled else 1100) * 1.5)


class _Mcap:
    """One .mcap file (chunks of mcap_file.CHUNK_SIZE, uncompressed, with CRCs): through the lean writer of
    bag/mcap_file.py, or (``library=True``, the reference path of bench_record.py and of a test)
    through the ``mcap`` package's public ``mcap.writer.Writer``."""

    suffix = ".mcap"

    def __init__(self, file: Path, library: bool = False):
        self.fh = open(file, "xb")
        if library:
            from mcap.writer import CompressionType, Writer

            from .mcap_file import CHUNK_SIZE
            self.w = Writer(self.fh, chunk_size=CHUNK_SIZE, compression=CompressionType.NONE, enable_crcs=True)
            self.w.start(profile="ros2", library=f"tether_capture-{__version__}")
            add = self.w.add_message
            self.write_many = lambda records: [add(cid, ts, data, ts) for cid, ts, data in records]
        else:
            from .mcap_file import McapFile
            self.w = McapFile(self.fh, profile="ros2", library=f"tether_capture-{__version__}")
            self.write_many = self.w.add_messages
        self.schemas = {}

    def add_topic(self, topic, msgtype, msgdef, rihs01, qos_text) -> int:
        if msgtype not in self.schemas:
            self.schemas[msgtype] = self.w.register_schema(msgtype, "ros2msg", msgdef.encode())
        return self.w.register_channel(topic, "cdr", self.schemas[msgtype],
                                       {"offered_qos_profiles": qos_text, "topic_type_hash": rihs01})

    def flush(self) -> None:
        self.w.flush()

    def close(self, metadata_text: str) -> None:
        self.w.flush()
        self.w.add_metadata("rosbag2", {"serialized_metadata": metadata_text})
        self.w.finish()
        self.fh.close()

    def abort(self) -> None:
        self.fh.close()


class _Sqlite3:
    """One .db3 file in rosbag2's schema 4, plus the CRC side table; committed on every flush."""

    suffix = ".db3"
    SCHEMA = f"""
    CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
    CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
    CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
      serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, type_description_hash TEXT NOT NULL);
    CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL,
      encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);
    CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
      data BLOB NOT NULL);
    CREATE INDEX timestamp_idx ON messages (timestamp ASC);
    CREATE TABLE {CRC_TABLE}(first_id INTEGER PRIMARY KEY, last_id INTEGER NOT NULL, crc32 INTEGER NOT NULL);
    INSERT INTO schema(schema_version, ros_distro) VALUES (4, 'jazzy');
    """

    def __init__(self, file: Path):
        import sqlite3

        if file.exists():
            raise FileExistsError(file)
        self.conn = sqlite3.connect(str(file))
        self.conn.execute("PRAGMA synchronous=NORMAL")
        self.conn.executescript(self.SCHEMA)
        self.types = set()
        self.topics = 0
        self.rows = 0

    def add_topic(self, topic, msgtype, msgdef, rihs01, qos_text) -> int:
        if msgtype not in self.types:
            self.types.add(msgtype)
            self.conn.execute("INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, "
                              "type_description_hash) VALUES (?, ?, ?, ?)", (msgtype, "ros2msg", msgdef, rihs01))
        self.topics += 1
        self.conn.execute("INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)",
                          (self.topics, topic, msgtype, "cdr", qos_text, rihs01))
        return self.topics

    def write_many(self, records) -> None:
        if not records:
            return
        first = self.rows + 1
        self.rows += len(records)
        self.conn.executemany("INSERT INTO messages (id, topic_id, timestamp, data) VALUES (?, ?, ?, ?)",
                              [(first + i, cid, ts, data) for i, (cid, ts, data) in enumerate(records)])
        self.conn.execute(f"INSERT INTO {CRC_TABLE} VALUES (?, ?, ?)", (first, self.rows, rows_crc(records)))

    def flush(self) -> None:
        self.conn.commit()

    def close(self, metadata_text: str) -> None:
        self.conn.execute("INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)",
                          (meta.VERSION, metadata_text))
        self.conn.commit()
        self.conn.close()

    def abort(self) -> None:
        try:
            self.conn.commit()    # what was written stays readable
        finally:
            self.conn.close()


class BagWriter:
    """Writes raw (serialized) messages into a rosbag2 bag; ``flush()`` bounds what a kill loses.

    ``topics``: {topic: type} (default: the suite's); ``offered_qos(topic)``: the QoS profiles
    (rosbag2's mappings, see bag/metadata.py) offered on a topic, asked when its channel is
    created (default: none recorded); ``definitions``: {type: .msg text} to record instead of
    the installed interface package's (a variant of a message, as a bag of another version);
    ``mcap_library``: write MCAP through the mcap package's Writer (the slower reference path)."""

    def __init__(self, path, storage: str = "mcap", scenario_yaml: str = "", topics=None, run_options=None,
                 offered_qos=None, definitions=None, mcap_library: bool = False):
        self.path = Path(path)
        self.storage = storage
        if storage not in STORAGES:
            raise InputError("storage", storage, "mcap or sqlite3")
        self.store = typestore(definitions)
        self.topic_types = dict(topics or SUITE_TOPICS)
        self.offered_qos = offered_qos or (lambda _topic: [])
        self.custom = {meta.CUSTOM_SCENARIO: scenario_yaml, meta.CUSTOM_VERSION: __version__,
                       meta.CUSTOM_RUN: json.dumps(run_options or {})}
        self.closed = True
        try:
            self.path.mkdir(mode=0o755)
            self.file = self.path / f"{self.path.name}_0{(_Mcap if storage == 'mcap' else _Sqlite3).suffix}"
            self._st = _Mcap(self.file, mcap_library) if storage == "mcap" else _Sqlite3(self.file)
        except OSError as exc:   # the directory taken in between, or not writable
            raise InputError("record", str(self.path), "a path that does not exist yet and can be written "
                                                       f"(another recording took it? {type(exc).__name__})") from None
        self.closed = False
        self._topics = {}            # topic -> {name, type, qos, hash}
        self._stats = {}             # topic -> [channel id, count, first stamp, last stamp] (the hot path's)
        String = self.store.types[SCENARIO_TYPE]
        self._add_topic(SCENARIO_TOPIC, SCENARIO_TYPE, [meta.SCENARIO_QOS])
        self.write_many([(SCENARIO_TOPIC, 0, self.store.serialize_cdr(String(data=scenario_yaml), SCENARIO_TYPE))])

    def _add_topic(self, topic, msgtype, profiles):
        msgdef, rihs01 = definition_and_hash(self.store, msgtype)
        cid = self._st.add_topic(topic, msgtype, msgdef, rihs01, meta.qos_text(profiles))
        self._topics[topic] = {"name": topic, "type": msgtype, "qos": list(profiles), "hash": rihs01}
        self._stats[topic] = [cid, 0, 2**63, -1]
        return self._stats[topic]

    def _topic(self, topic):
        t = self._stats.get(topic)
        if t is None:
            if topic not in self.topic_types:
                raise InputError("topic", topic, "one of the bag's topics: " + ", ".join(self.topic_types))
            t = self._add_topic(topic, self.topic_types[topic], self.offered_qos(topic))
        return t

    def write(self, topic: str, timestamp_ns: int, data) -> None:
        self.write_many([(topic, timestamp_ns, data)])

    def _failed(self, exc: OSError):
        """A full disk (or any write error): stop writing, one InputError naming the bag."""
        self.closed = True
        try:
            self._st.abort()
        except Exception:   # noqa: BLE001 - closing what is left; the error below is what counts
            pass
        raise InputError("record", str(self.path), f"a location that can hold the bag ({exc.strerror or exc}); "
                                                   "what reached the disk before is readable") from None

    def write_many(self, records) -> None:
        """Write [(topic, timestamp_ns, data), ...] in order."""
        self.write_stamped([(ts, topic, data) for topic, ts, data in records])

    def write_stamped(self, batch) -> None:
        """Write [(timestamp_ns, topic, data), ...] in order: the recorder's batches, as the raw
        tap takes them (ros/raw_tap.py), with no pass over them to reorder the fields."""
        if self.closed or not batch:
            return
        try:
            self._write_many(batch)
        except OSError as exc:
            self._failed(exc)

    def _write_many(self, batch) -> None:
        # the hot path of recording: one pass, a list lookup per message (bench_record.py)
        out = []
        add = out.append
        stats = self._stats
        for ts, topic, data in batch:
            t = stats.get(topic) or self._topic(topic)
            t[1] += 1
            if ts > t[3]:
                t[3] = ts
                if t[2] > ts:        # the first message of the topic
                    t[2] = ts
            elif ts < t[2]:
                t[2] = ts
            add((t[0], ts, data))
        self._st.write_many(out)

    @property
    def counts(self) -> dict:
        """Messages written so far per topic of the bag."""
        return {t: (self._stats[t][1] if t in self._stats else 0) for t in self.topic_types}

    def flush(self) -> None:
        """Push what is buffered to the file (MCAP: close the pending chunk; sqlite3: commit)."""
        if self.closed:
            return
        try:
            self._st.flush()
        except OSError as exc:
            self._failed(exc)

    def metadata(self) -> dict:
        topics = [dict(t, count=self._stats[n][1], start_ns=self._stats[n][2], end_ns=self._stats[n][3])
                  for n, t in self._topics.items()]
        return meta.bag_metadata(self.storage, [self.file.name], topics, self.custom)

    def close(self) -> None:
        if self.closed:
            return
        try:
            for topic in self.topic_types:      # every topic of the bag, also those that stayed silent
                self._topic(topic)
            info = self.metadata()
            text = meta.dump(info["rosbag2_bagfile_information"])
            self._st.close(text.strip())
            self.closed = True
            meta.write_metadata_file(self.path, info, text)
        except OSError as exc:
            self._failed(exc)
