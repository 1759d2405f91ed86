"""``aero2-twin compare``: repeated trials write every output; bad compare files are one-line errors."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys

import pytest
import yaml

from conftest import ctrl_c_with_workers

import twin.config.compare_spec
from twin.pipeline.compare import run_compare
from twin.pipeline.compare_trials import METRIC_KEYS, Trial, dominant_frequency, run_trial
from twin.apps.cli import main
from twin.config.compare_spec import load_compare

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
            for name in ("metrics.json", "scenario.yaml"):
                assert (run / name).stat().st_size > 0
            assert not (run / "log.mcap").exists()  # only with --logs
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


def test_the_shipped_compare_files_are_valid(scenarios_dir):
    spec = load_compare(scenarios_dir / "compare_seed001.yaml")
    assert spec.trials == 8 and {"pd", "smc_barrier", "adaptive_sta", "proposed", "sta", "sta3"} <= set(spec.scenarios)
    plant = spec.scenarios["proposed"].plant
    assert plant.dummy_mass is not None and plant.uncertainty.percent == 20.0
    se = load_compare(scenarios_dir / "self_excitation.yaml")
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
    ({"name": "x", "base": BASE, "controllers": {"c": {"type": "sta3", "backend": "gpu"}}},
     "cmp.yaml: controllers.c.backend"),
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


# ---- review fixes: failed trials, Ctrl-C, the compiled backend ----

def test_a_trial_whose_worker_raises_is_recorded_failed_and_the_study_goes_on(tmp_path, monkeypatch, capsys):
    path = _write(tmp_path, {"name": "tiny_cmp", "base": BASE, "trials": 2, "controllers": CONTROLLERS})
    spec = load_compare(path)
    pd = spec.scenarios["pd"]
    # a scenario that the worker cannot use (it raises there, a ValueError), the other runs
    bad_ctrl = pd.controller.model_copy(update={"observer": "pi", "poles": [-1.0]})  # one pole for an observer of three
    spec.scenarios["pd"] = pd.model_copy(update={"controller": bad_ctrl})
    monkeypatch.setattr(twin.config.compare_spec, "load_compare", lambda *a, **k: spec)
    out = tmp_path / "out"
    assert main(["compare", str(path), "--out", str(out), "--workers", "2"]) == 3
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("aero2-twin: error: ") and "2 run(s) failed" in err
    summary = json.loads((out / "comparison.json").read_text())
    c = summary["controllers"]
    assert (c["pd"]["n_ok"], c["pd"]["n_failed"], c["proposed"]["n_ok"]) == (0, 2, 2)
    assert all(t["status"] == "failed" and "observer poles" in t["error"] for t in c["pd"]["trials"])
    assert c["pd"]["metrics"]["rmse_deg.pitch"]["mean"] is None
    rows = {r["controller"]: r for r in csv.DictReader((out / "comparison.csv").open())}
    assert (rows["pd"]["n_ok"], rows["pd"]["n_failed"], rows["proposed"]["n_ok"]) == ("0", "2", "2")
    rec = json.loads((out / "runs" / "pd" / "trial_0" / "metrics.json").read_text())
    assert rec["status"] == "failed" and "observer poles" in rec["error"]
    for name in ("boxplots.png", "errors.png"):
        assert (out / name).stat().st_size > 0


def test_compare_runs_each_controller_on_its_backend(tmp_path, monkeypatch):
    import twin.pipeline.compare_trials as ct
    from twin.sim.compiled import CompiledSimulation
    from twin.sim.runtime import Simulation

    base = {k: v for k, v in BASE.items() if k != "plant"} | {"plant": {"uncertainty": {"percent": 20.0}}}
    sta3 = {"type": "sta3", "pitch": {"k1": 0.5, "k2": 0.5, "k3": 0.05}, "yaw": {"k1": 0.5, "k2": 0.5, "k3": 0.05}}
    path = _write(tmp_path, {"name": "backends", "base": base, "trials": 1,
                             "controllers": {"py": sta3, "compiled": {**sta3, "backend": "compiled"}}})
    spec = load_compare(path)
    built = []
    real = ct.make_simulation
    monkeypatch.setattr(ct, "make_simulation", lambda sc: built.append(real(sc)) or built[-1])
    for label in ("py", "compiled"):  # in this process, to see the Simulation the worker builds
        assert run_trial(Trial(label, 0, spec.scenarios[label], str(tmp_path / label), 0.5, 50.0))["status"] == "ok"
    assert [type(s) for s in built] == [Simulation, CompiledSimulation]
    summary = run_compare(spec, tmp_path / "out", workers=2)   # and in the worker processes
    py, comp = (summary["controllers"][k]["trials"][0] for k in ("py", "compiled"))
    assert py["status"] == comp["status"] == "ok" and py["uncertainty"] == comp["uncertainty"] != {}
    assert comp["values"]["rmse_deg.pitch"] == pytest.approx(py["values"]["rmse_deg.pitch"], rel=1e-6)


@pytest.mark.parametrize("after_s", [0.3, 5.0])  # workers still importing; workers simulating
def test_ctrl_c_during_compare_stops_the_workers_with_one_line(tmp_path, after_s):
    base = {**BASE, "duration": 600.0}
    path = _write(tmp_path, {"name": "long", "base": base, "trials": 2, "controllers": CONTROLLERS})
    code, err, alive = ctrl_c_with_workers(["compare", str(path), "--out", str(tmp_path / "o"), "--workers", "2"],
                                           "compare", after_s=after_s, start_timeout=30)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    last = err.strip().splitlines()[-1]
    if after_s < 1.0:  # the workers are still importing: no trial finished, nothing kept, and the line says so
        assert last == "aero2-twin: error: interrupted by SIGINT before any trial finished: nothing written"
        assert not (tmp_path / "o").exists()
    else:  # a 600 s trial on the compiled tick may finish within seconds: what finished is kept, and said
        kept = re.fullmatch(r"aero2-twin: error: interrupted by SIGINT(?: before any trial finished: nothing written"
                            r"|: (\d) of 4 trials finished; kept in (.+) \(comparison.json: status interrupted\))", last)
        assert kept, last
        if kept.group(1) is not None:
            assert int(kept.group(1)) < 4 and kept.group(2) == str(tmp_path / "o")
            summary = json.loads((tmp_path / "o" / "comparison.json").read_text())
            assert summary["status"] == "interrupted"
        else:
            assert not (tmp_path / "o").exists()
    assert not list(tmp_path.glob(".o.partial-*"))
    assert not alive


# ---- --backend, the batch executor ----

STA3 = {"type": "sta3", "pitch": {"k1": 0.5, "k2": 0.5, "k3": 0.05}, "yaw": {"k1": 0.5, "k2": 0.5, "k3": 0.05}}


def test_compare_goes_to_the_batch_when_every_law_compiles_and_matches_the_python_callbacks(tmp_path):
    base = {k: v for k, v in BASE.items() if k != "plant"} | {"plant": {"uncertainty": {"percent": 20.0}}}
    path = _write(tmp_path, {"name": "b", "base": base, "trials": 3,
                             "controllers": {"a": STA3, "b": {**STA3, "pitch": {"k1": 1.0, "k2": 0.5, "k3": 0.05}}}})
    runs = {}
    for backend in ("python", "compiled"):
        out = tmp_path / backend
        assert main(["compare", str(path), "--out", str(out), "--workers", "2", "--backend", backend,
                     "--logs"]) == 0
        runs[backend] = json.loads((out / "comparison.json").read_text())
        for label in ("a", "b"):
            for i in range(3):
                assert (out / "runs" / label / f"trial_{i}" / "log.mcap").stat().st_size > 0
    assert (runs["python"]["executor"], runs["compiled"]["executor"]) == ("pool", "batch")
    for label in ("a", "b"):
        py, comp = (runs[b]["controllers"][label]["trials"] for b in ("python", "compiled"))
        for tp, tc in zip(py, comp):
            assert tp["status"] == tc["status"] == "ok" and tp["uncertainty"] == tc["uncertainty"] != {}
            for key in METRIC_KEYS:
                assert tc["values"][key] == pytest.approx(tp["values"][key], rel=1e-9, abs=1e-12), key


def test_backend_flag_of_run_sets_the_controller_backend(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**{k: v for k, v in BASE.items() if k != "plant"}, "controller": STA3}))
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--backend", "compiled"]) == 0
    assert yaml.safe_load((tmp_path / "r" / "scenario.yaml").read_text())["controller"]["backend"] == "compiled"
    assert "compiled callback: kernel" in capsys.readouterr().out
    path.write_text(yaml.safe_dump({**{k: v for k, v in BASE.items() if k != "plant"},
                                    "controller": {**STA3, "backend": "compiled"}}))
    assert main(["run", str(path), "--out", str(tmp_path / "r2"), "--backend", "python"]) == 0
    assert yaml.safe_load((tmp_path / "r2" / "scenario.yaml").read_text())["controller"]["backend"] == "python"
    assert "compiled callback" not in capsys.readouterr().out


# ---- what a trial writes, and what is not stepping ----

def test_with_logs_every_trial_also_writes_a_log_with_the_same_metrics(tmp_path):
    from twin.io.log import read

    path = _write(tmp_path, {"name": "logs", "base": BASE, "trials": 1, "controllers": CONTROLLERS})
    for flag, out in (([], tmp_path / "plain"), (["--logs"], tmp_path / "logged")):
        assert main(["compare", str(path), "--out", str(out), "--workers", "1", *flag]) == 0
    for label in CONTROLLERS:
        plain, logged = (tmp_path / o / "runs" / label / "trial_0" for o in ("plain", "logged"))
        assert not (plain / "log.mcap").exists()
        assert read(logged / "log.mcap").status == "ok"
        a, b = (json.loads((d / "metrics.json").read_text()) for d in (plain, logged))
        for key in ("rmse_deg", "control_effort", "chattering", "estimation_rmse"):
            assert a[key] == b[key], key
        assert (plain / "scenario.yaml").read_text() == (logged / "scenario.yaml").read_text()


def test_the_linear_detrend_is_scipys():
    from scipy.signal import detrend

    from twin.pipeline.compare_trials import detrend_linear

    rng = np.random.default_rng(5)
    for n in (16, 101, 35001):
        e = np.cumsum(rng.normal(size=n)) + 0.01 * np.arange(n)
        np.testing.assert_allclose(detrend_linear(e), detrend(e), rtol=0, atol=1e-12 * np.abs(e).max())


def test_a_trial_loads_no_scipy_signal(tmp_path):
    """The dominant frequency's detrend is numpy's: a worker does not import scipy.signal (about a second)."""
    path = _write(tmp_path, {"name": "ns", "base": BASE, "trials": 1, "controllers": {"pd": {"type": "pd"}}})
    code = ("import sys\nfrom twin.config.compare_spec import load_compare\n"
            "from twin.pipeline.compare import trials_of\nfrom twin.pipeline.compare_trials import run_trial\n"
            f"spec = load_compare({str(path)!r})\n"
            f"res = run_trial(trials_of(spec, __import__('pathlib').Path({str(tmp_path / 'o')!r}))[0])\n"
            "print(res['status'], 'scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env={**__import__("os").environ, "AERO2_TWIN_BUILD": "off"})
    assert out.stdout.split() == ["ok", "False"], out.stderr


def test_a_resolved_scenario_is_written_as_pyyamls_safe_dump_writes_it():
    from pathlib import Path

    from twin.config.scenario import load_scenario, scenario_to_yaml

    root = Path(__file__).resolve().parent.parent
    scenarios = [load_scenario(root / "scenarios" / name) for name in
                 ("sta3_tracking.yaml", "fellag2024_paper.yaml", "sta3_smoothed.yaml")]
    scenarios += list(load_compare(root / "scenarios" / "compare_seed001.yaml").scenarios.values())
    for sc in scenarios:
        assert scenario_to_yaml(sc) == yaml.safe_dump(sc.model_dump(mode="json"), sort_keys=False)
