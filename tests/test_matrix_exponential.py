"""The numpy matrix exponential agrees with scipy.linalg.expm, and the observers' sampled
matrices with the exact zero-order hold, without importing scipy."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

from controllers.matrix_exponential import expm


def _exact(A: np.ndarray) -> np.ndarray:
    """exp(A) in 40-digit arithmetic (mpmath), rounded to doubles."""
    mpmath = pytest.importorskip("mpmath")
    with mpmath.workdps(40):
        return np.array(mpmath.expm(mpmath.matrix(A.tolist())).tolist(), dtype=float)


@pytest.mark.parametrize("scale", [1e-4, 1e-2, 0.3, 1.0, 3.0, 10.0])
def test_exp_of_random_matrices_is_accurate_to_a_few_ulps_per_unit_of_norm(scale):
    """Error against a 40-digit reference, relative to the largest entry: within
    8 ulps x max(1, ||A||_1)."""
    rng = np.random.default_rng(int(scale * 1e4))
    for _ in range(30):
        n = int(rng.integers(1, 8))
        A = rng.normal(size=(n, n)) * scale
        exact = _exact(A)
        error = np.abs(expm(A) - exact).max() / np.abs(exact).max()
        assert error <= 8 * np.finfo(float).eps * max(1.0, np.abs(A).sum(axis=0).max())


def test_exp_of_a_sampled_observer_is_scipys_to_a_few_ulps():
    from controllers.luenberger import observer_gain
    from twin.plant.params import get_params

    model = get_params("fellag2024").linear_model()
    L = observer_gain(model, [-20.0, -21.0, -22.0, -23.0])
    M = np.zeros((8, 8))
    M[:4, :4], M[:4, 4:6], M[:4, 6:] = model.A - L @ model.C, model.B, L
    np.testing.assert_allclose(expm(M * 1e-3), scipy_expm(M * 1e-3), rtol=0, atol=4e-15)


def test_exp_of_known_matrices():
    np.testing.assert_array_equal(expm(np.zeros((3, 3))), np.eye(3))
    t = 0.7
    rotation = expm(np.array([[0.0, -t], [t, 0.0]]))
    np.testing.assert_allclose(rotation, [[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]], rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(expm(np.array([[-2.0, 1.0], [0.0, -2.0]])),
                               np.exp(-2.0) * np.array([[1.0, 1.0], [0.0, 1.0]]), rtol=1e-15)
    np.testing.assert_allclose(expm(np.array([[50.0]])), [[np.exp(50.0)]], rtol=1e-14)


@pytest.mark.parametrize("bad, message", [(np.ones((2, 3)), "square"), (np.array([[np.nan]]), "NaNs")])
def test_bad_input_is_a_value_error(bad, message):
    with pytest.raises(ValueError, match=message):
        expm(bad)


def test_sampling_an_observer_imports_no_scipy():
    code = ("import sys\nfrom controllers.luenberger import LuenbergerObserver\n"
            "from controllers.linear_model import aero2_linear_model\n"
            "m = aero2_linear_model(Jp=0.0232, Jy=0.0238, Dp=0.002, Dy=0.0019, Ksp=0.0074, Kpp=0.0032, "
            "Kpy=0.0014, Kyp=-0.0032, Kyy=0.0061, Dt=0.1674)\nLuenbergerObserver(m, [-20, -21, -22, -23], 1e-3)\n"
            "print(sorted(k for k in sys.modules if k.startswith('scipy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
