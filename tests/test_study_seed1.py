"""Paper 1, Section V study (aerofdi.studies.seed1): one reduced run checked against independent numbers."""

import json

import numpy as np
import pytest
import scipy.stats

from aerofdi import errors
from aerofdi.identification.transmissibility import Transmissibility
from aerofdi.report import Report
from aerofdi.studies.seed1 import Seed1Result, Seed1Settings, noise_only_residual_std, run_seed1

SNR = 50.0
DRIFT_SENSORS = ("p", "q", "r")


@pytest.fixture(scope="module")
def study():
    calls = []
    result = run_seed1(Seed1Settings.quick(), progress=lambda message, fraction: calls.append(fraction))
    return result, calls


def _columns(record, names):
    return np.column_stack([np.asarray(record[name], dtype=float) for name in names])


def _trailing_norm(e, w):
    """sqrt(sum_{j=k-w}^{k} e_j^2) by direct convolution; NaN where the window holds a NaN."""
    squares = np.convolve(np.nan_to_num(e) ** 2, np.ones(w + 1))[: e.size]
    holes = np.convolve(np.isnan(e).astype(float), np.ones(w + 1))[: e.size] > 0
    out = np.sqrt(squares)
    out[holes] = np.nan
    out[:w] = np.nan
    return out


def test_quick_keeps_the_paper_flight_and_indices():
    quick, paper = Seed1Settings.quick(), Seed1Settings()
    for name in ("duration_s", "dt", "train", "validate", "r", "d", "w", "snr", "drift_slope", "onset_s"):
        assert getattr(quick, name) == getattr(paper, name)
    assert paper.train == (2500, 20000)
    assert paper.validate == (20001, 50000)
    assert quick.calibration_flights < paper.calibration_flights


def test_summary_schema(study):
    result, calls = study
    assert isinstance(result, Seed1Result)
    summary = json.loads(json.dumps(result.summary(), allow_nan=False))  # plain JSON, no NaN/inf
    assert {"cases", "settings", "validation", "false_alarms", "transfer_check"} <= set(summary)
    cases = summary["cases"]
    assert [c["sensor"] for c in cases] == [None, *DRIFT_SENSORS]
    assert [c["fault"] for c in cases] == ["none", "drift", "drift", "drift"]
    keys = {
        "fault",
        "sensor",
        "onset_s",
        "detected_s",
        "delay_s",
        "false_alarms_before_onset",
        "slope_deg_s2",
    }
    for case in cases:
        assert keys <= set(case)
        assert isinstance(case["false_alarms_before_onset"], int)
    for case in cases[1:]:
        assert case["onset_s"] == 300.0
        assert case["slope_deg_s2"] == 0.05
        assert isinstance(case["detected_s"], float)
        assert isinstance(case["delay_s"], float)
    settings = summary["settings"]
    assert (settings["r"], settings["d"], settings["w"], settings["snr"]) == (50, 50, 1000, 50.0)
    assert settings["snr_kind"] == "std"
    assert settings["inputs"] == ["p", "q", "beta"]
    assert settings["outputs"] == ["r"]
    assert settings["train"] == [2500, 20000]
    assert settings["validate"] == [20001, 50000]
    threshold = settings["threshold"]
    assert {"value", "method", "far_per_hour", "healthy_flight_hours", "how"} <= set(threshold)
    assert threshold["method"] == "gumbel"
    assert threshold["value"] > 0
    assert isinstance(threshold["how"], str)
    assert "Gumbel" in threshold["how"]
    assert threshold["healthy_flight_hours"] > 0
    for block in summary["false_alarms"].values():
        assert isinstance(block["alarms"], int)
        assert block["hours"] > 0
    assert summary["validation"]["residual_std"][0] > 0
    # progress: fractions in [0, 1], non-decreasing, ending at 1
    assert calls
    assert all(0.0 <= f <= 1.0 for f in calls)
    assert calls == sorted(calls)
    assert calls[-1] == 1.0


def test_drift_on_each_gyro_is_detected_after_onset_with_no_alarm_before(study):
    result, _ = study
    assert result.case(None)["false_alarms_before_onset"] == 0
    assert result.case(None)["first_alarm_s"] is None
    for sensor in DRIFT_SENSORS:
        case = result.case(sensor)
        assert case["detected_s"] is not None, sensor
        assert case["detected_s"] > 300.0
        assert case["delay_s"] == pytest.approx(case["detected_s"] - 300.0)
        assert case["false_alarms_before_onset"] == 0
        assert case["first_alarm_s"] == case["detected_s"]  # the first alarm of the record is the detection


