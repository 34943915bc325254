"""Health monitor (issue 14, parts 2-5): real ALFA flights, leaks refused, missing signals, files, CLI.

Real-data tests read ``../shared/data/alfa`` beside the checkout and skip when it is absent. The onsets
they check against come from the dataset's own table (``ground_truth/alfa_processed_sequences.csv``,
pre-failure time at 0.1 s), not from the reader. One monitor is trained once per module on the healthy
parts of ten flights and judged on two others.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import aerofdi as af
from aerofdi.benchmarks.alfa import Flight, _aggregate, _verdict
from aerofdi.benchmarks.alfa_rls import RLSDetector
from aerofdi.cli.app import app
from aerofdi.errors import GroundTruthLeakError, ModelFileError
from aerofdi.faults import Fault
from aerofdi.monitoring.health_checks import ResponseCheck, StatisticSettings, change_statistic

ALFA = Path(__file__).resolve().parents[2] / "shared" / "data" / "alfa"
PROCESSED = ALFA / "processed"
TRAIN = (
    "carbonZ_2018-09-11-15-05-11_2_no_failure",
    "carbonZ_2018-10-05-14-37-22_1_no_failure",
    "carbonZ_2018-10-05-15-52-12_1_no_failure",
    "carbonZ_2018-07-30-16-39-00_1_engine_failure",
    "carbonZ_2018-09-11-14-41-51_elevator_failure",
    "carbonZ_2018-09-11-17-55-30_1_right_aileron_failure",
    "carbonZ_2018-09-11-11-56-30_engine_failure",
    "carbonZ_2018-07-18-16-22-01_engine_failure_with_emr_traj",
    "carbonZ_2018-07-18-15-53-31_1_engine_failure",
    "carbonZ_2018-07-30-17-10-45_engine_failure_with_emr_traj",
)
RUDDER = "carbonZ_2018-09-11-15-06-34_3_rudder_left_failure"
ENGINE = "carbonZ_2018-09-11-14-22-07_1_engine_failure"
HEALTHY = "carbonZ_2018-10-05-14-37-22_1_no_failure"
runner = CliRunner()


def _names(named: str | None, candidates, component: str) -> bool:
    """``component`` named, or -- when another component's checks peak within the decision's factor 1.2 --
    undetermined with it ranked first. The stuck rudder also drives the pitch check: with these ten training
    flights yaw_balance peaks at 4.24x its bound and pitch_response at 3.85x since that check reads the turn
    pitch rate (3.51x before, a ratio of 1.21 against the factor 1.2)."""
    return named == component or (named == "undetermined" and list(candidates)[:1] == [component])


def _pre_failure_s() -> dict[str, float]:
    """Onsets from the dataset's table (independent of the reader)."""
    table = ALFA / "ground_truth" / "alfa_processed_sequences.csv"
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    return {r["full_name"]: float(r["pre_failure_s"]) for r in rows if r["pre_failure_s"] not in ("", "N/A")}


@pytest.fixture(scope="module")
def records() -> dict[str, pd.DataFrame]:
    names = (*TRAIN, RUDDER, ENGINE)
    if not all((PROCESSED / n).is_dir() for n in names):
        pytest.skip(f"ALFA data not found at {PROCESSED} (../shared/data/alfa)")
    return {n: af.read_alfa(PROCESSED / n) for n in names}


@pytest.fixture(scope="module")
def monitor(records: dict[str, pd.DataFrame]) -> af.HealthMonitor:
    return af.HealthMonitor().fit([records[n] for n in TRAIN])


@pytest.fixture(scope="module")
def reports(monitor: af.HealthMonitor, records: dict[str, pd.DataFrame]) -> dict[str, af.HealthReport]:
    return {n: monitor.evaluate(records[n]) for n in (RUDDER, ENGINE)}


# --------------------------------------------------------------------------------------------------
# the statistic, checked against an explicit loop


def test_change_statistic_equals_the_explicit_windowed_means():
    rng = np.random.default_rng(3)
    e = rng.standard_normal(400)
    e[[50, 51, 200]] = np.nan
    e[300:] += 2.5  # a step
    settings = StatisticSettings(
        mean_window_s=3.0, gap_s=0.5, windows_s=(0.1, 0.5), adaptive=True, floor=0.7, clip=4.0
    )
    dt = 0.1
    fast = change_statistic(e, dt, -1, settings)
    # clipped at 4 about the flight's own level: the median over [k0 - 35, k0 - 5) with k0 = k rounded
    # down to a multiple of 10 (re-evaluated every second, held in between)
    x = e.copy()
    for j in range(e.size):
        k0 = j - j % 10
        block = e[max(k0 - 5 - 30, 0) : max(k0 - 5, 0)]
        block = block[np.isfinite(block)]
        level = float(np.median(block)) if block.size >= 30 / 4 else 0.0
        x[j] = level + np.clip(e[j] - level, -4.0, 4.0)
    for k in (60, 150, 299, 305, 350, 399):
        end = k - 5
        trailing = x[max(end - 30, 0) : end]
        trailing = trailing[np.isfinite(trailing)]
        mean, spread = trailing.mean(), max(trailing.std(), 0.7)
        best = -math.inf
        for w in (1, 5):
            window = x[k - w + 1 : k + 1]
            window = window[np.isfinite(window)]
            best = max(best, -(window.mean() - mean) * math.sqrt(window.size) / spread)
        assert fast[k] == pytest.approx(best, rel=1e-10)
    # the step up is an increase: the one-sided (sign -1) statistic stays low, sign +1 fires
    up = change_statistic(e, dt, 1, settings)
    assert up[305] > 2.0
    assert fast[305] < 0


