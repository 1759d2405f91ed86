"""Scenario validation and the CLI: bad input gets one clear line and writes nothing."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import SCENARIOS, small_scenario
from twin.apps.cli import main
from twin.config.scenario import load_scenario


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_scenario_validates(path):
    assert main(["validate", str(path), "--quiet"]) == 0


def _write(tmp_path: Path, raw) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(raw if isinstance(raw, str) else yaml.safe_dump(raw))
    return p


BAD = {
    "unknown key": (small_scenario(colour="red"), "colour: unknown key"),
    "wrong type": (small_scenario(duration="long"), "duration: Input should be a valid number"),
    "missing key": ({k: v for k, v in small_scenario().items() if k != "controller"}, "controller: required key is missing"),
    "out of range": (small_scenario(controller={"type": "sta3", "pitch": {"k1": -2, "k2": 1, "k3": 1}}),
                     "controller.pitch.k1: expected a positive finite number, got -2.0"),
    "non-finite": (small_scenario(duration=float("inf")), "duration: Input should be a finite number"),
    "control period": (small_scenario(controller={"type": "sta3", "rate": 300.0}),
                       "controller.rate: expected a control period"),
    "nested unknown": (small_scenario(reference={"pitch": {"type": "square", "amplitude_deg": 1, "period": 2, "phase": 1}}),
                       "reference.pitch.phase: unknown key"),
    "bad parameter": (small_scenario(plant={"overrides": {"Jz": 1.0}}), "plant.overrides.Jz: expected a parameter name"),
    "yaml syntax": ("name: x\nduration: [1, 2\n", "YAML syntax error at line"),
    "unplaceable poles": (small_scenario(controller={"type": "sta3", "observer_poles": [-20, -20, -20, -20]}),
                          "controller: cannot build the controller"),
    "singular input block": (small_scenario(plant={"overrides": {"Kpp": 0.0, "Kpy": 0.0}}),
                             "controller: cannot build the controller: the input block of B is singular"),
    "inertia too small": (small_scenario(plant={"overrides": {"Jp": 1e-7}}), "plant.overrides: Jp/Jy too small"),
    "log rate": (small_scenario(log={"rate": 300.0}), "log.rate: expected the controller rate (1000 Hz) divided"),
    "unsafe name": (small_scenario(name="../../elsewhere"), "name: String should match pattern"),
    "unknown backend": (small_scenario(controller={"type": "pd", "backend": "numba"}),
                        "controller.backend: Input should be 'python' or 'compiled'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_gets_one_line_naming_file_and_key_and_writes_nothing(case, tmp_path, capsys):
    raw, expected = BAD[case]
    path = _write(tmp_path, raw)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and str(path) in err and expected in err, err
    assert not out.exists()


def test_missing_file_gets_one_line(tmp_path, capsys):
    code = main(["run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err.strip().endswith("nope.yaml: file not found")
    assert not (tmp_path / "out").exists()


def test_bad_input_from_the_console_script_has_no_traceback(tmp_path):
    path = _write(tmp_path, small_scenario(colour="red"))
    proc = subprocess.run([sys.executable, "-m", "twin", "run", str(path), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_set_overrides_keys_and_seed_overrides_the_seed(tmp_path):
    path = _write(tmp_path, small_scenario())
    sc = load_scenario(path, sets=["controller.pitch.k1=0.7", "disturbances.0.amplitude=0.3", "plant.motor_lag=0.1"],
                       seed=42)
    assert sc.controller.pitch.k1 == 0.7
    assert sc.disturbances[0].amplitude == 0.3
    assert sc.plant.resolved_params().tau_m == 0.1
    assert sc.seed == 42


def test_set_takes_exponent_numbers_that_yaml_reads_as_strings(tmp_path):
    path = _write(tmp_path, small_scenario())
    assert load_scenario(path, sets=["plant.overrides.Dp=2e-3"]).plant.overrides == {"Dp": 0.002}


def test_compiled_backend_with_the_loop_driver_is_refused_before_writing(tmp_path, capsys):
    path = _write(tmp_path, small_scenario(controller={"type": "sta3", "backend": "compiled"}))
    assert main(["run", str(path), "--driver", "loop", "--out", str(tmp_path / "o")]) == 2
    assert "compiled runs in the control callback only" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_default_log_rate_divides_the_controller_rate():
    from twin.config.scenario import parse_scenario

    sc = parse_scenario(small_scenario(controller={"type": "sta3", "rate": 250.0}))
    assert sc.log.rate == 125.0 and sc.ticks_per_log == 2


def test_bad_set_names_the_key(tmp_path, capsys):
    path = _write(tmp_path, small_scenario())
    assert main(["run", str(path), "--set", "controller.pitch.k1=abc", "--out", str(tmp_path / "o")]) == 2
    assert "controller.pitch.k1: Input should be a valid number" in capsys.readouterr().err


def test_run_writes_log_metrics_and_resolved_scenario(tmp_path, capsys):
    path = _write(tmp_path, small_scenario())
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert "RMSE (deg)" in stdout
    assert sorted(p.name for p in out.iterdir()) == [".aero2-twin.json", "log.mcap", "metrics.json", "scenario.yaml"]
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("rmse_deg", "max_abs_error_deg", "control_effort", "max_abs_voltage", "saturation_fraction",
                "chattering", "reaching_time_s", "estimation_rmse", "wall_s", "log_write_s", "realtime_factor"):
        assert key in metrics, key
    assert set(metrics["rmse_deg"]) == {"pitch", "yaw"}
    resolved = yaml.safe_load((out / "scenario.yaml").read_text())
    assert resolved["physics"] == {"timestep": 0.001, "integrator": "Euler"}  # defaults filled in


def test_run_loads_the_tick_after_the_folder_check_and_before_the_timed_simulation(tmp_path, capsys, monkeypatch):
    """A first run on a machine compiles the tick (about a minute): done before the simulation's
    clock starts and said in one line, never for a folder that is refused."""
    import twin.apps.cli as cli
    import twin.sim.backends as run_mod

    calls = []
    real = run_mod.load_tick
    monkeypatch.setattr(run_mod, "load_tick", lambda sc: calls.append(sc.duration) or real(sc) + 50.0)
    path = _write(tmp_path, small_scenario())
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("keep")
    assert main(["run", str(path), "--out", str(tmp_path / "foreign")]) == 2 and calls == []
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert calls == [3.0] and "the control tick was compiled in 5" in out  # the monkeypatched +50 s
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["status"] == "ok"
    monkeypatch.setattr(cli, "COMPILE_NOTICE_S", 1e9)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    assert "compiled in" not in capsys.readouterr().out


def test_a_failed_run_exits_non_zero_and_keeps_a_readable_log(tmp_path, capsys):
    from twin.io.log import read

    # a torque kick at 1 s on a spring too stiff for the 1 ms Euler step diverges
    raw = small_scenario(duration=5.0, plant={"stiffness": "spring", "overrides": {"Ksp": 1e6}}, reference={},
                         disturbances=[
        {"type": "step", "axis": "pitch", "channel": "torque", "time": 1.0, "value": 1e3}])
    path = _write(tmp_path, raw)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "run failed" in err and "non-finite" in err
    log = read(out / "log.mcap")
    assert log.status == "failed"
    assert 0 < log.recording.n < 500
    t_fail = float(err.split("non-finite state at t = ")[1].split()[0])
    assert 1.0 <= t_fail < 1.2, err  # the divergence time, not the time after MuJoCo's reset
    # the log ends at the last logged tick before the divergence (not at MuJoCo's reset state after it)
    assert t_fail - 0.011 < log.recording["t"][-1] <= t_fail
    assert json.loads((out / "metrics.json").read_text())["status"] == "failed"


def test_linearize_json_has_the_documented_shape_and_agrees(capsys):
    assert main(["linearize", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"mujoco", "analytic", "max_rel_diff"}
    assert len(data["mujoco"]["A"]) == 4 and len(data["mujoco"]["A"][0]) == 4
    assert len(data["mujoco"]["B"]) == 4 and len(data["mujoco"]["B"][0]) == 2
    assert data["max_rel_diff"] < 1e-4


def test_linearize_rejects_an_unknown_parameter_set(capsys):
    assert main(["linearize", "--params", "nope"]) == 2
    assert "--params: expected one of" in capsys.readouterr().err
