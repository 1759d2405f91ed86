"""``aero2-twin sweep`` of a four-wing MAV base scenario: the Aero 2's sweep machinery flies MAV runs."""

from __future__ import annotations

import json

import pytest
import yaml

from twin.apps.cli import main
from twin.config.fwmav_scenario import FwmavScenario, derive, load_fwmav_scenario
from twin.config.sweep_spec import load_sweep
from twin.pipeline.fwmav_sweep import sweep_metrics
from twin.pipeline.sweep import default_executor
from twin.pipeline.sweep_table import read_table
from twin.sim.fwmav_run import fly


def _sweep_file(tmp_path, **extra) -> str:
    base = {"name": "mav", "duration": 1.0, "plant": {"vehicle": "fwmav"}, "controller": {"law": "pd"}}
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    doc = {"name": "mav_sweep", "base": "base.yaml", "grid": {"plant.perturbation.moment": [0.8, 1.2]},
           "trials": 2, **extra}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_a_mav_sweep_flies_every_run_and_its_table_holds_each_flights_metrics(tmp_path, capsys):
    path = _sweep_file(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", path, "--out", str(out), "--workers", "2", "--plot", "--logs", "--no-progress"]) == 0
    assert "4 runs on local" in capsys.readouterr().out
    columns, rows = read_table(out / "results.csv")
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert {"rmse_deg.roll", "rmse_deg.pitch", "effort.pitch", "factors.moment"} <= set(columns)
    # run 3: moment factor 1.2, trial 1 (seed 1), flown again here by hand
    spec, runs = load_sweep(path)
    assert isinstance(runs[3].scenario, FwmavScenario) and runs[3].scenario.seed == 1
    by_hand = sweep_metrics(fly(derive(load_fwmav_scenario(tmp_path / "base.yaml"),
                                       {"plant.perturbation.moment": 1.2, "seed": 1})))
    assert float(rows[3]["rmse_deg.pitch"]) == pytest.approx(by_hand["rmse_deg"]["pitch"], rel=1e-9)
    assert float(rows[3]["factors.moment"]) == 1.2
    rec = json.loads((out / "runs" / "00003" / "metrics.json").read_text())
    assert rec["metrics"]["effort"]["roll"] == pytest.approx(by_hand["effort"]["roll"], rel=1e-9)
    assert (out / "runs" / "00003" / "log.mcap").is_file() and (out / "rmse_map.png").is_file()


def test_a_mav_sweep_axis_the_scenario_refuses_is_one_line_naming_the_axis(tmp_path, capsys):
    path = _sweep_file(tmp_path, grid={"plant.perturbation.moment": [5.0]})
    out = tmp_path / "out"
    assert main(["sweep", path, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aero2-twin: error: {path}: grid.plant.perturbation.moment") and "\n" not in err
    assert not out.exists()


def test_the_shipped_mav_sweep_is_valid_and_runs_on_the_process_pool(scenarios_dir):
    spec, runs = load_sweep(scenarios_dir / "fwmav_sweep_robustness.yaml")
    assert len(runs) == 12 and all(r.scenario.controller.backend == "compiled" for r in runs)
    assert default_executor(runs) == "local"
