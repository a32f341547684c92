"""Exact hold discretisation (stst.discretise): ZOH against scipy, FOH against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from stst.discretise import discretise, foh_matrices
from stst.errors import ParameterError
from stst.table import PAPER_PLANT, continuous_matrices


def random_system(seed: int, n: int = 4, m: int = 2, p: int = 3):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - 2.0 * np.eye(n)
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    return A, B, C, np.zeros((p, m))


SYSTEMS = {
    "random": (*random_system(0), 0.05),
    "table": (*continuous_matrices(PAPER_PLANT, 0.002, 500.0), 1 / 2048),
}


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_zoh_equals_scipy_cont2discrete(name):
    # Reference: scipy.signal.cont2discrete(method="zoh"); both exact → 1e-12 relative.
    A, B, C, D, dt = SYSTEMS[name]
    ad, bd = discretise(A, B, dt, hold="zoh")
    ad_ref, bd_ref, *_ = scipy.signal.cont2discrete((A, B, C, D), dt, method="zoh")
    np.testing.assert_allclose(ad, ad_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ad_ref)))
    np.testing.assert_allclose(bd, bd_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(bd_ref)))


def ramp_closed_form(a, b, x0, u0, slope, t):
    # ẋ = a x + b (u0 + slope·t): x = e^{at} x0 + b [u0 (e^{at}−1)/a + slope ((e^{at}−1)/a² − t/a)]
    em1 = np.expm1(a * t)
    return np.exp(a * t) * x0 + b * (u0 * em1 / a + slope * (em1 / a**2 - t / a))


@pytest.mark.parametrize("a", [-3.0, 0.5])
def test_foh_exact_for_a_ramp_input_of_a_scalar_system(a):
    # Closed form above; FOH is exact for linear u → 1e-12 relative over 200 steps.
    b, x0, u0, slope, dt = 2.0, 0.7, -1.0, 4.0, 0.01
    phi, g0, g1 = discretise([[a]], [[b]], dt, hold="foh")
    t = np.arange(201) * dt
    u = u0 + slope * t
    x = np.empty_like(t)
    x[0] = x0
    for k in range(1, t.size):
        x[k] = phi[0, 0] * x[k - 1] + g0[0, 0] * u[k - 1] + g1[0, 0] * u[k]
    exact = ramp_closed_form(a, b, x0, u0, slope, t)
    assert np.max(np.abs(x - exact)) <= 1e-12 * np.max(np.abs(exact))


def test_foh_of_a_constant_input_is_the_zoh():
    # A constant u is also linear: G0 + G1 must equal the ZOH's Bd, Phi its Ad.
    A, B, *_ = random_system(1)
    ad, bd = discretise(A, B, 0.1)
    phi, g0, g1 = discretise(A, B, 0.1, hold="foh")
    np.testing.assert_allclose(phi, ad, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(g0 + g1, bd, rtol=1e-12, atol=1e-14)


def foh_response(A, B, C, D, dt, u):
    phi, g0, g1 = discretise(A, B, dt, hold="foh")
    x = np.zeros(A.shape[0])
    y = [C @ x + D @ u[0]]
    for k in range(1, u.shape[0]):
        x = phi @ x + g0 @ u[k - 1] + g1 @ u[k]
        y.append(C @ x + D @ u[k])
    return np.array(y)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_foh_input_output_map_equals_scipy_foh(name):
    # scipy's FOH has a transformed state (x − G1 u) but the same map u → y: compare the
    # impulse, step and a random-input response from rest (both exact → 1e-12 relative).
    A, B, C, D, dt = SYSTEMS[name]
    sys_ref = scipy.signal.cont2discrete((A, B, C, D), dt, method="foh")
    n_steps, m = 300, B.shape[1]
    impulse = np.zeros((n_steps, m))
    impulse[1] = 1.0  # from rest: u_0 = 0 is consistent with x_0 = 0
    step = np.ones((n_steps, m))
    step[0] = 0.0
    noise = np.random.default_rng(2).standard_normal((n_steps, m))
    noise[0] = 0.0
    for u in (impulse, step, noise):
        y = foh_response(A, B, C, D, dt, u)
        _, y_ref, _ = scipy.signal.dlsim((*sys_ref[:4], dt), u)
        assert np.max(np.abs(y - y_ref)) <= 1e-12 * np.max(np.abs(y_ref))


def test_foh_matrices_is_the_foh_of_discretise():
    from stst.specimens import foh_matrices as from_specimens

    A, B, *_ = random_system(3)
    assert from_specimens is foh_matrices
    for got, want in zip(foh_matrices(A, B, 0.02), discretise(A, B, 0.02, hold="foh"), strict=True):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize(
    ("A", "B", "dt", "hold", "name"),
    [
        ([[0.0, 1.0]], [[1.0]], 0.1, "zoh", "A"),  # not square
        ([0.0, 1.0], [[1.0]], 0.1, "zoh", "A"),  # 1-D
        ([[math.nan]], [[1.0]], 0.1, "zoh", "A"),
        ([[0.0, 1.0], [0.0, 0.0]], [[1.0]], 0.1, "foh", "B"),  # wrong number of rows
        ([[0.0]], [1.0], 0.1, "zoh", "B"),  # 1-D
        ([[0.0]], [[math.inf]], 0.1, "foh", "B"),
        ([[0.0]], [[1.0]], 0.0, "zoh", "dt"),
        ([[0.0]], [[1.0]], -0.1, "foh", "dt"),
        ([[0.0]], [[1.0]], math.nan, "zoh", "dt"),
        ([[0.0]], [[1.0]], 0.1, "tustin", "hold"),
    ],
)
def test_bad_input_is_named(A, B, dt, hold, name):
    with pytest.raises(ParameterError) as err:
        discretise(A, B, dt, hold=hold)
    assert err.value.name == name
