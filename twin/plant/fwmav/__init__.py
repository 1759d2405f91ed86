"""The four-wing flapping-wing MAV of Park, Kim & Suk (2025): parameters, MJCF, cycle-averaged
aerodynamics (eqs. 1-16), actuators, onboard estimate, hover trim, linearisation and the
attitude and outer-loop control glue over the shared laws of ``controllers/``.

Modules: :mod:`~twin.plant.fwmav.params` (the parameter set and its provenance),
:mod:`~twin.plant.fwmav.aero` (eqs. 4-16), :mod:`~twin.plant.fwmav.model` (the MJCF and its
visual wings), :mod:`~twin.plant.fwmav.physics` (the forces in MuJoCo),
:mod:`~twin.plant.fwmav.trim`, :mod:`~twin.plant.fwmav.linearize`,
:mod:`~twin.plant.fwmav.actuators`, :mod:`~twin.plant.fwmav.estimate`,
:mod:`~twin.plant.fwmav.control`.
"""

from twin.plant.fwmav.params import NOMINAL, PROVENANCE, FwmavParams, perturbed
from twin.plant.fwmav.trim import HoverTrim, hover_trim

__all__ = ["FwmavParams", "NOMINAL", "PROVENANCE", "perturbed", "HoverTrim", "hover_trim"]
