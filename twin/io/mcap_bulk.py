"""An MCAP writer that takes messages in blocks: every message record, chunk and message
index of a block is built with numpy in bulk instead of one Python call per message.

The file follows the MCAP specification (https://mcap.dev/spec) as ``mcap.writer.Writer``
writes it: magic, Header, the Schema and Channel records, Metadata and Attachment
records, zstd-compressed Chunks each followed by its MessageIndex records, DataEnd, then
the summary (schemas, channels, Statistics, ChunkIndex, AttachmentIndex, MetadataIndex
and SummaryOffset groups), Footer (with the summary CRC) and the closing magic. The few
records that are not messages are serialised by the ``mcap`` package's own record
classes. Within a block, messages are ordered by log time (then channel), so each chunk
covers a time window, as Foxglove streams them; blocks are written in time order.

:class:`McapStream` writes the head when it opens and each block's chunks as they come
(flushed to the operating system at once), so a process killed mid-run leaves a file whose
complete chunks a reader without the summary can still read (twin/io/log_reader.py).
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

__all__ = ["ChannelSpec", "ChannelMessages", "McapStream", "CHUNK_BYTES", "ZSTD_PARAMS", "zstd_compressor"]

CHUNK_BYTES = 1 << 20  # uncompressed records per chunk at most, as mcap.writer.Writer's default
ZSTD_PARAMS = dict(window_log=18, hash_log=12, chain_log=10, search_log=1, min_match=7, target_length=0)
"""zstd's ``fast`` strategy with tables sized for chunks of at most :data:`CHUNK_BYTES`: on a log's
JSON chunks about 25 % faster than level 1 (its default tables), and slightly smaller
(benchmarks/bench_log.py, ``compression``)."""
_HEADER = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                    ("log_time", "<u8"), ("publish_time", "<u8")])  # a Message record before its data
_HEADER_BYTES = _HEADER.itemsize  # 31


@dataclass(frozen=True)
class ChannelSpec:
    """One channel and its schema (``schema_encoding`` ``jsonschema``, ``message_encoding`` ``json``, ...)."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema: bytes
    message_encoding: str


@dataclass(frozen=True)
class ChannelMessages:
    """A channel's messages of one block: ``log_ns[i]`` (ns) is the log and publish time of
    ``data[i]``."""

    log_ns: np.ndarray
    data: Sequence[bytes]


