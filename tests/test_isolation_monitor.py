"""The trained isolation monitor (aerofdi.monitoring.isolation_monitor) on short JSBSim c172p flights: fit,
decision,
file round trip, command line, and the errors that name their argument."""

from __future__ import annotations

import copy
import json
import math
import warnings
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import scipy.stats
from typer.testing import CliRunner

import aerofdi as af
from aerofdi.cli import app
from aerofdi.errors import (
    CalibrationWarning,
    ConfigurationError,
    InsufficientDataError,
    ModelFileError,
    TimeBaseError,
    UnknownSignalError,
)
from aerofdi.monitoring.isolation_monitor import FORMAT_NAME, gumbel_rate_factor
from aerofdi.monitoring.isolation_report import describe_decision

from manoeuvre_flights import BROADBAND_TRAINING, random_sinusoid

DURATION_S = 150.0
SNR = 50.0
ONSET_S = 100.0
RESULT_KEYS = {"first_alarm_s", "fired", "decision", "candidates", "frozen_from_s", "residuals"}


def _scenario(name: str, seed: int, excitation):
    from aerofdi.sim import Noise, Turbulence, load_scenario

    base = load_scenario("seed1-healthy")
    return replace(
        base,
        name=name,
        run=replace(base.run, duration_s=DURATION_S, seed=seed),
        excitation=excitation,
        noise=Noise(snr=None),  # noise of a fixed std is added below, as a real sensor's would be
        turbulence=Turbulence(level="none"),
    )


@pytest.fixture(scope="module")
def flights() -> dict:
    """Calm air, 150 s each: 2 broadband training flights, 6 calibration and 2 held-out flights on other
    sinusoids; white noise of a fixed std per sensor (SNR 50 of the first calibration flight)."""
    from aerofdi.sim import MEASURED, Excitation, simulate_many

    rng = np.random.default_rng(7)
    multisine, chirp = BROADBAND_TRAINING
    scenarios = [_scenario("train-multisine", 1, multisine), _scenario("train-chirp", 2, chirp)]
    for index in range(6):
        scenarios.append(_scenario(f"cal-{index}", 10 + index, random_sinusoid(rng)))
    for index in range(2):
        shift = float(rng.uniform(-180.0, 180.0))
        paper = Excitation(kind="seed1", omega_deg_s=30.0, phase_deg=(shift,) * 3)
        scenarios.append(_scenario(f"heldout-{index}", 30 + index, paper))
    records = simulate_many(scenarios, processes=2)
    reference = records[2]
    std = {name: float(np.std(reference[f"{name}_true"])) / SNR for name in MEASURED}
    std["psi"] = std["phi"]
    noisy = []
    for index, record in enumerate(records):
        draw = np.random.default_rng([7, index])
        columns = {"t": record["t"].to_numpy(float)}
        for name in MEASURED:
            columns[name] = record[f"{name}_true"].to_numpy(float) + std[name] * draw.standard_normal(
                len(record)
            )
        noisy.append(pd.DataFrame(columns))
    return {"training": noisy[:2], "calibration": noisy[2:8], "heldout": noisy[8:], "std": std}


@pytest.fixture(scope="module")
def monitor(flights) -> af.IsolationMonitor:
    with pytest.warns(CalibrationWarning, match=r"^calibration_records: 6 segment maxima"):
        return af.IsolationMonitor().fit(flights["training"], flights["calibration"])


def _drift(record: pd.DataFrame, sensor: str, slope: float = 0.05) -> pd.DataFrame:
    faulty = record.copy()
    fault = af.Fault("drift", onset_s=ONSET_S, params={"slope": slope})
    faulty[sensor] = fault.apply(record["t"].to_numpy(), record[sensor].to_numpy())
    return faulty


def test_quiet_on_a_held_out_healthy_flight(monitor, flights) -> None:
    report = monitor.evaluate(flights["heldout"][0])
    assert report.first_alarm_s is None
    assert (report.decision, report.fired, report.candidates) == (None, (), ())
    assert report.text == "no alarm"
    assert all(m < th for m, th in zip(report.maxima, report.thresholds, strict=True))
    assert report.monitored_s > 90.0  # 150 s minus the warm-up (skip, the running mean, the integrators)
    assert report.statistics.shape == (report.t.size, 6)
    # the reference faults' unit: the injected noise std, estimated from the training flights
    for name, scale in monitor.reference_scales.items():
        assert scale == pytest.approx(flights["std"][name], rel=0.1), name


