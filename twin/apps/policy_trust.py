"""The trust check every command that runs a scenario's controller makes first: a policy
(``controller.type: policy``) is code, loaded only under ``--allow-code``
(docs/trust.md)."""

from __future__ import annotations

from twin.core.errors import ScenarioError

__all__ = ["prepare_policies"]


def prepare_policies(scenarios, source: str) -> None:
    """Load (and probe) each scenario's policy before anything is made: a one-line
    ScenarioError unless the user trusts code (``--allow-code``) or when it cannot act."""
    from controllers.policy import code_trusted, untrusted_message

    for scenario in scenarios:
        config = scenario.controller
        if not getattr(config, "runs_code", False):
            continue
        if not code_trusted():
            raise ScenarioError(source, "controller.policy", untrusted_message(config.policy))
        params = scenario.plant.resolved_params()
        try:
            config.build(params.linear_model(), scenario.control_period, params.v_max)
        except ValueError as err:
            raise ScenarioError(source, "controller", str(err)) from None