def test_the_throttle_terms_of_the_engine_check():
    from aerofdi.monitoring.health_checks import DEFAULT_RESPONSE_CHECKS, _signal

    phi = np.array([0.0, 60.0, -60.0, np.nan])
    bank = _signal({"phi": phi}, "bank_load", 0.1)
    assert bank[:3] == pytest.approx([0.0, 1.0, 1.0])  # 1/cos(60 deg) - 1
    assert np.isnan(bank[3])
    command = np.array([31.0, 31.0, np.nan])
    # an autopilot without airspeed does not throttle on a speed error: the term is 0, not missing
    assert _signal({"vt_kt_cmd": command}, "tecs_speed_error", 0.1)[:2] == pytest.approx([0.0, 0.0])
    assert np.isnan(_signal({"vt_kt_cmd": command}, "tecs_speed_error", 0.1)[2])
    airspeed = {"vt_kt_cmd": command, "vt_kt": np.array([29.0, np.nan, 30.0])}
    with_airspeed = _signal(airspeed, "tecs_speed_error", 0.1)
    assert with_airspeed[0] == pytest.approx(2.0)
    assert np.isnan(with_airspeed[1])  # a gap in a flight that logs airspeed stays a gap
    engine = DEFAULT_RESPONSE_CHECKS[0]
    assert engine.name == "engine_thrust"
    assert {"theta_cmd", "vt_kt_cmd", "phi"} <= set(engine.columns)
    assert "vt_kt" not in engine.columns  # runs on flights whose airspeed reads zero


# --------------------------------------------------------------------------------------------------
# real flights


@pytest.mark.parametrize(
    ("flight", "component", "within_s"), [(RUDDER, "rudder", 1.5), (ENGINE, "engine", 2.0)]
)
def test_actuator_failures_found_after_the_onset_and_named(reports, flight, component, within_s):
    onset = _pre_failure_s()[flight]
    report = reports[flight]
    assert report.first_alarm_s is not None
    # the table's pre-failure time has a 0.1 s resolution
    assert onset - 0.1 <= report.first_alarm_s <= onset + within_s
    assert _names(report.decision.component, report.decision.candidates, component)
    assert report.decision.kind == "actuator"
    assert report.decision.evidence  # plain words
    assert all(a.start_s >= onset - 0.1 for a in report.alarms)  # no alarm before the onset


def test_actuator_failures_raise_no_sensor_alarm(reports):
    for report in reports.values():
        assert not [a for a in report.alarms if a.kind == "sensor"]
        assert any(c.ran and c.kind == "sensor" for c in report.checks)


def test_a_clipped_statistic_sees_a_fault_towards_the_flights_own_offset():
    # two IMUs that differ by 3 spreads on this flight: a fault towards that side must not be clipped away
    rng = np.random.default_rng(5)
    e = rng.standard_normal(600) - 3.0
    e[400:] -= 3.0
    settings = StatisticSettings(mean_window_s=20.0, gap_s=1.0, windows_s=(1.0, 2.0), clip=4.0)
    stat = change_statistic(e, 0.1, 0, settings)
    # the 2-s window over a 3-spread step: about 3 * sqrt(20) = 13; clipped about zero it was at most 1 * 4.5
    assert np.nanmax(stat[420:430]) > 9.0
    assert np.nanmax(stat[250:390]) < 5.0


