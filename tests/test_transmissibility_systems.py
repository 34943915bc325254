"""Known discrete systems for the transmissibility tests (paper 1, Sections II–III), and checks of them.

Each system has n = 4 states, 2 exogenous inputs and 3 outputs: y1, y2 are the pseudo-inputs (so G_i is
square, as paper 1 requires) and y3 the pseudo-output. The poles of T = G_o G_i^{-1} are the invariant
zeros of the pseudo-input channel (A, B, C_i, D_i), which the builders place:

* ``minimum_phase``: D_i invertible, zeros {0.5, -0.4, 0.3, 0.2} -> T proper and stable (causal);
* ``nonminimum_phase``: a zero at 2.5 -> T unstable, expanded noncausally (Section III);
* ``improper``: D_i = 0 with C_i B invertible (relative degree 1) and D_o != 0 (relative degree 0)
  -> the pseudo-output channel has more zeros: T improper, H_{-1} != 0 (Section III);
* ``unit_circle``: a zero at z = 1 -> T has a pole on the unit circle (alpha form).

Other test modules import the builders from here.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

import aerofdi as af

INPUTS, OUTPUTS = [0, 1], [2]
D_IN = np.array([[1.0, 0.3], [-0.2, 0.8]])


def _plant(seed: int) -> tuple[np.ndarray, np.ndarray, np.random.Generator]:
    rng = np.random.default_rng(seed)
    rotation, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    A = rotation @ np.diag([0.9, 0.6, -0.5, 0.3]) @ rotation.T
    B = rng.standard_normal((4, 2))
    return A, B, rng


def with_input_zeros(zeros: list[float], seed: int = 0) -> tuple[np.ndarray, ...]:
    """System whose pseudo-input channel has D_i = D_IN and the given invariant zeros.

    With D_i invertible the zeros are eig(A - B D_i^{-1} C_i); pole placement gives K with
    eig(A - B K) = zeros, and C_i = D_i K.
    """
    A, B, rng = _plant(seed)
    gain = scipy.signal.place_poles(A, B, zeros).gain_matrix
    C = np.vstack([D_IN @ gain, rng.standard_normal((1, 4))])
    D = np.vstack([D_IN, rng.standard_normal((1, 2))])
    return A, B, C, D


def minimum_phase() -> tuple[np.ndarray, ...]:
    return with_input_zeros([0.5, -0.4, 0.3, 0.2])


def nonminimum_phase() -> tuple[np.ndarray, ...]:
    return with_input_zeros([2.5, 0.4, -0.3, 0.2])


def unit_circle() -> tuple[np.ndarray, ...]:
    return with_input_zeros([1.0, -0.4, 0.3, 0.2])


def improper() -> tuple[np.ndarray, ...]:
    """D_i = 0, C_i B invertible, D_o != 0; seed 4 gives finite zeros 0.26 +- 0.11j."""
    A, B, rng = _plant(4)
    C = rng.standard_normal((3, 4))
    D = np.vstack([np.zeros((2, 2)), rng.standard_normal((1, 2))])
    return A, B, C, D


def simulate(system: tuple[np.ndarray, ...], u: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
    """Outputs (N, 3) of x(k+1) = A x + B u, y = C x + D u from x(0) = x0."""
    A, B, C, D = system
    return scipy.signal.dlsim((A, B, C, D, 1.0), u, x0=x0)[1]


def split(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return y[:, INPUTS], y[:, OUTPUTS]


def test_minimum_phase_zeros_are_placed():
    A, B, C, D = minimum_phase()
    np.testing.assert_allclose(af.invariant_zeros(A, B, C[:2], D[:2]), [-0.4, 0.2, 0.3, 0.5], atol=1e-9)
    assert np.all(np.abs(np.linalg.eigvals(A)) < 1)


def test_nonminimum_phase_zero_is_placed():
    A, B, C, D = nonminimum_phase()
    np.testing.assert_allclose(af.invariant_zeros(A, B, C[:2], D[:2]), [-0.3, 0.2, 0.4, 2.5], atol=1e-9)


def test_unit_circle_zero_is_placed():
    A, B, C, D = unit_circle()
    np.testing.assert_allclose(af.invariant_zeros(A, B, C[:2], D[:2]), [-0.4, 0.2, 0.3, 1.0], atol=1e-9)


def test_improper_system_has_relative_degrees_one_and_zero():
    A, B, C, D = improper()
    assert np.all(D[:2] == 0)
    assert abs(np.linalg.det(C[:2] @ B)) > 0.1
    assert np.all(D[2] != 0)
    zeros = af.invariant_zeros(A, B, C[:2], D[:2])
    assert len(zeros) == 2
    assert np.all(np.abs(zeros) < 0.3)


@pytest.mark.parametrize("builder", [minimum_phase, nonminimum_phase, improper, unit_circle])
def test_simulation_matches_state_recursion(builder):
    system = builder()
    A, B, C, D = system
    rng = np.random.default_rng(0)
    u, x0 = rng.standard_normal((20, 2)), rng.standard_normal(4)
    x, expected = x0.copy(), []
    for k in range(20):
        expected.append(C @ x + D @ u[k])
        x = A @ x + B @ u[k]
    np.testing.assert_allclose(simulate(system, u, x0), np.array(expected), rtol=1e-12, atol=1e-12)
