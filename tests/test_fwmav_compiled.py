"""The compiled flight of the four-wing MAV equals the Python path's bit for bit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from twin.config.fwmav_scenario import derive, load_fwmav_scenario
from twin.core.callback import control_callback
from twin.plant.fwmav import actuators, aero, control, trim
from twin.plant.fwmav.model import build_fwmav_model
from twin.sim import fwmav_compiled
from twin.sim.fwmav_run import Flight, design_model, fly

HOVER = "scenarios/fwmav_hover.yaml"
WAYPOINTS = [{"t": 0.0, "position": [0.0, 0.0, 1.0], "heading_deg": 0.0},
             {"t": 0.6, "position": [0.3, -0.2, 1.1], "heading_deg": 200.0}]
CASES = {
    "pi observer, noise, latency, waypoints with a heading": {
        "controller.law": "pi_observer_smc", "plant.estimate.latency_s": 0.006, "waypoints": WAYPOINTS},
    "p observer, random perturbation, dummy mass": {
        "controller.law": "smc_barrier", "controller.observer": "p", "plant.perturbation.random": True,
        "plant.dummy_mass.enabled": True},
    "adaptive sta without observer, no notch, no flapping": {
        "controller.law": "adaptive_sta", "plant.actuators.notch": False, "plant.flapping": False},
    "pd, no noise, outer loop at every tick": {
        "controller.law": "pd", "plant.estimate.angle_noise_deg": 0.0, "plant.estimate.rate_noise_deg_s": 0.0,
        "controller.outer_rate_hz": 500.0},
}


@pytest.fixture(scope="module")
def designs():
    return design_model()


@pytest.mark.parametrize("case", list(CASES))
def test_the_compiled_flight_equals_the_python_flight_bit_for_bit(designs, case):
    sc = derive(load_fwmav_scenario(HOVER), {"duration": 1.5, **CASES[case]})
    py = fly(sc, designs=designs)
    cc = fly(derive(sc, {"controller.backend": "compiled"}), designs=designs)
    assert py.columns == cc.columns and py.data.shape == cc.data.shape == (750, len(py.columns))
    assert not np.isnan(cc.data).any()                       # every row was written by the callback
    assert np.ptp(cc["pos.z"]) > 0.05 and np.ptp(cc["nu.e"]) > 0.0   # it flew and the law acted
    assert py.factors == cc.factors
    np.testing.assert_array_equal(cc.data, py.data)


def test_a_compiled_flight_runs_whole_not_tick_by_tick(designs):
    flight = Flight(derive(load_fwmav_scenario(HOVER), {"duration": 0.1}), designs=designs, backend="compiled")
    with pytest.raises(ValueError, match="runs whole"):
        flight.tick()
    with pytest.raises(ValueError, match="backend"):
        Flight(load_fwmav_scenario(HOVER), designs=designs, backend="cuda")


def test_the_callback_leaves_a_model_without_its_userdata_alone():
    model = build_fwmav_model()
    data = mujoco.MjData(model)
    with control_callback(fwmav_compiled.callback_pointer()):
        mujoco.mj_step(model, data, 3)
    assert not data.qfrc_applied.any()


def test_the_callback_compiles_the_plant_and_law_functions_of_the_python_path():
    shared = {fwmav_compiled.wrench: aero.wrench, fwmav_compiled.flap_wrench: aero.flap_wrench,
              fwmav_compiled.advance_phase: aero.advance_phase, fwmav_compiled.servo_step: actuators.servo_step,
              fwmav_compiled.lag_step: actuators.lag_step, fwmav_compiled.delay_step: actuators.delay_step,
              fwmav_compiled.notch_step: actuators.notch_step, fwmav_compiled.axis_update: control.axis_update,
              fwmav_compiled.outer_update: control.outer_update, fwmav_compiled.euler_angles: trim.euler_angles}
    for dispatcher, plain in shared.items():
        assert dispatcher.py_func.__code__ is plain.__code__, plain.__name__
