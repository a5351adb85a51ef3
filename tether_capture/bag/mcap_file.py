"""A lean MCAP writer for the recorder's hot path, written from the MCAP specification.

Why not only ``mcap.writer.Writer``: it builds a record object per message and costs about
4.8 us per message against 1.9 us here (bench_record.py measures both side by side), which
would raise the recording cost of the lockstep suite by 3-5 % of its CPU time per step. This
writer packs each Message record with one ``struct`` call into the pending chunk and keeps the
message index as it goes; everything else (chunks with the CRC-32 of their records, message
indexes, chunk indexes, statistics, metadata and its index, summary offsets, the footer's
summary CRC) is written as the specification lays it out. It uses no library's internals;
the ``mcap`` package's readers (and rosbags') read what it writes, checked by the tests.

Records (little endian): opcode u8, body length u64, body. Strings: u32 length + UTF-8; maps:
u32 byte length + entries; a chunk's records: u64 length + bytes.
"""
from __future__ import annotations

import struct
import zlib
from collections import defaultdict

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 0x07, 0x08, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F
_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<BQHIQQ")     # framing + channel id, sequence, log time, publish time
_MESSAGE_BODY = 2 + 4 + 8 + 8
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


def _string(s: str) -> bytes:
    b = s.encode()
    return _U32.pack(len(b)) + b


def _map(entries: bytes) -> bytes:
    return _U32.pack(len(entries)) + entries


def _string_map(d: dict) -> bytes:
    return _map(b"".join(_string(k) + _string(v) for k, v in d.items()))


def record(opcode: int, body: bytes) -> bytes:
    return _RECORD.pack(opcode, len(body)) + body


# A chunk is written whole when it closes: on a full disk what was in the pending chunk is lost,
# and what closed before stays readable. 64 kB keeps that loss small (a 500-kB file-size limit
# still holds several chunks) at a cost too small to measure in bench_record.py.
CHUNK_SIZE = 64 << 10


