"""Airspeed schedules of linear models and known inputs in aerofdi's diagnosis (issue 18)."""

import numpy as np
import pytest
import scipy.signal

from aerofdi import errors
from aerofdi.diagnosis.robust import RobustDiagnoser, RobustSettings, offtrim_error
from aerofdi.diagnosis.schedule import blend_weights, model_schedule, schedule_epsilon, trim_airspeed
from aerofdi.linear.model import LinearModel


def test_blend_weights_are_the_linear_interpolation_between_neighbouring_trims():
    trims = [100.0, 110.0, 130.0]
    weights = blend_weights(np.array([90.0, 100.0, 105.0, 115.0, 130.0, 150.0, np.nan]), trims)
    expected = [
        [1.0, 0.0, 0.0],  # held below the slowest trim
        [1.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.0, 0.75, 0.25],  # a quarter of the way from 110 to 130
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],  # held above the fastest
    ]
    np.testing.assert_allclose(weights[:-1], expected, atol=1e-12)
    assert np.all(np.isnan(weights[-1]))
    with pytest.raises(errors.ConfigurationError, match="trim_speeds"):
        blend_weights(np.ones(3), [110.0, 100.0])


def test_schedule_epsilon_is_the_blends_dynamic_pressure_error():
    # one trim: the familiar V^2 / V0^2 - 1
    speed = np.array([90.0, 100.0, 115.0])
    np.testing.assert_allclose(schedule_epsilon(speed, [100.0]), speed**2 / 100.0**2 - 1.0)
    # two trims 10 % apart, halfway: 105^2 (0.5 / 100^2 + 0.5 / 110^2) - 1, by hand
    assert schedule_epsilon(np.array([105.0]), [100.0, 110.0])[0] == pytest.approx(
        11025.0 * (0.5e-4 + 0.5 / 12100.0) - 1.0, rel=1e-12
    )
    # between trims 10 % apart the blend's error stays under 0.7 %, a single trim's reaches 21 %
    grid = np.linspace(100.0, 110.0, 101)
    assert np.max(np.abs(schedule_epsilon(grid, [100.0, 110.0]))) < 0.007
    assert schedule_epsilon(np.array([110.0]), [100.0])[0] == pytest.approx(0.21)
    # offtrim_error with a schedule uses that epsilon
    velocity = np.column_stack([np.full(50, 105.0), np.zeros(50), np.zeros(50)])
    trims = np.array([[110.0, 0.0, 0.0], [100.0, 0.0, 0.0]])  # any order
    error = offtrim_error(velocity, trims, np.full(50, 2.0), 10)
    assert error[-1] == pytest.approx(2.0 * (11025.0 * (0.5e-4 + 0.5 / 12100.0) - 1.0), rel=1e-9)
    with pytest.raises(errors.ConfigurationError, match="distinct"):
        offtrim_error(velocity, np.array([[100.0, 0, 0], [100.0, 0, 0]]), np.ones(50), 10)


def _model(speed, *, outputs=("u", "v", "w", "p"), inputs=("da",), dt=0.01, seed=0):
    rng = np.random.default_rng(seed)
    n = 4
    A = np.diag(rng.uniform(0.5, 0.9, n))
    B = rng.standard_normal((n, len(inputs)))
    C = rng.standard_normal((len(outputs), n))
    D = np.zeros((len(outputs), len(inputs)))
    y0 = dict.fromkeys(outputs, 0.0)
    if "u" in outputs:
        y0["u"] = speed
    trim = {"y0": y0, "u0": dict.fromkeys(inputs, 0.0)}
    return LinearModel(
        A,
        B,
        C,
        D,
        dt=dt,
        state_names=("a", "b", "c", "d"),
        input_names=inputs,
        output_names=outputs,
        trim=trim,
    )


def test_model_schedule_sorts_by_trim_airspeed_and_refuses_what_cannot_be_blended():
    fast, slow = _model(190.0), _model(170.0)
    assert trim_airspeed(fast) == pytest.approx(190.0)
    assert model_schedule([fast, slow]) == (slow, fast)
    assert model_schedule(fast) == (fast,)
    with pytest.raises(errors.ConfigurationError, match="empty"):
        model_schedule([])
    with pytest.raises(errors.ConfigurationError, match="same trim airspeed"):
        model_schedule([fast, _model(190.0)])
    with pytest.raises(errors.ConfigurationError, match="output_names"):
        model_schedule([fast, _model(170.0, outputs=("u", "v", "w", "q"))])
    with pytest.raises(errors.ConfigurationError, match="dt"):
        model_schedule([fast, _model(170.0, dt=0.02)])
    with pytest.raises(errors.ConfigurationError, match="u v w"):
        model_schedule([_model(190.0, outputs=("p", "q")), _model(170.0, outputs=("p", "q"))])
    with pytest.raises(errors.ConfigurationError, match="LinearModel"):
        model_schedule([fast, "slow.npz"])


def _record_of(model, u, extra):
    """Noise-free outputs of a discrete model driven by ``u`` (columns in input order), plus trim outputs."""
    system = scipy.signal.dlti(model.A, model.B, model.C, model.D, dt=model.dt)
    _, y, _ = scipy.signal.dlsim(system, u)
    record = {"t": np.arange(u.shape[0]) * model.dt}
    for index, name in enumerate(model.output_names):
        record[name] = y[:, index] + model.trim["y0"][name]
    record.update(extra)
    return record


