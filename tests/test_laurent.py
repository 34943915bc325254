"""laurent_coefficients: the exact Laurent expansion of T = G_o G_i^{-1} (paper 1, eqs. 8 and 12)."""

from __future__ import annotations

import control
import numpy as np
import pytest

import aerofdi as af
from aerofdi.errors import ConfigurationError, IllConditionedWarning, InputValueError, ShapeError
from test_transmissibility_systems import (
    INPUTS,
    OUTPUTS,
    improper,
    minimum_phase,
    nonminimum_phase,
    unit_circle,
    with_input_zeros,
)


def transmissibility_at(system, z: complex) -> np.ndarray:
    """T(z) = G_o(z) G_i(z)^{-1}, straight from the resolvent (independent of the module)."""
    A, B, C, D = system
    G = C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D
    return G[OUTPUTS] @ np.linalg.inv(G[INPUTS])


def laurent_sum(H: np.ndarray, d: int, z: complex) -> np.ndarray:
    lags = np.arange(-d, H.shape[0] - d)
    return np.tensordot(z ** (-lags.astype(float)), H, axes=1)


def test_first_order_closed_form():
    # G_i = (z + 0.5)/(z - 0.5), G_o = 1/(z - 0.5): T = 1/(z + 0.5) = sum_{j>=1} (-0.5)^(j-1) z^-j.
    A, B = np.array([[0.5]]), np.array([[1.0]])
    C, D = np.array([[1.0], [1.0]]), np.array([[1.0], [0.0]])
    H = af.laurent_coefficients((A, B, C, D), [0], [1], r=30, d=5)
    expected = np.zeros(36)
    expected[5 + 1 :] = (-0.5) ** np.arange(30)
    np.testing.assert_allclose(H[:, 0, 0], expected, atol=1e-14)


def test_minimum_phase_equals_markov_parameters_of_the_inverse_series():
    # D_i invertible: T = (A - B D_i^-1 C_i, B D_i^-1, C_o - D_o D_i^-1 C_i, D_o D_i^-1), stable here.
    system = minimum_phase()
    A, B, C, D = system
    Ci, Di, Co, Do = C[INPUTS], D[INPUTS], C[OUTPUTS], D[OUTPUTS]
    Di_inv = np.linalg.inv(Di)
    markov = af.markov_parameters(A - B @ Di_inv @ Ci, B @ Di_inv, Co - Do @ Di_inv @ Ci, Do @ Di_inv, 41)
    H = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=40, d=10)
    assert H.shape == (51, 1, 2)
    np.testing.assert_allclose(H[10:], markov, atol=1e-12)
    assert np.abs(H[:10]).max() < 1e-13  # proper and stable: no noncausal part


def test_nonminimum_phase_zero_gives_a_decaying_noncausal_part():
    system = nonminimum_phase()
    r = d = 45
    H = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=r, d=d)
    rng = np.random.default_rng(0)
    for omega in rng.uniform(-np.pi, np.pi, 5):
        z = np.exp(1j * omega)
        np.testing.assert_allclose(laurent_sum(H, d, z), transmissibility_at(system, z), atol=1e-10)
    noncausal = np.abs(H[:d]).max(axis=(1, 2))[::-1]  # |H_-1|, |H_-2|, ...
    assert noncausal[0] > 0.01
    # the pole at 2.5 dominates the noncausal tail: |H_-(n+1)| / |H_-n| -> 1/2.5
    np.testing.assert_allclose(noncausal[2:12] / noncausal[1:11], 0.4, rtol=1e-7)


def test_improper_transmissibility_has_the_predicted_forward_shift_term():
    # G_i ~ C_i B z^-1, G_o ~ D_o at z -> infinity: T = D_o (C_i B)^-1 z + O(1), so H_-1 = D_o (C_i B)^-1
    system = improper()
    _A, B, C, D = system
    H = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=40, d=6)
    np.testing.assert_allclose(H[6 - 1], D[OUTPUTS] @ np.linalg.inv(C[INPUTS] @ B), rtol=1e-10)
    assert np.abs(H[: 6 - 1]).max() < 1e-12  # no z^2, z^3, ... terms
    z = np.exp(0.7j)
    np.testing.assert_allclose(laurent_sum(H, 6, z), transmissibility_at(system, z), atol=1e-10)


def test_unit_circle_pole_raises_and_names_alpha():
    with pytest.raises(ConfigurationError, match=r"system: .*pole on or near the unit circle.*alpha") as info:
        af.laurent_coefficients(unit_circle(), INPUTS, OUTPUTS, r=10, d=10)
    assert "|z| = 1)" in str(info.value)  # the zero of G_i responsible is named


