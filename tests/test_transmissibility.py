"""Transmissibility: noncausal FIR identification and residual of paper 1 (eqs. 12–21)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import aerofdi as af
from aerofdi.errors import (
    ConfigurationError,
    IllConditionedWarning,
    InsufficientDataError,
    ModelFileError,
    NonFiniteError,
    NotExcitedError,
    ShapeError,
)
from test_transmissibility_systems import (
    INPUTS,
    OUTPUTS,
    improper,
    minimum_phase,
    nonminimum_phase,
    simulate,
    split,
    unit_circle,
    with_input_zeros,
)


def explicit_regressor(u: np.ndarray, r: int, d: int) -> np.ndarray:
    """Row k - r is phi(k) = [y_i(k+d); ...; y_i(k-r)] for k = r .. N-1-d (eq. 14)."""
    n = u.shape[0]
    return np.array([np.concatenate([u[k - j] for j in range(-d, r + 1)]) for k in range(r, n - d)])


def explicit_lstsq(u: np.ndarray, y: np.ndarray, r: int, d: int) -> np.ndarray:
    """Coefficients (r+d+1, q, m) of eq. (19) by numpy.linalg.lstsq on the explicit regressor."""
    theta = np.linalg.lstsq(explicit_regressor(u, r, d), y[r : len(y) - d], rcond=None)[0]
    return theta.reshape(r + d + 1, u.shape[1], y.shape[1]).transpose(0, 2, 1)


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def noisy(y: np.ndarray, rng: np.random.Generator, snr: float) -> np.ndarray:
    """Noise std = std(clean)/snr per channel (DESIGN.md's "SNR s")."""
    return y + rng.standard_normal(y.shape) * y.std(axis=0) / snr


def quiet_fit(model, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        return model.fit(*args, **kwargs)


# -- the fast path equals explicit least squares -------------------------------------------------------


@pytest.mark.parametrize(
    ("n", "r", "d", "snr"),
    [(6000, 30, 20, 20.0), (900, 8, 12, 5.0)],  # FFT path (N (r+d+1) > 2e5) and direct-sum path
)
def test_fit_equals_explicit_least_squares_on_noisy_system_data(n, r, d, snr):
    rng = np.random.default_rng(10)
    y = noisy(simulate(nonminimum_phase(), rng.standard_normal((n, 2))), rng, snr)
    y_in, y_out = split(y)
    model = af.Transmissibility(r, d).fit(y_in, y_out)
    assert model.coefficients.shape == (r + d + 1, 1, 2)
    assert relative_difference(model.coefficients, explicit_lstsq(y_in, y_out, r, d)) < 1e-9
    np.testing.assert_array_equal(model.lags, np.arange(-d, r + 1))


def test_fit_equals_explicit_least_squares_with_offsets_and_two_outputs():
    # Trim-like offsets make the normal equations ill conditioned; refinement keeps 1e-9.
    rng = np.random.default_rng(11)
    n, r, d = 5000, 25, 15
    u = np.cumsum(rng.standard_normal((n, 3)), axis=0) * 0.05 + np.array([3.0, -170.0, 8000.0]) * 1e-2
    y = rng.standard_normal((n, 2)) + u[:, :2] @ np.array([[0.3, 1.0], [-0.2, 0.5]])
    model = quiet_fit(af.Transmissibility(r, d), u, y)
    assert model.condition_number > 1e8  # a hard case for normal equations
    assert relative_difference(model.coefficients, explicit_lstsq(u, y, r, d)) < 1e-9


@settings(max_examples=40, deadline=None)
@given(
    r=st.integers(0, 4),
    d=st.integers(0, 4),
    m=st.integers(1, 3),
    q=st.integers(1, 2),
    extra=st.integers(1, 80),
    seed=st.integers(0, 2**32 - 1),
)
def test_fast_path_equals_lstsq_for_random_lags_and_data(r, d, m, q, extra, seed):
    rng = np.random.default_rng(seed)
    n = r + d + (r + d + 1) * m + extra
    u, y = rng.standard_normal((n, m)), rng.standard_normal((n, q))
    model = quiet_fit(af.Transmissibility(r, d), u, y)
    assert relative_difference(model.coefficients, explicit_lstsq(u, y, r, d)) < 1e-9


def test_residual_and_predict_are_eq_21_and_eq_14_computed_explicitly():
    rng = np.random.default_rng(12)
    r, d = 7, 5
    model = af.Transmissibility(r, d).fit(rng.standard_normal((400, 2)), rng.standard_normal((400, 2)))
    H = model.coefficients
    for n in (60, 20000):  # direct sum and FFT convolution paths
        u, y = rng.standard_normal((n, 2)), rng.standard_normal((n, 2))
        expected = np.full((n, 2), np.nan)
        for k in range(r, n - d):
            expected[k] = y[k] - sum(H[j + d] @ u[k - j] for j in range(-d, r + 1))
        e = model.residual(u, y)
        np.testing.assert_allclose(e, expected, rtol=1e-10, atol=1e-12, equal_nan=True)
        assert np.isnan(e[:r]).all()
        assert np.isnan(e[n - d :]).all()
        assert not np.isnan(e[r : n - d]).any()
        np.testing.assert_allclose(model.predict(u), y - expected, rtol=1e-10, atol=1e-12, equal_nan=True)


def test_cost_is_eq_18_on_the_training_data():
    rng = np.random.default_rng(13)
    u, y = rng.standard_normal((300, 2)), rng.standard_normal((300, 2))
    r, d = 4, 3
    model = af.Transmissibility(r, d).fit(u, y)
    e = model.residual(u, y)
    # V = 1/(l - d - r + 1) sum_{k=r}^{l-d} ||e(k)||^2 with l + 1 = N samples
    ell = len(u) - 1
    expected = sum(float(e[k] @ e[k]) for k in range(r, ell - d + 1)) / (ell - d - r + 1)
    assert model.cost == pytest.approx(expected, rel=1e-12)
    assert model.statistics["training"]["samples"] == ell - d - r + 1


def test_missing_samples_spoil_only_the_windows_that_contain_them():
    rng = np.random.default_rng(14)
    r, d = 3, 2
    model = af.Transmissibility(r, d).fit(rng.standard_normal((200, 2)), rng.standard_normal((200, 1)))
    u, y = rng.standard_normal((100, 2)), rng.standard_normal((100, 1))
    clean = model.residual(u, y)
    u[50, 0] = np.nan
    e = model.residual(u, y)
    spoiled = np.arange(50 - d, 50 + r + 1)  # k with 50 in k-r .. k+d
    assert np.isnan(e[spoiled]).all()
    keep = np.setdiff1d(np.arange(r, 100 - d), spoiled)
    np.testing.assert_allclose(e[keep], clean[keep], rtol=1e-12)


# -- known systems: the identified coefficients are the Laurent coefficients ----------------------------


def test_noise_free_minimum_phase_system_gives_the_laurent_coefficients():
    system = minimum_phase()
    rng = np.random.default_rng(20)
    r = d = 40
    y_in, y_out = split(simulate(system, rng.standard_normal((3000, 2))))
    model = quiet_fit(af.Transmissibility(r, d), y_in, y_out)
    truth = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=r, d=d)
    np.testing.assert_allclose(model.coefficients, truth, atol=1e-9 * np.abs(truth).max())
    v_in, v_out = split(simulate(system, rng.standard_normal((2000, 2)), x0=rng.standard_normal(4)))
    e = model.residual(v_in, v_out)
    assert np.nanmax(np.abs(e)) < 1e-6 * v_out.std()


def square_wave(n: int, period: int) -> np.ndarray:
    return np.where((np.arange(n) // (period // 2)) % 2 == 0, 1.0, -1.0)


def test_residual_is_independent_of_the_input_and_the_initial_state():
    # Identify with white noise from rest; validate with a sinusoid and a square wave from another initial
    # state. The relation y_o = T y_i holds for every trajectory of the system, so the residual vanishes up
    # to the truncation of eq. (12): every complete window k-r..k+d holds real samples of that trajectory
    # (the initial-state transient is part of it), and the weight of samples outside the window, ~0.5^r
    # here, is the truncation error. The first r rows have no complete window (NaN).
    system = minimum_phase()
    rng = np.random.default_rng(21)
    r = d = 40
    y_in, y_out = split(simulate(system, rng.standard_normal((3000, 2))))
    model = quiet_fit(af.Transmissibility(r, d), y_in, y_out)
    n = 3000
    k = np.arange(n)
    u = np.column_stack([np.sin(0.05 * k) + 0.3 * np.sin(0.31 * k), square_wave(n, 80)])
    v_in, v_out = split(simulate(system, u, x0=5.0 * rng.standard_normal(4)))
    e = model.residual(v_in, v_out)
    assert np.isnan(e[:r]).all()
    assert np.nanmax(np.abs(e)) < 1e-6 * v_out.std()
    # The premise is not trivial: the plant's own output is not predictable this way (another input).
    other = with_input_zeros([0.5, -0.4, 0.3, 0.2], seed=1)
    o_in, o_out = split(simulate(other, u))
    assert np.nanstd(model.residual(o_in, o_out)) > 1e-2 * o_out.std()


@pytest.mark.parametrize(
    ("builder", "d"),
    [(nonminimum_phase, 45), (improper, 10)],
    ids=["unstable T (nonminimum-phase zero)", "improper T (more zeros in the pseudo-output channel)"],
)
def test_noncausal_part_captures_unstable_and_improper_transmissibilities(builder, d):
    system = builder()
    rng = np.random.default_rng(22)
    r = 40
    y_in, y_out = split(simulate(system, rng.standard_normal((4000, 2))))
    truth = af.laurent_coefficients(system, INPUTS, OUTPUTS, r=r, d=d)
    assert np.abs(truth[:d]).max() > 1e-2  # a real noncausal part
    model = quiet_fit(af.Transmissibility(r, d), y_in, y_out)
    np.testing.assert_allclose(model.coefficients, truth, atol=1e-8 * np.abs(truth).max())
    v_in, v_out = split(simulate(system, rng.standard_normal((2000, 2)), x0=rng.standard_normal(4)))
    assert np.nanmax(np.abs(model.residual(v_in, v_out))) < 1e-6 * v_out.std()
    # A causal-only FIR (d = 0) cannot represent it: the residual stays at a few percent or more.
    causal = quiet_fit(af.Transmissibility(r + d, 0), y_in, y_out)
    assert np.nanstd(causal.residual(v_in, v_out)) > 1e-2 * v_out.std()


# -- alpha-scaled form (Section III) ---------------------------------------------------------------


def test_alpha_form_reparametrizes_without_changing_the_least_squares_predictor():
    system = unit_circle()  # T has a pole at z = 1
    rng = np.random.default_rng(30)
    r = d = 20
    y_in, y_out = split(noisy(simulate(system, rng.standard_normal((2000, 2))), rng, 50))
    plain = quiet_fit(af.Transmissibility(r, d), y_in, y_out)
    scaled = quiet_fit(af.Transmissibility(r, d, alpha=0.9), y_in, y_out)
    assert relative_difference(scaled.coefficients, plain.coefficients) < 1e-9
    lags = scaled.lags.astype(float)
    np.testing.assert_allclose(
        scaled.coefficients_alpha * (0.9**lags)[:, None, None], scaled.coefficients, rtol=1e-12
    )
    np.testing.assert_array_equal(plain.coefficients_alpha, plain.coefficients)
    v_in, v_out = split(simulate(system, rng.standard_normal((1000, 2))))
    np.testing.assert_allclose(scaled.residual(v_in, v_out), plain.residual(v_in, v_out), atol=1e-9)


def test_a_unit_circle_pole_leaves_a_residual_floor_that_low_frequency_content_sets():
    # Documented limitation: the Laurent coefficients of a unit-circle pole do not decay, so no FIR model
    # (alpha or not) predicts a pseudo-output with DC content; without it the residual can be small.
    rng = np.random.default_rng(31)
    r = d = 30

    def relative_residual(system, differences):
        w = rng.standard_normal((4000, 2))
        w_val = rng.standard_normal((4000, 2))
        for _ in range(differences):
            w, w_val = np.diff(w, axis=0, prepend=0.0), np.diff(w_val, axis=0, prepend=0.0)
        model = quiet_fit(af.Transmissibility(r, d, alpha=0.9), *split(simulate(system, w)))
        v_in, v_out = split(simulate(system, w_val))
        return np.nanstd(model.residual(v_in, v_out)) / v_out.std()

    assert relative_residual(unit_circle(), 0) > 0.05
    assert relative_residual(unit_circle(), 2) < 5e-3
    assert relative_residual(minimum_phase(), 0) < 1e-6


# -- detrending ----------------------------------------------------------------------------------------


def test_detrend_mean_is_least_squares_on_centred_signals_with_an_intercept():
    system = minimum_phase()
    rng = np.random.default_rng(40)
    y_in, y_out = split(simulate(system, rng.standard_normal((2000, 2))))
    offset_in, offset_out = np.array([3.0, -1.5]), np.array([170.0])  # trim values inconsistent with T(1)
    r = d = 15
    model = af.Transmissibility(r, d, detrend="mean").fit(y_in + offset_in, y_out + offset_out)
    raw_in, raw_out = y_in + offset_in, y_out + offset_out
    centred = explicit_lstsq(raw_in - raw_in.mean(0), raw_out - raw_out.mean(0), r, d)
    assert relative_difference(model.coefficients, centred) < 1e-9
    np.testing.assert_allclose(model.input_mean, raw_in.mean(0), rtol=1e-14)
    v_in, v_out = split(simulate(system, rng.standard_normal((1000, 2))))
    detrended = model.residual(v_in + offset_in, v_out + offset_out)
    assert abs(np.nanmean(detrended)) < 1e-3 * v_out.std()
    # The paper's default keeps the offsets: with r = d = 15 the FIR's DC gain cannot absorb the
    # inconsistent trim offset exactly, and the model is a different (worse) one.
    paper = quiet_fit(af.Transmissibility(r, d), raw_in, raw_out)
    assert np.nanstd(paper.residual(v_in + offset_in, v_out + offset_out)) > 10 * np.nanstd(detrended)


# -- bad input -------------------------------------------------------------------------------------


def test_too_few_samples_for_the_parameters():
    rng = np.random.default_rng(50)
    r, d, m = 5, 5, 2  # 22 coefficients per pseudo-output: N - r - d must be >= 23
    model = af.Transmissibility(r, d)
    with pytest.raises(InsufficientDataError, match=r"y_in: 32 samples give N-r-d = 22 residual rows"):
        model.fit(rng.standard_normal((32, m)), rng.standard_normal((32, 1)))
    model.fit(rng.standard_normal((33, m)), rng.standard_normal((33, 1)))  # just enough
    with pytest.raises(InsufficientDataError, match="needs at least r\\+d\\+1 = 11 samples"):
        model.residual(rng.standard_normal((10, m)), rng.standard_normal((10, 1)))


def test_non_finite_and_mismatched_training_data():
    rng = np.random.default_rng(51)
    u, y = rng.standard_normal((200, 2)), rng.standard_normal((200, 1))
    model = af.Transmissibility(3, 3)
    bad = u.copy()
    bad[17, 1] = np.nan
    with pytest.raises(NonFiniteError, match=r"y_in: contains 1 non-finite value\(s\).*\(17, 1\)"):
        model.fit(bad, y)
    bad_y = y.copy()
    bad_y[3] = np.inf
    with pytest.raises(NonFiniteError, match="y_out: contains 1 non-finite"):
        model.fit(u, bad_y)
    with pytest.raises(ShapeError, match="y_out: has 199 samples but y_in has 200"):
        model.fit(u, y[:-1])
    with pytest.raises(ShapeError, match="y_in: expected shape \\(N, channels\\)"):
        model.fit(np.ones((200, 2, 1)), y)
    model.fit(u, y)
    with pytest.raises(ShapeError, match="y_in: expected 2 column"):
        model.residual(u[:, :1], y)
    with pytest.raises(NonFiniteError, match="y_in: contains infinity"):
        model.residual(np.where(u > 2.5, np.inf, u), y)
    with pytest.raises(ShapeError, match="y_out: has 100 samples but y_in has 200"):
        model.residual(u, y[:100])
    with pytest.raises(ShapeError, match="input_names: expected 2 name"):
        af.Transmissibility(3, 3).fit(u, y, input_names=["p"])


def test_constant_pseudo_input_and_singular_normal_equations():
    rng = np.random.default_rng(52)
    u, y = rng.standard_normal((300, 2)), rng.standard_normal((300, 1))
    constant = u.copy()
    constant[:, 1] = 2.5
    with pytest.raises(NotExcitedError, match=r"y_in: column 1 \('q'\) is constant.*regularization"):
        af.Transmissibility(4, 4).fit(constant, y, input_names=["p", "q"])
    repeated = np.column_stack([u[:, 0], u[:, 0]])
    with pytest.raises(NotExcitedError, match=r"y_in: the normal equations are singular.*regularization="):
        af.Transmissibility(4, 4).fit(repeated, y)
    # ill conditioned but solvable: warns with the condition number
    nearly = np.column_stack([u[:, 0], u[:, 0] + 1e-5 * rng.standard_normal(300)])
    with pytest.warns(IllConditionedWarning, match=r"y_in: normal equations are ill conditioned \(condition"):
        af.Transmissibility(4, 4).fit(nearly, y)
    # regularization solves the singular case
    model = af.Transmissibility(4, 4, regularization="ridge").fit(repeated, y)
    assert np.all(np.isfinite(model.coefficients))


def test_bad_settings_and_unfitted_model():
    with pytest.raises(ConfigurationError, match="regularization: expected None, 'ridge' or 'tc'"):
        af.Transmissibility(2, 2, regularization="lasso")
    with pytest.raises(ValueError, match="r: must be >= 0"):
        af.Transmissibility(-1, 2)
    with pytest.raises(ValueError, match="d: expected an integer"):
        af.Transmissibility(2, 1.5)
    with pytest.raises(ConfigurationError, match="alpha: must differ from 1"):
        af.Transmissibility(2, 2, alpha=1)
    with pytest.raises(ValueError, match="alpha: must be a finite number > 0"):
        af.Transmissibility(2, 2, alpha=-0.5)
    with pytest.raises(ConfigurationError, match="detrend: expected None or 'mean'"):
        af.Transmissibility(2, 2, detrend="linear")
    with pytest.raises(ConfigurationError, match="model: not fitted"):
        af.Transmissibility(2, 2).residual(np.ones((10, 1)), np.ones((10, 1)))
    assert "not fitted" in repr(af.Transmissibility(2, 2))


# -- persistence -------------------------------------------------------------------------------------


def test_save_load_round_trip_reproduces_residuals_exactly(tmp_path):
    system = nonminimum_phase()
    rng = np.random.default_rng(60)
    y_in, y_out = split(noisy(simulate(system, rng.standard_normal((3000, 2))), rng, 50))
    model = af.Transmissibility(20, 20, regularization="tc", alpha=0.95, detrend="mean").fit(
        y_in,
        y_out,
        input_names=["p", "beta"],
        output_names=["r"],
        input_units=["deg/s", "deg"],
        output_units="deg/s",
        dt=0.01,
        t0=25.0,
        w=100,
    )
    v_in, v_out = split(noisy(simulate(system, rng.standard_normal((2000, 2))), rng, 50))
    stats = model.validate(v_in, v_out, w=100)
    assert stats["samples"] == 2000 - 40
    assert stats["windowed_norm"]["w"] == 100
    path = tmp_path / "model.json"
    model.save(path)
    loaded = af.Transmissibility.load(path)
    np.testing.assert_array_equal(loaded.residual(v_in, v_out), model.residual(v_in, v_out))
    np.testing.assert_array_equal(loaded.coefficients_alpha, model.coefficients_alpha)
    assert loaded.input_names == ["p", "beta"]
    assert loaded.output_units == ["deg/s"]
    assert loaded.dt == 0.01
    assert loaded.training_span["t_start"] == 25.0
    assert loaded.training_span["t_end"] == pytest.approx(25.0 + 2999 * 0.01)
    assert loaded.statistics == json.loads(json.dumps(model.statistics))
    assert loaded.hyperparameters == model.hyperparameters
    assert (loaded.r, loaded.d, loaded.alpha, loaded.regularization) == (20, 20, 0.95, "tc")
    content = json.loads(path.read_text())
    assert content["format"] == "aerofdi.transmissibility"
    assert content["format_version"] == 1
    assert content["aerofdi_version"] == af.__version__
    assert content["lags"] == list(range(-20, 21))
    stream = af.OnlineMonitor(loaded, w=10)
    steps = [stream.update(v_in[k], v_out[k]) for k in range(60)]
    assert steps[-1].residual == pytest.approx(model.residual(v_in, v_out)[59 - 20], rel=1e-12)
    rebuilt = af.Transmissibility.from_dict(json.loads(json.dumps(model.to_dict())))
    np.testing.assert_array_equal(rebuilt.residual(v_in, v_out), model.residual(v_in, v_out))
    broken = model.to_dict()
    broken["lags"] = broken["lags"][1:]
    with pytest.raises(ConfigurationError, match=r"^content: lags disagree"):
        af.Transmissibility.from_dict(broken)
    del broken["coefficients"]
    with pytest.raises(ConfigurationError, match=r"^content: missing key 'coefficients'"):
        af.Transmissibility.from_dict(broken)
    with pytest.raises(ConfigurationError, match=r"^content: expected a mapping"):
        af.Transmissibility.from_dict([1, 2])


def test_loading_bad_files_raises_model_file_errors(tmp_path):
    missing = tmp_path / "missing.json"
    with pytest.raises(ModelFileError, match=r"path: cannot read .*missing\.json"):
        af.Transmissibility.load(missing)
    not_json = tmp_path / "flight.csv"
    not_json.write_text("t,p,q\n0,1,2\n")
    with pytest.raises(ModelFileError, match=r"path: .*flight\.csv' is not a JSON file"):
        af.Transmissibility.load(not_json)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"name": "something else"}))
    with pytest.raises(ModelFileError, match="is not an aerofdi transmissibility model"):
        af.Transmissibility.load(other)
    rng = np.random.default_rng(61)
    good = tmp_path / "good.json"
    af.Transmissibility(2, 1).fit(rng.standard_normal((100, 2)), rng.standard_normal((100, 1))).save(good)
    content = json.loads(good.read_text())
    newer = tmp_path / "newer.json"
    newer.write_text(json.dumps({**content, "format_version": 99}))
    with pytest.raises(ModelFileError, match="has format_version 99"):
        af.Transmissibility.load(newer)
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text(json.dumps({**content, "coefficients": content["coefficients"][:-1]}))
    with pytest.raises(ModelFileError, match=r"corrupt\.json' is a corrupt transmissibility model.*shape"):
        af.Transmissibility.load(corrupt)
    truncated = tmp_path / "truncated.json"
    truncated.write_text(json.dumps({k: v for k, v in content.items() if k != "input_names"}))
    with pytest.raises(ModelFileError, match="missing key 'input_names'"):
        af.Transmissibility.load(truncated)
    with pytest.raises(ModelFileError, match="path: folder"):
        af.Transmissibility.load(good).save(tmp_path / "no" / "such" / "model.json")
