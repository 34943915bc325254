"""A second rate-gyro triad: in the test bed (``[redundant_gyros]``) and the isolation bank (``p_dual``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aerofdi.data.conventions import REDUNDANT_GYROS, column_units
from aerofdi.errors import ConfigurationError, InputValueError, ScenarioError
from aerofdi.faults import Fault
from aerofdi.monitoring.bank import (
    DUAL_GYRO_BANK,
    DUAL_GYRO_RESIDUALS,
    GNSS_BANK,
    GNSS_DUAL_GYRO_BANK,
    ResidualBank,
    ResidualSpec,
)
from aerofdi.sim import (
    Noise,
    RunSettings,
    Scenario,
    SensorFault,
    apply_sensor_faults,
    load_scenario,
    simulate,
)

from manoeuvre_flights import BROADBAND_TRAINING, random_sinusoid


def _scenario(**changes) -> Scenario:
    base = load_scenario("seed1-healthy")
    return dataclasses.replace(
        base,
        run=RunSettings(duration_s=40.0, dt_s=0.01, seed=5),
        noise=Noise(snr=50.0, signals=("p", "q", "r", "phi")),
        **changes,
    )


@pytest.fixture(scope="module")
def twin_flight():
    fault = SensorFault("q_2", Fault("bias", onset_s=20.0, params={"value": 0.5}))
    return simulate(_scenario(redundant_gyros=True, sensor_faults=(fault,)))


def test_twins_read_the_same_rates_with_their_own_noise_and_faults(twin_flight) -> None:
    record = twin_flight
    t = record["t"].to_numpy()
    healthy = t < 20.0
    for twin, primary in zip(REDUNDANT_GYROS, "pqr", strict=True):
        assert column_units(twin) == "deg/s"
        np.testing.assert_array_equal(record[f"{twin}_true"], record[f"{primary}_true"])
        own = record[twin].to_numpy() - record[f"{twin}_true"].to_numpy()
        other = record[primary].to_numpy() - record[f"{primary}_true"].to_numpy()
        # same sensor model (SNR 50 of the same clean rate), independent draws
        assert abs(own[healthy].std() / other[healthy].std() - 1.0) < 0.1
        assert abs(np.corrcoef(own[healthy], other[healthy])[0, 1]) < 0.1
    # the fault of q_2 moves q_2 only
    q2_error = record["q_2"].to_numpy() - record["q_2_true"].to_numpy()
    assert q2_error[t >= 20.0].mean() == pytest.approx(0.5, abs=0.02)
    q_error = record["q"].to_numpy() - record["q_true"].to_numpy()
    assert abs(q_error[t >= 20.0].mean()) < 0.02
    assert record.attrs["aerofdi"]["redundant_gyros"] == list(REDUNDANT_GYROS)


def test_twins_are_opt_in_and_same_seed_gives_the_same_bytes(twin_flight) -> None:
    plain = simulate(_scenario())
    assert not {c for c in plain.columns if c.startswith(REDUNDANT_GYROS)}
    # the primary sensors' noise does not change when the twins are flown
    for name in ("p", "q", "r", "phi"):
        np.testing.assert_array_equal(plain[name], twin_flight[name])
    fault = SensorFault("q_2", Fault("bias", onset_s=20.0, params={"value": 0.5}))
    again = simulate(_scenario(redundant_gyros=True, sensor_faults=(fault,)))
    for name in REDUNDANT_GYROS:
        assert again[name].to_numpy().tobytes() == twin_flight[name].to_numpy().tobytes()


def test_twin_faults_need_the_twins() -> None:
    fault = SensorFault("p_2", Fault("bias", onset_s=10.0, params={"value": 1.0}))
    with pytest.raises(ScenarioError, match=r"sensor_fault\]\]\[0\]\.signal: 'p_2' is a redundant gyro"):
        _scenario(sensor_faults=(fault,))
    with pytest.raises(ScenarioError, match=r"\[redundant_gyros\]: unknown key\(s\) 'count'"):
        Scenario.from_dict({"redundant_gyros": {"count": 2}})
    assert Scenario.from_dict({"redundant_gyros": {}}).redundant_gyros
    assert not Scenario.from_dict({}).redundant_gyros


def test_faults_after_the_flight_reach_the_twins(twin_flight) -> None:
    fault = SensorFault("r_2", Fault("drift", onset_s=10.0, params={"slope": 0.1}))
    out = apply_sensor_faults(twin_flight, (fault,), seed=2)
    t = out["t"].to_numpy()
    error = out["r_2"].to_numpy() - out["r_2_true"].to_numpy()
    np.testing.assert_allclose(error, np.where(t >= 10.0, 0.1 * (t - 10.0), 0.0), atol=1e-9)  # no noise
    np.testing.assert_array_equal(out["p_2"], out["p_2_true"])
    plain = simulate(_scenario())
    with pytest.raises(InputValueError, match=r"^sensor_faults: the record has no redundant gyro 'r_2'"):
        apply_sensor_faults(plain, (fault,))


def test_pair_residual_is_the_difference_and_isolates_the_twin(twin_flight) -> None:
    spec = ResidualSpec("p", ("p_2",), d=0, kind="redundant")
    assert spec.name == "p_dual"
    assert spec.support == frozenset({"p", "p_2"})
    bank = ResidualBank((*GNSS_BANK[:6], *DUAL_GYRO_RESIDUALS)).fit([twin_flight])
    residuals = bank.residuals(twin_flight)
    for index, axis in enumerate("pqr"):
        column = bank.names.index(f"{axis}_dual")
        np.testing.assert_array_equal(
            residuals[:, column], twin_flight[axis].to_numpy() - twin_flight[f"{axis}_2"].to_numpy()
        )
        # each twin fires its pair only; the primary its pair, its kinematic residual and force equations
        assert bank.signature_of(f"{axis}_2") == frozenset({column})
        assert {column, index} <= bank.signature_of(axis)
        assert bank.isolable_groups()[f"{axis}_2"] == (f"{axis}_2",)
    again = ResidualBank.from_dict(bank.to_dict())
    np.testing.assert_array_equal(again.residuals(twin_flight), residuals)
    assert DUAL_GYRO_BANK[-3:] == GNSS_DUAL_GYRO_BANK[-3:] == DUAL_GYRO_RESIDUALS


@pytest.mark.parametrize(
    ("output", "inputs", "d", "message"),
    [
        ("p", ("q_2",), 0, r"^output, inputs: a redundant residual compares a primary gyro with its twin"),
        ("beta", ("p_2",), 0, r"^output, inputs:"),
        ("p", ("p_2",), 3, r"^d: a redundant residual has no look-ahead"),
    ],
)
def test_pair_residual_checks_its_spec(output, inputs, d, message) -> None:
    with pytest.raises(ConfigurationError, match=message):
        ResidualSpec(output, inputs, d=d, kind="redundant")


@pytest.fixture(scope="module")
def twin_monitors(tmp_path_factory):
    """Calm-air 150-s flights as tests/test_isolation_monitor.py flies them, with a second gyro triad;
    the CLI fits one monitor that finds the triad by itself and one told to ignore it."""
    import pandas as pd
    from typer.testing import CliRunner

    import aerofdi as af
    from aerofdi.cli import app
    from aerofdi.sim import MEASURED, simulate_many

    base = load_scenario("seed1-healthy")
    rng = np.random.default_rng(11)

    def flight(name, seed, excitation):
        return dataclasses.replace(
            base,
            name=name,
            run=dataclasses.replace(base.run, duration_s=150.0, seed=seed),
            excitation=excitation,
        )

    multisine, chirp = BROADBAND_TRAINING
    scenarios = [flight("train-multisine", 1, multisine), flight("train-chirp", 2, chirp)]
    for index in range(7):
        scenarios.append(flight(f"sine-{index}", 10 + index, random_sinusoid(rng)))
    records = simulate_many(scenarios, processes=2)
    std = {name: float(np.std(records[2][f"{name}_true"])) / 50.0 for name in MEASURED}
    std["psi"] = std["phi"]
    folder = tmp_path_factory.mktemp("twins")
    paths = []
    for index, record in enumerate(records):
        draw = np.random.default_rng([11, index])
        columns = {"t": record["t"].to_numpy(float)}
        for name in (*MEASURED, *REDUNDANT_GYROS):
            primary = name[0] if name in REDUNDANT_GYROS else name
            columns[name] = record[f"{primary}_true"].to_numpy(float) + std[primary] * draw.standard_normal(
                len(record)
            )
        paths.append(af.write_flight(folder / f"{scenarios[index].name}.parquet", pd.DataFrame(columns)))
    runner = CliRunner()
    monitors = {}
    for label, flag in (("dual", []), ("single", ["--single-gyros"])):
        output = folder / f"{label}.json"
        result = runner.invoke(
            app,
            [
                "isolate-fit",
                *map(str, paths[:2]),
                *[f"--calibrate={p}" for p in paths[2:8]],
                "-o",
                str(output),
                *flag,
            ],
        )
        assert result.exit_code == 0, result.output
        monitors[label] = af.IsolationMonitor.load(output)
    return monitors, af.read_flight(paths[8])


def test_isolate_fit_finds_the_twins_and_names_a_drifting_twin(twin_monitors) -> None:
    monitors, heldout = twin_monitors
    dual, single = monitors["dual"], monitors["single"]
    assert dual.bank.names[-3:] == ["p_dual", "q_dual", "r_dual"]
    assert "p_dual" not in single.bank.names
    assert dual.evaluate(heldout).first_alarm_s is None  # quiet on a healthy flight
    delays = {}
    for sensor in ("p", "p_2"):
        faulty = heldout.copy()
        fault = Fault("drift", onset_s=100.0, params={"slope": 0.05})
        faulty[sensor] = fault.apply(heldout["t"].to_numpy(), heldout[sensor].to_numpy())
        report = dual.evaluate(faulty)
        assert report.decision == sensor, (sensor, report.text, report.candidates)
        delays[sensor] = report.first_alarm_s - 100.0
        if sensor == "p":
            alone = single.evaluate(faulty)
            assert alone.decision == "p"
            # the pair sees the drift against gyro noise: sooner than the roll-angle kinematics can
            assert delays["p"] < alone.first_alarm_s - 100.0 - 0.3
    assert 0.0 < delays["p_2"] < 3.0
