"""What a sweep refuses before it runs, and what ``sweep --resume`` never writes to: names that
would leave runs/, axes the run expansion would overwrite or silently ignore, links and
folders of other commands."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from conftest import small_scenario
from twin.apps.cli import main
from twin.core import files

MAV_BASE = {"name": "mav", "duration": 0.5, "plant": {"vehicle": "fwmav"}, "controller": {"law": "pd"}}


def _write(path: Path, doc: dict) -> str:
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(path)


def _aero2_sweep(tmp_path: Path, **extra) -> str:
    """Two 0.2 s runs of the Aero 2 on the Python callback (no compilation)."""
    base = small_scenario(duration=0.2, metrics={"settle_window": 0.1})
    base["controller"]["backend"] = "python"
    doc = {"name": "tiny", "scenario": base, "grid": {"plant.motor_lag": [0.1, 0.2]}, **extra}
    return _write(tmp_path / "tiny.yaml", doc)


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("aero2-twin: error: "), err
    return err


@pytest.mark.parametrize("kind", ["mav_scenario", "sweep", "compare", "mav_compare"])
def test_a_name_that_would_leave_runs_is_refused_in_every_kind_of_file(tmp_path, capsys, kind):
    bad = "../../escape"
    docs = {
        "mav_scenario": {**MAV_BASE, "name": bad},
        "sweep": {"name": bad, "scenario": small_scenario(duration=0.2), "grid": {"plant.motor_lag": [0.1]}},
        "compare": {"name": bad, "base": small_scenario(duration=0.2),
                    "controllers": {"sta3": small_scenario()["controller"]}},
        "mav_compare": {"name": bad, "base": MAV_BASE, "controllers": {"pd": {"law": "pd"}}},
    }
    path = _write(tmp_path / f"{kind}.yaml", docs[kind])
    assert main(["validate", path]) == 2
    err = _one_error_line(capsys)
    assert f"{kind}.yaml: name: String should match pattern" in err


@pytest.mark.parametrize("grid, random_axes, where", [
    ({"seed": [-1, 2]}, {}, "grid.seed: the sweep sets seed itself"),
    ({"name": ["a", "b"]}, {}, "grid.name: the sweep sets name itself"),
    ({"plant.motor_lag": [0.1], "plant.motor_lag,controller.pitch.k1": [0.5]}, {},
     "grid.plant.motor_lag,controller.pitch.k1: plant.motor_lag is set by grid.plant.motor_lag too"),
    ({"plant.overrides.Dp": [0.002]}, {"plant.overrides.Dp": {"uniform": [0.0018, 0.0022]}},
     "random.axes.plant.overrides.Dp: plant.overrides.Dp is set by grid.plant.overrides.Dp too"),
    ({"plant.overrides": [{"Dp": 0.002}], "plant.overrides.Jp": [0.0232]}, {},
     "grid.plant.overrides.Jp: plant.overrides.Jp is set by grid.plant.overrides too (through plant.overrides)"),
    ({"": [1.0]}, {}, "grid.: expected key paths joined by commas"),
    ({"plant.motor_lag,": [0.1]}, {}, "grid.plant.motor_lag,: expected key paths joined by commas"),
    ({"disturbances.5.amplitude": [0.1]}, {}, "grid.disturbances.5.amplitude: disturbances.5: expected an index"),
])
def test_an_axis_the_expansion_would_overwrite_or_that_repeats_a_key_is_one_line_naming_it(
        tmp_path, capsys, grid, random_axes, where):
    doc = {"name": "s", "scenario": small_scenario(duration=0.2), "grid": grid}
    if random_axes:
        doc["random"] = {"seed": 1, "axes": random_axes}
    path = _write(tmp_path / "s.yaml", doc)
    assert main(["validate", path]) == 2
    assert f"s.yaml: {where}" in _one_error_line(capsys)


def test_a_mav_base_with_several_trials_or_a_fixed_factor_beside_a_random_draw_is_refused(tmp_path, capsys):
    _write(tmp_path / "base.yaml", {**MAV_BASE, "trials": 8})
    axis = {"plant.actuators.servo_omega": [50.0]}
    path = _write(tmp_path / "s.yaml", {"name": "s", "base": "base.yaml", "grid": axis})
    assert main(["validate", path]) == 2
    assert "base.yaml: trials: a sweep run flies one trial" in _one_error_line(capsys)
    _write(tmp_path / "s.yaml", {"name": "s", "base": "base.yaml", "set": {"trials": 1}, "grid": axis})
    assert main(["validate", path]) == 0  # set: overrides the base's trials
    capsys.readouterr()
    _write(tmp_path / "base.yaml", {**MAV_BASE, "plant": {"vehicle": "fwmav", "perturbation": {"random": True}}})
    _write(tmp_path / "s.yaml", {"name": "s", "base": "base.yaml", "grid": {"plant.perturbation.moment": [0.8]}})
    assert main(["validate", path]) == 2
    assert "s.yaml: grid.plant.perturbation.moment: random: true draws drag_x, cop and moment" \
        in _one_error_line(capsys)


def test_plot_without_an_axis_and_batch_on_the_mav_are_refused_before_anything_runs(tmp_path, capsys):
    path = _aero2_sweep(tmp_path, grid={})
    out = tmp_path / "out"
    assert main(["sweep", path, "--out", str(out), "--plot", "--no-progress"]) == 2
    assert "tiny.yaml: grid: --plot draws the RMSE over the grid and random axes" in _one_error_line(capsys)
    assert not out.exists()
    _write(tmp_path / "base.yaml", MAV_BASE)
    mav = _write(tmp_path / "m.yaml", {"name": "m", "base": "base.yaml",
                                       "grid": {"plant.actuators.servo_omega": [50.0]}})
    assert main(["sweep", mav, "--out", str(out), "--executor", "batch", "--no-progress"]) == 2
    assert "--executor: batch runs only the Aero 2" in _one_error_line(capsys)
    assert not out.exists()


def _sweep(path: str, out: Path, *extra: str) -> int:
    return main(["sweep", path, "--out", str(out), "--executor", "local", "--workers", "1", "--no-progress", *extra])


def test_resume_removes_a_link_in_its_folder_and_never_writes_through_it(tmp_path, capsys):
    path = _aero2_sweep(tmp_path)
    out = tmp_path / "sw"
    assert _sweep(path, out) == 0
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "metrics.json").write_text('{"user": 1}')
    run0 = out / "runs" / "00000"
    for f in run0.iterdir():
        f.unlink()
    run0.rmdir()
    run0.symlink_to(victim, target_is_directory=True)
    (victim / "other.json").write_text('{"user": 2}')
    metrics1 = out / "runs" / "00001" / "metrics.json"
    metrics1.unlink()
    metrics1.symlink_to(victim / "other.json")
    assert _sweep(path, out, "--resume") == 0, capsys.readouterr().err
    assert json.loads((victim / "metrics.json").read_text()) == {"user": 1}
    assert json.loads((victim / "other.json").read_text()) == {"user": 2}
    for run in (run0, metrics1.parent):  # both runs flown again, into folders of the sweep's own
        assert run.is_dir() and not run.is_symlink() and not (run / "metrics.json").is_symlink()
        assert json.loads((run / "metrics.json").read_text())["status"] == "ok"
    assert "2 ran" in capsys.readouterr().out


def test_resume_refuses_a_folder_another_command_made(tmp_path, capsys):
    path = _aero2_sweep(tmp_path)
    out = tmp_path / "other"
    with files.staged_folder(out) as stage:
        files.set_invocation("run", ["run", "x.yaml"])
        (stage.path / "log.mcap").write_bytes(b"")
    before = sorted(p.name for p in out.iterdir())
    assert _sweep(path, out, "--resume") == 2
    err = _one_error_line(capsys)
    assert f"--resume {out}: holds the output of `run`, not of `sweep`" in err
    assert sorted(p.name for p in out.iterdir()) == before
    assert json.loads((out / files.MARKER).read_text())["command"] == "run"


def test_a_malformed_marker_and_an_out_below_a_file_are_named_as_such(tmp_path, capsys):
    path = _aero2_sweep(tmp_path)
    out = tmp_path / "bad"
    out.mkdir()
    (out / "results.csv").write_text("x")
    (out / files.MARKER).write_text("{not json")
    assert _sweep(path, out) == 2
    assert f"its {files.MARKER} marker is malformed" in _one_error_line(capsys)
    assert _sweep(path, tmp_path / "tiny.yaml" / "x") == 2
    assert "tiny.yaml is a file, not a folder" in _one_error_line(capsys)


def test_rmse_map_of_list_and_mapping_values_numbers_long_labels_without_a_layout_warning(tmp_path):
    import warnings

    from twin.pipeline.sweep_plot import MAX_LABEL, axis_values, plot_rmse_map
    from twin.pipeline.sweep_table import write_table

    refs = [{"pitch": {"type": "step", "final_deg": 5.0 + i, "time": 0.5}, "yaw": {"type": "step"}} for i in range(6)]
    dists = [[{"axis": "pitch", "amplitude": 0.2 * i, "bias": 0.5}, {"axis": "yaw", "bias": -1.0}] for i in range(5)]
    records = [{"sweep": {"run": i, "trial": 0, "seed": 0, "params": {"reference": r, "disturbances": d}},
                "status": "ok", "error": None, "wall_s": 0.1, "simulated_s": 1.0,
                "metrics": {"rmse_deg": {"pitch": 1.0, "yaw": 2.0}}}
               for i, (r, d) in enumerate((r, d) for r in refs for d in dists)]
    table = write_table(tmp_path, records)
    cells = [json.dumps(r) for r in refs]
    values, labels = axis_values(cells)
    assert values == cells and all(len(t) <= MAX_LABEL + 3 for t in labels)
    assert [t.split(":")[0] for t in labels] == [str(k + 1) for k in range(6)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert plot_rmse_map(table, tmp_path / "map.png").stat().st_size > 0


def test_an_error_of_the_base_names_the_base_and_a_sweep_file_as_base_is_named_as_such(tmp_path, capsys):
    inline = small_scenario(duration=0.2, metrics={"settle_window": 5.0})  # longer than the run
    path = _write(tmp_path / "s.yaml", {"name": "s", "scenario": inline, "grid": {"plant.motor_lag": [0.1]}})
    assert main(["validate", path]) == 2
    assert "s.yaml: scenario.metrics.settle_window:" in _one_error_line(capsys)
    _aero2_sweep(tmp_path)
    path = _write(tmp_path / "s.yaml", {"name": "s", "base": "tiny.yaml", "grid": {"plant.motor_lag": [0.1]}})
    assert main(["validate", path]) == 2
    assert "s.yaml: base: tiny.yaml is a sweep or compare file; expected a scenario file" in _one_error_line(capsys)


def test_the_summary_gives_a_slower_than_real_time_sweep_its_speed(tmp_path, capsys, monkeypatch):
    from twin.pipeline import sweep as sw

    real = sw.run_sweep

    def slow(*args, **kwargs):
        summary = real(*args, **kwargs)
        summary.wall_s = summary.simulated_s * 25.0  # as a first run that compiles its callback
        return summary

    monkeypatch.setattr(sw, "run_sweep", slow)
    assert _sweep(_aero2_sweep(tmp_path), tmp_path / "sw") == 0
    assert "simulated 0.4 s in 10.00 s (0.04x real time)" in capsys.readouterr().out
