"""The health monitor's trained-regime gate and the turn pitch rate of the pitch check (issue 14).

Synthetic flights check the gate's rule exactly (a toy roll check whose residual does not read the bank, so
the same fault gives the same statistic inside and outside the trained bank range); one real-data test
(skipped without ``../shared/data/alfa``) checks the healthy ALFA flight whose steep, slow turn raised the
actuator checks: trained on the other 21 flights, it no longer alarms, and it would without the gate.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import aerofdi as af
from aerofdi.identification.kinematics import body_rates_from_euler
from aerofdi.monitoring.health_checks import ResponseCheck, turn_pitch_rate

PROCESSED = Path(__file__).resolve().parents[2] / "shared" / "data" / "alfa" / "processed"
STEEP_TURN = "carbonZ_2018-10-05-15-52-12_1_no_failure"
TOY = ResponseCheck("toy_roll", "aileron", "p", ("roll_error",), description="p did not follow")


def _flight(seed: int, *, fault: tuple[float, float] | None = None, bank: float | None = None, gain=0.5):
    """A toy flight: ``p = 0.8 (phi_cmd - phi) + noise``; the fault removes ``gain`` of the response over
    ``fault`` and, with ``bank``, holds the bank there (from 1 s before to 1 s after)."""
    rng = np.random.default_rng(seed)
    t = np.arange(1200) * 0.1
    phi = 30.0 * np.sin(2 * np.pi * t / 40.0)
    error = rng.normal(0.0, 5.0, t.size)
    p = 0.8 * error + rng.normal(0.0, 1.0, t.size)
    if fault is not None:
        during = (t >= fault[0]) & (t < fault[1])
        p[during] -= gain * 0.8 * error[during]
        if bank is not None:
            phi[(t >= fault[0] - 1.0) & (t < fault[1] + 1.0)] = bank
    return pd.DataFrame({"t": t, "p": p, "phi": phi, "phi_cmd": phi + error})


@pytest.fixture(scope="module")
def toy() -> af.HealthMonitor:
    return af.HealthMonitor([TOY], [], [], regime_margin=2.0).fit([_flight(s) for s in range(3)])


def test_the_trained_regime_is_the_bank_range_of_the_healthy_training_samples(toy):
    low, high = toy.regime["abs_phi"]
    assert high == pytest.approx(30.0, abs=1e-9)  # the largest |phi| of the toy flights after skip_s
    assert 0.0 <= low < 0.1
    assert set(toy.regime) == {"abs_phi"}


def test_outside_the_trained_bank_a_small_exceedance_is_listed_not_alarmed(toy):
    inside = toy.evaluate(_flight(9, fault=(60.0, 70.0)))
    assert inside.first_alarm_s == pytest.approx(61.1)
    assert inside.outside_trained_regime == ()
    outside = toy.evaluate(_flight(9, fault=(60.0, 70.0), bank=50.0))
    assert outside.first_alarm_s is None
    assert outside.decision.component is None
    (interval,) = outside.outside_trained_regime
    assert (interval["start_s"], interval["end_s"]) == pytest.approx((59.0, 70.9))
    assert "reached 50.0, trained range 0.0 .. 30.0" in interval["reason"]
    held = interval["exceedances"]
    assert held[0]["signal"] == "toy_roll"
    assert held[0]["t_s"] == pytest.approx(61.1)  # where the alarm would have been
    # the toy residual does not read the bank: what the gate held back is the statistic the alarm saw inside
    assert max(e["peak"] for e in held) == pytest.approx(inside.checks[0].peak, rel=1e-12)
    assert max(e["peak"] for e in held) < toy.regime_margin
    payload = outside.to_dict()["outside_trained_regime"]
    assert payload["regime_margin"] == 2.0
    assert payload["intervals"][0]["exceedances"][0]["t_s"] == pytest.approx(61.1)
    assert "outside the trained regime" in outside.text
    json.dumps(outside.to_dict(), allow_nan=False)


def test_a_large_exceedance_alarms_outside_the_trained_regime_too(toy):
    inside = toy.evaluate(_flight(9, fault=(60.0, 70.0), gain=1.0))
    outside = toy.evaluate(_flight(9, fault=(60.0, 70.0), bank=50.0, gain=1.0))
    assert inside.checks[0].peak > 2.0 * 1.3
    assert outside.first_alarm_s is not None
    assert outside.first_alarm_s >= inside.first_alarm_s
    assert outside.checks[0].peak == pytest.approx(inside.checks[0].peak / 2.0, rel=1e-12)


def test_regime_margin_one_turns_the_gate_off_and_a_margin_below_one_is_refused():
    train = [_flight(s) for s in range(3)]
    ungated = af.HealthMonitor([TOY], [], [], regime_margin=1.0).fit(train)
    report = ungated.evaluate(_flight(9, fault=(60.0, 70.0), bank=50.0))
    assert report.first_alarm_s == pytest.approx(61.1)
    assert report.outside_trained_regime[0]["exceedances"] == []
    with pytest.raises(af.errors.ConfigurationError, match="regime_margin"):
        af.HealthMonitor([TOY], [], [], regime_margin=0.5)
    with pytest.raises(af.errors.ConfigurationError, match="regime_variables"):
        af.HealthMonitor([TOY], [], [], regime_variables=("beta",))


def test_the_regime_travels_in_the_monitor_file_and_an_older_file_has_no_gate(tmp_path, toy):
    path = tmp_path / "toy.json"
    toy.save(path)
    loaded = af.HealthMonitor.load(path)
    assert loaded.regime == toy.regime
    record = _flight(9, fault=(60.0, 70.0), bank=50.0)
    assert loaded.evaluate(record).to_dict() == toy.evaluate(record).to_dict()
    content = json.loads(path.read_text())
    del content["regime"]  # a file written before the gate
    path.write_text(json.dumps(content))
    assert af.HealthMonitor.load(path).evaluate(record).first_alarm_s == pytest.approx(61.1)


def test_a_flight_read_in_windows_gives_the_same_regime_intervals(tmp_path, toy):
    from aerofdi.monitoring.chunked import health_file

    record = _flight(9, fault=(60.0, 70.0), bank=50.0, gain=1.0)
    path = tmp_path / "toy.parquet"
    af.write_flight(path, record)
    memory = toy.evaluate(af.read_flight(path))
    for rows in (150, 237):  # windows that cut the interval and its exceedances
        chunked = health_file(toy, path, chunk_rows=rows)
        assert chunked.to_dict() == memory.to_dict()


def test_turn_pitch_rate_is_the_pitch_rate_of_a_level_coordinated_turn():
    # independent truth: a level turn at bank phi and speed V has heading rate g tan(phi) / V (the centripetal
    # acceleration V^2 / R = g tan(phi)); the Euler kinematics give the body pitch rate of that heading rate
    dt, v_kt, bank, pitch = 0.1, 60.0, 45.0, 5.0
    psi_dot = math.degrees(32.174 * math.tan(math.radians(bank)) / (v_kt * 1.6878099))
    t = np.arange(0.0, 10.0, dt)
    rates = body_rates_from_euler(np.full(t.size, bank), np.full(t.size, pitch), psi_dot * t, dt)
    columns = {"phi": np.full(3, bank), "theta": np.full(3, pitch), "vg_kt": np.full(3, v_kt)}
    assert turn_pitch_rate(columns) == pytest.approx(np.full(3, rates[5, 1]), rel=1e-9)
    assert rates[5, 1] == pytest.approx(12.82, abs=0.01)
    # airspeed where logged, the ground speed where not; floored at 15 kt; NaN without attitude
    columns["vt_kt"] = np.array([30.0, np.nan, 5.0])
    columns["phi"] = np.array([bank, -bank, np.nan])
    got = turn_pitch_rate(columns)
    assert got[0] == pytest.approx(2.0 * rates[5, 1], rel=1e-9)
    assert got[1] == pytest.approx(rates[5, 1], rel=1e-9)  # symmetric in the bank's sign
    assert math.isnan(got[2])
    columns["phi"] = np.full(3, bank)
    assert turn_pitch_rate(columns)[2] == pytest.approx(4.0 * rates[5, 1], rel=1e-9)  # 15 kt, not 5


def test_the_steep_slow_healthy_turn_no_longer_alarms_and_would_without_the_gate():
    folders = sorted(p for p in PROCESSED.iterdir() if p.is_dir()) if PROCESSED.is_dir() else []
    if STEEP_TURN not in {p.name for p in folders}:
        pytest.skip(f"ALFA data not found at {PROCESSED} (../shared/data/alfa)")
    others = [af.read_alfa(p) for p in folders if p.name != STEEP_TURN]
    record = af.read_alfa(PROCESSED / STEEP_TURN)
    monitor = af.HealthMonitor(reconstruction_checks=(), sensor_checks=()).fit(others)
    report = monitor.evaluate(record)
    assert report.first_alarm_s is None
    held = {e["signal"] for iv in report.outside_trained_regime for e in iv["exceedances"]}
    assert {"yaw_balance", "roll_response"} <= held
    (steep,) = [iv for iv in report.outside_trained_regime if iv["exceedances"]]
    assert "bank |phi|" in steep["reason"]
    assert 49.0 < steep["start_s"] < 51.0
    # the turn entry at 47.6 s, where pitch_response alarmed before it read the turn pitch rate, is inside
    # the regime and below threshold now
    pitch = next(c for c in report.checks if c.name == "pitch_response")
    assert pitch.first_alarm_s is None
    monitor.regime_margin = 1.0
    assert monitor.evaluate(record).first_alarm_s is not None
