"""Regularized transmissibility identification: ridge and two-sided TC priors, empirical Bayes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import aerofdi as af
from aerofdi.errors import IllConditionedWarning, NotExcitedError
from test_transmissibility import explicit_regressor, noisy
from test_transmissibility_systems import minimum_phase, simulate, split


def explicit_prior(model, u: np.ndarray, hyper: dict) -> np.ndarray:
    """Prior covariance P~ (relative to the noise variance) in the a*m + c layout, built from the docs.

    On the RMS-scaled coefficients rms_c H_j[o, c]: ridge c I; TC c+ l+^max(j,k) on lags j, k >= 0 and
    c- l-^(max(|j|,|k|)-1) on lags j, k < 0, sides and channels independent. The reported scales are
    absolute variances (scale x noise variance).
    """
    m = u.shape[1]
    rms = np.sqrt(np.mean(u**2, axis=0))
    lags = model.lags
    noise = hyper["noise_variance"]
    n = len(lags) * m
    P = np.zeros((n, n))
    for a, j in enumerate(lags):
        for b, k in enumerate(lags):
            for c in range(m):
                if hyper["kind"] == "ridge":
                    value = hyper["scale"] if a == b else 0.0
                elif j >= 0 and k >= 0:
                    value = hyper["causal_scale"] * hyper["causal_decay"] ** max(j, k)
                elif j < 0 and k < 0:
                    value = hyper["noncausal_scale"] * hyper["noncausal_decay"] ** (max(-j, -k) - 1)
                else:
                    value = 0.0
                P[a * m + c, b * m + c] = value / noise / rms[c] ** 2
    return P


def explicit_regularized(model, u, y, hyper) -> tuple[np.ndarray, float]:
    """Posterior mean (on the alpha-scaled coefficients) and -2 log marginal likelihood, M x M explicitly."""
    r, d = model.r, model.d
    Phi = explicit_regressor(u, r, d)
    scale = np.repeat((model.alpha or 1.0) ** model.lags.astype(float), u.shape[1])
    Phi = Phi * scale  # regressor of H_{j,alpha}: alpha^j y_i(k - j)
    target = y[r : len(y) - d, 0]
    P = explicit_prior(model, u, hyper)
    covariance = np.eye(len(target)) + Phi @ P @ Phi.T
    weights = np.linalg.solve(covariance, target)
    theta_scaled = P @ Phi.T @ weights  # = (Phi^T Phi + P^-1)^-1 Phi^T y
    quadratic = float(target @ weights)
    objective = len(target) * np.log(quadratic / len(target)) + np.linalg.slogdet(covariance)[1]
    return scale * theta_scaled, objective


def coefficients_vector(model) -> np.ndarray:
    return model.coefficients[:, 0, :].reshape(-1)


def short_noisy_record(seed: int, n: int, snr: float = 5.0):
    rng = np.random.default_rng(seed)
    y = simulate(minimum_phase(), rng.standard_normal((n, 2)))
    return split(noisy(y, rng, snr)), split(y), rng


@pytest.mark.parametrize(
    ("kind", "alpha"), [("ridge", None), ("tc", None), ("tc", 0.9)], ids=["ridge", "tc", "tc-alpha"]
)
def test_estimate_is_the_explicit_posterior_mean_at_an_optimum_of_the_marginal_likelihood(kind, alpha):
    (u, y), _, _ = short_noisy_record(70, 260, snr=10.0)
    model = af.Transmissibility(6, 4, regularization=kind, alpha=alpha).fit(u, y)
    (hyper,) = model.hyperparameters
    theta, objective = explicit_regularized(model, u, y, hyper)
    np.testing.assert_allclose(coefficients_vector(model), theta, rtol=1e-8, atol=1e-10 * np.abs(theta).max())
    assert hyper["objective"] == pytest.approx(objective, rel=1e-9, abs=1e-7)
    # A (local) optimum: moving any hyperparameter does not improve the explicit objective by more than
    # 1e-3 (a likelihood ratio of 1.0005; scales of a side the data do not need drift towards 0 with a
    # flat objective, where the optimizer's tolerance stops it).
    for key in [k for k in hyper if k.endswith(("scale", "decay"))]:
        for factor in (0.8, 1.25) if key.endswith("scale") else (0.98, 1.02):
            value = hyper[key] * factor
            moved = {**hyper, key: min(value, 1.0 - 1e-7) if key.endswith("decay") else value}
            assert explicit_regularized(model, u, y, moved)[1] >= objective - 1e-3


def test_tc_lowers_the_validation_residual_at_low_snr_with_few_samples():
    # SNR 5 on pseudo-inputs and pseudo-output, 300 samples for 62 coefficients per output.
    (u, y), _, rng = short_noisy_record(104, 300)
    r = d = 15
    v_clean = split(simulate(minimum_phase(), rng.standard_normal((4000, 2))))
    v_noisy = split(noisy(np.hstack(v_clean), rng, 5.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        plain = af.Transmissibility(r, d).fit(u, y)
    tc = af.Transmissibility(r, d, regularization="tc").fit(u, y)

    def rms(model, data):
        return float(np.sqrt(np.nanmean(model.residual(*data) ** 2)))

    assert rms(tc, v_noisy) < 0.96 * rms(plain, v_noisy)  # measured 0.90 (0.87-0.95 over 8 seeds)
    assert rms(tc, v_clean) < 0.8 * rms(plain, v_clean)  # the model error itself: measured 0.54
    (hyper,) = tc.hyperparameters
    assert 0.0 < hyper["causal_decay"] < 1.0
    assert hyper["noise_variance"] > 0


def test_regularization_accepts_a_constant_nonzero_channel_as_an_intercept():
    rng = np.random.default_rng(72)
    u = np.column_stack([rng.standard_normal(300), np.ones(300)])
    y = (0.7 * u[:, 0] + 2.0)[:, None] + 0.01 * rng.standard_normal((300, 1))
    model = af.Transmissibility(3, 3, regularization="ridge").fit(u, y)
    v = np.column_stack([rng.standard_normal(200), np.ones(200)])
    e = model.residual(v, (0.7 * v[:, 0] + 2.0)[:, None])
    assert np.nanstd(e) < 0.05
    with pytest.raises(NotExcitedError, match=r"y_in: column 1 .* is constant \(0\.0\)"):
        af.Transmissibility(3, 3, regularization="tc").fit(np.column_stack([u[:, 0], np.zeros(300)]), y)
