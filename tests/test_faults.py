"""Fault models (aerofdi.faults): every kind checked numerically against its definition."""

from __future__ import annotations

import numpy as np
import pytest

from aerofdi import faults
from aerofdi.errors import ConfigurationError, InputValueError, NotExcitedError, ShapeError

DT = 0.01
T = np.arange(1001) * DT  # 0 .. 10 s
X = 2.0 * np.sin(2 * np.pi * 0.5 * T) + 0.3
ONSET = 4.0
K0 = 400  # first active sample


def test_active_mask_starts_at_onset_and_ends_before_end():
    mask = faults.active_mask(T, ONSET, 6.0)
    assert not mask[:K0].any()
    assert mask[K0:600].all()
    assert not mask[600:].any()


def test_active_mask_rejects_end_before_onset():
    with pytest.raises(InputValueError, match="end_s"):
        faults.active_mask(T, 5.0, 4.0)


def test_bias_adds_value_only_while_active():
    y = faults.bias(T, X, value=0.7, onset_s=ONSET, end_s=8.0)
    np.testing.assert_array_equal(y[:K0], X[:K0])
    np.testing.assert_allclose(y[K0:800] - X[K0:800], 0.7, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(y[800:], X[800:])


def test_drift_is_slope_times_time_since_onset():
    y = faults.drift(T, X, slope=0.05, onset_s=ONSET)
    np.testing.assert_array_equal(y[:K0], X[:K0])
    np.testing.assert_allclose(y[K0:] - X[K0:], 0.05 * (T[K0:] - ONSET), rtol=0, atol=1e-12)
    assert y[-1] - X[-1] == pytest.approx(0.05 * 6.0, abs=1e-12)


def test_stuck_freezes_at_value_at_onset_by_default():
    y = faults.stuck(T, X, onset_s=ONSET)
    np.testing.assert_array_equal(y[:K0], X[:K0])
    assert np.all(y[K0:] == X[K0])


def test_stuck_at_given_value_and_jam_default_zero():
    np.testing.assert_array_equal(faults.stuck(T, X, onset_s=ONSET, value=-1.5)[K0:], -1.5)
    jammed = faults.jam(T, X, onset_s=ONSET)
    np.testing.assert_array_equal(jammed[K0:], 0.0)
    np.testing.assert_array_equal(jammed[:K0], X[:K0])


def test_scale_about_reference():
    y = faults.scale(T, X, factor=2.0, onset_s=ONSET, reference=0.3)
    np.testing.assert_allclose(y[K0:], 0.3 + 2.0 * (X[K0:] - 0.3), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(y[:K0], X[:K0])


def test_saturation_symmetric_and_one_sided():
    y = faults.saturation(T, X, limit=1.0, reference=0.3, onset_s=ONSET)
    assert y[K0:].max() == pytest.approx(1.3)
    assert y[K0:].min() == pytest.approx(-0.7)
    inside = np.abs(X[K0:] - 0.3) < 1.0
    np.testing.assert_array_equal(y[K0:][inside], X[K0:][inside])
    upper_only = faults.saturation(T, X, upper=1.0, onset_s=0.0)
    assert upper_only.max() == pytest.approx(1.0)
    assert upper_only.min() == pytest.approx(X.min())


def test_saturation_needs_a_limit():
    with pytest.raises(InputValueError, match="limit"):
        faults.saturation(T, X, onset_s=0.0)


def test_deadzone_is_continuous_and_shrinks_by_width():
    y = faults.deadzone(T, X, width=0.5, reference=0.3, onset_s=0.0)
    deviation = X - 0.3
    expected = 0.3 + np.sign(deviation) * np.maximum(np.abs(deviation) - 0.5, 0.0)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-15)
    assert np.all(y[np.abs(deviation) <= 0.5] == 0.3)


def test_rate_saturation_limits_the_slope_and_matches_a_plain_loop():
    rate = 2.0  # deg/s: the sine peaks at 2*pi*0.5*2 = 6.3 deg/s
    y = faults.rate_saturation(T, X, rate=rate, onset_s=ONSET)
    np.testing.assert_array_equal(y[:K0], X[:K0])
    assert np.max(np.abs(np.diff(y[K0 - 1 :]))) <= rate * DT + 1e-12
    reference = X.copy()
    for k in range(K0, len(T)):
        reference[k] = reference[k - 1] + np.clip(X[k] - reference[k - 1], -rate * DT, rate * DT)
    np.testing.assert_allclose(y, reference, rtol=0, atol=1e-12)


def test_rate_saturation_that_never_binds_returns_the_signal():
    y = faults.rate_saturation(T, X, rate=100.0, onset_s=ONSET)
    np.testing.assert_array_equal(y, X)


def test_loss_of_effectiveness_and_damage():
    y = faults.loss_of_effectiveness(T, X, effectiveness=0.25, onset_s=ONSET)
    np.testing.assert_allclose(y[K0:], 0.25 * X[K0:], rtol=0, atol=1e-15)
    z = faults.damage(T, X, effectiveness=0.5, offset=1.0, onset_s=ONSET)
    np.testing.assert_allclose(z[K0:], 0.5 * X[K0:] + 1.0, rtol=0, atol=1e-15)
    with pytest.raises(InputValueError, match="effectiveness"):
        faults.loss_of_effectiveness(T, X, effectiveness=1.5, onset_s=0.0)


def test_separated_surface_floats_at_value():
    y = faults.separated(T, X, onset_s=ONSET)
    np.testing.assert_array_equal(y[K0:], 0.0)


def test_noise_std_snr_kinds():
    clean = np.sin(np.linspace(0, 20, 5000))
    assert faults.noise_std(clean, 50.0) == pytest.approx(np.std(clean) / 50.0)
    assert faults.noise_std(clean, 50.0, "power") == pytest.approx(np.std(clean) / np.sqrt(50.0))
    with pytest.raises(NotExcitedError):
        faults.noise_std(np.ones(10), 50.0)
    with pytest.raises(ConfigurationError, match="snr_kind"):
        faults.noise_std(clean, 50.0, "amplitude")


def test_noise_level_seed_and_window():
    t = np.arange(200_000) * DT
    clean = np.sin(0.7 * t)
    noisy = faults.noise(t, clean, rng=3, snr=50.0)
    assert np.std(noisy - clean) == pytest.approx(np.std(clean) / 50.0, rel=0.01)
    again = faults.noise(t, clean, rng=np.random.default_rng(3), snr=50.0)
    assert noisy.tobytes() == again.tobytes()
    other = faults.noise(t, clean, rng=4, snr=50.0)
    assert not np.array_equal(noisy, other)
    windowed = faults.noise(t, clean, rng=3, std=0.1, onset_s=100.0)
    np.testing.assert_array_equal(windowed[:10_000], clean[:10_000])
    assert np.std(windowed[10_000:] - clean[10_000:]) == pytest.approx(0.1, rel=0.02)


def test_inputs_are_validated():
    with pytest.raises(ShapeError, match="x"):
        faults.bias(T, X[:-1], value=1.0, onset_s=0.0)
    with pytest.raises(InputValueError, match="t"):
        faults.bias(T[::-1], X, value=1.0, onset_s=0.0)
    with pytest.raises(InputValueError, match="slope"):
        faults.drift(T, X, slope=np.nan, onset_s=0.0)


def test_fault_record_dispatch_and_round_trip():
    fault = faults.Fault("drift", onset_s=ONSET, params={"slope": 0.05})
    np.testing.assert_array_equal(fault.apply(T, X), faults.drift(T, X, slope=0.05, onset_s=ONSET))
    assert faults.Fault.from_dict(fault.to_dict()) == fault
    assert faults.Fault("rate_limit", params={"rate": 1.0}).kind == "rate_saturation"


def test_fault_reference_trim_must_be_resolved():
    fault = faults.Fault("scale", onset_s=1.0, params={"factor": 2.0, "reference": "trim"})
    with pytest.raises(ConfigurationError, match="reference"):
        fault.apply(T, X)
    resolved = fault.resolved(0.3)
    np.testing.assert_array_equal(
        resolved.apply(T, X), faults.scale(T, X, factor=2.0, onset_s=1.0, reference=0.3)
    )


@pytest.mark.parametrize(
    ("kind", "params", "match"),
    [
        ("warp", {}, "unknown fault kind"),
        ("bias", {}, "needs value"),
        ("bias", {"value": 1.0, "slope": 2.0}, "unknown parameter"),
        ("saturation", {"reference": 0.0}, "needs limit"),
        ("noise", {}, "exactly one"),
        ("loss_of_effectiveness", {"effectiveness": -0.1}, "effectiveness"),
    ],
)
def test_fault_record_rejects_bad_specifications(kind, params, match):
    with pytest.raises(ConfigurationError, match=match):
        faults.Fault(kind, onset_s=1.0, params=params)


def test_apply_faults_in_sequence():
    chain = [
        faults.Fault("bias", onset_s=ONSET, params={"value": 1.0}),
        faults.Fault("saturation", onset_s=ONSET, params={"limit": 1.5}),
    ]
    y = faults.apply_faults(T, X, chain)
    expected = np.where(T >= ONSET - 1e-9, np.clip(X + 1.0, -1.5, 1.5), X)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(faults.apply_faults(T, X, []), X)


@pytest.mark.parametrize("shape", ["sine", "walk", "square", "noise"])
def test_rate_saturation_segments_match_the_recursion_on_random_signals(shape):
    rng = np.random.default_rng({"sine": 1, "walk": 2, "square": 3, "noise": 4}[shape])
    for _ in range(25):
        n = int(rng.integers(2, 4000))
        t = np.cumsum(rng.uniform(0.005, 0.02, n))
        if shape == "sine":
            x = np.sin(t * rng.uniform(0.1, 5.0)) * rng.uniform(0.1, 5.0)
        elif shape == "walk":
            x = np.cumsum(rng.standard_normal(n)) * 0.1
        elif shape == "square":
            x = 2.0 * np.sign(np.sin(t * rng.uniform(0.5, 3.0))) + 0.01 * rng.standard_normal(n)
        else:
            x = rng.standard_normal(n)  # switches every sample: exercises the loop fallback
        rate = float(rng.uniform(0.01, 20.0))
        onset = float(t[rng.integers(0, n)])
        y = faults.rate_saturation(t, x, rate=rate, onset_s=onset)
        expected = x.copy()
        for k in range(max(int(np.argmax(t >= onset - 1e-9)), 1), n):
            step = rate * (t[k] - t[k - 1])
            expected[k] = expected[k - 1] + np.clip(x[k] - expected[k - 1], -step, step)
        np.testing.assert_allclose(y, expected, rtol=0, atol=1e-9)
