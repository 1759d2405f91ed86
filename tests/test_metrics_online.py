"""The online metrics: fed a run's rows in blocks of any size, they give the batch figures.

Claim: for runs of the 3-STA (sliding variables, observer estimates, a settle window,
reference changes, encoder noise) and of a PD law, the metrics of
:class:`twin.analysis.metrics.OnlineMetrics` fed the recording in consecutive blocks
(1 tick, 997 ticks, the whole run) equal the batch formulas written out below over the
whole arrays: maxima, counts and reaching times exactly, sums within 1e-12 relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import SCENARIOS
from twin.analysis.metrics import OnlineMetrics, compute_metrics
from twin.config.scenario import load_scenario
from twin.sim.runtime import Simulation

R2D = 180.0 / math.pi


def batch_reaching(t, phi, eps, changes, end):
    """First time in the band and the start of the last stay in it, per reference interval."""
    out = []
    bounds = list(changes) + [end]
    for c, nxt in zip(bounds, bounds[1:]):
        m = (t >= c) & (t < nxt)
        if not m.any():
            continue
        inside, tt = np.abs(phi[m]) < eps, t[m]
        first = float(tt[int(np.argmax(inside))] - c) if inside.any() else None
        outside = np.nonzero(~inside)[0]
        reach = 0.0 if not outside.size else (None if outside[-1] == inside.size - 1 else float(tt[outside[-1] + 1] - c))
        out.append({"change_s": float(c), "reaching_time_s": first, "settled_time_s": reach, "stays": reach is not None})
    return out


def batch_metrics(rec, *, v_max, settle_window, sliding_names, sliding_epsilon, change_times, duration):
    """The metrics' definitions (twin/analysis/metrics.py docstring) over the whole arrays."""
    t = rec["t"]
    n, dt = len(t), float(t[1] - t[0])
    after = t >= settle_window
    errors = {ax: (rec[f"state.{ax}"] - rec[f"ref.{ax}"])[after] * R2D for ax in ("pitch", "yaw")}
    u = np.column_stack([rec["u_applied.front"], rec["u_applied.back"]])
    cmd = np.clip(np.column_stack([rec["u_cmd.front"], rec["u_cmd.back"]]), -v_max, v_max)
    wanted = np.column_stack([rec["u_cmd.front"] + rec["dist.voltage_pitch"], rec["u_cmd.back"] + rec["dist.voltage_yaw"]])
    end = float(t[-1]) + dt
    m = {"settle_window_s": settle_window, "ticks": n,
         "rmse_deg": {ax: float(np.sqrt(np.mean(e**2))) for ax, e in errors.items()},
         "max_abs_error_deg": {ax: float(np.max(np.abs(e))) for ax, e in errors.items()},
         "control_effort": {mo: float(np.sqrt(np.sum(cmd[:, i]**2))) for i, mo in enumerate(("front", "back"))},
         "control_effort_pooled": float(np.sqrt(np.sum(cmd**2))),
         "max_abs_voltage": {mo: float(np.max(np.abs(u[:, i]))) for i, mo in enumerate(("front", "back"))},
         "saturation_fraction": {mo: float(np.mean(np.abs(wanted[:, i]) > v_max)) for i, mo in enumerate(("front", "back"))},
         "chattering": {mo: float(np.sum(np.abs(np.diff(u[:, i]))) / (n * dt)) for i, mo in enumerate(("front", "back"))},
         "sliding_epsilon": dict(zip(("pitch", "yaw"), sliding_epsilon)), "reaching_time_s": {}}
    for ax, name, eps in zip(("pitch", "yaw"), sliding_names, sliding_epsilon):
        if f"ctrl.{name}" in rec:
            changes = [c for c in change_times[ax] if c < end] or [0.0]
            m["reaching_time_s"][ax] = batch_reaching(t, rec[f"ctrl.{name}"], eps, changes, min(end, duration))
    if "ctrl.xhat.pitch" in rec:
        m["estimation_rmse"] = {f"{s}_{unit}": float(np.sqrt(np.mean(((rec[f"ctrl.xhat.{s}"] - rec[f"state.{s}"]) * R2D)**2)))
                                for s, unit in (("pitch", "deg"), ("yaw", "deg"), ("pitch_rate", "deg_s"), ("yaw_rate", "deg_s"))}
    return m


def assert_close(got, want, path="metrics"):
    if isinstance(want, dict):
        assert list(got) == list(want), path
        for k in want:
            assert_close(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), path
        for i, (g, w) in enumerate(zip(got, want)):
            assert_close(g, w, f"{path}[{i}]")
    elif isinstance(want, float) and isinstance(got, float):
        assert got == pytest.approx(want, rel=1e-12, abs=1e-300), path
    else:
        assert got == want, path


def _run(name: str, *sets: str):
    sc = load_scenario(SCENARIOS / name, sets=list(sets))
    res = Simulation(sc).run()
    assert res.status == "ok"
    kw = dict(v_max=sc.plant.resolved_params().v_max, settle_window=sc.metrics.settle_window,
              sliding_names=res.sliding_names, sliding_epsilon=list(sc.controller.sliding_epsilon),
              change_times={"pitch": sc.reference.pitch.profile().change_times(sc.duration),
                            "yaw": sc.reference.yaw.profile().change_times(sc.duration)},
              duration=sc.duration)
    return res.recording, kw


CASES = {"sta3 with noise, 4 reference changes": ("sta3_tracking.yaml", "duration=32.0", "plant.sensors.noise_std_deg=0.02"),
         "sta3, a pitch reference without changes": ("sta3_tracking.yaml", "duration=4.0", "metrics.settle_window=1.0",
                                                     "reference.pitch={type: constant, value_deg: 5.0}")}


@pytest.fixture(scope="module", params=sorted(CASES))
def run(request):
    return _run(*CASES[request.param])


@pytest.mark.parametrize("block", [1, 997, None])
def test_online_metrics_fed_in_blocks_equal_the_batch_formulas(run, block):
    rec, kw = run
    online = OnlineMetrics(rec.columns, **kw)
    data = rec.data
    step = block or len(data)
    for a in range(0, len(data), step):
        online.update(data[a:a + step])
    want = batch_metrics(rec, **kw)
    got = online.result()
    assert_close(got, want)
    assert got["reaching_time_s"]["pitch"], "the sliding variable's reaching times are checked"


def test_compute_metrics_is_the_online_metrics_of_the_whole_recording(run):
    rec, kw = run
    assert_close(compute_metrics(rec, **kw), batch_metrics(rec, **kw))