def test_names_the_q_gyro_after_the_drift_onset(monitor, flights) -> None:
    healthy = flights["heldout"][1]
    report = monitor.evaluate(_drift(healthy, "q"))
    assert report.decision == "q"
    assert report.text == "q gyro"
    assert report.fired == ("q", "w_dot")  # the pitch rate enters the vertical force equation: q u
    assert ONSET_S < report.first_alarm_s < ONSET_S + 5.0  # 0.05 deg/s^2: found within seconds
    # the vertical force equation sees the pitch-rate drift first (q u: ~170 ft/s times the drift)
    assert report.residual_first_alarm_s[5] == report.first_alarm_s < report.residual_first_alarm_s[1]
    assert report.first_alarm_s <= report.decision_s <= report.first_alarm_s + monitor.hold_s
    # the fast path of the benchmark (only the reached residual, from the onset on) agrees
    fault = af.Fault("drift", onset_s=ONSET_S, params={"slope": 0.05})
    outcome = monitor.evaluate_fault(monitor.state(healthy), "q", fault, horizon_s=40.0)
    assert outcome.decision == "q"
    assert outcome.delay_s == pytest.approx(report.first_alarm_s - ONSET_S, abs=0.011)
    # a roll-gyro drift and a pitch-attitude drift: named by their hypotheses
    assert monitor.evaluate(_drift(healthy, "p", 0.1)).decision == "p"
    theta = monitor.evaluate(_drift(healthy, "theta", 0.1))
    assert theta.decision == "theta"
    assert {"q", "u_dot"} <= set(theta.fired)  # the pitch rate and the gravity check


def test_save_load_round_trip_is_exact(monitor, flights, tmp_path) -> None:
    path = tmp_path / "monitor.json"
    monitor.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["monitor.json"]  # atomic: no temporary left
    content = json.loads(path.read_text())
    assert content["format"] == FORMAT_NAME
    assert content["format_version"] == 2
    assert content["aerofdi_version"] == af.__version__
    assert content["sensors"] == monitor.sensors
    assert content["settings"]["isolation"] == "hypotheses"
    assert all(len(channel["scales"]) == 20 for channel in content["detector"]["channels"])
    loaded = af.IsolationMonitor.load(path)
    assert loaded.to_dict() == monitor.to_dict()
    assert loaded.bank.patterns == monitor.bank.patterns  # frozenset keys restored
    np.testing.assert_array_equal(loaded.bank.force_parameters, monitor.bank.force_parameters)
    faulty = _drift(flights["heldout"][1], "q")
    before, after = monitor.evaluate(faulty), loaded.evaluate(faulty)
    assert np.array_equal(before.statistics, after.statistics, equal_nan=True)
    assert after.to_dict() == before.to_dict()


def test_bank_with_an_identified_fir_round_trips() -> None:
    rng = np.random.default_rng(3)
    n = 6000
    t = np.arange(n) * 0.01
    ay = rng.standard_normal(n)
    phi = np.cumsum(rng.standard_normal(n)) * 0.01
    record = {"t": t, "ay": ay, "phi": phi, "beta": 0.5 * ay + 0.2 * np.roll(phi, 1)}
    bank = af.ResidualBank([af.ResidualSpec("beta", ("ay", "phi"), r=3, d=3)]).fit([record], skip_s=0.0)
    bank.patterns = {"beta": {frozenset({0}): 4}, "ay": {}}  # ay: learned, never fired
    copy_ = af.ResidualBank.from_dict(json.loads(json.dumps(bank.to_dict())))
    assert copy_.patterns == bank.patterns
    np.testing.assert_array_equal(copy_.models[0].coefficients, bank.models[0].coefficients)
    assert np.array_equal(copy_.residuals(record), bank.residuals(record), equal_nan=True)
    content = bank.to_dict()
    content["patterns"] = {"beta": [{"fired": ["alpha"], "count": 1}]}
    with pytest.raises(UnknownSignalError, match=r"^fired:"):
        af.ResidualBank.from_dict(content)