def test_a_known_input_is_removed_and_not_diagnosed():
    """A model with the throttle: taken as known, the aileron estimate is the command; reconstructed
    without it, the throttle's response is read as aileron."""
    model = _model(170.0, inputs=("da", "thr"), seed=4)
    rng = np.random.default_rng(5)
    count = 3000
    t = np.arange(count) * model.dt
    da = 2.0 * np.sin(2 * np.pi * 0.3 * t)
    thr = np.where(t > 15.0, 2.0, 0.0) + 0.5 * np.sin(2 * np.pi * 0.1 * t + rng.uniform())
    record = _record_of(
        model, np.column_stack([da, thr]), {"da_cmd": da, "da_link": da, "thr_cmd": thr, "n1": 80 + 20 * thr}
    )
    settings = RobustSettings(known_inputs=("thr",), trajectory=False, adaptive_s=None)
    diagnoser = RobustDiagnoser(model, settings)
    assert diagnoser.inputs == ("da",)
    assert diagnoser.known_inputs == ("thr",)
    report = diagnoser.diagnose(record)
    assert set(report.results) == {"aileron"}  # the engine is not diagnosed
    estimate = report.estimates["da_hat"].to_numpy()
    b, a = scipy.signal.butter(2, 2.0, fs=100.0)
    filtered = scipy.signal.lfilter(b, a, da)
    late = t > 5.0
    assert np.nanmax(np.abs(estimate[late] - filtered[late])) < 1e-6
    assert report.results["aileron"].case == 1
    # the throttle ignored: its response lands in the aileron estimate
    reduced = LinearModel(
        model.A,
        model.B[:, :1],
        model.C,
        model.D[:, :1],
        dt=model.dt,
        state_names=model.state_names,
        input_names=("da",),
        output_names=model.output_names,
        trim=model.trim,
    )
    blind = RobustDiagnoser(reduced, settings).diagnose(record).estimates["da_hat"].to_numpy()
    assert np.nanmax(np.abs(blind[late] - filtered[late])) > 0.05
    with pytest.raises(errors.ConfigurationError, match="known_inputs"):
        RobustSettings(known_inputs="thr")
    with pytest.raises(errors.ConfigurationError, match="no model input"):
        RobustDiagnoser(_model(170.0, inputs=("thr",)), settings)


def test_a_schedule_of_one_model_is_the_model_and_a_blend_stays_between_its_members():
    slow, fast = _model(170.0, seed=7), _model(190.0, seed=8)
    count = 2000
    t = np.arange(count) * slow.dt
    da = np.sin(2 * np.pi * 0.4 * t)
    record = _record_of(slow, da[:, None], {"da_cmd": da, "da_link": da})
    record["u"] = record["u"] - 170.0 + 180.0  # halfway between the trims, in u
    settings = RobustSettings(trajectory=False, adaptive_s=None)
    one = RobustDiagnoser([slow], settings).diagnose(record).estimates["da_hat"].to_numpy()
    alone = RobustDiagnoser(slow, settings).diagnose(record).estimates["da_hat"].to_numpy()
    np.testing.assert_array_equal(one, alone)
    blend = RobustDiagnoser([fast, slow], settings).diagnose(record)
    from_fast = RobustDiagnoser(fast, settings).diagnose(record).estimates["da_hat"].to_numpy()
    b, a = scipy.signal.butter(2, 2.0, fs=100.0)
    low = [
        scipy.signal.lfilter(b, a, x, zi=scipy.signal.lfilter_zi(b, a) * x[0])[0]
        for x in (record["u"], record["v"], record["w"])
    ]  # the measured airspeed, low-passed like the outputs
    weight_slow = np.clip((190.0 - np.sqrt(sum(x**2 for x in low))) / 20.0, 0.0, 1.0)
    expected = weight_slow * alone + (1.0 - weight_slow) * from_fast
    np.testing.assert_allclose(blend.estimates["da_hat"].to_numpy(), expected, atol=1e-9, equal_nan=True)
    assert blend.estimates.attrs["aerofdi"]["reconstruction"]["schedule_airspeeds"] == [170.0, 190.0]


def test_linearize_schedule_trims_each_airspeed_and_reports_the_ones_it_cannot():
    from aerofdi.sim import linearize_schedule
    from aerofdi.sim.trim import KT_TO_FPS, TrimCondition

    condition = TrimCondition(altitude_ft=8000.0, airspeed_kt=100.58)
    models, skipped = linearize_schedule(
        "c172p", condition, ["u", "v", "w", "p", "q", "r"], [110.0, 95.0, 160.0]
    )
    assert [speed for speed, _ in skipped] == [160.0]  # beyond the c172p's level-flight speed at 8000 ft
    assert "trim" in skipped[0][1].lower()
    assert [round(m.trim["vt_kt"], 6) for m in models] == [95.0, 110.0]
    for model, speed in zip(models, (95.0, 110.0), strict=True):
        assert model.trim["x0"]["vt"] == pytest.approx(speed * KT_TO_FPS, rel=1e-6)
        assert trim_airspeed(model) == pytest.approx(speed * KT_TO_FPS, rel=1e-3)
    assert model_schedule(models[::-1]) == tuple(models)
    with pytest.raises(errors.InputValueError, match="distinct"):
        linearize_schedule("c172p", condition, ["u"], [100.0, 100.0])
    with pytest.raises(errors.TrimFailureError):
        linearize_schedule("c172p", condition, ["u"], [170.0])
