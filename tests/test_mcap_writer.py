"""The bulk MCAP writer (twin/io/mcap_bulk.py): a valid file by the mcap package's own
readers (CRCs, summary, indexes), the exact numbers, and empty or non-finite recordings."""

from __future__ import annotations

import json

import numpy as np
from mcap.reader import make_reader
from mcap.records import Message, MessageIndex
from mcap.stream_reader import StreamReader

from twin.io.log import read, write_log
from twin.sim.recording import Recording


def _recording(n: int, rng) -> Recording:
    rec = Recording(n, ["phi.pitch", "phi.yaw"])
    rec.buffer[:] = rng.standard_normal(rec.buffer.shape) * 10.0 ** rng.integers(-300, 300, rec.buffer.shape)
    rec.buffer[:, 0] = np.arange(n) * 0.001
    rec.buffer[5, 3] = np.nan
    rec.buffer[6, 4] = np.inf
    rec.buffer[7, 5] = -0.0
    rec.n = n
    return rec


def test_the_log_is_valid_mcap_with_exact_numbers_and_time_ordered_chunks(tmp_path):
    rec = _recording(20_000, np.random.default_rng(0))  # several chunks
    path = tmp_path / "log.mcap"
    write_log(path, rec, every=1, scenario_yaml="name: x\n", status="ok")
    with open(path, "rb") as f:  # every record framed right, chunk CRCs checked, chunks decompressed
        records = list(StreamReader(f, validate_crcs=True).records)
    assert sum(isinstance(r, Message) for r in records) == 7 * 20_000
    assert any(isinstance(r, MessageIndex) for r in records)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 7 * 20_000
        assert len(summary.chunk_indexes) > 1
        starts = [c.message_start_time for c in summary.chunk_indexes]
        assert starts == sorted(starts)  # each chunk a time window
        state = [json.loads(m.data) for _s, _c, m in reader.iter_messages(topics=["/aero2/state"])]
    assert len(state) == 20_000 and state[5]["pitch_rate"] is None and state[6]["yaw_rate"] is None  # JSON null
    back = read(path)
    for col in ("state.pitch", "state.yaw", "state.pitch_rate", "ctrl.phi.yaw", "u_cmd.front"):
        np.testing.assert_array_equal(back[col], np.where(np.isfinite(rec[col]), rec[col], np.nan), err_msg=col)


def test_an_empty_recording_gives_a_readable_log_with_its_status(tmp_path):
    rec = Recording(10, ["phi.pitch"])
    write_log(tmp_path / "log.mcap", rec, every=1, scenario_yaml="name: e\n", status="failed", error="at t = 0")
    back = read(tmp_path / "log.mcap")
    assert back.recording.n == 0 and back.status == "failed" and back.error == "at t = 0"
    assert not list(tmp_path.glob("*.partial"))
