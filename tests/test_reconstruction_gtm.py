"""Paper 2, Section VI on the linearized NASA GTM (shared data): structure and 2-delay reconstruction.

The model is GTM_DesignSim's linearization at 500 ft, 60 kt, level flight (the grid point nearest to the
paper's 625 ft / 95 ft/s), outputs u, v, p, r and inputs aileron, elevator, rudder (deg), discretized with
a zero-order hold at 0.01 s. See ../shared/data/README.md.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import aerofdi as af
import aerofdi.errors as err

from gtm_data import gtm_discrete


def paper_inputs(samples):
    t = 0.01 * np.arange(samples)
    aileron = 2.0 * np.sin(2 * np.pi * 0.5 * t)
    elevator = 2.0 * ((0.7 * t) % 1.0 - 0.5)  # sawtooth
    rudder = 2.0 * ((1.3 * t) % 1.0 - 0.5)
    return np.column_stack([aileron, elevator, rudder])


def simulate(A, B, C, x0, U):
    x, Y = x0.copy(), np.empty((U.shape[0], C.shape[0]))
    for k, u in enumerate(U):
        Y[k] = C @ x
        x = A @ x + B @ u
    return Y


def test_gtm_relative_degree_and_minimal_realization_without_zeros():
    A, B, C, D = gtm_discrete()
    H = af.markov_parameters(A, B, C, D, 40)
    assert af.relative_degree(H) == 1
    np.testing.assert_array_equal(af.relative_degree(H, per_input=True), [1, 1, 1])
    assert af.minimal_delay(H) == 1  # rank H_1 = m: l0 = d (Proposition 1)
    Ar, Br, Cr, Dr = af.minimal_realization(A, B, C, D)
    assert Ar.shape[0] < A.shape[0]  # position and heading do not reach u, v, p, r
    assert af.invariant_zeros(Ar, Br, Cr, Dr).size == 0
    assert af.invariant_zeros(A, B, C, D).size > 0  # the removed modes are (decoupling) zeros at ~1
    np.testing.assert_allclose(af.markov_parameters(Ar, Br, Cr, Dr, 40), H, atol=1e-12)


def test_gtm_two_delay_reconstruction_from_exact_markov_and_era_gamma():
    A, B, C, D = gtm_discrete()
    H = af.markov_parameters(A, B, C, D, 80)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither ill conditioned nor unit-circle zeros
        rec = af.InputReconstructor.from_markov(H, r=20, l=2)
    assert rec.zeros.size == 0
    assert rec.rank_deficiency == 0
    U = paper_inputs(600)
    x0 = np.random.default_rng(0).normal(scale=0.01, size=A.shape[0])
    y = simulate(A, B, C, x0, U)
    U_hat = rec.reconstruct(y)
    assert rec.delay() == 2
    assert rec.position() == 18  # no zeros: the latest position, delay l
    assert np.all(np.isnan(U_hat[:18]))
    assert np.all(np.isfinite(U_hat[18 : 600 - 2]))
    assert np.all(np.isnan(U_hat[600 - 2 :]))
    error = np.nanmax(np.abs(U_hat - U), axis=0)
    assert np.all(error < 1e-3 * np.max(np.abs(U)))
    _, U_window = rec.estimate(y[:21])
    np.testing.assert_allclose(U_window, U[:19], atol=1e-3)


def test_gtm_era_gamma_is_better_conditioned_than_true_gamma():
    A, B, C, D = gtm_discrete()
    with pytest.warns(err.IllConditionedWarning, match="condition number"):
        true_gamma = af.InputReconstructor.from_system(A, B, C, D, r=20, l=2)
    era_gamma = af.InputReconstructor.from_markov(af.markov_parameters(A, B, C, D, 80), r=20, l=2)
    assert era_gamma.condition_number < 1e-2 * true_gamma.condition_number  # paper 2, Section I