class McapStream:
    """An MCAP file written block by block to ``stream`` (positioned at 0).

    Opening writes the magic, Header, Schemas, Channels, ``metadata`` records (name,
    key-values) and ``attachments`` (name, media type, data); :meth:`write_block` appends
    chunks; :meth:`add_metadata` a metadata record; :meth:`finish` the DataEnd, summary and
    footer. The sequence number of a message is its index on its channel over the whole file.
    """

    def __init__(self, stream: BinaryIO, channels: Sequence[ChannelSpec], *, library: str,
                 metadata: Sequence[tuple[str, dict[str, str]]] = (),
                 attachments: Sequence[tuple[str, str, bytes]] = (), chunk_bytes: int = CHUNK_BYTES) -> None:
        self._stream, self._chunk_bytes = stream, chunk_bytes
        self._rb = RecordBuilder()
        self._ib = RecordBuilder()  # the chunk index records, kept for the summary
        self._cctx = zstd_compressor()
        self._schemas = [Schema(id=i, name=c.schema_name, encoding=c.schema_encoding, data=c.schema)
                         for i, c in enumerate(channels, start=1)]
        self._channels = [Channel(id=i, topic=c.topic, message_encoding=c.message_encoding, schema_id=i, metadata={})
                          for i, c in enumerate(channels, start=1)]
        self._counts = np.zeros(len(channels) + 1, np.int64)
        self._chunk_index: list[bytes] = []  # serialised ChunkIndex records (~150 B per chunk, not ~1.5 kB objects)
        self._meta_index: list[MetadataIndex] = []
        self._att_index: list[AttachmentIndex] = []
        self._t_min: int | None = None
        self._t_max = 0
        stream.write(MCAP0_MAGIC)
        self._pos = len(MCAP0_MAGIC)
        Header(profile="", library=library).write(self._rb)
        for record in (*self._schemas, *self._channels):
            record.write(self._rb)
        self._flush()
        for name, values in metadata:
            self.add_metadata(name, values)
        for name, media_type, data in attachments:
            start = self._pos
            Attachment(create_time=0, log_time=0, name=name, media_type=media_type, data=data).write(self._rb)
            self._att_index.append(AttachmentIndex(offset=start, length=self._rb.count, create_time=0, log_time=0,
                                                   data_size=len(data), name=name, media_type=media_type))
            self._flush()
        stream.flush()

    def _flush(self) -> None:
        data = self._rb.end()
        self._stream.write(data)
        self._pos += len(data)

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """Append a Metadata record (indexed in the summary)."""
        start = self._pos
        Metadata(name=name, metadata=values).write(self._rb)
        self._meta_index.append(MetadataIndex(offset=start, length=self._rb.count, name=name))
        self._flush()

    def write_block(self, messages: Sequence[ChannelMessages]) -> None:
        """Append ``messages[c]`` (channel ``c``, in the order the channels were given) as one
        or more chunks ordered by (log time, channel), and flush them to the operating system."""
        ids = np.concatenate([np.full(len(m.data), i, np.uint16) for i, m in enumerate(messages, start=1)]
                             or [np.zeros(0, np.uint16)])
        if not len(ids):
            return
        times = np.concatenate([np.asarray(m.log_ns, np.int64) for m in messages])
        seqs = np.concatenate([np.arange(len(m.data), dtype=np.int64) + self._counts[i]
                               for i, m in enumerate(messages, start=1)]).astype(np.uint32)
        for i, m in enumerate(messages, start=1):
            self._counts[i] += len(m.data)
        data_all = [d for m in messages for d in m.data]
        order = np.lexsort((ids, times))
        ids, times, seqs = ids[order], times[order], seqs[order]
        data_all = [data_all[i] for i in order.tolist()]
        lengths = np.fromiter(map(len, data_all), np.int64, len(data_all))
        ends = np.cumsum(lengths + _HEADER_BYTES)
        chunk_of = (ends - 1) // self._chunk_bytes
        bounds = np.flatnonzero(np.diff(chunk_of)) + 1
        starts = np.concatenate([[0], bounds]).astype(np.int64)
        stops = np.concatenate([bounds, [len(ends)]]).astype(np.int64)
        for a, b in zip(starts.tolist(), stops.tolist()):
            self._write_chunk(ids[a:b], seqs[a:b], times[a:b], data_all[a:b], lengths[a:b])
        self._t_min = int(times[0]) if self._t_min is None else min(self._t_min, int(times[0]))
        self._t_max = max(self._t_max, int(times[-1]))
        self._stream.flush()

    def _write_chunk(self, ids: np.ndarray, seqs: np.ndarray, times: np.ndarray, data: list[bytes],
                     lengths: np.ndarray) -> None:
        records, offsets = _message_records(ids, seqs, times, data, lengths)
        compressed = self._cctx.compress(records)
        chunk = Chunk(compression="zstd", data=compressed, message_start_time=int(times[0]),
                      message_end_time=int(times[-1]), uncompressed_crc=zlib.crc32(records),
                      uncompressed_size=len(records))
        chunk_start = self._pos
        chunk.write(self._rb)
        chunk_length = self._rb.count
        self._flush()
        index_start = self._pos
        index_offsets = {}
        for cid in np.unique(ids).tolist():
            sel = ids == cid
            pairs = np.empty((int(sel.sum()), 2), "<u8")
            pairs[:, 0] = times[sel]
            pairs[:, 1] = offsets[sel]
            body = pairs.tobytes()
            index_offsets[cid] = self._pos
            record = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(body), cid, len(body)) + body
            self._stream.write(record)
            self._pos += len(record)
        ChunkIndex(
            message_start_time=chunk.message_start_time, message_end_time=chunk.message_end_time,
            chunk_start_offset=chunk_start, chunk_length=chunk_length, message_index_offsets=index_offsets,
            message_index_length=self._pos - index_start, compression="zstd", compressed_size=len(compressed),
            uncompressed_size=len(records)).write(self._ib)
        self._chunk_index.append(self._ib.end())

    def finish(self, metadata: Sequence[tuple[str, dict[str, str]]] = ()) -> None:
        """Write the last ``metadata`` records, DataEnd, the summary, the Footer (with the
        summary CRC) and the closing magic (see :meth:`reopen`)."""
        rb, stream = self._rb, self._stream
        self._finished_at = (self._pos, len(self._meta_index))
        for name, values in metadata:
            self.add_metadata(name, values)
        DataEnd(data_section_crc=0).write(rb)
        self._flush()
        counts = {i: int(self._counts[i]) for i in range(1, len(self._counts))}
        stats = Statistics(message_count=int(self._counts.sum()), schema_count=len(self._schemas),
                           channel_count=len(self._channels), attachment_count=len(self._att_index),
                           metadata_count=len(self._meta_index), chunk_count=len(self._chunk_index),
                           message_start_time=self._t_min or 0, message_end_time=self._t_max,
                           channel_message_counts=counts)
        summary_start = self._pos
        sb = RecordBuilder()
        groups = []
        for opcode, records in ((Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels),
                                (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, self._chunk_index),
                                (Opcode.ATTACHMENT_INDEX, self._att_index),
                                (Opcode.METADATA_INDEX, self._meta_index)):
            start = sb.count
            for record in records:
                if isinstance(record, bytes):  # already serialised (the chunk index)
                    sb.write(record)
                else:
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
        stream.flush()

    def reopen(self) -> None:
        """Undo :meth:`finish` (the stream must be seekable): cut the file back to where it
        was before, so that it can be finished again with other last metadata."""
        pos, n_meta = self._finished_at
        self._stream.seek(pos)
        self._stream.truncate()
        self._pos = pos
        del self._meta_index[n_meta:]


def zstd_compressor() -> zstandard.ZstdCompressor:
    """The chunks' compressor (:data:`ZSTD_PARAMS`)."""
    return zstandard.ZstdCompressor(compression_params=zstandard.ZstdCompressionParameters(
        strategy=zstandard.STRATEGY_FAST, **ZSTD_PARAMS))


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
