"""The four-wing MAV's MJCF, aerodynamics, trim and linearisation (Park, Kim & Suk 2025, eqs. 1-16)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from twin.plant.fwmav.aero import wrench
from twin.plant.fwmav.linearize import hand_linearization, mjcf_linearization, paper_model
from twin.plant.fwmav.model import FWMAV_SCENE_XML, FWMAV_XML, WINGS, DummyMassSpec, WingPose, build_fwmav_model
from twin.plant.fwmav.params import GRAVITY, NOMINAL, PROVENANCE, FwmavParams, perturbed
from twin.plant.fwmav.physics import AeroForces
from twin.plant.fwmav.trim import euler_from_xmat, hover_trim, trim_quat
from twin.core.callback import control_callback


def _step(model: mujoco.MjModel, data: mujoco.MjData, seconds: float, rng=None) -> None:
    aero = AeroForces(model, NOMINAL)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    with control_callback(aero):
        for _ in range(int(seconds / model.opt.timestep)):
            if rng is not None:
                data.ctrl[:] = rng.uniform(lo, hi)
            mujoco.mj_step(model, data)
            aero.advance(data, model.opt.timestep)


@pytest.mark.parametrize("path", [FWMAV_XML, FWMAV_SCENE_XML], ids=lambda p: p.name)
def test_every_fwmav_xml_loads_and_steps_under_random_inputs_with_its_aerodynamics_without_warnings(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    _step(model, data, 1.0, rng=np.random.default_rng(0))
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))


def test_the_dummy_mass_model_steps_without_warnings_and_weighs_10_g():
    model = build_fwmav_model(dummy_mass=DummyMassSpec())
    data = mujoco.MjData(model)
    _step(model, data, 1.0, rng=np.random.default_rng(1))
    assert all(w.number == 0 for w in data.warning)
    assert model.body("dummy_mass").mass[0] == pytest.approx(0.010)


def test_the_xml_numbers_are_the_nominal_parameter_set():
    xml = mujoco.MjModel.from_xml_path(str(FWMAV_XML))
    built = build_fwmav_model(NOMINAL, scene=False)
    body = xml.body("fwmav")
    assert body.mass[0] == pytest.approx(NOMINAL.mass)
    np.testing.assert_allclose(body.inertia, [NOMINAL.Ix, NOMINAL.Iy, NOMINAL.Iz])
    for name in ("cop", "thrust_front_left", "thrust_rear_left", "thrust_front_right", "thrust_rear_right"):
        np.testing.assert_allclose(xml.site(name).pos, built.site(name).pos, err_msg=name)
    assert built.site("cop").pos[2] == pytest.approx(NOMINAL.l1)
    assert built.site("thrust_front_right").pos.tolist() == pytest.approx([NOMINAL.r0, -NOMINAL.r_y, NOMINAL.l1])


def test_the_vehicle_spans_45_cm_and_its_wings_flap_visibly():
    model = build_fwmav_model()
    tip_y = max(abs(model.geom(n).pos[1]) + model.geom(n).size[0] for n in WINGS)   # the MJCF's rest pose
    assert 2 * tip_y == pytest.approx(NOMINAL.span)
    data = mujoco.MjData(model)
    wings = WingPose(model)
    spans = []
    for phase in (0.0, math.pi):
        wings.set(phase)
        mujoco.mj_forward(model, data)
        spans.append([data.geom(n).xpos.copy() for n in WINGS])
    moved = max(np.linalg.norm(a - b) for a, b in zip(*spans))
    assert moved > 0.03                     # the wing centres sweep several centimetres per stroke


def test_every_parameter_has_a_provenance_row_marked_printed_or_estimated():
    names = " ".join(row[0] for row in PROVENANCE)
    for field in FwmavParams.__dataclass_fields__:
        assert field in names, field
    assert {row[2].split()[0] for row in PROVENANCE} <= {"printed", "estimated"}


def test_hover_trim_carries_the_weight_inside_the_12_13_hz_regime():
    trim = hover_trim(NOMINAL)
    assert 12.0 <= trim.flap_hz <= 13.0
    fx, _, fz, mx, my, _ = wrench(NOMINAL, 0, 0, 0, 0, 0, trim.flap_hz, trim.delta_e, 0.0, 0.0)
    assert math.hypot(fx, fz) == pytest.approx(NOMINAL.mass * GRAVITY, rel=1e-12)   # T^2 + D_x^2 = (m g)^2
    assert -fz == pytest.approx(NOMINAL.mass * GRAVITY * math.cos(trim.pitch_rad), rel=1e-12)
    assert my == pytest.approx(0.0, abs=1e-15) and mx == 0.0
    assert math.degrees(trim.pitch_rad) == pytest.approx(-2.0, abs=0.05)   # the paper: trimmed slightly nose-down


def test_hover_trim_holds_in_the_mjcf():
    model = build_fwmav_model(timestep=0.002)
    data = mujoco.MjData(model)
    trim = hover_trim(NOMINAL)
    data.qpos[:7] = (0, 0, 1, *trim_quat(trim.pitch_rad))
    data.ctrl[:4] = (trim.flap_hz, trim.delta_e, 0.0, 0.0)
    aero = AeroForces(model, NOMINAL, flapping=False)
    with control_callback(aero):
        for _ in range(1000):
            mujoco.mj_step(model, data)
    assert np.max(np.abs(data.qvel)) < 1e-9
    assert np.max(np.abs(data.qpos[:3] - [0, 0, 1])) < 1e-9


@pytest.mark.parametrize("params", [NOMINAL, perturbed(NOMINAL, drag_x=1.2, cop=0.8, moment=1.2)],
                         ids=["nominal", "perturbed"])
def test_the_mjcf_linearisation_matches_eqs_1_16_linearised_by_hand(params):
    mj, hand = mjcf_linearization(params), hand_linearization(params)
    assert np.max(np.abs(mj.A - hand.A)) <= 1e-6 * np.max(np.abs(hand.A))
    assert np.max(np.abs(mj.B - hand.B)) <= 1e-6 * np.max(np.abs(hand.B))
    A6, B6 = paper_model(mj)
    H6, HB6 = paper_model(hand)
    assert np.max(np.abs(A6 - H6)) <= 1e-6 * np.max(np.abs(H6))
    assert np.max(np.abs(B6 - HB6)) <= 1e-6 * np.max(np.abs(HB6))


def test_the_paper_model_has_the_terms_of_eqs_1_16_one_by_one():
    p, trim = NOMINAL, hover_trim(NOMINAL)
    A6, B6 = paper_model(mjcf_linearization(p))
    g0 = GRAVITY * math.cos(trim.pitch_rad)
    expect = {
        (0, 0): -p.b_x0 / p.mass,             # (1), (10): D_x = -b_x0 (u - l1 q)
        (0, 1): p.b_x0 * p.l1 / p.mass,
        (0, 2): -g0,                          # (1): -g sin(theta) about theta0
        (1, 0): p.l1 * p.b_x0 / p.Iy,         # (3), (6): -l1 D_x
        (1, 1): -p.l1 ** 2 * p.b_x0 / p.Iy,
        (2, 1): 1.0,
        (3, 3): -p.b_y0 / p.mass,             # (14)-(15)
        (3, 5): g0,
        (5, 4): 1.0,
    }
    scale = np.max(np.abs(A6))
    for (i, j), value in expect.items():
        assert A6[i, j] == pytest.approx(value, abs=1e-6 * scale), (i, j)
    others = np.ones_like(A6, dtype=bool)
    for ij in expect:
        others[ij] = False
    assert np.max(np.abs(A6[others])) <= 1e-6 * scale
    c = p.moment_freq_neg
    assert B6[1, 0] == pytest.approx(2 * p.moment_slope * (1 + c * (trim.flap_hz - p.hover_hz)) / p.Iy, rel=1e-6)
    assert B6[4, 1] == pytest.approx(2 * p.r_y * p.thrust_slope * p.diff_freq_max_hz / p.Ix, rel=1e-6)   # (16)


def test_euler_angles_round_trip_through_the_mjcf_quaternion():
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, trim_quat(0.1, -0.2, 0.3))
    assert euler_from_xmat(R) == pytest.approx((-0.2, 0.1, 0.3))


def test_the_flapping_wobble_is_seen_by_the_rate_sensor_at_the_flapping_frequency():
    model = build_fwmav_model(timestep=0.002)
    data = mujoco.MjData(model)
    trim = hover_trim(NOMINAL)
    data.qpos[:7] = (0, 0, 1, *trim_quat(trim.pitch_rad))
    data.ctrl[:4] = (trim.flap_hz, trim.delta_e, 0.0, 0.0)
    aero = AeroForces(model, NOMINAL)
    q = []
    with control_callback(aero):
        for _ in range(500):
            mujoco.mj_step(model, data)
            aero.advance(data, 0.002)
            q.append(data.sensor("body_rate").data[1])
    q = np.asarray(q) - np.polyval(np.polyfit(np.arange(500), q, 2), np.arange(500))
    spectrum = np.abs(np.fft.rfft(q))
    freqs = np.fft.rfftfreq(500, 0.002)
    assert abs(freqs[np.argmax(spectrum[1:]) + 1] - trim.flap_hz) <= 1.0


def test_the_perturbation_scales_drag_cop_and_control_moment():
    p = perturbed(NOMINAL, drag_x=1.2, cop=0.8, moment=1.2)
    assert (p.b_x0, p.l1, p.moment_slope, p.r_y) == pytest.approx(
        (1.2 * NOMINAL.b_x0, 0.8 * NOMINAL.l1, 1.2 * NOMINAL.moment_slope, 1.2 * NOMINAL.r_y))
    with pytest.raises(ValueError, match="drag_x"):
        perturbed(NOMINAL, drag_x=-1.0)


def test_the_renderer_shows_the_wings_flapping():
    model = build_fwmav_model()
    data = mujoco.MjData(model)
    data.qpos[:7] = (0, 0, 1, 1, 0, 0, 0)
    wings = WingPose(model)
    frames = []
    with mujoco.Renderer(model, 120, 160) as renderer:
        for phase in (0.0, math.pi):
            wings.set(phase)
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="side")
            frames.append(renderer.render().astype(int))
    changed = np.mean(np.any(frames[0] != frames[1], axis=2))
    assert changed > 0.002          # the wings moved on screen, the body did not


def test_the_docs_provenance_table_is_the_parameter_modules():
    from pathlib import Path

    page = (Path(__file__).resolve().parent.parent / "docs" / "fwmav.md").read_text()
    for name, value, status, reasoning in PROVENANCE:
        assert f"| {name} | {value} | {status} | {reasoning} |" in page, name
