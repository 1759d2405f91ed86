"""Sweeps (twin/pipeline/sweep*.py, twin/config/sweep_*.py): run list, executors, results table,
failures, resume, Ctrl-C, --backend."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
import yaml

from conftest import ctrl_c_with_workers, small_scenario
from twin.pipeline import sweep as sw
from twin.pipeline import sweep_executors as ex
from twin.pipeline.sweep_plot import axis_values, plot_rmse_map
from twin.pipeline.sweep_table import read_table, write_table
from twin.config.sweep_spec import load_sweep
from twin.apps.cli import main
from twin.core.errors import ScenarioError

HAS_RAY = importlib.util.find_spec("ray") is not None
# wall time differs between backends and runs; everything else must be identical
VOLATILE = {"wall_s"}


def _sweep_file(tmp_path: Path, **extra) -> Path:
    """2 gains x 2 pitch stiffnesses (one divergent) x 2 trials with encoder noise = 8 runs."""
    base = small_scenario(duration=1.0, metrics={"settle_window": 0.2})
    base["controller"]["backend"] = "compiled"
    base["plant"] = {"stiffness": "spring", "sensors": {"noise_std_deg": 0.02}}
    spec = {
        "name": "tiny",
        "scenario": base,
        "grid": {"controller.pitch.k1,controller.yaw.k1": [0.5, 1.0],
                 "plant.overrides.Ksp": [0.0074, 1.0e6]},
        "random": {"seed": 3, "axes": {"plant.overrides.Dp": {"uniform": [0.0018, 0.0022]}}},
        "trials": 2,
        **extra,
    }
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _table(out: Path) -> list[dict]:
    cols, rows = read_table(out / "results.csv")
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def test_the_run_list_is_deterministic_with_grid_random_axes_and_trials(tmp_path):
    path = _sweep_file(tmp_path)
    spec, runs = load_sweep(path)
    again = load_sweep(path)[1]
    assert len(runs) == 8 and [r.params for r in runs] == [r.params for r in again]
    assert [r.seed for r in runs[:2]] == [1, 2]  # trial t: base seed + t
    assert all(0.0018 <= r.params["plant.overrides.Dp"] <= 0.0022 for r in runs)
    assert runs[0].raw["controller"]["yaw"]["k1"] == 0.5 and runs[4].raw["controller"]["pitch"]["k1"] == 1.0


def test_every_backend_gives_the_same_results_table_and_records_the_failing_runs(tmp_path):
    path = _sweep_file(tmp_path)
    configs = [("batch", 1), ("batch", 2), ("local", 1), ("local", 2)] + ([("ray", 2)] if HAS_RAY else [])
    tables = {}
    for backend, n in configs:
        out = tmp_path / f"{backend}{n}"
        summary = sw.run_sweep(path, out, executor=backend, workers=n, progress=False)
        assert (summary.ran, summary.ok, summary.failed) == (8, 4, 4)
        tables[(backend, n)] = _table(out)
        assert len(list((out / "runs").glob("*/metrics.json"))) == 8
    first = tables[configs[0]]
    for key, table in tables.items():
        assert table == first, key
    failed = [r for r in first if r["status"] == "failed"]
    assert len(failed) == 4 and all(r["plant.overrides.Ksp"] == "1000000.0" for r in failed)
    assert all("non-finite" in r["error"] for r in failed)
    ok = [r for r in first if r["status"] == "ok"]
    assert all(float(r["rmse_deg.pitch"]) >= 0 and r["error"] == "" for r in ok)


@pytest.mark.skipif(not HAS_RAY, reason="ray is not installed (pip install 'aero2-twin[cluster]')")
def test_ray_backend_runs_on_a_local_ray_with_2_cpus(tmp_path):
    summary = sw.run_sweep(_sweep_file(tmp_path), tmp_path / "ray", executor="ray", workers=2, progress=False)
    assert summary.executor == "ray" and summary.ran == 8


def test_ray_missing_says_how_to_get_it(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):
        if name == "ray":
            raise ImportError("no ray")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(ScenarioError, match=r"pip install 'aero2-twin\[cluster\]'"):
        sw.run_sweep(_sweep_file(tmp_path), tmp_path / "r", executor="ray", progress=False)


def test_resume_runs_only_the_missing_runs_and_gives_the_same_table(tmp_path):
    path = _sweep_file(tmp_path)
    out = tmp_path / "out"
    sw.run_sweep(path, out, executor="batch", workers=2, progress=False)
    full = _table(out)
    for run_id in ("00001", "00004", "00006"):
        (out / "runs" / run_id / "metrics.json").unlink()
    summary = sw.run_sweep(path, out, executor="local", workers=2, resume=True, progress=False)
    assert (summary.ran, summary.skipped) == (3, 5)
    assert _table(out) == full
    with pytest.raises(ScenarioError, match="--resume"):
        sw.run_sweep(path, out, executor="batch", progress=False)  # without --resume: refused
    changed = _sweep_file(tmp_path, trials=3)
    with pytest.raises(ScenarioError, match="another run list"):
        sw.run_sweep(changed, out, resume=True, progress=False)


def test_ctrl_c_leaves_the_folder_consistent_and_resume_completes_it(tmp_path, monkeypatch):
    path = _sweep_file(tmp_path)
    out = tmp_path / "out"
    real = ex.finish
    calls = []

    def interrupting(run, result, out_dir, logs):
        calls.append(run.index)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(run, result, out_dir, logs)

    monkeypatch.setattr(ex, "finish", interrupting)
    summary = sw.run_sweep(path, out, executor="batch", workers=1, progress=False)
    assert summary.interrupted
    recorded = sorted(p.parent.name for p in (out / "runs").glob("*/metrics.json"))
    rows = _table(out)
    assert [f"{int(r['run']):05d}" for r in rows] == recorded and 0 < len(rows) < 8
    assert not list(out.rglob("*.partial"))
    monkeypatch.setattr(ex, "finish", real)
    done = sw.run_sweep(path, out, executor="batch", resume=True, progress=False)
    assert done.ran == 8 - len(rows) and len(_table(out)) == 8


def test_cli_sweep_writes_table_plot_and_exits_3_when_runs_failed(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["sweep", str(_sweep_file(tmp_path)), "--out", str(out), "--executor", "batch",
                 "--workers", "2", "--plot", "--no-progress", "--logs"])
    assert code == 3
    text = capsys.readouterr()
    assert "8 ran (4 ok, 4 failed)" in text.out and "4 run(s) failed" in text.err
    assert (out / "rmse_map.png").stat().st_size > 0
    assert (out / "runs" / "00000" / "log.mcap").exists()
    rec = json.loads((out / "runs" / "00000" / "metrics.json").read_text())
    assert rec["status"] == "ok" and rec["sweep"]["params"]["controller.pitch.k1,controller.yaw.k1"] == 0.5


def test_shipped_robustness_sweep_has_at_least_64_runs_and_goes_to_batch(scenarios_dir):
    spec, runs = load_sweep(scenarios_dir / "sweep_sta3_robustness.yaml")
    assert len(runs) >= 64
    assert ex.compilable(runs)
    assert len({json.dumps(r.params, sort_keys=True) for r in runs}) == len(runs)


# ---- review fixes: categorical axes, axis validation, Ray shutdown, shared error wording ----

def test_rmse_map_takes_a_categorical_axis_with_its_values_as_ticks(tmp_path):
    records = []
    for i, (stiffness, k1) in enumerate((s, k) for s in ("gravity", "spring") for k in (1.0, 0.5, 2.0)):
        records.append({"sweep": {"run": i, "trial": 0, "seed": 1,
                                  "params": {"plant.stiffness": stiffness, "controller.pitch.k1": k1}},
                        "status": "ok" if i != 4 else "failed", "error": None, "wall_s": 0.1, "simulated_s": 1.0,
                        "metrics": {"rmse_deg": {"pitch": 0.1 * i, "yaw": 0.2 * i}}})
    table = write_table(tmp_path, records)
    assert axis_values(["gravity", "spring", "gravity"]) == (["gravity", "spring"], ["gravity", "spring"])
    assert axis_values(["1.0", "0.5", "2.0"]) == (["0.5", "1.0", "2.0"], ["0.5", "1", "2"])
    for x, y in (("plant.stiffness", "controller.pitch.k1"), ("controller.pitch.k1", "plant.stiffness"),
                 ("plant.stiffness", None)):
        png = plot_rmse_map(table, tmp_path / "map.png", x=x, y=y)
        assert png.stat().st_size > 0
        png.unlink()


@pytest.mark.parametrize("section, where", [
    ({"grid": {"controller.pitch.kk1": [0.5, 1.0]}}, "grid.controller.pitch.kk1: unknown key"),
    ({"grid": {"controller.pitch.k1,controller.yaw.kk1": [0.5]}},
     "grid.controller.pitch.k1,controller.yaw.kk1: unknown key"),
    ({"grid": {"plant.motor_lag": [0.1, -1.0]}}, "grid.plant.motor_lag: Input should be greater than or equal to 0"),
    ({"set": {"durration": 2.0}}, "set.durration: unknown key"),
    ({"random": {"axes": {"plant.overrides.Dpp": {"uniform": [0.1, 0.2]}}}},
     "random.axes.plant.overrides.Dpp: expected a parameter name"),
])
def test_a_wrong_key_path_or_value_in_an_axis_is_one_line_naming_the_sweep_file_and_the_axis(
        tmp_path, capsys, section, where):
    spec = {"name": "bad", "scenario": small_scenario(duration=1.0, metrics={"settle_window": 0.2}), "trials": 1,
            **section}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    with pytest.raises(ScenarioError, match="^" + str(path).replace(".", r"\.") + ": "):
        load_sweep(path)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"bad.yaml: {where}" in err


def test_an_error_in_the_base_scenario_names_the_base(tmp_path):
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(small_scenario(durashun=1.0)))
    path = tmp_path / "sw.yaml"
    path.write_text(yaml.safe_dump({"name": "s", "base": "base.yaml", "trials": 2}))
    with pytest.raises(ScenarioError, match=r"base\.yaml: durashun: unknown key$"):
        load_sweep(path)
    path.write_text(yaml.safe_dump({"name": "s", "scenario": small_scenario(durashun=1.0), "trials": 2}))
    with pytest.raises(ScenarioError, match=r"sw\.yaml: scenario\.durashun: unknown key$"):
        load_sweep(path)


@pytest.mark.parametrize("extra, message", [
    ({"trials": 0}, "trials: Input should be greater than or equal to 1, got 0"),
    ({"random": {"axes": {"plant.overrides.Dp": {"normal": [1.0]}}}},
     "random.axes.plant.overrides.Dp.normal: List should have at least 2 items after validation, not 1, got [1.0]"),
    ({"random": {"axes": {"plant.overrides.Dp": {"gauss": [1.0, 2.0]}}}},
     "random.axes.plant.overrides.Dp: expected {uniform: [low, high]} or {normal: [mean, std]}, got"),
])
def test_sweep_file_errors_are_worded_as_scenario_errors(tmp_path, extra, message):
    with pytest.raises(ScenarioError) as err:
        load_sweep(_sweep_file(tmp_path, **extra))
    assert f"tiny.yaml: {message}" in str(err.value) and "_Normal" not in str(err.value)


@pytest.mark.skipif(not HAS_RAY, reason="ray is not installed (pip install 'aero2-twin[cluster]')")
def test_the_local_ray_a_sweep_starts_is_shut_down_also_on_ctrl_c(tmp_path, monkeypatch):
    import ray

    assert not ray.is_initialized()
    summary = sw.run_sweep(_sweep_file(tmp_path, trials=1), tmp_path / "a", executor="ray", workers=2,
                           progress=False)
    assert summary.ran == 4 and not ray.is_initialized()

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ray, "wait", interrupted)
    summary = sw.run_sweep(_sweep_file(tmp_path, trials=1), tmp_path / "b", executor="ray", workers=2,
                           progress=False)
    assert summary.interrupted and not ray.is_initialized()


def test_a_random_draw_out_of_range_fails_only_its_own_run(tmp_path):
    """k1 ~ normal(0.2, 0.3): some draws are negative (refused by the scenario); those runs
    are recorded as failed with the reason, the others run."""
    base = small_scenario(duration=1.0, metrics={"settle_window": 0.2})
    base["controller"]["backend"] = "compiled"
    spec = {"name": "draws", "scenario": base, "trials": 6,
            "random": {"seed": 1, "axes": {"controller.pitch.k1": {"normal": [0.2, 0.3]}}}}
    path = tmp_path / "draws.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    _spec, runs = load_sweep(path)
    negative = {r.index for r in runs if r.params["controller.pitch.k1"] <= 0}
    assert 0 < len(negative) < len(runs)
    sw.run_sweep(path, tmp_path / "out", executor="local", workers=1)
    rows = _table(tmp_path / "out")
    failed = {int(r["run"]) for r in rows if r["status"] == "failed"}
    assert failed == negative
    assert all("greater than 0" in r["error"] for r in rows if r["status"] == "failed")


# ---- one parse per run, --backend, the executor choice ----

def test_each_run_is_parsed_once_and_the_executors_parse_none(tmp_path, monkeypatch):
    import twin.config.sweep_runs as runs_mod

    calls = []
    real = runs_mod.parse_scenario
    monkeypatch.setattr(runs_mod, "parse_scenario", lambda raw, src: calls.append(src) or real(raw, src))
    path = _sweep_file(tmp_path)
    loaded = load_sweep(path)
    assert len(calls) == len(loaded[1]) == 8 and all(r.scenario is not None for r in loaded[1])
    import twin.config.scenario as scenario_mod

    monkeypatch.setattr(scenario_mod, "parse_scenario", lambda *a, **k: pytest.fail("parsed again"))
    summary = sw.run_sweep(path, tmp_path / "out", executor="batch", workers=1, progress=False, loaded=loaded)
    assert summary.ran == 8 and len(calls) == 8


def test_workers_are_not_forked_from_a_process_that_loaded_ray_and_give_the_same_table(tmp_path, monkeypatch):
    """A forked child of a process that ran Ray may crash in _raylet.so (twin.sim.pool.start_method):
    once Ray is loaded the pools start from a fork server, with the same results."""
    import sys
    import types

    from twin.sim import pool

    path = _sweep_file(tmp_path)
    sw.run_sweep(path, tmp_path / "fork", executor="batch", workers=2, progress=False)
    monkeypatch.setitem(sys.modules, "ray", sys.modules.get("ray") or types.ModuleType("ray"))
    assert pool.start_method() == "forkserver"
    for executor in ("batch", "local"):
        sw.run_sweep(path, tmp_path / executor, executor=executor, workers=2, progress=False)
        assert _table(tmp_path / executor) == _table(tmp_path / "fork"), executor


def test_backend_python_runs_the_sweep_on_python_callbacks_with_the_same_table(tmp_path, capsys):
    path = _sweep_file(tmp_path, trials=1)
    compiled = sw.run_sweep(path, tmp_path / "c", progress=False)
    python = sw.run_sweep(path, tmp_path / "p", backend="python", workers=2, progress=False)
    assert (compiled.executor, python.executor) == ("batch", "local")
    assert all(r.scenario.controller.backend == "python" for r in load_sweep(path, backend="python")[1])
    a, b = _table(tmp_path / "c"), _table(tmp_path / "p")
    assert [r["status"] for r in a] == [r["status"] for r in b] and len(a) == 4, \
        [(r["status"], r.get("error")) for r in a + b]
    for ra, rb in zip(a, b):
        if ra["status"] == "ok":
            for key in ("rmse_deg.pitch", "rmse_deg.yaw", "control_effort.front", "control_effort.back",
                        "control_effort_pooled"):
                assert float(rb[key]) == pytest.approx(float(ra[key]), rel=1e-9, abs=1e-12), key
    with pytest.raises(ScenarioError, match="--executor: batch runs the compiled callback only"):
        sw.run_sweep(path, tmp_path / "x", executor="batch", backend="python", progress=False)
    assert main(["sweep", str(path), "--out", str(tmp_path / "cli"), "--backend", "python", "--no-progress"]) == 3
    assert "4 runs on local" in capsys.readouterr().out


def test_ctrl_c_stops_the_batch_shard_workers_with_one_line(tmp_path):
    base = small_scenario(duration=300.0, metrics={"settle_window": 0.2})
    base["controller"]["backend"] = "compiled"
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump({"name": "long", "scenario": base, "trials": 4}, sort_keys=False))
    code, err, alive = ctrl_c_with_workers(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "2",
                                            "--no-progress"], "sweep", after_s=1.0, start_timeout=60)
    assert code == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("aero2-twin: error: interrupted")
    assert not alive
    assert (tmp_path / "o" / "results.csv").exists() and not list((tmp_path / "o").rglob("*.partial"))
