"""Evaluate a policy (or any law) on an environment's task with the twin's own metrics.

An evaluation runs the task's scenario through the twin's runtime (twin/sim/runtime.py)
with the controller section replaced: ``{"type": "policy", "policy": ...}`` for a learned
policy (:mod:`controllers.policy`), the task's classical baseline, or any law. Trial i uses
scenario seed ``seed + i`` (noise, dummy mass azimuth, ``plant.uncertainty`` draw) and, for
tasks with a random initial attitude (``recover``), an attitude drawn from
``default_rng([seed, i])`` within the task's ranges; every controller gets the same trials.
Each trial returns the metrics dictionary of ``aero2-twin run`` (twin/analysis/metrics.py:
``rmse_deg``, ``control_effort``, ``saturation_fraction``, ``chattering``...), so learned and
classical controllers compare on one footing; the same policy also runs in ``compare`` files
(``controllers: {ppo: {type: policy, policy: model.zip, rate: 100}}``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from twin.config.scenario import Scenario, parse_scenario
from twin.envs.spec import EnvSpec
from twin.pipeline.run import run_scenario

__all__ = ["trial_scenarios", "evaluate", "evaluate_policy", "policy_controller", "summarize"]


def policy_controller(spec: EnvSpec, policy: str, *, algorithm: str = "PPO") -> dict[str, Any]:
    """The scenario controller section that runs ``policy`` at the environment's control period."""
    return {"type": "policy", "policy": policy, "algorithm": algorithm, "rate": 1.0 / spec.period,
            "observer": spec.observer, "observer_poles": list(spec.observer_poles)}


def trial_scenarios(spec: EnvSpec, controller: dict[str, Any], *, trials: int = 1, seed: int = 0) -> list[Scenario]:
    """The ``trials`` scenarios of an evaluation (module docstring), validated."""
    base = spec.scenario.model_dump(mode="json")
    base.pop("log", None)  # its rate follows the controller's
    out = []
    for i in range(trials):
        raw = {**base, "seed": seed + i, "controller": dict(controller)}
        if spec.initial.active:
            r = spec.initial
            u = np.random.default_rng([seed, i]).uniform(-1.0, 1.0, size=4)
            ini = dict(raw["plant"]["initial"])
            for key, half, x in zip(("pitch_deg", "yaw_deg", "pitch_rate_deg_s", "yaw_rate_deg_s"),
                                    (r.pitch_deg, r.yaw_deg, r.pitch_rate_deg_s, r.yaw_rate_deg_s), u):
                ini[key] = ini[key] + half * float(x)
            raw["plant"] = {**raw["plant"], "initial": ini}
        out.append(parse_scenario(raw, f"<{spec.name} trial {i}>"))
    return out


def evaluate(spec: EnvSpec, controller: dict[str, Any], *, trials: int = 1, seed: int = 0) -> list[dict]:
    """Run ``controller`` on the task's trials; the metrics dictionary of each."""
    return [run_scenario(sc).metrics for sc in trial_scenarios(spec, controller, trials=trials, seed=seed)]


def evaluate_policy(policy: str, spec: EnvSpec, *, trials: int = 1, seed: int = 0,
                    algorithm: str = "PPO") -> list[dict]:
    """:func:`evaluate` for a policy ("module:function" or an SB3 .zip)."""
    return evaluate(spec, policy_controller(spec, policy, algorithm=algorithm), trials=trials, seed=seed)


def summarize(metrics: list[dict]) -> dict[str, float]:
    """Means over trials of the figures a comparison table shows (deg, V, fractions)."""
    keys = (("rmse_deg", "pitch"), ("rmse_deg", "yaw"), ("max_abs_error_deg", "pitch"),
            ("max_abs_error_deg", "yaw"), ("control_effort", "front"), ("control_effort", "back"),
            ("control_effort_pooled", None), ("saturation_fraction", "front"),
            ("saturation_fraction", "back"), ("chattering", "front"), ("chattering", "back"))
    out = {}
    for group, name in keys:
        vals = [m[group] if name is None else m[group][name] for m in metrics if m.get("status") == "ok"]
        vals = [v for v in vals if v is not None and math.isfinite(v)]
        out[group if name is None else f"{group}.{name}"] = float(np.mean(vals)) if vals else float("nan")
    out["trials_ok"] = sum(m.get("status") == "ok" for m in metrics)
    return out
