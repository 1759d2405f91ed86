"""``analyze fwmav --figure N`` refuses, before anything flies, a scenario that cannot give figure N."""

from __future__ import annotations

import pytest
import yaml

import twin.analysis.fwmav_figures as figs
from twin.apps.cli import main
from twin.config.fwmav_scenario import load_fwmav_scenario


def _scenario(tmp_path, duration: float = 10.0, **controller) -> str:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"name": "s", "duration": duration, "plant": {"vehicle": "fwmav"},
                                    "controller": {"law": "pi_observer_smc", **controller}}))
    return str(path)


@pytest.fixture
def nothing_flies(monkeypatch):
    """Any flight of the figures fails the test: the checks come first."""
    def no_flight(*_args, **_kwargs):
        raise AssertionError("a flight started")

    for name in ("fly", "fly_trials"):
        monkeypatch.setattr(figs, name, no_flight)


@pytest.mark.parametrize("figure", ["6", "7", "89"])
@pytest.mark.parametrize("duration", [0.5, 2.0, 3.5])
def test_too_short_a_flight_is_one_line_naming_the_duration(tmp_path, capsys, nothing_flies, figure, duration):
    path = _scenario(tmp_path, duration)
    assert main(["analyze", "fwmav", "--figure", figure, path]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"aero2-twin: error: {path}: duration: expected at least 4 s for figure {figure} (2 s of take-off "
                   f"left out, then 2 s), got {duration:g} s")


@pytest.mark.parametrize("controller", [{"law": "pd"}, {"law": "smc_barrier"}, {"observer": "none"},
                                        {"law": "adaptive_sta", "observer": "none"}])
def test_figure_7_without_an_observer_is_refused(tmp_path, capsys, nothing_flies, controller):
    path = _scenario(tmp_path, **controller)
    assert main(["analyze", "fwmav", "--figure", "7", path]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aero2-twin: error: {path}: controller.observer: expected p or pi for figure 7")
    assert "\n" not in err


@pytest.mark.parametrize("controller, key", [({"law": "pd"}, "controller.law"),
                                             ({"observer": "p"}, "controller.observer")])
def test_figure_5_without_the_proposed_laws_pi_observer_is_refused(tmp_path, capsys, nothing_flies, controller,
                                                                   key):
    path = _scenario(tmp_path, **controller)
    assert main(["analyze", "fwmav", "--figure", "5", path]) == 2
    assert capsys.readouterr().err.strip().startswith(f"aero2-twin: error: {path}: {key}: expected the proposed law")


@pytest.mark.parametrize("figure, name", [("5", "fig5_bandwidth"), ("6", "fig6_observer"), ("7", "fig7_poles"),
                                          ("89", "fig8_flight")])
def test_the_shipped_figure_scenarios_meet_their_preconditions(figure, name):
    assert figs.figure_problem(load_fwmav_scenario(f"scenarios/fwmav_{name}.yaml"), figure) is None


def test_an_observer_with_any_law_may_fly_figure_7_at_the_least_duration(tmp_path):
    sc = load_fwmav_scenario(_scenario(tmp_path, figs.TAKEOFF_S + figs.WINDOW_S, law="smc_barrier", observer="p"))
    assert figs.figure_problem(sc, "7") is None
