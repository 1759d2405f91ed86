"""``aero2-twin compare``: repeated trials write every output; bad compare files are one-line errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest
import yaml

from twin.cli import main
from twin.compare import METRIC_KEYS, dominant_frequency, load_compare, run_compare

import numpy as np

BASE = {
    "name": "tiny", "duration": 2.0, "seed": 3,
    "plant": {"dummy_mass": {}, "uncertainty": {"percent": 20.0}},
    "reference": {"pitch": {"type": "step", "final_deg": 5.0, "time": 0.2},
                  "yaw": {"type": "step", "final_deg": 5.0, "time": 0.2}},
    "metrics": {"settle_window": 0.5},
}
CONTROLLERS = {"pd": {"type": "pd"}, "proposed": {"type": "pi_observer_smc", "poles": "fast"}}


def _write(tmp_path, doc, name="cmp.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def test_compare_with_two_trials_of_two_controllers_writes_every_file(tmp_path):
    path = _write(tmp_path, {"name": "tiny_cmp", "base": BASE, "trials": 5, "controllers": CONTROLLERS})
    out = tmp_path / "out"
    assert main(["compare", str(path), "--trials", "2", "--out", str(out), "--workers", "2"]) == 0
    for name in ("comparison.json", "comparison.csv", "boxplots.png", "errors.png"):
        assert (out / name).stat().st_size > 0, name
    for label in CONTROLLERS:
        for i in range(2):
            run = out / "runs" / label / f"trial_{i}"
            for name in ("log.mcap", "metrics.json", "scenario.yaml"):
                assert (run / name).stat().st_size > 0
            assert yaml.safe_load((run / "scenario.yaml").read_text())["seed"] == 3 + i
    summary = json.loads((out / "comparison.json").read_text())
    assert summary["trials"] == 2 and list(summary["controllers"]) == list(CONTROLLERS)
    for c in summary["controllers"].values():
        assert c["n_ok"] == 2 and set(c["metrics"]) == set(METRIC_KEYS)
        assert all(c["metrics"][k]["mean"] is not None and c["metrics"][k]["std"] >= 0 for k in METRIC_KEYS)
        a, b = c["trials"]
        assert a["uncertainty"] != b["uncertainty"]          # each trial draws its own plant
    # common random numbers: trial i of every controller has the same plant
    pd, prop = summary["controllers"]["pd"]["trials"], summary["controllers"]["proposed"]["trials"]
    assert pd[0]["uncertainty"] == prop[0]["uncertainty"]
    rows = list(csv.DictReader((out / "comparison.csv").open()))
    assert [r["controller"] for r in rows] == list(CONTROLLERS)
    assert float(rows[0]["rmse_deg.pitch_mean"]) == pytest.approx(
        summary["controllers"]["pd"]["metrics"]["rmse_deg.pitch"]["mean"], rel=1e-5)


def test_dominant_frequency_finds_an_oscillation_in_the_error():
    t = np.arange(0, 10, 0.001)
    e = 0.3 * np.sin(2 * np.pi * 3.5 * t) + 0.05 * t
    assert dominant_frequency(t, e, 0.5, 50.0) == pytest.approx(3.5, abs=0.1)


def test_the_shipped_compare_files_are_valid():
    spec = load_compare("scenarios/compare_seed001.yaml")
    assert spec.trials == 8 and {"pd", "smc_barrier", "adaptive_sta", "proposed", "sta", "sta3"} <= set(spec.scenarios)
    plant = spec.scenarios["proposed"].plant
    assert plant.dummy_mass is not None and plant.uncertainty.percent == 20.0
    se = load_compare("scenarios/self_excitation.yaml")
    assert {s.controller.observer for s in se.scenarios.values()} == {"none", "p", "pi"}
    assert se.scenarios["pi_observer"].plant.actuator.active


@pytest.mark.parametrize("doc, where", [
    ({"name": "x", "base": BASE, "controllers": CONTROLLERS, "trails": 2}, "cmp.yaml: trails: unknown key"),
    ({"name": "x", "controllers": CONTROLLERS}, "cmp.yaml: base: required key is missing"),
    ({"name": "x", "base": BASE, "controllers": {}}, "cmp.yaml: controllers"),
    ({"name": "x", "base": BASE, "controllers": {"pd": {"type": "pd", "pitch": {"kp": -1, "kd": 1}}}},
     "cmp.yaml: controllers.pd.pitch.kp"),
    ({"name": "x", "base": BASE, "controllers": {"pd": {"type": "nope"}}}, "cmp.yaml: controllers.pd"),
    ({"name": "x", "base": BASE, "controllers": {"a/b": {"type": "pd"}}}, "cmp.yaml: controllers.a/b"),
    ({"name": "x", "base": {**BASE, "duration": -1}, "controllers": CONTROLLERS}, "cmp.yaml: base.duration"),
    ({"name": "x", "base": "missing.yaml", "controllers": CONTROLLERS}, "missing.yaml: file not found"),
    ({"name": "x", "base": BASE, "trials": 0, "controllers": CONTROLLERS}, "cmp.yaml: trials"),
])
def test_bad_compare_files_are_rejected_with_one_line_and_nothing_written(tmp_path, capsys, doc, where):
    path = _write(tmp_path, doc)
    out = tmp_path / "out"
    assert main(["compare", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("aero2-twin: error: ")
    assert where in err
    assert not out.exists()


def test_a_bad_compare_file_exits_non_zero_without_a_traceback(tmp_path):
    path = _write(tmp_path, {"name": "x", "base": BASE, "controllers": {"pd": {"type": "pd", "gain": 1}}})
    res = subprocess.run([sys.executable, "-m", "twin", "compare", str(path), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().endswith("controllers.pd.gain: unknown key")
    assert not (tmp_path / "o").exists()