def test_corrupt_monitor_files_raise_model_file_error(monitor, tmp_path) -> None:
    good = monitor.to_dict()

    def write(name: str, content) -> str:
        path = tmp_path / name
        path.write_text(content if isinstance(content, str) else json.dumps(content))
        return str(path)

    newer = dict(good, format_version=3)
    missing = {k: v for k, v in good.items() if k != "detector"}
    short = dict(good, thresholds=good["thresholds"][:5])
    bad_filter = copy.deepcopy(good)
    bad_filter["detector"]["channels"][0]["whitener"]["coefficients"][0] = 2.0
    bad_pattern = copy.deepcopy(good)
    bad_pattern["bank"]["patterns"]["q"] = [{"fired": ["q", "x_dot"], "count": 3}]
    cases = {
        "text.json": ("{not json", "not a JSON file"),
        "list.json": ([1, 2], "not an aerofdi isolation monitor"),
        "other.json": (dict(good, format="aerofdi.transmissibility"), "not an aerofdi isolation monitor"),
        "newer.json": (newer, "format_version 3"),
        "missing.json": (missing, "missing detector"),
        "short.json": (short, "thresholds"),
        "filter.json": (bad_filter, "coefficients"),
        "pattern.json": (bad_pattern, "x_dot"),
    }
    for name, (content, problem) in cases.items():
        with pytest.raises(ModelFileError, match=r"^path: ") as caught:
            af.IsolationMonitor.load(write(name, content))
        assert problem in str(caught.value), (name, str(caught.value))
    with pytest.raises(ModelFileError, match=r"^path: cannot read"):
        af.IsolationMonitor.load(tmp_path / "absent.json")


def test_errors_name_the_argument(monitor, flights) -> None:
    healthy = flights["heldout"][0]
    with pytest.raises(UnknownSignalError, match=r"^record: no column ax "):
        monitor.evaluate(healthy.drop(columns=["ax"]))
    with pytest.raises(TimeBaseError, match=r"^record: its sample step 0\.02 s"):
        monitor.evaluate(healthy.iloc[::2].reset_index(drop=True))
    with pytest.raises(InsufficientDataError, match=r"^record: "):
        monitor.evaluate(healthy.iloc[:3000])  # 30 s: all warm-up
    with pytest.raises(ConfigurationError, match=r"^monitor: not fitted"):
        af.IsolationMonitor().evaluate(healthy)
    training, calibration = flights["training"], flights["calibration"]
    with pytest.raises(UnknownSignalError, match=r"^training_records\[1\]: no column psi"):
        af.IsolationMonitor().fit([training[0], training[1].drop(columns=["psi"])], calibration)
    with pytest.raises(InsufficientDataError, match=r"^calibration_records: 3 flight\(s\) given"):
        af.IsolationMonitor().fit(training, calibration[:3])
    short = [c.iloc[:6000] for c in calibration]  # 60 s: too short to be monitored
    with pytest.raises(InsufficientDataError, match=r"^calibration_records\[0\]: 60 s long"):
        af.IsolationMonitor().fit(training, short)
    with pytest.raises(InsufficientDataError, match=r"^training_records\[0\]: "):
        af.IsolationMonitor().fit([t.iloc[:8000] for t in training], calibration)
    with pytest.raises(af.errors.InputValueError, match=r"^far_per_hour: 10000 alarms/h over 6 residuals"):
        af.IsolationMonitor().fit(training, calibration, far_per_hour=1e4)
    with pytest.raises(af.errors.InputValueError, match=r"^calibration_records: expected a sequence"):
        af.IsolationMonitor().fit(training, calibration[0])


def test_warns_only_when_the_rate_cannot_be_trusted(monitor) -> None:
    rng = np.random.default_rng(5)
    trial = copy.deepcopy(monitor)
    # per-flight maxima of 500-s flights, one column per residual
    many = [3.0 + 0.3 * rng.gumbel(size=(500, 6)) for _ in range(100)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationWarning)
        trial.calibrate(many, dt=1.0)  # 100 flights: a factor below 3
    assert trial.calibration["rate_uncertainty_factor"] < 3.0
    with pytest.warns(CalibrationWarning, match=r"About \d+ healthy flights"):
        trial.calibrate(many[:20], dt=1.0)


def test_gumbel_rate_factor_matches_a_monte_carlo_of_the_fit() -> None:
    """The threshold's spread over repeated calibrations, in Gumbel scales, is the formula's."""
    n, p = 40, 1e-3
    rng = np.random.default_rng(11)
    estimates = []
    for _ in range(300):
        loc, scale = scipy.stats.gumbel_r.fit(rng.gumbel(size=n))
        estimates.append(scipy.stats.gumbel_r.isf(p, loc=loc, scale=scale))
    observed = float(np.std(estimates))  # true scale 1
    assert math.log(gumbel_rate_factor(n, p)) == pytest.approx(observed, rel=0.15)
    assert gumbel_rate_factor(4 * n, p) == pytest.approx(math.sqrt(gumbel_rate_factor(n, p)), rel=1e-12)