def test_the_gyro_pair_is_recalibrated_on_the_flights_own_past_and_keeps_a_bias():
    from aerofdi.monitoring.health_monitor import _recalibrated

    rng = np.random.default_rng(11)
    n, dt = 3000, 0.1
    t = np.arange(n) * dt
    u = np.column_stack([20 * np.sin(0.3 * t), 8 * np.sin(0.17 * t + 1), 15 * np.sin(0.11 * t + 2)])
    noise = 0.3 * rng.standard_normal(n)
    e = 0.04 * u[:, 2] + noise  # this flight's IMUs differ by 4 % in yaw scale
    clean = _recalibrated(e.copy(), u, dt)
    e[2000:] += 2.0  # a 2-deg/s bias from sample 2000
    out = _recalibrated(e, u, dt)
    healthy = slice(1000, 2000)
    raw = np.std(e[healthy] - noise[healthy])
    assert raw > 0.3
    # the scale difference is learned from the past (shrunk towards the pooled operator: not all of it)
    assert np.std(out[healthy] - noise[healthy]) < 0.3 * raw
    # the bias shows in full until it enters the trailing window (1 s), and mostly after it: only the
    # slopes are corrected (a step that correlates with slow inputs lends them part of itself)
    assert out[2000:2010] - clean[2000:2010] == pytest.approx(np.full(10, 2.0))
    assert np.mean(out[2010:2100] - clean[2010:2100]) > 1.2
    # causal: the future does not move the past
    changed = e.copy()
    changed[2500:] += 50.0
    assert np.array_equal(_recalibrated(changed, u, dt)[:2500], out[:2500])


def test_injected_two_deg_per_s_gyro_bias_is_found_within_two_seconds_and_the_imu_named(monitor, records):
    flight = records[RUDDER]
    onset = _pre_failure_s()[RUDDER]
    clean = flight[flight["t"] < onset - 1.0].reset_index(drop=True)
    clean.attrs = {"aerofdi": {"faults": []}}
    assert monitor.evaluate(clean).first_alarm_s is None
    for sensor, at in (("q", 40.0), ("p", 45.0), ("r", 45.0), ("q_imu2", 40.0), ("p_imu2", 45.0)):
        faulty = clean.copy()
        t = faulty["t"].to_numpy()
        x = faulty[sensor].to_numpy().copy()
        finite = np.isfinite(x)  # the first sample precedes the IMU's first message
        x[finite] = Fault("bias", onset_s=at, params={"value": 2.0}).apply(t[finite], x[finite])
        faulty[sensor] = x
        faulty.attrs = clean.attrs
        report = monitor.evaluate(faulty)
        assert report.first_alarm_s is not None
        assert at <= report.first_alarm_s <= at + 2.0
        assert report.decision.kind == "sensor"
        # two gyros that disagree name the axis; which IMU, the attitude's kinematics tell (the third witness)
        assert report.decision.component == sensor, report.decision.evidence
        assert report.decision.decided_s <= at + 8.0
        assert "failed (log-likelihood ratio" in report.decision.evidence[0]


def test_missing_second_imu_is_monitored_with_what_remains(monitor, records):
    flight = records[RUDDER].drop(columns=[c for c in records[RUDDER].columns if c.endswith("_imu2")])
    flight.attrs = records[RUDDER].attrs
    report = monitor.evaluate(flight)
    skipped = {c.name for c in report.not_run}
    assert {"p_imu2", "q_imu2", "r_imu2"} <= skipped
    assert all("no column" in c.reason for c in report.not_run if c.name.endswith("_imu2"))
    assert _names(report.decision.component, report.decision.candidates, "rudder")
    assert "checks_not_run" in report.to_dict()


# --------------------------------------------------------------------------------------------------
# leaks


def test_a_leaky_column_is_refused():
    with pytest.raises(GroundTruthLeakError, match="pwm_throttle"):
        af.HealthMonitor([ResponseCheck("cheat", "engine", "ax", ("pwm_throttle", "q"), sign=-1)], (), ())
    with pytest.raises(GroundTruthLeakError, match="throttle_hud"):
        af.HealthMonitor([ResponseCheck("cheat", "engine", "ax", ("throttle_hud",))], (), ())


def test_a_column_the_record_marks_as_leaking_is_refused(records):
    flights = []
    for name in TRAIN[:2]:
        flight = records[name].copy()
        flight.attrs = {"aerofdi": {"faults": [], "ground_truth_leak_columns": ["v_d"]}}
        flights.append(flight)
    with pytest.raises(GroundTruthLeakError, match="v_d"):
        af.HealthMonitor().fit(flights)


def test_the_default_checks_read_no_alfa_leak_column(monitor, records):
    leaks = set(records[ENGINE].attrs["aerofdi"]["ground_truth_leak_columns"])
    assert "pwm_throttle" in leaks
    assert "throttle_hud" in leaks
    read = {c for fitted in monitor._fitted_checks() for c in fitted.check.columns}
    assert not read & leaks
    assert not any(c.endswith("_true") for c in read)


# --------------------------------------------------------------------------------------------------
# the file, the command line