def test_detection_times_from_an_independent_causal_statistic(study):
    """Drift added by hand, residual, trailing norm by convolution, first crossing at t_k + d T_s."""
    result, _ = study
    s, record = result.settings, result.record
    t = record["t"].to_numpy(float)
    for sensor in DRIFT_SENSORS:
        faulty = {name: record[name].to_numpy(float).copy() for name in s.inputs + s.outputs}
        faulty[sensor] += np.where(t >= s.onset_s, s.drift_slope * (t - s.onset_s), 0.0)
        e = result.model.residual(_columns(faulty, s.inputs), _columns(faulty, s.outputs))[:, 0]
        e[: s.monitor_from] = np.nan
        statistic = _trailing_norm(e, s.w)
        alarm_time = t + s.d * s.dt
        above = np.flatnonzero(statistic > result.threshold.value)
        assert alarm_time[above[0]] >= s.onset_s
        assert result.case(sensor)["detected_s"] == pytest.approx(alarm_time[above[0]], abs=1e-9)
        np.testing.assert_allclose(result.curves[sensor]["trailing"], statistic, rtol=1e-9, equal_nan=True)


def test_forward_window_is_the_paper_eq23_and_looks_ahead(study):
    result, _ = study
    s = result.settings
    w = s.w
    forward, trailing = result.curves["p"]["forward"], result.curves["p"]["trailing"]
    np.testing.assert_allclose(forward[:-w], trailing[w:], rtol=1e-12, equal_nan=True)
    # the forward E rises before the fault: at t = 295 s its window already holds drifting samples
    k = round(295.0 / s.dt)
    assert forward[k] > 1.2 * result.curves["none"]["forward"][k]
    assert trailing[k] == pytest.approx(result.curves["none"]["trailing"][k], rel=1e-12)


def test_identification_uses_the_paper_samples(study):
    result, _ = study
    s, record = result.settings, result.record
    u, y = _columns(record, s.inputs), _columns(record, s.outputs)
    independent = Transmissibility(r=50, d=50).fit(u[2500:20001], y[2500:20001])
    np.testing.assert_allclose(result.model.coefficients, independent.coefficients, rtol=1e-9, atol=1e-12)
    assert result.model.coefficients.shape == (101, 1, 3)


def test_validation_residual_is_at_the_noise_level(study):
    """Residual std vs the analytic noise-only level sqrt(sigma_r^2 + sum_j H_j diag(sigma_in^2) H_j^T)."""
    result, _ = study
    s, record = result.settings, result.record
    sigma = {name: np.std(record[f"{name}_true"].to_numpy(float)) / SNR for name in s.inputs + s.outputs}
    for name, value in sigma.items():  # the flight's noise really has that level
        realized = np.std(record[name].to_numpy(float) - record[f"{name}_true"].to_numpy(float))
        assert realized == pytest.approx(value, rel=0.02), name
    H = result.model.coefficients[:, 0, :]
    noise_only = np.sqrt(
        sigma["r"] ** 2 + sum(np.sum(H[:, c] ** 2) * sigma[n] ** 2 for c, n in enumerate(s.inputs))
    )
    e = result.model.residual(_columns(record, s.inputs), _columns(record, s.outputs))[20001:50001, 0]
    e = e[np.isfinite(e)]
    residual_std = np.std(e)
    assert noise_only <= residual_std <= 1.3 * noise_only
    assert result.validation["noise_only_std"][0] == pytest.approx(noise_only, rel=1e-9)
    assert result.validation["residual_std"][0] == pytest.approx(residual_std, rel=1e-9)
    # the excess is model error: the model on the noise-free signals, and the variances add up
    true_in = _columns(record, [f"{n}_true" for n in s.inputs])
    true_out = _columns(record, [f"{n}_true" for n in s.outputs])
    model_error = result.model.residual(true_in, true_out)[20001:50001, 0]
    model_error = np.std(model_error[np.isfinite(model_error)])
    assert residual_std**2 == pytest.approx(noise_only**2 + model_error**2, rel=0.05)
    assert model_error < noise_only


def test_threshold_comes_from_other_flights_with_other_trajectories(study):
    result, _ = study
    s = result.settings
    calibration = result.calibration
    assert result.threshold.segments == s.calibration_flights
    assert s.seed not in calibration["seeds"]
    assert not set(calibration["seeds"]) & set(calibration["heldout_seeds"])
    phases = [tuple(item["phase_deg"]) for item in calibration["excitation"]]
    assert len(set(phases)) == len(phases)  # every flight has its own excitation phase
    for item in calibration["excitation"]:  # ... common to the three surfaces (a time shift)
        offsets = np.asarray(item["phase_deg"])
        assert np.ptp(offsets) == pytest.approx(0.0, abs=1e-9)
    # the Gumbel quantile of the per-flight maxima for 0.01 alarms per flight hour
    maxima = np.asarray(calibration["maxima"])
    loc, scale = scipy.stats.gumbel_r.fit(maxima)
    probability = s.far_per_hour * result.threshold.segment_s / 3600.0
    assert result.threshold.value == pytest.approx(
        scipy.stats.gumbel_r.isf(probability, loc, scale), rel=1e-6
    )
    assert result.threshold.value > maxima.max()
    held = result.false_alarms["heldout"]
    assert held["flights"] == s.heldout_flights
    assert held["hours"] == pytest.approx(
        s.heldout_flights * (s.samples - s.monitor_from - s.w - s.d) * s.dt / 3600
    )
    expected = sum(int(m > result.threshold.value) for m in calibration["heldout_maxima"])
    assert held["flights_with_alarm"] == expected


