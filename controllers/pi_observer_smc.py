"""PI observer + barrier-adaptive SMC: the proposed law of Park, Kim & Suk.

* PI observer, eqs. (20)-(21), gains by pole placement on ``A' - L' C'`` (eqs. 40-41):
  :mod:`controllers.pi_observer` (per-axis order 3 on the Aero 2; pole sets nominal
  (-1, -9, -10), fast (-1, -15, -16), very fast (-1, -21, -22), selectable by name).
* Sliding manifold on the estimate, eq. (26): ``s_hat = (xhat_rate - rate_d) + lam (xhat_angle - angle_d)``.
* Control, eq. (42): ``nu_cmd = -M(s_hat) sign(s_hat) + h`` with the two-phase barrier gain
  of eq. (43) (:mod:`controllers.smc_barrier`) and ``h = -B_lower^-1 dhat`` (V) from the
  observer's integral state, which compensates the accumulated estimation error (a
  constant input bias, the dummy mass's mean torque, model error).

The observer is fed with the command (``clip(nu_cmd, -v_max, v_max)``), not with the
(unmodeled) actuator output, so the discontinuous control closes through the ideal
observer loop; the plant enters only through ``Lp (y - C xhat)`` and ``Li``. Replacing the
PI observer by a P observer (``observer: p``) or by the measurements (``observer: none``)
gives the two other configurations of Park, Kim & Suk's Fig. 6.
"""

from __future__ import annotations

from collections.abc import Sequence

from controllers.axis_law import AxisLawController, ObserverKind
from controllers.linear_model import LinearModel
from controllers.smc_barrier import BarrierGains, BarrierSMCAxis

__all__ = ["pi_observer_smc"]


def pi_observer_smc(model: LinearModel, *, pitch: BarrierGains, yaw: BarrierGains,
                    poles: str | Sequence[float] = "fast", observer: ObserverKind = "pi",
                    h_feedback: bool = True, period: float, v_max: float,
                    x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0), voltage_map: str = "full") -> AxisLawController:
    """The proposed law (module docstring) as a :class:`~controllers.axis_law.AxisLawController`."""
    return AxisLawController(model, (BarrierSMCAxis(pitch), BarrierSMCAxis(yaw)), observer=observer,
                             poles=poles, h_feedback=h_feedback and observer == "pi", period=period,
                             v_max=v_max, x0=x0, voltage_map=voltage_map)