def test_monitor_file_round_trip(tmp_path, monitor, records, reports):
    path = tmp_path / "health.json"
    monitor.save(path)
    content = json.loads(path.read_text())
    assert content["format"] == "aerofdi.health_monitor"
    assert set(content["attribution"]) == {"p", "q", "r"}
    assert af.HealthMonitor.load(path).attribution == monitor.attribution
    assert content["format_version"] == 1
    again = af.HealthMonitor.load(path).evaluate(records[ENGINE])
    assert again.to_dict() == reports[ENGINE].to_dict()
    path.write_text(json.dumps({"format": "aerofdi.isolation_monitor", "format_version": 1}))
    with pytest.raises(ModelFileError, match="not an aerofdi health monitor"):
        af.HealthMonitor.load(path)


def test_health_fit_and_health_commands(tmp_path, monitor, records):
    paths = []
    for name in TRAIN[:3]:
        path = tmp_path / f"{name}.parquet"
        af.write_flight(path, records[name])
        paths.append(str(path))
    result = runner.invoke(app, ["health-fit", *paths, "-o", str(tmp_path / "m.json")])
    assert result.exit_code == 0, result.output
    assert "left out" in result.output  # the surface-command checks: no da_cmd in ALFA flights
    monitor.save(tmp_path / "full.json")
    target = tmp_path / "rudder.parquet"
    af.write_flight(target, records[RUDDER])
    result = runner.invoke(app, ["health", str(target), "--monitor", str(tmp_path / "full.json"), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert _names(report["decision"]["component"], report["decision"]["candidates"], "rudder")
    assert report["first_alarm_s"] > 60.0
    result = runner.invoke(app, ["health", str(target), "--monitor", str(tmp_path / "full.json")])
    assert result.exit_code == 0
    assert "rudder" in result.output.split("decision: ")[1].splitlines()[0]


# --------------------------------------------------------------------------------------------------
# the benchmark's counting and the RLS baseline


def _flight(component, onset):
    return Flight("f", None, component, None, onset, None, False)


def test_per_flight_counting_follows_the_issue():
    assert _verdict(None, None) == "TN"
    assert _verdict(12.0, None) == "FP"
    assert _verdict(None, 50.0) == "FN"
    assert _verdict(49.9, 50.0) == "FP"
    assert _verdict(50.0, 50.0) == "TP"
    flights = [_flight("engine", 50.0), _flight("engine", 60.0), _flight("rudder", 40.0), _flight(None, None)]
    outcomes = [
        {"verdict": "TP", "delay_s": 1.0, "named_right": True},
        {"verdict": "FP", "delay_s": None, "named_right": None},
        {"verdict": "TP", "delay_s": 3.0, "named_right": False},
        {"verdict": "TN", "delay_s": None, "named_right": None},
    ]
    block = _aggregate(flights, outcomes)
    assert (block["TP"], block["FP"], block["FN"], block["TN"]) == (2, 1, 0, 1)
    assert block["precision"] == pytest.approx(2 / 3)
    assert block["recall"] == 1.0
    assert block["accuracy"] == 0.75
    assert block["per_kind"]["engine"]["delay_mean_s"] == 1.0
    assert block["delay_max_s"] == 3.0
    assert block["named_right"] == 1


def test_rls_baseline_alarms_when_the_command_response_changes():
    rng = np.random.default_rng(7)
    n, dt, change = 1200, 0.1, 80.0

    def flight(gain_after):
        t = np.arange(n) * dt
        u = np.repeat(rng.uniform(-20, 20, n // 40), 40)
        y = np.zeros(n)
        for k in range(2, n):
            gain = gain_after if t[k] >= change else 1.0
            y[k] = 1.5 * y[k - 1] - 0.6 * y[k - 2] + 0.1 * gain * u[k - 1] + 0.05 * rng.standard_normal()
        return pd.DataFrame({"t": t, "phi_cmd": u, "phi": y})

    healthy = [flight(1.0) for _ in range(4)]
    detector = RLSDetector().fit(healthy, [np.ones(n, dtype=bool)] * 4)
    report = detector.evaluate(flight(0.3))
    assert report.first_alarm_s is not None
    assert change <= report.first_alarm_s <= change + 5.0


def test_a_long_record_read_in_windows_gives_the_same_health_report(tmp_path, monitor, records):
    """aerofdi health on a record too long for memory reads it in overlapping windows (issue 19)."""
    from aerofdi.monitoring.chunked import health_file

    def rounded(value):
        if isinstance(value, float):
            return round(value, 9)
        if isinstance(value, dict):
            return {k: rounded(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [rounded(v) for v in value]
        return value

    for name in (RUDDER, ENGINE, HEALTHY if HEALTHY in records else TRAIN[0]):
        path = tmp_path / "long.parquet"
        af.write_flight(path, records[name])
        memory = monitor.evaluate(af.read_flight(path))
        rows = len(records[name])
        chunked = health_file(monitor, path, chunk_rows=max(200, rows // 5))  # about five windows
        assert rounded(chunked.to_dict()) == rounded(memory.to_dict()), name
