"""An MCAP writer for messages known in advance: every message record, chunk and message
index is built with numpy in bulk instead of one Python call per message.

The file follows the MCAP specification (https://mcap.dev/spec) as ``mcap.writer.Writer``
writes it: magic, Header, the Schema and Channel records, Metadata and Attachment
records, zstd-compressed Chunks each followed by its MessageIndex records, DataEnd, then
the summary (schemas, channels, Statistics, ChunkIndex, AttachmentIndex, MetadataIndex
and SummaryOffset groups), Footer (with the summary CRC) and the closing magic. The few
records that are not messages are serialised by the ``mcap`` package's own record
classes. Messages are ordered by log time (then channel), so each chunk covers a time
window, as Foxglove streams them.
"""

from __future__ import annotations

import itertools
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header,
                          Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.writer import MCAP0_MAGIC

__all__ = ["ChannelMessages", "write_mcap"]

CHUNK_BYTES = 1 << 20  # uncompressed records per chunk, as mcap.writer.Writer's default
ZSTD_LEVEL = 1  # zstd's fastest standard level; smaller files than level 3 on these logs
_HEADER = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                    ("log_time", "<u8"), ("publish_time", "<u8")])  # a Message record before its data
_HEADER_BYTES = _HEADER.itemsize  # 31


@dataclass(frozen=True)
class ChannelMessages:
    """One channel and all its messages: ``log_ns[i]`` (ns) is the log and publish time of
    ``data[i]``; the sequence number is ``i``."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema: bytes
    message_encoding: str
    log_ns: np.ndarray
    data: Sequence[bytes]


def write_mcap(stream: BinaryIO, channels: Sequence[ChannelMessages], *, library: str,
               metadata: Sequence[tuple[str, dict[str, str]]] = (),
               attachments: Sequence[tuple[str, str, bytes]] = (), chunk_bytes: int = CHUNK_BYTES) -> None:
    """Write a complete MCAP file to ``stream`` (positioned at 0): ``channels`` with their
    messages, ``metadata`` records (name, key-values) and ``attachments`` (name, media type,
    data)."""
    rb = RecordBuilder()
    pos = 0

    def flush() -> None:
        nonlocal pos
        data = rb.end()
        stream.write(data)
        pos += len(data)

    stream.write(MCAP0_MAGIC)
    pos = len(MCAP0_MAGIC)
    Header(profile="", library=library).write(rb)
    schemas, chans = [], []
    for i, ch in enumerate(channels, start=1):
        schemas.append(Schema(id=i, name=ch.schema_name, encoding=ch.schema_encoding, data=ch.schema))
        chans.append(Channel(id=i, topic=ch.topic, message_encoding=ch.message_encoding, schema_id=i, metadata={}))
    for record in (*schemas, *chans):
        record.write(rb)
    flush()
    meta_index, att_index = [], []
    for name, values in metadata:
        start = pos
        Metadata(name=name, metadata=values).write(rb)
        meta_index.append(MetadataIndex(offset=start, length=rb.count, name=name))
        flush()
    for name, media_type, data in attachments:
        start = pos
        Attachment(create_time=0, log_time=0, name=name, media_type=media_type, data=data).write(rb)
        att_index.append(AttachmentIndex(offset=start, length=rb.count, create_time=0, log_time=0,
                                         data_size=len(data), name=name, media_type=media_type))
        flush()

    # every message, ordered by (log time, channel)
    ids = np.concatenate([np.full(len(ch.data), i, np.uint16) for i, ch in enumerate(channels, start=1)]
                         or [np.zeros(0, np.uint16)])
    times = np.concatenate([np.asarray(ch.log_ns, np.int64) for ch in channels] or [np.zeros(0, np.int64)])
    seqs = np.concatenate([np.arange(len(ch.data), dtype=np.uint32) for ch in channels]
                          or [np.zeros(0, np.uint32)])
    data_all = [d for ch in channels for d in ch.data]
    order = np.lexsort((ids, times))
    ids, times, seqs = ids[order], times[order], seqs[order]
    data_all = [data_all[i] for i in order.tolist()]
    lengths = np.fromiter(map(len, data_all), np.int64, len(data_all))
    sizes = lengths + _HEADER_BYTES
    ends = np.cumsum(sizes)
    chunk_of = (ends - 1) // chunk_bytes if len(ends) else ends
    bounds = np.flatnonzero(np.diff(chunk_of)) + 1
    starts_idx = np.concatenate([[0], bounds]).astype(np.int64) if len(ends) else np.zeros(0, np.int64)
    stops_idx = np.concatenate([bounds, [len(ends)]]).astype(np.int64) if len(ends) else np.zeros(0, np.int64)
    cctx = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
    chunk_index = []
    for a, b in zip(starts_idx.tolist(), stops_idx.tolist()):
        records, offsets = _message_records(ids[a:b], seqs[a:b], times[a:b], data_all[a:b], lengths[a:b])
        compressed = cctx.compress(records)
        chunk = Chunk(compression="zstd", data=compressed, message_start_time=int(times[a]),
                      message_end_time=int(times[b - 1]), uncompressed_crc=zlib.crc32(records),
                      uncompressed_size=len(records))
        chunk_start = pos
        chunk.write(rb)
        chunk_length = rb.count
        flush()
        index_start = pos
        index_offsets = {}
        for cid in np.unique(ids[a:b]).tolist():
            sel = ids[a:b] == cid
            pairs = np.empty((int(sel.sum()), 2), "<u8")
            pairs[:, 0] = times[a:b][sel]
            pairs[:, 1] = offsets[sel]
            body = pairs.tobytes()
            index_offsets[cid] = pos
            record = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(body), cid, len(body)) + body
            stream.write(record)
            pos += len(record)
        chunk_index.append(ChunkIndex(
            message_start_time=chunk.message_start_time, message_end_time=chunk.message_end_time,
            chunk_start_offset=chunk_start, chunk_length=chunk_length, message_index_offsets=index_offsets,
            message_index_length=pos - index_start, compression="zstd", compressed_size=len(compressed),
            uncompressed_size=len(records)))

    DataEnd(data_section_crc=0).write(rb)
    flush()
    counts = {i: len(ch.data) for i, ch in enumerate(channels, start=1)}
    stats = Statistics(message_count=int(len(times)), schema_count=len(schemas), channel_count=len(chans),
                       attachment_count=len(att_index), metadata_count=len(meta_index),
                       chunk_count=len(chunk_index),
                       message_start_time=int(times.min()) if len(times) else 0,
                       message_end_time=int(times.max()) if len(times) else 0,
                       channel_message_counts=counts)
    summary_start = pos
    sb = RecordBuilder()
    groups = []
    for opcode, records in ((Opcode.SCHEMA, schemas), (Opcode.CHANNEL, chans), (Opcode.STATISTICS, [stats]),
                            (Opcode.CHUNK_INDEX, chunk_index), (Opcode.ATTACHMENT_INDEX, att_index),
                            (Opcode.METADATA_INDEX, meta_index)):
        start = sb.count
        for record in records:
            record.write(sb)
        groups.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                    group_length=sb.count - start))
    summary_offset_start = summary_start + sb.count
    for group in groups:
        group.write(sb)
    summary = sb.end()
    crc = zlib.crc32(summary)
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start), crc)
    stream.write(summary)
    Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc).write(rb)
    stream.write(rb.end())
    stream.write(MCAP0_MAGIC)


def _message_records(ids: np.ndarray, seqs: np.ndarray, times: np.ndarray, data: list[bytes],
                     lengths: np.ndarray) -> tuple[bytes, np.ndarray]:
    """The Message records of one chunk, concatenated, and the offset of each in them."""
    n = len(data)
    header = np.empty(n, _HEADER)
    header["op"] = Opcode.MESSAGE
    header["length"] = lengths + (_HEADER_BYTES - 9)  # channel, sequence, times and data
    header["channel"] = ids
    header["sequence"] = seqs
    header["log_time"] = times
    header["publish_time"] = times
    sizes = lengths + _HEADER_BYTES
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    hb = header.tobytes()
    heads = [hb[i:i + _HEADER_BYTES] for i in range(0, n * _HEADER_BYTES, _HEADER_BYTES)]
    return b"".join(itertools.chain.from_iterable(zip(heads, data))), offsets