class McapFile:
    """Writes one MCAP file into the binary stream ``fh`` (uncompressed chunks of ``chunk_size``)."""

    def __init__(self, fh, *, profile: str = "ros2", library: str = "", chunk_size: int = CHUNK_SIZE):
        self.fh = fh
        self.chunk_size = chunk_size
        self.schemas, self.channels = [], []         # their records, repeated in the summary
        self.metadata_index = []
        self.chunk_indexes = []
        self.channel_counts = defaultdict(int)
        self.message_count = 0
        self.start_time, self.end_time = None, None
        self._new_chunk()
        fh.write(MAGIC)
        fh.write(record(OP_HEADER, _string(profile) + _string(library)))

    def _new_chunk(self):
        self.chunk = bytearray()
        self.chunk_index = {}          # channel id -> ([log time, ...], [offset in chunk, ...])
        self.chunk_start = self.chunk_end = None

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self.schemas) + 1
        rec = record(OP_SCHEMA, _U16.pack(sid) + _string(name) + _string(encoding) + _U32.pack(len(data)) + data)
        self.schemas.append(rec)
        self.chunk += rec
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict) -> int:
        cid = len(self.channels) + 1
        rec = record(OP_CHANNEL, _U16.pack(cid) + _U16.pack(schema_id) + _string(topic) + _string(message_encoding)
                     + _string_map(metadata))
        self.channels.append(rec)
        self.chunk += rec
        return cid

    def add_messages(self, records) -> None:
        """[(channel id, log time ns, data), ...]; publish time = log time, as rosbag2 writes.
        Per message: one struct call and two appends to its channel's index (the recorder's hot
        path); the counts and the index records are made when the chunk is closed."""
        if not records:
            return
        chunk, index, pack = self.chunk, self.chunk_index, _MESSAGE.pack
        for cid, ts, data in records:
            entry = index.get(cid)
            if entry is None:
                entry = index[cid] = ([], [])
            entry[0].append(ts)
            entry[1].append(len(chunk))
            chunk += pack(OP_MESSAGE, _MESSAGE_BODY + len(data), cid, 0, ts, ts)
            chunk += data
        self.message_count += len(records)
        lo, hi = min(r[1] for r in records), max(r[1] for r in records)
        self.chunk_start = lo if self.chunk_start is None else min(lo, self.chunk_start)
        self.chunk_end = hi if self.chunk_end is None else max(hi, self.chunk_end)
        if len(chunk) > self.chunk_size:
            self.close_chunk()

    def close_chunk(self) -> None:
        """Write the pending chunk (if it holds a message) and its message indexes."""
        if not self.chunk_index:
            return
        data = bytes(self.chunk)
        start, end = self.chunk_start, self.chunk_end
        offset = self.fh.tell()
        body = (_U64.pack(start) + _U64.pack(end) + _U64.pack(len(data)) + _U32.pack(zlib.crc32(data))
                + _string("") + _U64.pack(len(data)) + data)
        self.fh.write(record(OP_CHUNK, body))
        chunk_length = self.fh.tell() - offset
        index_offsets, indexes = [], bytearray()
        base = self.fh.tell()
        for cid, (times, places) in self.chunk_index.items():
            index_offsets.append((cid, base + len(indexes)))
            pairs = [0] * (2 * len(times))
            pairs[0::2], pairs[1::2] = times, places
            pairs = struct.pack(f"<{len(pairs)}Q", *pairs)
            indexes += record(OP_MESSAGE_INDEX, _U16.pack(cid) + _U32.pack(len(pairs)) + pairs)
            self.channel_counts[cid] += len(times)
        self.fh.write(indexes)
        offsets = _map(b"".join(_U16.pack(c) + _U64.pack(o) for c, o in index_offsets))
        self.chunk_indexes.append(record(OP_CHUNK_INDEX, _U64.pack(start) + _U64.pack(end) + _U64.pack(offset)
                                         + _U64.pack(chunk_length) + offsets + _U64.pack(len(indexes))
                                         + _string("") + _U64.pack(len(data)) + _U64.pack(len(data))))
        self.start_time = start if self.start_time is None else min(start, self.start_time)
        self.end_time = end if self.end_time is None else max(end, self.end_time)
        self._new_chunk()

    def flush(self) -> None:
        self.close_chunk()
        self.fh.flush()

    def add_metadata(self, name: str, data: dict) -> None:
        self.close_chunk()
        offset = self.fh.tell()
        rec = record(OP_METADATA, _string(name) + _string_map(data))
        self.fh.write(rec)
        self.metadata_index.append(record(OP_METADATA_INDEX, _U64.pack(offset) + _U64.pack(len(rec)) + _string(name)))

    def finish(self) -> None:
        """Close the last chunk and write the data end, the summary and the footer."""
        self.close_chunk()
        if self.chunk:      # schemas and channels registered after the last message: outside any chunk
            self.fh.write(self.chunk)
        self.fh.write(record(OP_DATA_END, _U32.pack(0)))
        summary_start = self.fh.tell()
        summary, offsets = bytearray(), []

        def group(opcode, records):
            if records:
                offsets.append(record(OP_SUMMARY_OFFSET, bytes([opcode]) + _U64.pack(summary_start + len(summary))
                                      + _U64.pack(sum(len(r) for r in records))))
                for r in records:
                    summary.extend(r)
        stats = (_U64.pack(self.message_count) + _U16.pack(len(self.schemas)) + _U32.pack(len(self.channels))
                 + _U32.pack(0) + _U32.pack(len(self.metadata_index)) + _U32.pack(len(self.chunk_indexes))
                 + _U64.pack(self.start_time or 0) + _U64.pack(self.end_time or 0)
                 + _map(b"".join(_U16.pack(c) + _U64.pack(n) for c, n in sorted(self.channel_counts.items()))))
        group(OP_SCHEMA, self.schemas)
        group(OP_CHANNEL, self.channels)
        group(OP_STATISTICS, [record(OP_STATISTICS, stats)])
        group(OP_CHUNK_INDEX, self.chunk_indexes)
        group(OP_METADATA_INDEX, self.metadata_index)
        summary_offset_start = summary_start + len(summary)
        for r in offsets:
            summary.extend(r)
        footer_head = _RECORD.pack(OP_FOOTER, 8 + 8 + 4) + _U64.pack(summary_start) + _U64.pack(summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self.fh.write(summary)
        self.fh.write(footer_head + _U32.pack(crc))
        self.fh.write(MAGIC)
