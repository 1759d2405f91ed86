"""``aero2-twin run`` for a four-wing MAV scenario (``plant.vehicle: fwmav``) and ``analyze fwmav``.

``run`` flies every trial of the scenario (twin/pipeline/fwmav_flights.py) and writes, into
a staged folder that replaces ``--out`` whole when complete: ``log.mcap`` (the first trial;
``log_<i>.mcap`` for the others), ``metrics.json`` (the status; per trial: RMSE, effort,
largest angles, real-time factor, from t = 2 s, after the take-off) and ``scenario.yaml``;
an interrupted run keeps what flew. ``validate`` prints the resolved scenario. ``compare
FILE`` with a MAV base scenario flies every listed law's trials on ``--workers`` processes
(twin/pipeline/fwmav_compare.py; twin/apps/cli.py runs it and prints
:func:`fwmav_compare_table`). ``analyze fwmav --figure 5|6|7|89 SCENARIO`` checks the
figure's preconditions, then prints its numbers as JSON (twin/analysis/fwmav_figures.py).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from twin.core.errors import ScenarioError
from twin.core.yaml_load import load_yaml

if TYPE_CHECKING:
    from twin.config.fwmav_scenario import FwmavScenario

__all__ = ["load_with_sets", "cmd_run_fwmav", "cmd_validate_fwmav", "fwmav_compare_table", "add_analyze_parser",
           "cmd_analyze_fwmav"]


def load_with_sets(path: str, sets: list[str], seed: int | None) -> FwmavScenario:
    """The scenario with ``--set KEY.PATH=VALUE`` overrides (values parsed as YAML) and ``--seed``."""
    from twin.config.fwmav_scenario import derive, parse_fwmav_scenario  # here: --help builds the parser alone
    from twin.config.scenario import set_value

    sc = parse_fwmav_scenario(load_yaml(path), path)
    changes: dict[str, object] = {}
    for item in sets:
        key, eq, value = item.partition("=")
        if not eq:
            raise ScenarioError(path, item, "--set: expected KEY.PATH=VALUE")
        changes[key] = set_value(value, key, path)
    if seed is not None:
        changes["seed"] = seed
    return derive(sc, changes, source=path) if changes else sc


def cmd_run_fwmav(args):
    """``run`` of a MAV scenario: flies and writes (:func:`twin.pipeline.fwmav_flights.run_fwmav_scenario`),
    prints a line per trial; returns the :class:`~twin.pipeline.fwmav_flights.FwmavRunOutput`."""
    from twin.pipeline.fwmav_flights import log_name, run_fwmav_scenario

    backend = [f"controller.backend={args.backend}"] if getattr(args, "backend", None) else []
    sc = load_with_sets(args.scenario, [*args.sets, *backend], args.seed)
    out_dir = Path(args.out) if args.out else Path("runs") / sc.name
    output = run_fwmav_scenario(sc, out_dir)
    for m in output.metrics["trials"]:
        line = f"{sc.name} trial {m['trial']}: {m['status']}, {m['simulated_s']:.3f} s flown"
        if "rmse_roll_deg" in m:
            line += (f"; rmse roll {m['rmse_roll_deg']:.3f} deg, pitch {m['rmse_pitch_deg']:.3f} deg; effort roll "
                     f"{m['effort_roll']:.3f}, pitch {m['effort_pitch']:.3f}; {m['real_time_factor']:.1f}x real time")
        print(line)
    print(f"{sc.name}: {output.status}")
    logs = ", ".join(log_name(m["trial"]) for m in output.metrics["trials"])
    print(f"wrote {out_dir}/{logs}, metrics.json, scenario.yaml")
    if output.earlier is not None:
        print(output.earlier.note())
    return output


def fwmav_compare_table(spec, summary: dict) -> list[str]:
    """The lines ``compare`` prints for a MAV study: per controller the mean +- std of RMSE and
    effort per axis (``n/a`` for a deviation of one trial) and its finished trials."""
    keys = (("rmse_roll_deg", "RMSE roll deg"), ("rmse_pitch_deg", "RMSE pitch deg"), ("effort_roll", "effort roll"),
            ("effort_pitch", "effort pitch"))
    width = max(len(lb) for lb in summary["controllers"]) + 2
    lines = [f"{spec.name}: {spec.trials} trials per controller, mean +- std",
             " " * width + "".join(f"{name:>20}" for _, name in keys) + "   ok"]
    for label, c in summary["controllers"].items():
        cells = []
        for k, _ in keys:
            m = c["metrics"][k]
            std = "n/a" if m["std"] is None else f"{m['std']:.3f}"
            cells.append("-" if m["mean"] is None else f"{m['mean']:.3f} +- {std}")
        lines.append(f"{label:<{width}}" + "".join(f"{x:>20}" for x in cells) + f"   {c['n_ok']}/{c['n_ok'] + c['n_failed']}")
    return lines


def cmd_validate_fwmav(args) -> int:
    """``validate``: the resolved scenario as YAML (every default filled in), one line with ``--quiet``."""
    sc = load_with_sets(args.scenario, args.sets, None)
    if getattr(args, "quiet", False):
        print(f"{args.scenario}: valid fwmav scenario")
    else:
        print(yaml.safe_dump(sc.model_dump(), sort_keys=False), end="")
    return 0


def add_analyze_parser(sub) -> None:
    fw = sub.add_parser("fwmav", help="the four-wing MAV's Figs. 5-9 (Park, Kim & Suk 2025) as JSON")
    fw.add_argument("--figure", choices=("5", "6", "7", "89"), required=True)
    fw.add_argument("scenario", help="a plant.vehicle: fwmav scenario (scenarios/fwmav_fig*.yaml)")


def cmd_analyze_fwmav(args) -> int:
    from twin.analysis import fwmav_figures as figs

    sc = load_with_sets(args.scenario, [], None)
    if (problem := figs.figure_problem(sc, args.figure)) is not None:  # before anything flies
        raise ScenarioError(args.scenario, *problem)
    if args.figure == "5":
        grid = [20.0, 24.0, 26.0, 28.0, 29.0, 30.0, 32.0, 35.0, 40.0, 50.54]
        points, crossing = figs.fig5_twin_sweep(sc, grid)
        out = {"eq39_critical_rad_s": figs.fig5_prediction(lam=sc.controller.lam[0]), "twin_critical_rad_s": crossing,
               "twin_points": [p.__dict__ for p in points]}
    elif args.figure == "6":
        out = figs.fig6_observers(sc)
    elif args.figure == "7":
        out = figs.fig7_poles(sc)
    else:
        out = figs.fig89_comparison(sc)
    print(json.dumps(out, indent=2, default=float))
    return 0