def test_alpha_form_is_the_expansion_inside_the_unit_circle_pole():
    system = unit_circle()
    # The noncausal tail of the unit-circle pole does not decay; evaluated on |z| = 0.9 it sums like
    # 0.9^n, so 320 lags reach round-off. alpha = 0.97 keeps alpha^-320 ~ 2e4 (round-off amplification).
    d = 320
    H = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=40, d=d, alpha=0.97)
    # Same annulus (0.5 < |z| < 1) for alpha = 0.9: the Laurent expansion is unique.
    np.testing.assert_allclose(
        af.laurent_coefficients(system, INPUTS, OUTPUTS, r=40, d=60, alpha=0.9), H[d - 60 :], atol=1e-11
    )
    for omega in (0.6, 1.7, -2.4):
        z = 0.9 * np.exp(1j * omega)
        np.testing.assert_allclose(laurent_sum(H, d, z), transmissibility_at(system, z), atol=1e-9)
    # T ~ R/(z - 1) near z = 1. Inside the pole, R/(z-1) = -R sum_{n>=0} z^n: a constant tail
    # H_-n -> -R. Outside it (alpha > 1), R/(z-1) = R sum_{n>=1} z^-n: H_n -> R on the causal side.
    residue = residue_at_one(system)
    assert np.abs(residue).max() > 0.05
    np.testing.assert_allclose(H[0], -residue, atol=1e-8)
    np.testing.assert_allclose(H[60], -residue, atol=1e-8)
    outside = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=80, d=5, alpha=1.05)
    np.testing.assert_allclose(outside[-1], residue, atol=1e-8)
    np.testing.assert_allclose(outside[-30], residue, atol=1e-8)


def test_a_pole_near_the_circle_stops_convergence():
    # |H_j| ~ 0.999^j: a 4096-point grid aliases at the 1e-2 level, so the doubling check gives up.
    system = with_input_zeros([0.999, -0.4, 0.3, 0.2])
    with pytest.raises(ConfigurationError, match=r"still change by .* at a 4096-point grid.*0\.999"):
        af.laurent_coefficients(system, INPUTS, OUTPUTS, r=10, d=10, max_grid=4096)
    H = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=10, d=10)  # the default grid limit suffices
    full = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=40000, d=5)  # 0.999^40000 ~ 4e-18
    np.testing.assert_allclose(full[:16], H[5:], atol=1e-10)  # lags -5 .. 10 of both
    z = np.exp(0.3j)
    np.testing.assert_allclose(laurent_sum(full, 5, z), transmissibility_at(system, z), atol=1e-8)


def test_alpha_far_lags_warn_about_round_off_amplification():
    with pytest.warns(IllConditionedWarning, match=r"alpha: .*amplifies the round-off"):
        af.laurent_coefficients(unit_circle(), INPUTS, OUTPUTS, r=10, d=200, alpha=0.9)


def residue_at_one(system) -> np.ndarray:
    """Residue of T at z = 1 by a small circle: R = (1/2 pi i) oint T dz (the two tails differ by R)."""
    theta = 2 * np.pi * np.arange(256) / 256
    radius = 0.05
    points = 1 + radius * np.exp(1j * theta)
    values = np.array([transmissibility_at(system, z) for z in points])
    residue = np.mean(values * (radius * np.exp(1j * theta))[:, None, None], axis=0)
    return residue.real


def test_statespace_objects_are_accepted():
    A, B, C, D = minimum_phase()
    expected = af.laurent_coefficients((A, B, C, D), INPUTS, OUTPUTS, r=5, d=2)
    discrete = control.ss(A, B, C, D, True)
    np.testing.assert_array_equal(af.laurent_coefficients(discrete, INPUTS, OUTPUTS, r=5, d=2), expected)
    with pytest.raises(ConfigurationError, match="system: is a continuous-time"):
        af.laurent_coefficients(control.ss(A, B, C, D), INPUTS, OUTPUTS, r=5, d=2)


def test_bad_arguments():
    system = minimum_phase()
    with pytest.raises(ShapeError, match=r"inputs: 1 pseudo-input\(s\) but the system has 2 exogenous"):
        af.laurent_coefficients(system, [0], [2], r=5, d=5)
    with pytest.raises(InputValueError, match="outputs: indices"):
        af.laurent_coefficients(system, [0, 1], [1], r=5, d=5)
    with pytest.raises(InputValueError, match="inputs: must be <= 2"):
        af.laurent_coefficients(system, [0, 3], [2], r=5, d=5)
    with pytest.raises(InputValueError, match="inputs: repeated"):
        af.laurent_coefficients(system, [0, 0], [2], r=5, d=5)
    with pytest.raises(InputValueError, match="r: must be >= 0"):
        af.laurent_coefficients(system, INPUTS, OUTPUTS, r=-1, d=5)
    with pytest.raises(ConfigurationError, match="alpha: must differ from 1"):
        af.laurent_coefficients(system, INPUTS, OUTPUTS, alpha=1.0)
    with pytest.raises(InputValueError, match="system: expected"):
        af.laurent_coefficients(system[:2], INPUTS, OUTPUTS)
