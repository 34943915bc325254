"""windowed_norm (paper 1, eq. 23) and OnlineMonitor (eq. 21 sample by sample)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import aerofdi as af
from aerofdi.errors import ConfigurationError, InsufficientDataError, NonFiniteError, ShapeError


def explicit_forward(e: np.ndarray, w: int) -> np.ndarray:
    """E(k) = sqrt(sum_{j=k}^{k+w} ||e(j)||^2) by an explicit loop with exact summation (eq. 23)."""
    e2 = e.reshape(len(e), -1)
    out = np.full(len(e), np.nan)
    for k in range(len(e) - w):
        window = e2[k : k + w + 1]
        if not np.isnan(window).any():
            out[k] = math.sqrt(math.fsum(float(v) ** 2 for v in window.ravel()))
    return out


def test_forward_window_is_eq_23_with_w_plus_one_samples():
    rng = np.random.default_rng(0)
    e = rng.standard_normal(300)
    for w in (0, 1, 7, 50, 299):
        np.testing.assert_allclose(af.windowed_norm(e, w), explicit_forward(e, w), rtol=1e-13, equal_nan=True)
    assert np.isnan(af.windowed_norm(e, 7)[-7:]).all()
    assert not np.isnan(af.windowed_norm(e, 7)[-8])


def test_trailing_window_is_the_forward_window_shifted_by_w():
    rng = np.random.default_rng(1)
    e = rng.standard_normal((200, 2))
    forward, trailing = af.windowed_norm(e, 10), af.windowed_norm(e, 10, align="trailing")
    np.testing.assert_array_equal(trailing[10:], forward[:-10])
    assert np.isnan(trailing[:10]).all()
    k = 57  # trailing E(k) = sqrt(sum_{j=k-w}^{k} ||e(j)||^2)
    assert trailing[k] == pytest.approx(np.sqrt(np.sum(e[k - 10 : k + 1] ** 2)), rel=1e-14)


def test_columns_combine_in_the_euclidean_norm_or_stay_separate():
    rng = np.random.default_rng(2)
    e = rng.standard_normal((100, 3))
    combined = af.windowed_norm(e, 5)
    np.testing.assert_allclose(combined, explicit_forward(e, 5), rtol=1e-13, equal_nan=True)
    separate = af.windowed_norm(e, 5, per_column=True)
    assert separate.shape == (100, 3)
    for c in range(3):
        np.testing.assert_allclose(separate[:, c], explicit_forward(e[:, c], 5), rtol=1e-13, equal_nan=True)
    np.testing.assert_allclose(np.sqrt(np.sum(separate**2, axis=1)), combined, rtol=1e-13, equal_nan=True)


def test_nan_marks_every_window_that_holds_a_nan():
    e = np.arange(1.0, 21.0)
    e[[0, 9]] = np.nan  # e.g. the first residual rows of an FIR window, and a dropout
    E = af.windowed_norm(e, 3)
    expected = explicit_forward(e, 3)
    np.testing.assert_allclose(E, expected, rtol=1e-14, equal_nan=True)
    assert np.isnan(E[[0, 6, 7, 8, 9]]).all()
    assert not np.isnan(E[[1, 5, 10]]).any()
    both = np.column_stack([np.ones(20), e])  # a NaN in any column spoils the combined norm
    np.testing.assert_array_equal(np.isnan(af.windowed_norm(both, 3)), np.isnan(E))
    per_column = af.windowed_norm(both, 3, per_column=True)
    assert not np.isnan(per_column[:-3, 0]).any()


def test_no_cancellation_after_a_huge_residual():
    # A difference of one running cumulative sum loses every digit of these windows.
    rng = np.random.default_rng(3)
    e = np.concatenate(([1e9], 1e-4 * rng.standard_normal(4000)))
    E = af.windowed_norm(e, 25)
    np.testing.assert_allclose(E, explicit_forward(e, 25), rtol=1e-13, equal_nan=True)
    cumulative = np.concatenate(([0.0], np.cumsum(e**2)))
    naive = np.sqrt(np.abs(cumulative[26:] - cumulative[:-26]))
    assert np.nanmax(np.abs(naive[1:] - E[1 : len(naive)]) / E[1 : len(naive)]) > 0.5  # the naive way fails


@settings(max_examples=60, deadline=None)
@given(
    e=arrays(
        np.float64,
        st.integers(1, 60),
        elements=st.one_of(st.floats(-1e6, 1e6), st.just(np.nan)),
    ),
    w=st.integers(0, 70),
)
def test_windowed_norm_matches_the_explicit_sum(e, w):
    if w + 1 > len(e):
        with pytest.raises(InsufficientDataError, match="w: a window of w"):
            af.windowed_norm(e, w)
        return
    expected = explicit_forward(e, w)
    np.testing.assert_allclose(af.windowed_norm(e, w), expected, rtol=1e-12, atol=1e-300, equal_nan=True)


def test_windowed_norm_rejects_bad_input():
    with pytest.raises(NonFiniteError, match="e: contains infinity"):
        af.windowed_norm(np.array([1.0, np.inf, 2.0]), 1)
    with pytest.raises(ShapeError, match="e: expected shape"):
        af.windowed_norm(np.ones((3, 2, 2)), 1)
    with pytest.raises(ConfigurationError, match="align: expected"):
        af.windowed_norm(np.ones(5), 1, align="centred")
    with pytest.raises(InsufficientDataError, match="w: a window of w"):
        af.windowed_norm(np.ones(5), 5)
    with pytest.raises(ValueError, match="w: must be >= 0"):
        af.windowed_norm(np.ones(5), -1)


# -- OnlineMonitor -------------------------------------------------------------------------------------


def _fitted_model(detrend=None, r=6, d=4, q=2):
    rng = np.random.default_rng(4)
    u = rng.standard_normal((500, 3)) + 2.0
    y = rng.standard_normal((500, q)) - 1.0
    return af.Transmissibility(r, d, detrend=detrend).fit(u, y), rng


def _stream(monitor, u, y):
    n, q = y.shape
    residual = np.full((n, q), np.nan)
    norm = np.full(n, np.nan)
    returned = []
    for k in range(n):
        step = monitor.update(u[k], y[k])
        returned.append(step)
        if step is not None:
            residual[step.sample] = step.residual
            norm[step.sample] = step.norm
    return residual, norm, returned


@pytest.mark.parametrize("detrend", [None, "mean"])
def test_monitor_equals_the_batch_residual_and_trailing_norm(detrend):
    model, rng = _fitted_model(detrend)
    u = rng.standard_normal((700, 3)) + 2.0
    y = rng.standard_normal((700, 2))
    u[350, 1] = np.nan  # a dropout spoils the windows that contain it, in both paths
    monitor = af.OnlineMonitor(model, w=30)
    residual, norm, returned = _stream(monitor, u, y)
    batch = model.residual(u, y)
    np.testing.assert_allclose(residual, batch, rtol=1e-12, atol=1e-12, equal_nan=True)
    np.testing.assert_array_equal(np.isnan(residual), np.isnan(batch))
    batch_norm = af.windowed_norm(batch, 30, align="trailing")
    np.testing.assert_allclose(norm, batch_norm, rtol=1e-12, equal_nan=True)
    np.testing.assert_array_equal(np.isnan(norm), np.isnan(batch_norm))
    # residual at k arrives with sample k + d; nothing before r + d samples
    r, d = model.r, model.d
    assert all(step is None for step in returned[: r + d])
    assert [step.sample for step in returned[r + d : r + d + 3]] == [r, r + 1, r + 2]


def test_monitor_has_no_drift_on_a_long_stream():
    model, rng = _fitted_model(r=2, d=1, q=1)
    n = 20000
    u = rng.standard_normal((n, 3))
    y = rng.standard_normal((n, 1))
    y[100] = 1e6  # a huge residual early on must not spoil later small windows
    monitor = af.OnlineMonitor(model, w=9)
    _, norm, _ = _stream(monitor, u, y)
    batch_norm = af.windowed_norm(model.residual(u, y), 9, align="trailing")
    np.testing.assert_allclose(norm, batch_norm, rtol=1e-12, equal_nan=True)


def test_monitor_reset_and_bad_samples():
    model, rng = _fitted_model()
    monitor = af.OnlineMonitor(model, w=5)
    u, y = rng.standard_normal((30, 3)), rng.standard_normal((30, 2))
    first = [monitor.update(u[k], y[k]) for k in range(30)]
    monitor.reset()
    again = [monitor.update(u[k], y[k]) for k in range(30)]
    assert [s is None for s in first] == [s is None for s in again]
    np.testing.assert_array_equal(first[-1].residual, again[-1].residual)
    with pytest.raises(ShapeError, match="y_in_sample: expected 3 value"):
        monitor.update(u[0, :2], y[0])
    with pytest.raises(ShapeError, match="y_out_sample: expected 2 value"):
        monitor.update(u[0], y[0, :1])
    with pytest.raises(NonFiniteError, match="y_out_sample: contains infinity"):
        monitor.update(u[0], [np.inf, 0.0])
    with pytest.raises(ConfigurationError, match="model: not fitted"):
        af.OnlineMonitor(af.Transmissibility(2, 2), w=5)
    with pytest.raises(ValueError, match="w: must be >= 0"):
        af.OnlineMonitor(model, w=-2)