def test_decision_in_plain_words() -> None:
    assert describe_decision("q", ("q",)) == "q gyro"
    assert describe_decision("undetermined", ("phi", "p")) == "undetermined between phi and p"
    assert (
        describe_decision("undetermined", ("ay", "beta", "vt_kt"))
        == "undetermined between ay, beta and vt_kt"
    )
    assert describe_decision("undetermined", ()).startswith("undetermined (no sensor")
    assert describe_decision(None) == "no alarm"


def test_command_line_fits_and_runs_on_files(monitor, flights, tmp_path) -> None:
    paths = {}
    for role in ("training", "calibration", "heldout"):
        for index, record in enumerate(flights[role]):
            paths[(role, index)] = af.write_flight(tmp_path / f"{role}-{index}.parquet", record)
    faulty = af.write_flight(tmp_path / "q-drift.parquet", _drift(flights["heldout"][1], "q"))
    runner = CliRunner()
    output = tmp_path / "monitor.json"
    fit = runner.invoke(
        app,
        [
            "isolate-fit",
            str(tmp_path / "training-*.parquet"),  # a quoted glob, expanded like --calibrate's
            "--calibrate",
            str(tmp_path / "calibration-*.parquet"),
            "-o",
            str(output),
        ],
    )
    assert fit.exit_code == 0, fit.output
    assert "warning:" in fit.output  # six calibration flights cannot support 0.01 per hour
    saved = json.loads(output.read_text())
    assert saved["thresholds"] == monitor.to_dict()["thresholds"]  # the CLI fits what the API fits
    assert saved["bank"]["patterns"] == monitor.to_dict()["bank"]["patterns"]

    run = runner.invoke(app, ["isolate", str(faulty), "--monitor", str(output), "--json"])
    assert run.exit_code == 0, run.output
    result = json.loads(run.stdout)
    assert set(result) == RESULT_KEYS
    assert (result["decision"], result["fired"]) == ("q", ["q", "w_dot"])
    assert ONSET_S < result["first_alarm_s"] < ONSET_S + 5.0
    assert [r["name"] for r in result["residuals"]] == ["p", "q", "r", "u_dot", "v_dot", "w_dot"]
    q = result["residuals"][1]
    assert set(q) == {"name", "threshold", "max", "first_alarm_s"}
    assert q["max"] > q["threshold"]
    assert (
        min(r["first_alarm_s"] for r in result["residuals"] if r["first_alarm_s"]) == result["first_alarm_s"]
    )

    table = runner.invoke(app, ["isolate", str(faulty), "--monitor", str(output)])
    assert table.exit_code == 0, table.output
    assert "max statistic" in table.output
    assert "decision: q gyro" in table.output
    quiet = runner.invoke(app, ["isolate", str(paths[("heldout", 0)]), "--monitor", str(output)])
    assert "decision: no alarm" in quiet.output

    broken = tmp_path / "broken.json"
    broken.write_text(output.read_text()[:-200])
    bad = runner.invoke(app, ["isolate", str(faulty), "--monitor", str(broken)])
    assert bad.exit_code == 1
    assert "ModelFileError: path:" in bad.output
    af.write_flight(tmp_path / "no-ax.parquet", flights["heldout"][0].drop(columns=["ax"]))
    missing = runner.invoke(app, ["isolate", str(tmp_path / "no-ax.parquet"), "--monitor", str(output)])
    assert missing.exit_code == 1
    assert "UnknownSignalError: record: no column ax" in missing.output
    same = runner.invoke(
        app,
        [
            "isolate-fit",
            str(paths[("training", 0)]),
            "--calibrate",
            str(paths[("training", 0)]),
            "-o",
            "x.json",
        ],
    )
    assert same.exit_code == 1
    assert "also a training flight" in same.output


def test_patterns_ignore_onsets_where_the_healthy_flight_already_alarms(monitor, flights) -> None:
    """Thresholds from flights unlike the training ones must not turn healthy alarms into patterns."""
    trial = copy.deepcopy(monitor)
    trial.isolation = "patterns"  # the first monitor's decision, still available
    states = [trial.state(record) for record in flights["training"]]
    onsets = trial.default_onsets_s(150.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationWarning)  # the monitor's own thresholds: none left out
        learned = trial.learn(states, onsets_s=onsets)
        assert learned["q"]  # the q gyro's reference faults fired
        assert trial.learn(states, onsets_s=onsets) == learned
        later_only = trial.learn(states, onsets_s=onsets[1:])
    # a healthy excursion of the p statistic 10 s after the first onset, on both training flights
    spiked = copy.deepcopy(states)
    index = trial.names.index("p")
    for state in spiked:
        state.statistic[round((onsets[0] + 10.0) / trial.dt), index] = 1e6
    with pytest.warns(
        CalibrationWarning, match=r"^states: 2 of 6 reference-fault onsets left out .*\(residuals p\)"
    ):
        assert trial.learn(spiked, onsets_s=onsets) == later_only
    trial.thresholds = [replace(th, value=1e-9) for th in trial.thresholds]
    with pytest.raises(InsufficientDataError, match=r"^states: every training record alarms"):
        trial.learn(states, onsets_s=onsets)


