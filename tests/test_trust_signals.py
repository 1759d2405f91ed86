"""No run lost, one line and the right exit status: signals, pipes, full disks, closed streams, the viewer.

Real ``python -m twin`` processes: every terminating signal that can be caught keeps what
ran with status 128 + N; a closed pipe on stdout is quiet (141); ``>/dev/full`` and a
full disk name the path and "no space"; a closed stderr changes nothing but the missing
line; a host the viewer cannot bind is refused within seconds, a non-loopback one warns,
and the viewer ends with 143 on SIGTERM. Environments follow the Gymnasium contract."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from conftest import ROOT, small_scenario
from test_signals import _finish, _simulating, _staging, _start, _wait_for
from twin.apps.cli import main
from twin.io.log import read

OTHER_SIGNALS = [signal.SIGHUP, signal.SIGUSR1, signal.SIGUSR2, signal.SIGALRM, signal.SIGXCPU, signal.SIGPIPE]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


@pytest.mark.parametrize("signum", OTHER_SIGNALS, ids=lambda s: s.name)
def test_every_terminating_signal_keeps_a_readable_log_with_its_own_status(tmp_path, signum):
    out = tmp_path / "out"
    proc = _start(tmp_path, out, duration=600.0)
    _wait_for(lambda: _simulating(proc), proc, "the progress line")
    proc.send_signal(signum)
    err = _finish(proc, signum)  # exit 128 + signum, one error line, no traceback
    assert f"interrupted by {signum.name} at t = " in err
    log = read(out / "log.mcap")
    assert log.status == json.loads((out / "metrics.json").read_text())["status"] == "interrupted"
    assert 0 < log.recording.n < 60000 and not _staging(out)


def _scenario(tmp_path: Path) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(small_scenario(duration=1.0)))
    return path


def test_a_closed_pipe_on_stdout_is_quiet_and_the_run_is_kept(tmp_path):
    _scenario(tmp_path)
    for args in (["validate", "s.yaml"], ["run", "s.yaml", "--out", "out"]):
        proc = subprocess.Popen([sys.executable, "-m", "twin", *args], cwd=tmp_path, env=ENV,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        proc.stdout.readline()  # as `| head -1`: one line, then the reader is gone
        proc.stdout.close()
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=300) in (0, 141), err
        assert "aero2-twin: error" not in err and "Traceback" not in err and "Exception" not in err, err
    assert read(tmp_path / "out" / "log.mcap").status == "ok"


def test_a_full_stdout_is_one_line_naming_stdout(tmp_path):
    _scenario(tmp_path)
    with open("/dev/full", "w") as full:
        res = subprocess.run([sys.executable, "-m", "twin", "validate", "s.yaml"], cwd=tmp_path, env=ENV,
                             stdout=full, stderr=subprocess.PIPE, text=True, timeout=300)
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines() == [
        "aero2-twin: error: stdout: cannot write the command's output (no space left on the device)"]


def test_a_closed_stderr_keeps_the_exit_status_and_prints_nothing_on_stdout(tmp_path):
    res = subprocess.run(f"'{sys.executable}' -m twin validate nowhere.yaml 2>&-", shell=True, cwd=tmp_path,
                         env=ENV, capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and res.stdout == ""


def test_a_full_disk_while_writing_names_the_file_and_no_space(tmp_path, capsys, monkeypatch):
    from twin.core import files

    real_fsync = os.fsync

    def full(fd):
        if os.readlink(f"/proc/self/fd/{fd}").endswith("metrics.json.partial"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(files.os, "fsync", full)
    sc = _scenario(tmp_path)
    assert main(["run", str(sc), "--out", str(tmp_path / "out")]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("aero2-twin: error: ")
    assert "metrics.json: cannot write it (no space left on the device)" in line
    assert not (tmp_path / "out").exists() and not [p for p in tmp_path.iterdir() if ".partial" in p.name]


@pytest.mark.parametrize("host,expected", [
    ("999.1.1.1", "expected an IP address of this machine or a host name"),
    ("10.255.255.1", "cannot listen on 10.255.255.1"),
    ("no-such-host.invalid", "the name does not resolve"),
    ("", "expected an IP address of this machine or a host name"),
])
def test_a_host_the_viewer_cannot_bind_is_refused_in_about_a_second(host, expected, tmp_path, capsys):
    from twin.apps.viewer_server import check_host

    with pytest.raises(ValueError, match=expected):
        check_host(host)
    assert main(["view", str(tmp_path / "nowhere"), "--host", host]) == 2
    assert f"--host: {host!r}: " in capsys.readouterr().err


def test_the_viewer_warns_beyond_loopback_and_exits_143_on_sigterm(tmp_path):
    sc = _scenario(tmp_path)
    assert subprocess.run([sys.executable, "-m", "twin", "run", str(sc), "--out", "out"], cwd=tmp_path, env=ENV,
                          capture_output=True, timeout=300).returncode == 0
    proc = subprocess.Popen([sys.executable, "-m", "twin", "view", "out", "--host", "0.0.0.0", "--port", "8791"],
                            cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = []  # viser's banner, then "aero2-twin view: 1 run(s) at http://... (Ctrl-C to stop)"
        while not any("Ctrl-C to stop" in ln for ln in lines) and len(lines) < 50 and proc.poll() is None:
            lines.append(proc.stdout.readline())
        assert any("Ctrl-C to stop" in ln for ln in lines), (lines, proc.poll())
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 143
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = proc.stderr.read()
    assert "aero2-twin: warning: the viewer listens on 0.0.0.0 (every network interface)" in err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "aero2-twin: error: interrupted by SIGTERM"


def test_a_step_after_truncation_or_before_reset_raises_reset_needed():
    from twin.envs import Aero2Env

    env = Aero2Env("hold")
    with pytest.raises(gym.error.ResetNeeded, match="no episode yet"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    for _ in range(env.env_spec.n_steps - 1):
        assert not env.step(np.zeros(2))[3]
    assert env.step(np.zeros(2))[3]  # truncated
    with pytest.raises(gym.error.ResetNeeded, match=f"truncated at step {env.env_spec.n_steps}"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    env.step(np.zeros(2))


BAD_ACTIONS = {"NaN": ([np.nan, 0.0], "expected finite numbers"), "inf": ([np.inf, 0.0], "expected finite numbers"),
               "complex": (np.array([0.5 + 1j, 0.0]), "got complex numbers"),
               "text": (["a", "b"], "expected real numbers"), "three values": ([0.1, 0.2, 0.3], "got shape \\(3,\\)")}


@pytest.mark.parametrize("case", sorted(BAD_ACTIONS))
def test_a_bad_action_is_refused_before_it_touches_the_state(case):
    from twin.envs import Aero2Env

    action, message = BAD_ACTIONS[case]
    env = Aero2Env("hold")
    env.reset(seed=0)
    env.step(np.array([0.3, -0.2]))
    before = (env.data.qpos.copy(), env.data.qvel.copy(), env.data.ctrl.copy(), env.io.k.copy(), env.data.time)
    with pytest.raises(ValueError, match=message):
        env.step(action)
    after = (env.data.qpos, env.data.qvel, env.data.ctrl, env.io.k, env.data.time)
    assert all(np.array_equal(a, b) for a, b in zip(before, after))
    env.step(np.zeros(2))  # the episode goes on from where it was


@pytest.mark.parametrize("case", ["NaN", "complex"])
def test_a_vector_env_refuses_a_bad_action_before_any_sub_env_steps(case):
    from twin.envs import Aero2VectorEnv

    action, message = BAD_ACTIONS[case]
    vec = Aero2VectorEnv(2, "hold")
    vec.reset(seed=0)
    k = vec.io.k.copy()
    with pytest.raises(ValueError, match=message):
        vec.step(np.stack([np.asarray(action), np.zeros(2)]))
    assert np.array_equal(vec.io.k, k)
