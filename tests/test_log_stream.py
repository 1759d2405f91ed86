"""The log written as the run goes: blocks give the same messages as one write, a file cut
anywhere (a killed run) is read up to its last complete chunk, and a run killed by SIGKILL
leaves a log in its staging folder with every second it had logged."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from twin.io.log import read, write_log
from twin.io.log_reader import INCOMPLETE
from twin.io.log_stream import LogWriter
from twin.sim.recording import Recording

ROOT = Path(__file__).resolve().parent.parent


def _recording(n: int) -> Recording:
    rec = Recording(n, ["phi.pitch", "phi.yaw"])
    rng = np.random.default_rng(3)
    rec.buffer[:] = rng.standard_normal(rec.buffer.shape)
    rec.buffer[:, 0] = np.arange(n) * 0.001
    rec.n = n
    return rec


def _messages(path) -> list[tuple[str, int, int, dict]]:
    with open(path, "rb") as f:
        return sorted((c.topic, m.log_time, m.sequence, json.loads(m.data)) for _s, c, m in make_reader(f).iter_messages())


def test_a_log_streamed_in_uneven_blocks_holds_the_messages_of_one_write(tmp_path):
    rec = _recording(5003)
    write_log(tmp_path / "whole.mcap", rec, every=10, scenario_yaml="name: s\n")
    with open(tmp_path / "blocks.mcap", "wb") as f:
        w = LogWriter(f, rec.columns, every=10, period=0.001, scenario_yaml="name: s\n")
        for a, b in ((0, 7), (7, 1000), (1000, 1001), (1001, 4999), (4999, 5003)):
            w.write(rec.data[a:b])
        w.finish()
    assert _messages(tmp_path / "blocks.mcap") == _messages(tmp_path / "whole.mcap")
    back = read(tmp_path / "blocks.mcap")
    np.testing.assert_array_equal(back["ctrl.phi.yaw"], rec["ctrl.phi.yaw"][::10])


def test_a_file_cut_anywhere_reads_up_to_its_last_complete_chunk_with_status_incomplete(tmp_path):
    rec = _recording(20_000)
    stream = io.BytesIO()
    w = LogWriter(stream, rec.columns, every=1, period=0.001, scenario_yaml="name: cut\n")
    ends = []  # file size after each block and the ticks written by then
    for a in range(0, rec.n, 1000):
        w.write(rec.data[a:a + 1000])
        ends.append((stream.tell(), a + 1000))
    data = stream.getvalue()  # never finished: no aero2.run, no summary, no footer
    rng = np.random.default_rng(0)
    for cut in sorted(rng.integers(ends[0][0], len(data), 12).tolist()) + [len(data)]:
        path = tmp_path / "cut.mcap"
        path.write_bytes(data[:cut])
        log = read(path)
        whole_blocks = max(ticks for size, ticks in ends if size <= cut)
        assert log.status == INCOMPLETE and "did not finish" in log.error
        assert whole_blocks <= log.recording.n <= whole_blocks + 1000, cut
        np.testing.assert_array_equal(log["state.pitch"], rec["state.pitch"][:log.recording.n])


def test_a_finished_log_cut_in_its_summary_keeps_its_status(tmp_path):
    rec = _recording(3000)
    write_log(tmp_path / "log.mcap", rec, every=1, scenario_yaml="name: s\n", status="failed", error="at t = 2")
    data = (tmp_path / "log.mcap").read_bytes()
    (tmp_path / "log.mcap").write_bytes(data[:-40])  # footer and magic gone
    log = read(tmp_path / "log.mcap")
    assert (log.status, log.error, log.recording.n) == ("failed", "at t = 2", 3000)


def test_a_run_killed_by_sigkill_leaves_a_log_with_every_second_it_had_logged(tmp_path):
    out = tmp_path / "out"
    child = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from conftest import small_scenario
        from twin.config.scenario import parse_scenario
        from twin.pipeline.run import run_scenario

        def progress(fraction):  # called after each simulated second is logged
            print(round(fraction * 600_000), flush=True)

        run_scenario(parse_scenario(small_scenario(duration=600.0)), {str(out)!r}, progress=progress)
    """)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    logged = []
    deadline = time.monotonic() + 240
    while len(logged) < 5 and time.monotonic() < deadline:  # 5 s simulated and logged
        logged.append(int(proc.stdout.readline()))
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert len(logged) == 5, "the child did not report its progress"
    staging = list(tmp_path.glob(".out.partial-*"))
    assert len(staging) == 1 and not out.exists()
    log = read(staging[0] / "log.mcap")
    assert log.status == INCOMPLETE
    assert log.recording.n >= logged[-1] // 10  # 100 Hz of a 1 kHz run: every logged second is there
    assert np.all(np.diff(log["t"]) > 0) and log["t"][0] == 0.0
