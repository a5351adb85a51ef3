"""What a killed recording left: the messages that reached the file, read without metadata.yaml.

A bag whose writer never closed has no metadata.yaml; its MCAP has no summary or footer (the
records before the cut are intact and are read in order, chunk CRCs checked), its sqlite3
database holds every transaction committed by a flush (row CRCs checked by the reader first).
"""
from __future__ import annotations

from pathlib import Path

from ..core import InputError
from .contents import KEEP_TOPICS, Collector, check_types, embedded_definitions
from .types import typestore


def recover(path: Path, keep_topics=KEEP_TOPICS):
    """The recovered contents of a bag rosbags cannot open, or None if it is not one of ours."""
    contents = recover_mcap(path, keep_topics)
    if contents is None:
        contents = recover_sqlite3(path, keep_topics)
    return contents


def recover_mcap(path: Path, keep_topics=KEEP_TOPICS):
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import CRCValidationError, StreamReader

    files = [path] if path.is_file() and path.suffix == ".mcap" else sorted(path.glob("*.mcap")) \
        if path.is_dir() else []
    if not files:
        return None
    schemas, channels = {}, {}
    col = Collector(keep_topics)
    store = None
    with open(files[0], "rb") as fh:
        try:
            for rec in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    ch = channels[rec.channel_id]
                    if store is None:
                        store = typestore(embedded_definitions(
                            (sc.name, sc.data.decode()) for sc in schemas.values()) or None)
                    col.add(store, ch.topic, schemas[ch.schema_id].name, rec.log_time, rec.data)
        except CRCValidationError:
            raise InputError("bag", str(path), "a bag whose chunks match their CRC (this one is damaged)") from None
        except Exception:   # the cut: a truncated record, a missing footer
            pass
    if not channels:
        return None
    check_types(path, [(ch.topic, schemas[ch.schema_id].name if ch.schema_id in schemas else "?")
                       for ch in channels.values()])
    return _recovered(col, path)


def recover_sqlite3(path: Path, keep_topics=KEEP_TOPICS):
    import sqlite3

    files = [path] if path.is_file() and path.suffix == ".db3" else sorted(path.glob("*.db3")) \
        if path.is_dir() else []
    if not files:
        return None
    col = Collector(keep_topics)
    try:
        conn = sqlite3.connect(f"file:{files[0]}?mode=ro", uri=True)
        try:
            topics = {tid: (name, msgtype) for tid, name, msgtype in
                      conn.execute("SELECT id, name, type FROM topics")}
            check_types(path, list(topics.values()))
            store = typestore(embedded_definitions(conn.execute(
                "SELECT topic_type, encoded_message_definition FROM message_definitions")) or None)
            for tid, ts, data in conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id"):
                if tid in topics:
                    col.add(store, topics[tid][0], topics[tid][1], ts, data)
        finally:
            conn.close()
    except sqlite3.Error:
        return None
    except InputError:
        raise
    except Exception as exc:   # noqa: BLE001 - a crafted database: foreign bytes where CDR should be
        raise InputError("bag", str(path), f"a tether-capture bag with the suite's own messages "
                                           f"({type(exc).__name__})") from None
    if not col.counts:
        return None
    return _recovered(col, path)


def _recovered(col, path):
    contents = col.contents(path, "", "", {})
    contents.recovered = True
    return contents
