"""Measured experiments in: CSV, QUARC .mat, twin MCAP; bad files are one line each."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.io

from twin.core.errors import ScenarioError
from twin.io.measured import parse_columns, read_measurement

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


def _csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def _good_rows(n=50):
    t = np.arange(n) * 0.002
    return [(ti, 10.0 if ti > 0.02 else 0.0, 0.0, 0.01 * ti, -0.02 * ti) for ti in t]


def test_csv_with_the_standard_columns_reads_the_measured_channels_only(tmp_path):
    m = read_measurement(_csv(tmp_path / "a.csv", ["t", "front_V", "back_V", "pitch", "yaw"], _good_rows()))
    assert sorted(m.channels) == ["pitch", "yaw"]
    assert m.t[0] == 0.0 and m.front_V.max() == 10.0 and len(m.t) == 50


def test_csv_columns_mapping_and_degrees(tmp_path):
    rows = [(r[0] + 5.0, r[1], r[2], math.degrees(r[3]), 3.0) for r in _good_rows()]
    path = _csv(tmp_path / "b.csv", ["time", "vp", "vy", "theta_deg", "speed"], rows)
    m = read_measurement(path, columns=parse_columns("t=time,front_V=vp,back_V=vy,pitch=theta_deg,front_speed=speed"),
                         angle_unit="deg")
    assert m.t[0] == 0.0  # time shifted to start at 0
    np.testing.assert_allclose(m.channels["pitch"], [r[3] for r in _good_rows()], atol=1e-12)
    assert m.channels["front_speed"][0] == 3.0  # a speed is rad/s whatever the angle unit


def test_quarc_to_file_mat_one_matrix_row_zero_time(tmp_path):
    rows = np.array(_good_rows()).T  # rows: t, front_V, back_V, pitch, yaw
    scipy.io.savemat(tmp_path / "data.mat", {"aero": rows})
    m = read_measurement(tmp_path / "data.mat")
    np.testing.assert_array_equal(m.channels["yaw"], rows[4])
    scipy.io.savemat(tmp_path / "swap.mat", {"aero": rows[[0, 1, 2, 4, 3]]})
    m2 = read_measurement(tmp_path / "swap.mat", columns={"pitch": "4", "yaw": "3"})
    np.testing.assert_array_equal(m2.channels["pitch"], rows[3])


def test_twin_mcap_log_reads_volts_encoder_angles_and_rotor_speeds(tmp_path):
    from twin.config.scenario import load_scenario
    from twin.pipeline.run import run_scenario

    sc = load_scenario(ROOT / "scenarios" / "rig_pitch_pulse.yaml", sets=["duration=3.0"])
    run_scenario(sc, tmp_path / "run")
    m = read_measurement(tmp_path / "run")
    assert sorted(m.channels) == ["back_speed", "front_speed", "pitch", "yaw"]
    assert m.front_V.max() == 10.0 and len(m.t) == 1500


BAD = {
    "missing_column": (["t", "front_V", "pitch"], [(0, 0, 0), (0.1, 0, 0)], "back_V: required column is missing"),
    "time_not_increasing": (["t", "front_V", "back_V", "pitch"], [(0, 0, 0, 0), (0.1, 0, 0, 0), (0.1, 0, 0, 0)],
                            "t: expected strictly increasing times"),
    "nan": (["t", "front_V", "back_V", "pitch"], [(0, 0, 0, 0), (0.1, 0, 0, "nan")], "pitch: expected finite numbers"),
    "header_only": (["t", "front_V", "back_V", "pitch"], [], "header but no samples"),
    "degrees_as_radians": (["t", "front_V", "back_V", "pitch"], [(0, 0, 0, 0), (0.1, 5, 0, 30.0)],
                           "pitch: expected radians, got |pitch| up to 30 (degrees? pass --angle-unit deg)"),
    "millivolts": (["t", "front_V", "back_V", "pitch"], [(0, 0, 0, 0), (0.1, 10000, 0, 0.1)],
                   "front_V: expected volts (the rig's range is +-24 V)"),
    "milliseconds": (["t", "front_V", "back_V", "pitch"], [(2.0 * k, 0, 0, 0) for k in range(3000)],
                     "t: expected seconds, got samples 2 apart over 5998 (milliseconds?)"),
    "no_channel": (["t", "front_V", "back_V"], [(0, 0, 0), (0.1, 1, 0)], "expected at least one measured channel"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_csv_files_are_one_line_errors_from_the_reader_and_the_cli(tmp_path, case):
    header, rows, expected = BAD[case]
    path = _csv(tmp_path / f"{case}.csv", header, rows)
    with pytest.raises(ScenarioError, match=__import__("re").escape(expected)):
        read_measurement(path)
    proc = subprocess.run([sys.executable, "-m", "twin", "replay", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=ROOT, env={**__import__("os").environ,
                                                                        "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and str(path) in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()  # no half-written output


def test_empty_file_and_wrong_suffix_and_bad_mat(tmp_path):
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ScenarioError, match="the file is empty"):
        read_measurement(tmp_path / "empty.csv")
    (tmp_path / "x.txt").write_text("t\n")
    with pytest.raises(ScenarioError, match="expected a .csv, .mat or .mcap file"):
        read_measurement(tmp_path / "x.txt")
    scipy.io.savemat(tmp_path / "two.mat", {"a": np.zeros((5, 3)), "b": np.zeros((5, 3))})
    with pytest.raises(ScenarioError, match="expected one numeric matrix"):
        read_measurement(tmp_path / "two.mat")
    scipy.io.savemat(tmp_path / "short.mat", {"a": np.zeros((2, 10))})
    with pytest.raises(ScenarioError, match="expected rows back_V=2"):
        read_measurement(tmp_path / "short.mat")
    with pytest.raises(ScenarioError, match="expected NAME=COLUMN"):
        parse_columns("pitch")
    with pytest.raises(ScenarioError, match="expected one of t, front_V"):
        parse_columns("roll=x")


def test_a_fifo_a_device_or_a_folder_is_refused_in_one_line_without_blocking(tmp_path):
    import os

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    for path, kind in ((fifo, "a FIFO"), ("/dev/zero", "a character device"), (tmp_path, "a folder")):
        with pytest.raises(ScenarioError, match=f"{kind}.*, not a file"):
            read_measurement(path)
