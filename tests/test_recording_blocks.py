"""Block recording: a run in flat memory gives the whole run's recording, row for row.

Claims: with the recording in blocks (the kernel writes tick k at row k - block_start of a
reused block, the noise drawn block by block), the rows handed on as the run goes are the
whole-run recording to the last bit, for the Python backend (compiled and plain tick, both
drivers), the compiled backend and a Batch, and for a run that fails after its first blocks;
a recording past its first block refuses to pose as the whole run; the tick refuses to write
past a full block; a logged run in blocks writes the same log and metrics as one with the
whole recording in memory.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import small_scenario
from twin.config.scenario import parse_scenario
from twin.pipeline.run import run_scenario
from twin.sim.batch import run_batch
from twin.sim.compiled import CompiledSimulation
from twin.sim.recording import PartialRecordingError
from twin.sim.runtime import Simulation

# every plant feature, encoder and rate noise, and a law that reads the measured rates
FEATURES = {"dummy_mass": {}, "uncertainty": {"percent": 20.0},
            "actuator": {"delay": 0.01, "notch": {"frequency_hz": 12.5}, "second_order": {}},
            "sensors": {"noise_std_deg": 0.02, "rate_noise_std_deg_s": 0.5}}
LAW = {"type": "smc_barrier", "observer": "none"}


def _scenario(backend: str, duration: float = 3.5):
    return parse_scenario(small_scenario(duration=duration, controller={**LAW, "backend": backend}, plant=FEATURES))


def _blocked(sim, **run) -> tuple[object, np.ndarray]:
    rows: list[np.ndarray] = []
    result = sim.run(on_rows=lambda r: rows.append(r.copy()), **run)
    return result, np.concatenate(rows)


@pytest.mark.parametrize("tick", ["compiled", "plain"])
@pytest.mark.parametrize("driver", ["callback", "loop"])
def test_python_backend_rows_in_blocks_are_the_whole_recording(tick, driver, monkeypatch):
    monkeypatch.setenv("AERO2_TWIN_TICK", tick)
    sc = _scenario("python")
    whole = Simulation(sc).run(driver=driver)
    sim = Simulation(sc, block_s=1.0)
    assert sim.tick_backend == tick and "meas.pitch_rate" in sim.recording.columns
    result, rows = _blocked(sim, driver=driver)
    assert sim.recording.buffer.shape[0] == 1000 < whole.recording.n  # one block of 1 s held
    assert result.status == whole.status == "ok" and result.recording.n == whole.recording.n
    assert np.array_equal(rows, whole.recording.data)


def test_compiled_backend_and_batch_rows_in_blocks_are_the_whole_recording():
    sc = _scenario("compiled")
    whole = CompiledSimulation(sc).run()
    batch = run_batch([sc], nthread=1)[0]
    sim = CompiledSimulation(sc, block_s=1.0)
    result, rows = _blocked(sim)
    assert sim.recording.buffer.shape[0] == 1000 and result.recording.n == whole.recording.n == 3500
    assert np.array_equal(rows, whole.recording.data)
    assert np.array_equal(rows, batch.recording.data)
    again, rows_again = _blocked(sim)  # a second run of the same simulation starts its noise over
    assert np.array_equal(rows_again, rows)


def test_a_recording_past_its_first_block_refuses_to_pose_as_the_whole_run():
    sim = Simulation(_scenario("python", duration=2.5), block_s=1.0)
    result = sim.run()
    rec = result.recording
    assert (rec.start, rec.n, len(rec.rows)) == (2000, 2500, 500)
    with pytest.raises(PartialRecordingError, match="keeps only ticks 2000 .. 2499 of 2500"):
        rec["t"]
    with pytest.raises(PartialRecordingError):
        rec.data
    assert np.array_equal(rec.rows[:, 0], np.arange(2000, 2500) * 0.001)


def test_a_logged_run_in_blocks_writes_the_log_and_metrics_of_the_whole_recording(tmp_path, monkeypatch):
    import twin.pipeline.run as run_module

    monkeypatch.setattr(run_module, "BLOCK_S", 1.0)
    sc = _scenario("python")
    blocked = run_scenario(sc, tmp_path / "blocked")
    whole = run_scenario(sc, tmp_path / "whole", whole_recording=True)
    assert not blocked.result.recording.complete and whole.result.recording.complete
    assert (tmp_path / "blocked" / "log.mcap").read_bytes() == (tmp_path / "whole" / "log.mcap").read_bytes()
    a, b = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("blocked", "whole"))
    for timing in ("wall_s", "realtime_factor", "log_write_s"):
        a.pop(timing), b.pop(timing)
    assert a == b


class _FailsAt:
    """A host law (proportional on the measured angles) that raises at ``t_fail`` s."""

    signal_names: tuple[str, ...] = ("e.pitch",)
    sliding_names: tuple[str, ...] = ()

    def __init__(self, t_fail: float) -> None:
        self.t_fail, self._e = t_fail, 0.0

    def reset(self) -> None:
        self._e = 0.0

    def update(self, t, y, r):
        if t >= self.t_fail:
            raise RuntimeError("law failed")
        self._e = r[0] - y[0]
        return (5.0 * self._e, 0.0)

    def signals(self):
        return (self._e,)


def test_a_run_that_fails_after_its_first_blocks_hands_on_every_row_it_recorded():
    sc = _scenario("python")
    whole = Simulation(sc, controller=_FailsAt(2.5)).run()
    result, rows = _blocked(Simulation(sc, controller=_FailsAt(2.5), block_s=1.0))
    assert result.status == whole.status == "failed" and "law failed" in result.error
    assert result.recording.n == whole.recording.n == 2500 and result.recording.start == 2000
    assert np.array_equal(rows, whole.recording.data)


@pytest.mark.parametrize("tick", ["compiled", "plain"])
def test_the_tick_refuses_to_write_past_a_full_block(tick, monkeypatch):
    import mujoco

    from twin.sim.kernels import layout as L
    from twin.sim.runtime import failure_of

    monkeypatch.setenv("AERO2_TWIN_TICK", tick)
    sim = Simulation(_scenario("python"), block_s=1.0)
    sim.reset()
    m, d, ud = sim.model, sim.data, sim.data.userdata

    def call() -> int:  # one mjcb_control call as MuJoCo makes it (positions of this qpos first)
        mujoco.mj_kinematics(m, d)
        return sim._entries["control_at"](ud, d.time)

    status = [call() or mujoco.mj_step(m, d) for _ in range(1000)]
    assert not any(status) and ud[L.TICK] == 1000  # the block is full; the host did not move it on
    assert call() == L.STATUS_BLOCK_FULL
    assert ud[L.TICK] == 1000 and "the recording block was full" in str(failure_of(ud))
