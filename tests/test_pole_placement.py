"""The numpy pole placement gives scipy.signal.place_poles's gains: equal to the last bit on the
twin's observers, equal on single-input systems, the requested eigenvalues on any controllable pair."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy.signal import place_poles

from controllers.pi_observer import POLE_SETS
from controllers.pi_observer_mimo import PAPER_POLE_SETS, set_poles
from controllers.pole_placement import place_real_poles
from twin.plant.params import PARAMETER_SETS, get_params

LUENBERGER_POLES = ([-20.0, -21.0, -22.0, -23.0], [-5.0, -6.0, -7.0, -8.0], [-10.0, -10.0, -12.0, -12.0],
                    [-1.0, -2.0, -3.0, -4.0])


def _twin_designs():
    """(A, B, poles) of every observer design the twin makes: the Luenberger observer of each
    parameter set (dual pair, 2 outputs), the per-axis PI and P observers, an order-4 PI
    observer with two outputs (the paper's sets, one pole repeated), and the MAV's pitch and
    roll observers of its hover linearisation."""
    for name in PARAMETER_SETS:
        model = get_params(name).linear_model()
        for poles in LUENBERGER_POLES:
            yield model.A.T, model.C.T, poles
        for row in (2, 3):
            a0, a1 = model.A[row, row - 2], model.A[row, row]
            for poles in POLE_SETS.values():
                A = np.array([[0.0, 1.0, 0.0], [a0, a1, 1.0], [0.0, 0.0, 0.0]])
                C = np.array([[1.0, 0.0, 0.0]])
                yield A.T, C.T, poles
                yield A[:2, :2].T, C[:, :2].T, poles[1:]
    A = np.array([[-0.1, 0.0, -9.81], [0.2, -1.5, 0.0], [0.0, 1.0, 0.0]])
    B = np.array([[0.0], [12.0], [0.0]])
    C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    Ap = np.block([[A, B], [np.zeros((1, 4))]])
    Cp = np.hstack([C, np.zeros((2, 1))])
    for poles in PAPER_POLE_SETS.values():
        yield Ap.T, Cp.T, poles
    from twin.sim.fwmav_run import design_model

    for axis in design_model():
        n, outputs = axis.A.shape[0], axis.C.shape[0]
        Ap = np.block([[axis.A, axis.B], [np.zeros((1, n + 1))]])
        Cp = np.hstack([axis.C, np.zeros((outputs, 1))])
        for name in PAPER_POLE_SETS:
            yield Ap.T, Cp.T, set_poles(name, n, integral=True)
            yield axis.A.T, axis.C.T, set_poles(name, n, integral=False)


def _random_pairs(seed: int, inputs: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n = int(rng.integers(max(2, inputs + 1), 7))
        yield rng.normal(size=(n, n)), rng.normal(size=(n, inputs)), -np.sort(rng.uniform(0.5, 10.0, size=n))


def test_the_gains_of_the_twins_observers_equal_scipys_to_the_last_bit():
    designs = list(_twin_designs())
    assert len(designs) > 50
    for A, B, poles in designs:
        np.testing.assert_array_equal(place_real_poles(A, B, poles), place_poles(A, B, poles).gain_matrix)


def test_a_single_input_gain_is_scipys():
    for A, B, poles in _random_pairs(1, 1, 100):
        np.testing.assert_allclose(place_real_poles(A, B, poles), place_poles(A, B, poles).gain_matrix,
                                   rtol=1e-9, atol=1e-9 * np.abs(place_poles(A, B, poles).gain_matrix).max())


@pytest.mark.parametrize("inputs", [2, 3])
def test_a_multi_input_gain_places_the_requested_eigenvalues_as_closely_as_scipys(inputs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a few random pairs do not converge in 30 sweeps, in both
        for A, B, poles in _random_pairs(inputs, inputs, 100):
            ours = np.sort(np.linalg.eigvals(A - B @ place_real_poles(A, B, poles)).real)
            theirs = np.sort(np.linalg.eigvals(A - B @ place_poles(A, B, poles).gain_matrix).real)
            scale = np.abs(poles).max()
            err_ours = np.abs(ours - np.sort(poles)).max() / scale
            err_theirs = np.abs(theirs - np.sort(poles)).max() / scale
            assert err_ours < max(1e-6, 10 * err_theirs)


def test_a_full_rank_input_matrix_gives_the_least_squares_gain():
    A = np.array([[0.0, 1.0], [-2.0, -0.5]])
    B = np.eye(2)
    K = place_real_poles(A, B, [-3.0, -4.0])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - B @ K).real), [-4.0, -3.0], rtol=1e-12)
    np.testing.assert_array_equal(K, place_poles(A, B, [-3.0, -4.0]).gain_matrix)


@pytest.mark.parametrize("poles, message", [
    ([-20.0, -20.0, -20.0, -20.0], "repeated more than rank"),
    ([-20.0, -21.0, -22.0], "expected 4 poles"),
    ([-np.inf, -21.0, -22.0, -23.0], "infs or NaNs"),
])
def test_poles_that_cannot_be_placed_are_a_value_error(poles, message):
    model = get_params("fellag2024").linear_model()
    with pytest.raises(ValueError, match=message):
        place_real_poles(model.A.T, model.C.T, poles)


def test_an_uncontrollable_pair_is_a_value_error():
    A = np.diag([-1.0, -2.0, -3.0])
    B = np.array([[1.0], [1.0], [0.0]])  # the third state is out of reach
    with pytest.raises(ValueError, match="can't be placed"):
        place_real_poles(A, B, [-4.0, -5.0, -6.0])


def test_designing_an_observer_imports_no_scipy_signal():
    code = ("import sys\nfrom controllers.luenberger import observer_gain\n"
            "from controllers.linear_model import aero2_linear_model\n"
            "m = aero2_linear_model(Jp=0.0232, Jy=0.0238, Dp=0.002, Dy=0.0019, Ksp=0.0074, Kpp=0.0032, "
            "Kpy=0.0014, Kyp=-0.0032, Kyy=0.0061, Dt=0.1674)\nobserver_gain(m, [-20, -21, -22, -23])\n"
            "print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
