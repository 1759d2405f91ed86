"""``aero2-twin run`` / ``validate`` on a ``plant.vehicle: fwmav`` scenario: outputs, log, bad input."""

from __future__ import annotations

import json

from mcap.reader import make_reader

from twin.apps.cli import main

HOVER = "scenarios/fwmav_hover.yaml"


def test_run_writes_the_log_metrics_and_scenario_of_a_fwmav_flight(tmp_path, capsys):
    out = tmp_path / "hover"
    assert main(["run", HOVER, "--out", str(out), "--set", "duration=1.0"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".aero2-twin.json", "log.mcap", "metrics.json", "scenario.yaml"]
    metrics = json.loads((out / "metrics.json").read_text())["trials"][0]
    assert metrics["rmse_pitch_deg"] < 1.0
    with open(out / "log.mcap", "rb") as stream:
        summary = make_reader(stream).get_summary()
    counts = {c.topic: summary.statistics.channel_message_counts[i] for i, c in summary.channels.items()}
    assert counts == {t: 500 for t in ("/fwmav/state", "/fwmav/estimate", "/fwmav/reference", "/fwmav/control",
                                      "/fwmav/controller")}
    assert "wrote" in capsys.readouterr().out


def test_a_bad_override_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "bad"
    assert main(["run", HOVER, "--out", str(out), "--set", "controller.poles=slow"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aero2-twin: error: {HOVER}: controller.poles:") and "\n" not in err
    assert not out.exists()


def test_validate_resolves_a_fwmav_scenario(capsys):
    assert main(["validate", HOVER]) == 0
    assert "vehicle: fwmav" in capsys.readouterr().out


def test_set_values_parse_as_for_the_aero2(capsys):
    """A number without a dot (a string to YAML 1.1) is the number; a value that is no YAML is one line."""
    assert main(["validate", HOVER, "--set", "duration=2e0"]) == 0
    assert "\nduration: 2.0\n" in capsys.readouterr().out
    assert main(["validate", HOVER, "--set", "name=[unclosed"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aero2-twin: error: {HOVER}: name: cannot parse the value") and "\n" not in err