def test_a_long_record_read_in_windows_gives_the_same_report(monitor, flights, tmp_path) -> None:
    """aerofdi isolate on a record too long for memory reads it in overlapping windows (issue 19)."""
    from aerofdi.monitoring.chunked import isolate_file

    for label, record in (
        ("healthy", flights["heldout"][0]),
        ("q drift", _drift(flights["heldout"][1], "q")),
        ("theta drift", _drift(flights["heldout"][1], "theta", 0.1)),
    ):
        path = tmp_path / "long.parquet"
        af.write_flight(path, record)
        memory = monitor.evaluate(af.read_flight(path))
        chunked = isolate_file(monitor, path, chunk_rows=2500)  # 150 s in 6 windows
        expected, got = memory.to_dict(), chunked.to_dict()
        # the statistics agree to rounding (FFT convolutions of other lengths): maxima to 1e-9
        maxima = [row.pop("max") for row in expected["residuals"]]
        assert [row.pop("max") for row in got["residuals"]] == pytest.approx(maxima, rel=1e-9), label
        assert got == expected, label  # alarms, first alarms, fired set and decision: identical
        assert (chunked.decision_s, chunked.monitored_s) == (memory.decision_s, memory.monitored_s), label


def test_a_clipped_air_angle_is_named_by_its_frozen_reading(monitor, flights) -> None:
    """A saturated angle of attack departs from the true angle, which its reading no longer shows, while
    the normal accelerometer still follows it: the hypotheses can prefer a_z. The reading itself sits at
    its limit, without the noise every healthy sample carries, and that names it."""
    healthy = flights["heldout"][1]
    alpha = healthy["alpha"].to_numpy()
    upper = float(np.median(alpha) + 0.5 * np.std(alpha))
    faulty = healthy.copy()
    fault = af.Fault("saturation", onset_s=ONSET_S, params={"upper": upper, "lower": -90.0})
    faulty["alpha"] = fault.apply(healthy["t"].to_numpy(), alpha)
    report = monitor.evaluate(faulty)
    assert report.first_alarm_s is not None
    assert report.decision == "alpha"
    run = monitor.last_frozen["alpha"]
    assert run.evident
    assert healthy["t"].to_numpy()[run.start] >= ONSET_S
    assert report.frozen_from_s == pytest.approx(healthy["t"].to_numpy()[run.start])
    assert report.to_dict()["frozen_from_s"] == report.frozen_from_s
    assert not any(r.evident for s, r in monitor.last_frozen.items() if s != "alpha")
    # a drift keeps its noise: no frozen reading, the hypotheses decide as before
    drift = monitor.evaluate(_drift(healthy, "q"))
    assert drift.decision == "q"
    assert drift.frozen_from_s is None
    assert not any(r.evident for r in monitor.last_frozen.values())


def test_training_and_calibration_flights_of_different_sensor_noise_are_reported() -> None:
    """Whiteners fitted on noisy training flights do not whiten noise-free calibration flights: the
    thresholds come out 100-1000 times too high and the monitor goes blind, so the fit says so."""
    from aerofdi.monitoring.isolation_monitor import _warn_noise_mismatch

    t = np.arange(3000) * 0.01
    smooth = np.sin(2 * np.pi * 0.2 * t)

    def record(alpha_noise: float, seed: int) -> dict:
        local = np.random.default_rng(seed)
        return {
            "alpha": smooth + alpha_noise * local.standard_normal(t.size),
            "q": smooth + 0.05 * local.standard_normal(t.size),
        }

    noisy = [record(0.05, k) for k in range(2)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_noise_mismatch(["alpha", "q"], noisy, [record(0.06, 10 + k) for k in range(3)])  # alike
    with pytest.warns(CalibrationWarning, match=r"alpha 0\.0\d+ / 0\.00\d+") as caught:
        _warn_noise_mismatch(["alpha", "q"], noisy, [record(0.001, 20 + k) for k in range(3)])
    assert "q " not in str(caught[0].message)
