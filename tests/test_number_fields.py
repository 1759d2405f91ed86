"""A parameter set refuses a non-finite field, a non-positive inertia and a negative damping, in one line."""

from __future__ import annotations

import math

import pytest

from twin.plant.params import PlantParams


@pytest.mark.parametrize("field,value,message", [
    ("Kpp", math.nan, "Kpp: expected a finite number, got nan"),
    ("Jp", 0.0, "Jp: expected a positive number, got 0.0"),
    ("Rm", -2.0, "Rm: expected a positive number, got -2.0"),
    ("Dp", -1e-4, "Dp: expected a number >= 0, got -0.0001"),
])
def test_a_parameter_set_refuses_a_bad_field_in_one_line(field, value, message):
    with pytest.raises(ValueError, match=f"^{message}$".replace("(", r"\(")):
        PlantParams(**{field: value})
    assert PlantParams(**{field: 1.0}).replace(**{field: 2.0}) == PlantParams(**{field: 2.0})
