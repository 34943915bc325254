"""Isolation with a bank of structured residuals (aerofdi.isolation): signatures, decisions, JSBSim."""

from __future__ import annotations

import numpy as np
import pytest

import aerofdi as af
from aerofdi.errors import ConfigurationError, UnknownSignalError
from aerofdi.isolation import DEFAULT_BANK, UNDETERMINED
from aerofdi.kinematics import body_rates_from_euler

DT = 0.01


def test_default_bank_signatures_and_isolable_groups() -> None:
    bank = af.ResidualBank(DEFAULT_BANK)
    assert bank.names == ["p", "q", "r", "beta", "alpha"]
    for index, gyro in enumerate(("p", "q", "r")):
        assert bank.signature_of(gyro) == {index}  # one residual per gyro
    for angle in ("phi", "theta", "psi"):
        assert bank.signature_of(angle) == {0, 1, 2, 3, 4}  # the kinematic pseudo-sensors read all three
    groups = bank.isolable_groups()
    assert groups["p"] == ("p",)
    assert groups["q"] == ("q",)
    assert groups["r"] == ("r",)
    assert groups["vt_kt"] == ("vt_kt",)  # the only sensor in exactly the beta and alpha residuals
    assert set(groups["beta"]) == {"beta", "ay"}  # nothing but the beta residual reads either
    assert set(groups["alpha"]) == {"alpha", "az", "ax", "h"}
    assert set(groups["phi"]) == {"phi", "theta", "psi"}
    matrix = bank.signature_matrix()
    assert matrix.shape == (5, len(bank.sensors))
    assert matrix[:, bank.sensors.index("phi")].all()


def test_decision_logic_on_synthetic_statistics() -> None:
    bank = af.ResidualBank(DEFAULT_BANK)
    statistics = np.zeros((1000, 5))
    statistics[300:, 1] = 2.0  # q's residual crosses first ...
    statistics[450:, 3] = 2.0  # ... beta's 1.5 s later
    limits = [1.0] * 5
    first = af.isolate(statistics, limits, bank, dt=DT, hold_s=1.0)
    assert (first.alarm_index, first.sensor, first.fired) == (300, "q", ("q",))
    both = af.isolate(statistics, limits, bank, dt=DT, hold_s=2.0)
    assert both.fired == ("q", "beta")
    assert both.sensor == UNDETERMINED
    assert both.candidates == ()
    statistics[300:, :] = 2.0  # every residual: an attitude sensor, which of the three is unknown
    every = af.isolate(statistics, limits, bank, dt=DT)
    assert every.sensor == UNDETERMINED
    assert set(every.candidates) == {"phi", "theta", "psi"}
    assert af.isolate(statistics, limits, bank, dt=DT, among=["p", "phi"]).sensor == "phi"
    lower = af.isolate(np.where(statistics > 0, 0.8, 0.0), limits, bank, dt=DT)
    assert lower.alarm_index is None
    assert lower.sensor is None
    statistics[:] = 0.0
    statistics[500:, 3] = 2.0
    assert af.isolate(statistics, limits, bank, dt=DT).candidates == ("beta", "ay")
    assert af.isolate(statistics, limits, bank, dt=DT, start=600).alarm_index == 600


