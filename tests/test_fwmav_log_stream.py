"""The MAV log written as the flight goes: blocks give the messages of one write, a run's log
holds the values the flight recorded, and a run killed by SIGKILL at a random tick leaves a
log in its staging folder that the MAV reader opens with at least 95 % of the ticks flown."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from twin.config.fwmav_scenario import derive, load_fwmav_scenario
from twin.io.fwmav_log import FwmavLogWriter, write_fwmav_log
from twin.io.fwmav_replay import is_fwmav_log, load_fwmav_replay
from twin.pipeline.fwmav_flights import run_fwmav_scenario
from twin.sim.fwmav_run import COLUMNS, FEED_S, Flight, fly

ROOT = Path(__file__).resolve().parent.parent
HOVER = str(ROOT / "scenarios" / "fwmav_hover.yaml")
SCENARIO_YAML = (ROOT / "scenarios" / "fwmav_hover.yaml").read_text()


def _rows(n: int) -> np.ndarray:
    rows = np.random.default_rng(5).standard_normal((n, len(COLUMNS)))
    rows[:, 0] = np.arange(n) * 0.002
    return rows


def _messages(path) -> list[tuple[str, int, int, dict]]:
    with open(path, "rb") as f:
        return sorted((c.topic, m.log_time, m.sequence, json.loads(m.data)) for _s, c, m in make_reader(f).iter_messages())


def test_a_log_streamed_in_uneven_blocks_holds_the_messages_of_one_write(tmp_path):
    rows = _rows(2500)
    for every in (1, 3):
        write_fwmav_log(tmp_path / "whole.mcap", COLUMNS, rows, scenario_yaml=SCENARIO_YAML, every=every)
        with open(tmp_path / "streamed.mcap", "wb") as stream:
            writer = FwmavLogWriter(stream, COLUMNS, scenario_yaml=SCENARIO_YAML, every=every)
            for a, b in ((0, 1), (1, 50), (50, 51), (51, 1200), (1200, 2500)):
                writer.write(rows[a:b])
            writer.finish()
        assert _messages(tmp_path / "streamed.mcap") == _messages(tmp_path / "whole.mcap")
        np.testing.assert_array_equal(load_fwmav_replay(tmp_path / "streamed.mcap").data, rows[::every])


def test_a_log_never_finished_is_read_up_to_its_last_complete_chunk(tmp_path):
    rows = _rows(3000)
    stream = io.BytesIO()
    writer = FwmavLogWriter(stream, COLUMNS, scenario_yaml=SCENARIO_YAML)
    ends = []
    for a in range(0, 3000, 500):
        writer.write(rows[a:a + 500])
        ends.append((stream.tell(), a + 500))
    data = stream.getvalue()  # no summary, no footer
    for cut in sorted(np.random.default_rng(0).integers(ends[0][0], len(data), 8).tolist()) + [len(data)]:
        path = tmp_path / "cut.mcap"
        path.write_bytes(data[:cut])
        whole_blocks = max(ticks for size, ticks in ends if size <= cut)
        replay = load_fwmav_replay(path)
        assert is_fwmav_log(path)
        assert whole_blocks <= len(replay.data) <= whole_blocks + 500, cut
        np.testing.assert_array_equal(replay.data, rows[:len(replay.data)])


def test_a_run_logs_the_values_its_flight_recorded(tmp_path):
    sc = derive(load_fwmav_scenario(HOVER), {"duration": 0.7})
    run_fwmav_scenario(sc, tmp_path / "out")
    logged = load_fwmav_replay(tmp_path / "out").data
    flown = fly(sc).data
    assert len(flown) == round(0.7 * sc.controller.rate_hz)
    np.testing.assert_array_equal(logged, flown)


def test_a_run_killed_by_sigkill_at_a_random_tick_leaves_a_log_with_95_percent_of_the_ticks_flown(tmp_path):
    rate_hz = load_fwmav_scenario(HOVER).controller.rate_hz
    kill_tick = int(np.random.default_rng().integers(round(2.0 * rate_hz), round(4.0 * rate_hz)))
    out = tmp_path / "out"
    child = textwrap.dedent(f"""
        import os, signal
        from twin.config.fwmav_scenario import derive, load_fwmav_scenario
        from twin.pipeline.fwmav_flights import run_fwmav_scenario
        from twin.sim.fwmav_run import Flight

        real = Flight._tick

        def ticking(self, commands):
            real(self, commands)
            if self.n_ticks == {kill_tick}:
                os.kill(os.getpid(), signal.SIGKILL)

        Flight._tick = ticking
        run_fwmav_scenario(derive(load_fwmav_scenario({HOVER!r}), {{"duration": 600}}), {str(out)!r})
    """)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", child], env=env, cwd=tmp_path, timeout=600)
    assert proc.returncode == -signal.SIGKILL
    staging = list(tmp_path.glob(".out.partial-*"))
    assert len(staging) == 1 and not out.exists()
    replay = load_fwmav_replay(staging[0])
    n = len(replay.data)
    assert kill_tick - round(FEED_S * rate_hz) <= n <= kill_tick  # every block handed over is there
    assert n >= 0.95 * kill_tick, (n, kill_tick)
    assert replay.t[0] == 0.0 and np.all(np.diff(replay.t) > 0)


def test_a_compiled_flight_hands_over_every_chunk_it_flies():
    sc = derive(load_fwmav_scenario(HOVER), {"duration": 2.5, "controller.backend": "compiled"})
    blocks: list[np.ndarray] = []
    flight = Flight(sc)
    result = flight.run(on_rows=lambda rows: blocks.append(rows.copy()))
    assert len(blocks) == 3  # about a second each
    np.testing.assert_array_equal(np.concatenate(blocks), result.data)
    assert flight.fed == len(result.data)
