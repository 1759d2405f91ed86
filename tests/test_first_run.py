"""A first run waits for no compile, and a command that does not simulate loads no numba.

Claims: ``validate``, ``--help`` and ``linearize`` finish without importing numba (checked
in a fresh process, where an import anywhere on their path would show in sys.modules);
a run with an empty numba cache runs the plain Python tick, compiles nothing in its own
process, and prints the same table as a run with the compiled tick; the background build
refuses to run twice on one cache.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "sta3_tracking.yaml"

_PROBE = """
import sys
from twin.apps.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exit:
    code = exit.code
print("MODULES", " ".join(sorted(m for m in sys.modules if m.split(".")[0] in ("numba", "llvmlite", "scipy", "mujoco"))))
sys.exit(code)
"""


def _env(**extra: str) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "AERO2_TWIN_BUILD": "off", **extra}
    env.pop("AERO2_TWIN_TICK", None)
    return env


def _loaded(args: list[str]) -> set[str]:
    proc = subprocess.run([sys.executable, "-c", _PROBE, *args], capture_output=True, text=True, env=_env(),
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    line = [x for x in proc.stdout.splitlines() if x.startswith("MODULES")][-1]
    return set(line.split()[1:])


@pytest.mark.parametrize("args", [["--help"], ["validate", "--quiet", str(SCENARIO)], ["linearize"],
                                  ["validate", str(ROOT / "scenarios" / "compare_seed001.yaml")]])
def test_commands_that_do_not_simulate_load_no_numba(args):
    loaded = _loaded(args)
    assert not {m for m in loaded if m.split(".")[0] in ("numba", "llvmlite")}
    if args == ["--help"]:
        assert not loaded  # nor scipy nor mujoco
    if args[0] == "validate":
        # pole placement is numpy's; the zero-order hold keeps scipy.linalg.expm (the recordings' last bits)
        assert not {m for m in loaded if m.startswith("scipy.signal")}


def test_loading_the_tick_builds_no_model_nor_controller(monkeypatch):
    """Before a timed run only the tick is loaded: the scenario's model and controller are built once, by the run."""
    from twin.config.scenario import load_scenario
    from twin.sim.backends import load_tick
    from twin.sim.instance import PlantInstance

    monkeypatch.setenv("AERO2_TWIN_BUILD", "off")
    monkeypatch.setenv("AERO2_TWIN_TICK", "plain")
    built = []
    monkeypatch.setattr(PlantInstance, "from_scenario", lambda *a, **k: built.append(a))
    scenario = load_scenario(SCENARIO)
    monkeypatch.setattr(type(scenario.controller), "build", lambda *a, **k: built.append(a))
    assert load_tick(scenario) >= 0.0
    assert built == []


def _table(out: str) -> list[str]:
    """The printed summary without the line of wall times (which no two runs share)."""
    return [line for line in out.splitlines() if "real time" not in line and "first run" not in line]


def test_a_run_prints_the_same_table_with_an_empty_cache_and_with_the_compiled_tick(tmp_path):
    args = [sys.executable, "-m", "twin", "run", str(SCENARIO), "--set", "duration=12.0"]
    cold = subprocess.run([*args, "--out", str(tmp_path / "cold")], capture_output=True, text=True, cwd=ROOT,
                          env=_env(NUMBA_CACHE_DIR=str(tmp_path / "empty_cache")), timeout=300)
    warm = subprocess.run([*args, "--out", str(tmp_path / "warm")], capture_output=True, text=True, cwd=ROOT,
                          env=_env(AERO2_TWIN_TICK="compiled"), timeout=600)
    assert cold.returncode == warm.returncode == 0, cold.stderr + warm.stderr
    assert _table(cold.stdout) == [line.replace("warm", "cold") for line in _table(warm.stdout)]
    assert "RMSE (deg)" in cold.stdout
    cached = [p for p in (tmp_path / "empty_cache").rglob("*") if p.is_file()]
    assert not cached, f"the cold run compiled into the cache: {cached[:3]}"
    assert (tmp_path / "cold" / "log.mcap").read_bytes() != b""


def test_an_empty_cache_gives_the_plain_tick_and_a_built_one_the_compiled_tick(tmp_path):
    probe = ("from twin.config.scenario import load_scenario; from twin.sim.runtime import Simulation; "
             f"print(Simulation(load_scenario({str(SCENARIO)!r})).tick_backend)")
    cold = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, timeout=120,
                          env=_env(NUMBA_CACHE_DIR=str(tmp_path / "cache")))
    assert cold.stdout.split() == ["plain"], cold.stderr
    build = subprocess.run([sys.executable, "-m", "twin.sim.kernels.build"], capture_output=True, text=True,
                           cwd=ROOT, timeout=900, env=_env())  # the default cache: compiled once, then loaded
    assert build.returncode == 0, build.stderr
    warm = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, timeout=120,
                          env=_env())
    assert warm.stdout.split() == ["compiled"], warm.stderr


def test_a_second_background_build_of_one_cache_exits_at_once(tmp_path):
    env = _env(NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    where = subprocess.run([sys.executable, "-c", "from twin.sim.kernels import build; "
                            "print(build.lock_path()); print(build.log_path())"],
                           capture_output=True, text=True, cwd=ROOT, env=env, timeout=60).stdout.split()
    lock, log = Path(where[0]), Path(where[1])
    log.unlink(missing_ok=True)
    with open(lock, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # as a running build holds it
        subprocess.run([sys.executable, "-m", "twin.sim.kernels.build", "--detach"], cwd=ROOT, env=env,
                       timeout=60, check=True)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "another build" not in (log.read_text() if log.exists() else ""):
            time.sleep(0.2)
    assert "another build of this cache is running" in log.read_text()
    assert not (tmp_path / "cache").exists()  # it compiled nothing


def test_the_background_build_can_be_switched_off(monkeypatch):
    from twin.sim.kernels.build import start_background_build

    monkeypatch.setenv("AERO2_TWIN_BUILD", "off")
    assert start_background_build() is False


def test_an_unknown_tick_mode_is_one_line(monkeypatch):
    from twin.core.errors import ScenarioError
    from twin.sim.kernels.select import tick_mode

    monkeypatch.setenv("AERO2_TWIN_TICK", "fast")
    with pytest.raises(ScenarioError, match="expected one of auto, plain, compiled, got 'fast'"):
        tick_mode()