def test_transfer_check_reports_the_shipped_scenario(study):
    result, _ = study
    transfer = result.transfer
    assert len(transfer["flights"]) == result.settings.transfer_flights
    for flight in transfer["flights"]:
        assert flight["max_E_over_threshold"] == pytest.approx(flight["max_E"] / result.threshold.value)
        assert flight["alarms"] >= int(flight["max_E"] > result.threshold.value)


def test_report_section_writes_the_figures(study, tmp_path):
    result, _ = study
    report = Report("seed1", tmp_path)
    result.add_to_report(report)
    path = report.write()
    names = sorted(p.name for p in report.figures)
    assert names == [
        "seed1_fig1_markov.png",
        "seed1_fig2_prediction.png",
        "seed1_fig3_windowed_norm.png",
        "seed1_fig4_threshold.png",
    ]
    for figure in report.figures:
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert figure.stat().st_size > 10_000
    text = path.read_text()
    assert text.count("data:image/png;base64,") == 4
    assert "FORWARD window" in text
    assert "trailing" in text
    assert f"{result.threshold.value:.4g}" in text
    assert "Trained on a single-frequency excitation" in text  # issue 6: the check, in the report


def test_excitation_check_says_the_paper_training_is_one_frequency_one_direction(study):
    result, _ = study
    check = result.summary()["excitation_check"]
    assert check["names"] == list(result.settings.inputs)
    assert check["single_frequency"]
    assert check["frequency_groups"] == 1
    low, high = (float(v) for v in check["warnings"][0].split("within ")[1].split(" Hz")[0].split("-"))
    assert low <= 30.0 / 360.0 <= high  # paper 1's Omega = 30 deg/s = 0.0833 Hz
    assert check["independent_directions"] == 1  # three surfaces at fixed ratios: one direction
    assert any("move together" in text for text in check["warnings"])


def test_noise_only_level_matches_monte_carlo():
    rng = np.random.default_rng(3)
    H = rng.standard_normal((7, 2, 3)) * 0.3
    sigma_in, sigma_out = np.array([0.5, 1.0, 2.0]), np.array([0.2, 0.7])
    n = 400_000
    noise_in = rng.standard_normal((n, 3)) * sigma_in
    noise_out = rng.standard_normal((n, 2)) * sigma_out
    e = noise_out.copy()
    for j in range(7):  # e(k) = n_o(k) - sum_j H_j n_i(k - j) over 7 lags
        e[6:] -= noise_in[6 - j : n - j] @ H[j].T
    np.testing.assert_allclose(
        np.std(e[6:], axis=0), noise_only_residual_std(H, sigma_in, sigma_out), rtol=0.01
    )
    with pytest.raises(errors.InputValueError, match="coefficients"):
        noise_only_residual_std(H, sigma_in[:2], sigma_out)


@pytest.mark.parametrize(
    ("changes", "argument"),
    [
        ({"inputs": ("p", "x")}, "inputs"),
        ({"outputs": ("p",)}, "outputs"),
        ({"validate": (15000, 50000)}, "validate"),
        ({"train": (2500, 60000)}, "train"),
        ({"onset_s": 600.0}, "onset_s"),
        ({"snr_kind": "db"}, "snr_kind"),
        ({"threshold_method": "guess"}, "threshold_method"),
        ({"calibration_flights": 0}, "calibration_flights"),
        ({"w": 0}, "w"),
    ],
)
def test_bad_settings_name_the_argument(changes, argument):
    with pytest.raises(errors.InputValueError, match=f"^{argument}"):
        Seed1Settings(**changes)


def test_figures_draw_beside_a_folder_named_like_a_mathtext_font(study, tmp_path, monkeypatch):
    """The README's own ``--output-dir cal/`` leaves a folder ``cal`` in the working directory; matplotlib
    (3.11) resolves the font of ``\\mathcal`` by that name and opened the folder (IsADirectoryError in
    ``aerofdi demo``). No figure may depend on what the working directory holds."""
    result, _ = study
    (tmp_path / "cal").mkdir()
    monkeypatch.chdir(tmp_path)
    report = Report("seed1", tmp_path / "out")
    result.add_to_report(report)
    assert len(report.figures) == 4