def _known_system(seed: int, n: int = 30_000) -> dict[str, np.ndarray]:
    """Attitude from smooth random manoeuvres; gyros = the kinematic rates; beta = a known FIR of ay, phi."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    out = {"t": t}
    for name, scale in (("phi", 8.0), ("theta", 3.0), ("psi", 20.0)):
        frequencies = rng.uniform(0.02, 0.8, 6)
        phases = rng.uniform(0, 2 * np.pi, 6)
        out[name] = scale * np.sin(2 * np.pi * np.outer(t, frequencies) + phases).sum(axis=1) / 3
    out["ay"] = 0.5 * rng.standard_normal(n)  # broadband: its lags are identifiable one by one
    out["theta"] += 2.0
    rates = body_rates_from_euler(out["phi"], out["theta"], out["psi"], DT, method="forward")
    out["p"], out["q"], out["r"] = rates.T
    out["beta"] = 0.5 * out["ay"] + 0.2 * np.roll(out["phi"], 1)
    noise = {
        "phi": 0.05,
        "theta": 0.03,
        "psi": 0.05,
        "ay": 0.005,
        "p": 0.03,
        "q": 0.02,
        "r": 0.02,
        "beta": 0.005,
    }
    for name, sigma in noise.items():
        out[name] = out[name] + sigma * rng.standard_normal(n)
    return out


_KNOWN_BANK = (
    af.ResidualSpec("p", ("p_kin",), d=25, kind="kinematic"),
    af.ResidualSpec("q", ("q_kin",), d=25, kind="kinematic"),
    af.ResidualSpec("r", ("r_kin",), d=25, kind="kinematic"),
    af.ResidualSpec("beta", ("ay", "phi"), r=3, d=3),
)


@pytest.fixture(scope="module")
def known_monitor():
    bank = af.ResidualBank(_KNOWN_BANK).fit([_known_system(1)])
    healthy = [bank.residuals(_known_system(s)) for s in (2, 3)]
    detector = af.SequentialDetector.fit(healthy, order=60, windows=(50, 100, 200, 400), mean_window=1500)
    calibration = [detector.statistic(bank.residuals(_known_system(s))) for s in range(4, 14)]
    thresholds = af.calibrate_thresholds(calibration, DT, far_per_hour=0.05)
    return bank, detector, thresholds


def test_bank_identifies_the_known_fir_and_isolates_each_sensor(known_monitor) -> None:
    bank, detector, thresholds = known_monitor
    coefficients = bank.models[3].coefficients  # beta = 0.5 ay(k) + 0.2 phi(k-1)
    expected_ay = np.zeros(7)
    expected_ay[3] = 0.5
    np.testing.assert_allclose(coefficients[:, 0, 0], expected_ay, atol=0.01)
    assert coefficients[:, 0, 1].sum() == pytest.approx(0.2, abs=0.01)  # smooth phi: its DC gain
    assert bank.models[0] is None  # kinematic: nothing identified
    record = _known_system(40)
    healthy = detector.statistic(bank.residuals(record))
    assert af.isolate(healthy, thresholds, bank, dt=DT).alarm_index is None
    onset = 20_000
    for sensor, size in (("q", 0.05), ("r", 0.05), ("p", 0.05)):
        faulty = dict(record)
        faulty[sensor] = record[sensor] + size * DT * np.maximum(np.arange(record["t"].size) - onset, 0)
        result = af.isolate(
            detector.statistic(bank.residuals(faulty)), thresholds, bank, dt=DT, start=onset - 30
        )
        assert result.sensor == sensor
        assert 0 < (result.alarm_index - onset) * DT < 5.0
    faulty = dict(record)
    faulty["beta"] = record["beta"] + np.where(np.arange(record["t"].size) >= onset, 0.05, 0.0)
    result = af.isolate(detector.statistic(bank.residuals(faulty)), thresholds, bank, dt=DT, start=onset - 30)
    assert result.fired == ("beta",)  # beta and ay share the signature
    assert result.sensor == UNDETERMINED
    assert result.candidates == ("beta", "ay")


def test_kinematic_residual_is_the_filtered_difference() -> None:
    record = _known_system(5, n=2000)
    spec = af.ResidualSpec("r", ("r_kin",), d=10, kind="kinematic", cutoff_hz=3.0)
    bank = af.ResidualBank([spec]).fit([record])
    signals = bank.signals(record)
    taps = spec.prefilter(DT)
    assert taps.sum() == pytest.approx(1.0, abs=1e-12)
    assert taps.size == 21
    e = bank.residuals(record)[:, 0]
    k = 777
    expected = sum(taps[i] * (signals["r"][k + 10 - i] - signals["r_kin"][k + 10 - i]) for i in range(21))
    assert e[k] == pytest.approx(expected, abs=1e-12)
    assert np.isnan(e[:10]).all()
    assert np.isnan(e[-10:]).all()


def test_specs_reject_what_they_cannot_check() -> None:
    with pytest.raises(ConfigurationError, match=r"^inputs:"):
        af.ResidualSpec("p", ("q", "p"))  # the residual of p would read p itself ...
    with pytest.raises(ConfigurationError, match=r"^inputs:"):
        af.ResidualSpec("phi", ("p_kin",))  # ... and so would phi's from p_kin (phi theta psi)
    with pytest.raises(ConfigurationError, match=r"^inputs:"):
        af.ResidualSpec("q", ("r_kin",), kind="kinematic")
    with pytest.raises(ConfigurationError, match=r"^specs:"):
        af.ResidualBank([af.ResidualSpec("p", ("ay",)), af.ResidualSpec("p", ("az",))])
    with pytest.raises(UnknownSignalError, match=r"^sensor:"):
        af.ResidualBank(DEFAULT_BANK).signature_of("rpm")


def test_short_simulated_flight_isolates_gyro_drifts() -> None:
    """JSBSim c172p, 120 s: the kinematic bank names the drifting gyro within seconds."""
    from dataclasses import replace

    from aerofdi.sim import Excitation, Noise, load_scenario, simulate

    base = load_scenario("seed1-healthy")
    noise = Noise(snr=50.0, signals=("p", "q", "r", "phi", "theta"))

    def flight(seed: int, excitation: Excitation) -> dict[str, np.ndarray]:
        scenario = replace(
            base, run=replace(base.run, duration_s=120.0, seed=seed), excitation=excitation, noise=noise
        )
        record = simulate(scenario)
        columns = {name: record[name].to_numpy(float) for name in ("t", "p", "q", "r", "phi", "theta", "psi")}
        rng = np.random.default_rng(seed)
        columns["psi"] = columns["psi"] + 0.1 * rng.standard_normal(columns["t"].size)
        return columns

    specs = [af.ResidualSpec(g, (f"{g}_kin",), d=25, kind="kinematic") for g in ("p", "q", "r")]
    training = flight(1, Excitation(kind="multisine"))
    bank = af.ResidualBank(specs).fit([training])
    train_residuals = bank.residuals(training)
    train_residuals[:2500] = np.nan
    detector = af.SequentialDetector.fit([train_residuals], order=100, windows=(50, 100, 200, 400))
    test = flight(2, base.excitation)  # paper 1's sinusoids: another manoeuvre than the training one
    healthy = detector.statistic(bank.residuals(test))
    assert np.nanmax(healthy) < 6.0
    onset = 8000
    for sensor in ("p", "q", "r"):
        faulty = dict(test)
        faulty[sensor] = test[sensor] + 0.05 * DT * np.maximum(np.arange(test["t"].size) - onset, 0)
        result = af.isolate(
            detector.statistic(bank.residuals(faulty)), [6.0] * 3, bank, dt=DT, start=onset - 30
        )
        assert result.sensor == sensor, (sensor, result)
        assert (result.alarm_index - onset) * DT < 6.0
