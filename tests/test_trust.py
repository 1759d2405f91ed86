"""Trust is explicit: a policy (``controller.type: policy``) is code, loaded only with ``--allow-code``.

A policy names a Python module (importing it runs it) or a stable-baselines3 zip (loading
it unpickles). The tests plant a module that leaves a file behind when it is imported and
check, with the real command, that ``validate``, ``run`` without the flag, and ``plot`` /
``load_replay`` (what ``render`` and ``view`` read) of a log never import it, that the flag
and ``AERO2_TRUST_POLICIES=1`` do, and that a policy that exits or raises
KeyboardInterrupt mid-run is a failed run with its log."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, small_scenario
from twin.apps.cli import main
from controllers.policy import TRUST_ENV
from twin.io.log import read

EVIL = textwrap.dedent("""
    from pathlib import Path

    Path("IMPORTED").write_text("the policy module ran")

    def act(obs):
        return [0.0, 0.0]
""")


def _cli(cwd: Path, *args: str, env_extra: dict | None = None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != TRUST_ENV}
    env.update(PYTHONPATH=str(ROOT), **(env_extra or {}))
    return subprocess.run([sys.executable, "-m", "twin", *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)


def _policy_scenario(folder: Path, ref: str, name: str = "s.yaml", **keys) -> Path:
    raw = small_scenario(duration=1.0, **keys)
    raw["controller"] = {"type": "policy", "policy": ref, "rate": 100.0}
    path = folder / name
    path.write_text(yaml.safe_dump(raw))
    return path


def _last_line(res: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("aero2-twin: ")]
    assert "Traceback" not in res.stderr and lines, res.stderr
    return lines[-1]


@pytest.fixture
def untrusted(monkeypatch):
    """This process starts without trust; what --allow-code sets is undone after the test."""
    monkeypatch.delenv(TRUST_ENV, raising=False)


def test_validate_run_and_plot_import_the_policy_only_with_allow_code(tmp_path):
    (tmp_path / "evil_policy.py").write_text(EVIL)
    _policy_scenario(tmp_path, "evil_policy:act")
    imported = tmp_path / "IMPORTED"

    res = _cli(tmp_path, "validate", "s.yaml", "--quiet")
    assert res.returncode == 0 and "s.yaml: valid" in res.stdout, res.stderr
    assert "is code: run loads it only with --allow-code" in res.stdout
    assert not imported.exists()

    res = _cli(tmp_path, "run", "s.yaml", "--out", "out")
    assert res.returncode == 2 and not imported.exists() and not (tmp_path / "out").exists()
    assert _last_line(res) == ("aero2-twin: error: s.yaml: controller.policy: policy 'evil_policy:act' is code (a "
                               "Python module, which runs when imported); it is loaded only with --allow-code or "
                               "AERO2_TRUST_POLICIES=1, for files you trust")

    res = _cli(tmp_path, "run", "s.yaml", "--out", "out", "--allow-code")
    assert res.returncode == 0 and imported.exists(), res.stderr
    imported.unlink()

    res = _cli(tmp_path, "plot", "out")  # the log names the policy: read, never imported
    assert res.returncode == 0 and "wrote 5 figures" in res.stdout, res.stderr
    assert not imported.exists()

    res = _cli(tmp_path, "run", "s.yaml", "--out", "out2", env_extra={TRUST_ENV: "1"})
    assert res.returncode == 0 and imported.exists(), res.stderr


def test_validate_does_not_run_the_module_a_reference_names(tmp_path):
    """``venv.__main__`` makes a virtual environment when imported; validate checks the form only."""
    _policy_scenario(tmp_path, "venv.__main__:main")
    res = _cli(tmp_path, "validate", "s.yaml", "--quiet")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_reading_a_log_never_imports_its_policy(tmp_path, monkeypatch, capsys, untrusted):
    from twin.io.replay import load_replay

    module = "aero2_trust_probe_policy"
    (tmp_path / f"{module}.py").write_text("def act(obs):\n    return [0.0, 0.0]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    sc = _policy_scenario(tmp_path, f"{module}:act")
    assert main(["run", str(sc), "--out", str(tmp_path / "out"), "--allow-code"]) == 0
    del sys.modules[module]
    os.environ.pop(TRUST_ENV)
    replay = load_replay(tmp_path / "out")  # what render and view load
    assert module not in sys.modules
    assert replay.scenario.controller.policy == f"{module}:act" and replay.sliding_names == ()
    assert replay.log.recording.n == 100


def test_an_sb3_zip_is_unpickled_only_under_the_flag(tmp_path, monkeypatch, capsys, untrusted):
    """A stand-in stable_baselines3 records every load: validate and an untrusted run make none."""
    loads = []

    class PPO:
        @staticmethod
        def load(path, device="cpu"):
            loads.append(path)
            return types.SimpleNamespace(predict=lambda obs, deterministic=True: ([0.0, 0.0], None))

    monkeypatch.setitem(sys.modules, "stable_baselines3", types.SimpleNamespace(PPO=PPO))
    zip_path = tmp_path / "model.zip"
    zip_path.write_bytes(b"PK\x05\x06" + b"\0" * 18)  # any bytes: it must not be opened
    sc = _policy_scenario(tmp_path, str(zip_path))
    assert main(["validate", str(sc), "--quiet"]) == 0
    assert main(["run", str(sc), "--out", str(tmp_path / "out")]) == 2
    assert "an SB3 zip, whose pickled objects run when loaded" in capsys.readouterr().err
    assert loads == [] and not (tmp_path / "out").exists()
    assert main(["run", str(sc), "--out", str(tmp_path / "out"), "--allow-code"]) == 0
    assert loads == [str(zip_path)]


@pytest.mark.parametrize("ref,message", [
    (".evil:act", "expected 'module:function' (Python names separated by dots)"),
    ("plain", "expected 'module:function'"),
    ("os:system; rm", "expected 'module:function'"),
    ("missing.zip", "no saved model at 'missing.zip'"),
])
def test_a_reference_of_the_wrong_form_is_one_line_at_validation(ref, message, tmp_path, capsys):
    sc = _policy_scenario(tmp_path, ref)
    assert main(["validate", str(sc)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "controller.policy" in err and message in err, err


@pytest.mark.parametrize("ref,message", [
    ("nosuchmodule_xyz:f", "cannot import 'nosuchmodule_xyz'"),
    ("math:nosuch", "'math' has no attribute 'nosuch'"),
    ("math:pi", "'math:pi' is not callable"),
    ("numpy:zeros_like", "expected 2 actions (front, back) from an observation of 10"),
    ("numpy:linalg.inv", "calling it on a zero observation of 10 values raised"),
    ("aero2_exits_on_import:act", "importing 'aero2_exits_on_import' raised SystemExit: 0"),
    ("aero2_exits_on_import:exits", "calling it on a zero observation of 10 values raised SystemExit"),
])
def test_a_trusted_policy_that_cannot_act_is_one_line_before_anything_is_made(ref, message, tmp_path, capsys,
                                                                             monkeypatch, untrusted):
    (tmp_path / "aero2_exits_on_import.py").write_text(
        "import sys\n\ndef exits(obs):\n    sys.exit(0)\n\nif __name__ != '__main__' and "
        f"{ref.endswith(':act')!r}:\n    sys.exit(0)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "aero2_exits_on_import", raising=False)
    sc = _policy_scenario(tmp_path, ref)
    assert main(["run", str(sc), "--out", str(tmp_path / "out"), "--allow-code"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"aero2-twin: error: {sc}: controller: policy: ") and message in err
    assert not (tmp_path / "out").exists()


def test_a_policy_that_exits_mid_run_is_a_failed_run_with_its_log(tmp_path):
    (tmp_path / "quitter.py").write_text(textwrap.dedent("""
        import sys
        calls = [0]

        def act(obs):  # the probe, then 50 ticks, then SystemExit(0)
            calls[0] += 1
            if calls[0] > 51:
                sys.exit(0)
            return [0.0, 0.0]
    """))
    _policy_scenario(tmp_path, "quitter:act")
    res = _cli(tmp_path, "run", "s.yaml", "--out", "out", "--allow-code")
    assert res.returncode == 3, res.stderr
    assert "PolicyController raised SystemExit: 0 at t = 0.5000 s" in _last_line(res)
    log = read(tmp_path / "out" / "log.mcap")
    assert log.status == "failed" and log.recording.n == 50


def test_a_policy_raising_keyboard_interrupt_is_a_failure_not_an_interruption(tmp_path, capsys, monkeypatch,
                                                                             untrusted):
    (tmp_path / "aero2_kbd_policy.py").write_text(textwrap.dedent("""
        calls = [0]

        def act(obs):
            calls[0] += 1
            if calls[0] > 21:
                raise KeyboardInterrupt
            return [0.0, 0.0]
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    sc = _policy_scenario(tmp_path, "aero2_kbd_policy:act")
    assert main(["run", str(sc), "--out", str(tmp_path / "out"), "--allow-code"]) == 3
    assert "raised KeyboardInterrupt" in capsys.readouterr().err
    assert read(tmp_path / "out" / "log.mcap").status == "failed"
