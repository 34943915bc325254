"""Simulated flights (aerofdi.sim.flight): record layout, fault chain in the loop, sensor faults, seeds."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aerofdi import faults
from aerofdi.errors import ConfigurationError, InputValueError, TrimFailureError
from aerofdi.faults import Fault
from aerofdi.sim import (
    MEASURED,
    ActuatorFault,
    Aircraft,
    Excitation,
    Noise,
    RunSettings,
    Scenario,
    SensorFault,
    TrimCondition,
    Turbulence,
    apply_sensor_faults,
    fly,
    load_scenario,
    plan_flight,
    simulate,
    simulate_many,
    trim,
)

TRUE_COLUMNS = [f"{name}_true" for name in (*MEASURED, "rpm")] + [
    "da_link_true",
    "de_link_true",
    "dr_link_true",
    "thr_link_true",
    "da_true",
    "de_true",
    "dr_true",
    "thr_true",
]


def _seed2(duration_s: float = 24.0, **changes) -> Scenario:
    base = load_scenario("seed2-fig08-healthy")
    return Scenario(
        name=changes.pop("name", "test"),
        aircraft=base.aircraft,
        trim=base.trim,
        run=RunSettings(duration_s=duration_s, dt_s=0.01, seed=changes.pop("seed", 0)),
        excitation=base.excitation,
        **changes,
    )


def _actuator(surface, component, kind, onset=16.0, **params):
    return ActuatorFault(surface, component, Fault(kind, onset, None, params))


@pytest.fixture(scope="module")
def healthy():
    return simulate(_seed2())


def _after(record, onset=16.0):
    return record["t"].to_numpy() >= onset - 1e-9


def test_record_layout_units_and_metadata(healthy):
    record = healthy
    assert record.columns[0] == "t"
    for name in (*MEASURED, "rpm", "da_cmd", "de_cmd", "dr_cmd", "thr_cmd", "da_link", "de_link", "dr_link"):
        assert name in record.columns
    for name in TRUE_COLUMNS:
        assert name in record.columns
    t = record["t"].to_numpy()
    assert len(t) == 2401
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=0, atol=1e-12)
    meta = record.attrs["aerofdi"]
    assert meta["aircraft"] == "c172p"
    assert meta["dt_s"] == 0.01
    assert meta["seed"] == 0
    assert meta["trim"]["alpha_deg"] == pytest.approx(1.37, abs=0.05)
    assert meta["units"]["p"] == "deg/s"
    assert meta["units"]["da_link_true"] == "deg"
    assert meta["units"]["ax"] == "ft/s^2"
    assert meta["noise"]["snr_kind"] == "std"
    # angles in degrees, speeds in ft/s, az about -g in level flight
    assert record["alpha_true"].iloc[0] == pytest.approx(meta["trim"]["alpha_deg"], abs=1e-9)
    assert record["u_true"].iloc[0] == pytest.approx(meta["trim"]["u_fps"], abs=1e-9)
    assert record["az_true"].mean() == pytest.approx(-32.2, abs=1.5)
    assert record["h_true"].iloc[0] == pytest.approx(8000.0, abs=1e-6)


def test_seed1_commands_are_paper1_sinusoids_added_to_trim():
    scenario = load_scenario("seed1-healthy")
    scenario = Scenario(
        name="seed1-short",
        run=RunSettings(duration_s=30.0),
        excitation=scenario.excitation,
        noise=scenario.noise,
    )
    record = simulate(scenario)
    t = record["t"].to_numpy()
    trim = record.attrs["aerofdi"]["trim"]["deflections_deg"]
    omega = math.radians(30.0)
    np.testing.assert_allclose(record["da_cmd"] - trim["da"], np.sin(omega * t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        record["de_cmd"] - trim["de"], np.sin(omega * t + math.pi / 4), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(record["dr_cmd"] - trim["dr"], np.cos(omega * t), rtol=0, atol=1e-12)
    # healthy chain: linkage, linkage sensor and effective deflection follow the command exactly
    for s in ("da", "de", "dr"):
        np.testing.assert_array_equal(record[f"{s}_true"], record[f"{s}_cmd"])
        np.testing.assert_array_equal(record[f"{s}_link"], record[f"{s}_cmd"])


def test_noise_is_at_the_stated_snr_on_paper1_signals():
    scenario = Scenario(name="noise", run=RunSettings(duration_s=60.0), noise=Noise(snr=50.0))
    record = simulate(scenario)
    for name in ("p", "q", "r", "beta"):
        error = record[name] - record[f"{name}_true"]
        assert np.std(error) == pytest.approx(np.std(record[f"{name}_true"]) / 50.0, rel=0.1), name
        assert abs(np.mean(error)) < 4 * np.std(error) / math.sqrt(len(error))
    np.testing.assert_array_equal(record["alpha"], record["alpha_true"])


def test_every_sensor_fault_kind_lands_on_the_record():
    onset = 10.0
    specs = {
        "p": Fault("drift", onset, None, {"slope": 0.05}),
        "q": Fault("stuck", onset),
        "r": Fault("bias", onset, 15.0, {"value": 0.3}),
        "beta": Fault("scale", onset, None, {"factor": 1.5}),
        "phi": Fault("saturation", onset, None, {"limit": 0.2}),
        "theta": Fault("rate_saturation", onset, None, {"rate": 0.05}),
        "alpha": Fault("deadzone", onset, None, {"width": 0.05, "reference": "trim"}),
        "v": Fault("jam", onset, None, {"value": 1.0}),
    }
    scenario = _seed2(20.0, sensor_faults=tuple(SensorFault(s, f) for s, f in specs.items()))
    record = simulate(scenario)
    t = record["t"].to_numpy()
    active = t >= onset - 1e-9
    for name in specs:
        true = record[f"{name}_true"].to_numpy()
        measured = record[name].to_numpy()
        np.testing.assert_array_equal(measured[~active], true[~active])
        assert not np.array_equal(measured[active], true[active]), name
    p = record["p"] - record["p_true"]
    np.testing.assert_allclose(p[active], 0.05 * (t[active] - onset), rtol=0, atol=1e-12)
    assert np.all(record["q"][active] == record["q_true"][active].iloc[0])
    r_window = active & (t < 15.0 - 1e-9)
    np.testing.assert_allclose((record["r"] - record["r_true"])[r_window], 0.3, atol=1e-12)
    np.testing.assert_array_equal(record["r"][t >= 15.0], record["r_true"][t >= 15.0])
    np.testing.assert_allclose(record["beta"][active], 1.5 * record["beta_true"][active], rtol=1e-14)
    assert record["phi"][active].abs().max() <= 0.2 + 1e-12
    assert np.max(np.abs(np.diff(record["theta"][t >= onset - 0.01 - 1e-9]))) <= 0.05 * 0.01 + 1e-12
    alpha0 = record["alpha_true"].iloc[0]
    expected = faults.deadzone(
        t, record["alpha_true"].to_numpy(), width=0.05, reference=alpha0, onset_s=onset
    )
    np.testing.assert_array_equal(record["alpha"], expected)
    np.testing.assert_array_equal(record["v"][active], 1.0)
    # sensor faults do not touch the flight
    healthy = simulate(_seed2(20.0))
    for column in TRUE_COLUMNS:
        np.testing.assert_array_equal(record[column], healthy[column])
    kinds = {f["signal"]: f["kind"] for f in record.attrs["aerofdi"]["faults"]}
    assert kinds == {name: fault.kind for name, fault in specs.items()}
    assert record.attrs["aerofdi"]["faults"][2]["end_s"] == 15.0


def test_stuck_linkage_changes_the_response_and_the_linkage_sensor_shows_it(healthy):
    record = simulate(_seed2(actuator_faults=(_actuator("aileron", "linkage", "stuck"),)))
    after = _after(record)
    stuck_value = record["da_link_true"][after].iloc[0]
    np.testing.assert_array_equal(record["da_link_true"][after], stuck_value)
    np.testing.assert_array_equal(record["da_link"][after], stuck_value)
    np.testing.assert_array_equal(record["da_true"], record["da_link_true"])
    assert record["da_cmd"][after].std() > 0.5  # the command keeps moving
    np.testing.assert_array_equal(record["da_cmd"], healthy["da_cmd"])
    # identical before the onset, different after
    before = ~after
    np.testing.assert_array_equal(record["p_true"][before], healthy["p_true"][before])
    assert np.max(np.abs(record["p_true"][after] - healthy["p_true"][after])) > 0.5  # deg/s
    assert record.attrs["aerofdi"]["faults"][0] == {
        "surface": "aileron",
        "component": "linkage",
        "kind": "stuck",
        "onset_s": 16.0,
        "end_s": None,
        "params": {},
    }


def test_linkage_sensor_fault_leaves_the_flight_unchanged(healthy):
    record = simulate(_seed2(actuator_faults=(_actuator("aileron", "linkage_sensor", "bias", value=0.5),)))
    for column in [*TRUE_COLUMNS, *MEASURED, "rpm", "da_cmd", "de_link", "dr_link"]:
        np.testing.assert_array_equal(record[column], healthy[column], err_msg=column)
    after = _after(record)
    difference = record["da_link"] - record["da_link_true"]
    np.testing.assert_allclose(difference[after], 0.5, atol=1e-12)
    np.testing.assert_array_equal(difference[~after], 0.0)


def test_surface_faults_act_between_linkage_and_aerodynamics(healthy):
    record = simulate(
        _seed2(
            actuator_faults=(
                _actuator("elevator", "surface", "stuck"),
                _actuator("rudder", "surface", "loss_of_effectiveness", effectiveness=0.5),
            )
        )
    )
    after = _after(record)
    # the linkage (and its sensor) still follow the command: Table 3 case 4
    np.testing.assert_array_equal(record["de_link"], record["de_cmd"])
    np.testing.assert_array_equal(record["de_link_true"], record["de_cmd"])
    np.testing.assert_array_equal(record["de_true"][after], record["de_true"][after].iloc[0])
    np.testing.assert_allclose(record["dr_true"][after], 0.5 * record["dr_link_true"][after], rtol=1e-15)
    assert np.max(np.abs(record["q_true"][after] - healthy["q_true"][after])) > 0.1


def test_linkage_rate_limit_saturation_and_scale_about_trim():
    record = simulate(
        _seed2(
            actuator_faults=(
                _actuator("elevator", "linkage", "rate_saturation", rate=0.5),
                _actuator("aileron", "linkage", "saturation", limit=0.5, reference="trim"),
                _actuator("rudder", "linkage", "scale", factor=2.0, reference="trim"),
            )
        )
    )
    after = _after(record)
    trim = record.attrs["aerofdi"]["trim"]["deflections_deg"]
    assert np.max(np.abs(np.diff(record["de_link_true"][record["t"] >= 16.0 - 0.01 - 1e-9]))) <= 0.005 + 1e-12
    assert record["da_link_true"][after].max() == pytest.approx(trim["da"] + 0.5)
    assert record["da_link_true"][after].min() == pytest.approx(trim["da"] - 0.5)
    np.testing.assert_allclose(
        record["dr_link_true"][after] - trim["dr"], 2.0 * (record["dr_cmd"][after] - trim["dr"]), atol=1e-12
    )


def test_combined_linkage_and_linkage_sensor_faults_case5():
    record = simulate(load_scenario("seed2-extra-aileron-linkage-stuck-sensor-bias"))
    after = _after(record)
    stuck = record["da_link_true"][after].iloc[0]
    np.testing.assert_allclose(record["da_link"][after], stuck + 0.5, atol=1e-12)
    np.testing.assert_array_equal(record["da_true"][after], stuck)


def test_engine_chain_thrust_loss_and_rpm_sensor_bias(healthy):
    record = simulate(
        _seed2(
            actuator_faults=(
                _actuator("engine", "surface", "loss_of_effectiveness", effectiveness=0.5),
                _actuator("engine", "linkage_sensor", "bias", value=100.0),
            )
        )
    )
    after = _after(record)
    np.testing.assert_array_equal(record["thr_cmd"], healthy["thr_cmd"])
    np.testing.assert_allclose(record["thr_true"][after], 0.5 * record["thr_cmd"][after], rtol=1e-15)
    assert record["rpm_true"].iloc[-1] < healthy["rpm_true"].iloc[-1] - 100.0
    np.testing.assert_allclose((record["rpm"] - record["rpm_true"])[after], 100.0, atol=1e-9)


def test_same_seed_same_bytes_other_seed_other_noise_and_turbulence():
    scenario = Scenario(
        name="mc",
        run=RunSettings(duration_s=20.0, seed=1),
        noise=Noise(snr=50.0),
        turbulence=Turbulence("light"),
    )
    first, again, other = simulate(scenario), simulate(scenario), simulate(scenario, seed=2)
    assert list(first.columns) == list(again.columns)
    for column in first.columns:
        assert first[column].to_numpy().tobytes() == again[column].to_numpy().tobytes(), column
    assert first.attrs == again.attrs
    assert not np.array_equal(first["p_true"], other["p_true"])  # another turbulence realization
    assert not np.array_equal(first["p"] - first["p_true"], other["p"] - other["p_true"])  # other noise
    assert other.attrs["aerofdi"]["seed"] == 2
    assert first.attrs["aerofdi"]["turbulence"]["seed"] != other.attrs["aerofdi"]["turbulence"]["seed"]


def test_without_randomness_seeds_only_change_noise():
    scenario = Scenario(name="calm", run=RunSettings(duration_s=10.0), noise=Noise(snr=50.0))
    a, b = simulate(scenario, seed=5), simulate(scenario, seed=6)
    np.testing.assert_array_equal(a["p_true"], b["p_true"])
    assert not np.array_equal(a["p"], b["p"])


def test_monte_carlo_flights_differ_in_their_clean_trajectory():
    scenario = load_scenario("seed1-healthy-varied")
    scenario = Scenario(
        name="varied",
        run=RunSettings(duration_s=20.0, initial_perturbation_deg=1.0),
        excitation=scenario.excitation,
        turbulence=Turbulence("none"),
    )
    a, b = simulate(scenario, seed=1), simulate(scenario, seed=2)
    assert not np.array_equal(a["da_cmd"], b["da_cmd"])  # jittered phase and amplitude
    assert a["p_true"].iloc[0] != b["p_true"].iloc[0]  # different initial state (pre-manoeuvre)
    realized = a.attrs["aerofdi"]["excitation"]["realized"]
    assert realized["phase_deg"] != b.attrs["aerofdi"]["excitation"]["realized"]["phase_deg"]


def test_one_clean_flight_serves_many_sensor_faults():
    fault = SensorFault("p", Fault("drift", 5.0, None, {"slope": 0.05}))
    noise = Noise(snr=50.0)
    direct = simulate(
        Scenario(name="x", run=RunSettings(duration_s=10.0), noise=noise, sensor_faults=(fault,))
    )
    clean = simulate(Scenario(name="x", run=RunSettings(duration_s=10.0)))
    derived = apply_sensor_faults(clean, [fault], noise_settings=noise, seed=0)
    for column in MEASURED:
        np.testing.assert_array_equal(derived[column], direct[column], err_msg=column)
    assert derived.attrs["aerofdi"]["faults"][0]["signal"] == "p"


def test_parallel_flights_are_bit_identical_to_serial_ones():
    scenarios = [Scenario(name="par", run=RunSettings(duration_s=5.0), noise=Noise(snr=50.0))]
    calls = []
    parallel = simulate_many(
        scenarios, seeds=[3, 4], processes=2, mp_context="fork", progress=lambda *c: calls.append(c)
    )
    assert calls == [(1, 2), (2, 2)]
    serial = [simulate(scenarios[0], seed=s) for s in (3, 4)]
    for a, b in zip(parallel, serial, strict=True):
        for column in a.columns:
            assert a[column].to_numpy().tobytes() == b[column].to_numpy().tobytes(), column


def test_excitation_beyond_the_surface_range_is_rejected():
    with pytest.raises(ConfigurationError, match="aileron"):
        simulate(
            Scenario(name="big", run=RunSettings(duration_s=1.0), excitation=Excitation(amplitude_deg=40.0))
        )


@pytest.mark.parametrize("kind", ["seed2", "multisine", "chirp", "doublet", "none"])
def test_other_excitations_fly(kind):
    record = simulate(Scenario(name=kind, run=RunSettings(duration_s=12.0), excitation=Excitation(kind=kind)))
    deviation = record["de_cmd"] - record.attrs["aerofdi"]["trim"]["deflections_deg"]["de"]
    if kind == "none":
        np.testing.assert_array_equal(deviation, 0.0)
    else:
        assert 0.1 < deviation.abs().max() <= 3.5


def test_user_excitation_arrays_are_interpolated():
    t = np.array([0.0, 5.0, 10.0])
    values = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 0.5], [0.0, 0.0, 0.0]])
    record = simulate(
        Scenario(
            name="user",
            run=RunSettings(duration_s=10.0),
            excitation=Excitation(kind="user", user_t=t, user_values=values),
        )
    )
    trim = record.attrs["aerofdi"]["trim"]["deflections_deg"]
    row = int(np.searchsorted(record["t"], 2.5))
    assert record["da_cmd"].iloc[row] - trim["da"] == pytest.approx(0.5, abs=1e-12)
    assert record["de_cmd"].iloc[row] - trim["de"] == pytest.approx(-0.5, abs=1e-12)


@pytest.mark.parametrize(
    ("aircraft", "condition"),
    [("c172p", TrimCondition()), ("737", TrimCondition(altitude_ft=8000.0, airspeed_kt=250.0))],
)
def test_jsbsim_sees_exactly_the_effective_deflection(aircraft, condition):
    """Command drive (c172p) and override (737 rudder, bypassing its yaw damper) deliver the chain value."""
    scenario = Scenario(
        name="drive",
        aircraft=aircraft,
        trim=condition,
        run=RunSettings(duration_s=20.0),
        actuator_faults=(_actuator("rudder", "linkage", "stuck", onset=5.0),),
    )
    model = Aircraft(aircraft)
    plan = plan_flight(scenario, model, trim(model, condition))
    clean = fly(model, plan)
    for surface in ("aileron", "elevator", "rudder"):
        mapping = model.surfaces[surface]
        seen = math.degrees(model[mapping.position_property])
        assert seen == pytest.approx(plan.chain[surface].effective[-1], abs=1e-12), surface
    assert np.ptp(plan.chain["rudder"].effective[plan.t >= 5.0]) == 0.0
    assert np.all(np.isfinite(clean["r"]))


def test_timing_convention_row_k_holds_state_at_tk_and_input_from_tk():
    """A step in the deflection moves the specific force in its own row; the rates follow one row later."""
    record = simulate(
        Scenario(
            name="step",
            run=RunSettings(duration_s=4.0),
            excitation=Excitation(kind="doublet", amplitude_deg=2.0, start_s=1.0, width_s=0.5, gap_s=1.0),
        )
    )

    def first_step(column):
        return int(np.argmax(np.abs(np.diff(record[column].to_numpy())) > 1.0)) + 1

    k_aileron, k_elevator = first_step("da_true"), first_step("de_true")
    assert record["t"].iloc[k_aileron] == pytest.approx(1.0)
    assert record["t"].iloc[k_elevator] == pytest.approx(2.0)
    az = record["az_true"].to_numpy()
    jump, before = abs(az[k_elevator] - az[k_elevator - 1]), abs(az[k_elevator - 1] - az[k_elevator - 2])
    assert jump > 0.5  # ft/s^2: lift from the elevator acts at once (feedthrough, same row)
    assert jump > 50 * before
    p = record["p_true"].to_numpy()
    assert abs(p[k_aileron] - p[k_aileron - 1]) < 1e-6  # the state has not moved yet
    assert abs(p[k_aileron + 1] - p[k_aileron]) > 0.05  # deg/s: it moves over the next step


def test_logged_rows_are_jsbsim_values_with_and_without_an_engine_sensor():
    """The packed log holds what JSBSim reports; an aircraft without an engine sensor flies the same loop."""
    scenario = Scenario(name="log", run=RunSettings(duration_s=3.0))
    model = Aircraft("c172p")
    plan = plan_flight(scenario, model, trim(model, scenario.trim))
    clean = fly(model, plan)
    assert clean["p"][-1] == pytest.approx(math.degrees(model["velocities/p-rad_sec"]), rel=1e-15)
    assert clean["theta"][-1] == pytest.approx(math.degrees(model["attitude/theta-rad"]), rel=1e-15)
    assert clean["h"][-1] == model["position/h-sl-ft"]
    assert clean["u"][-1] == model["velocities/u-aero-fps"]
    assert clean["rpm"][-1] == model["propulsion/engine/engine-rpm"]
    assert clean["rpm"][0] != clean["rpm"][-1]  # a column of its own, not a repeated value

    sensorless = Aircraft("c172p")
    sensorless.engine = dataclasses.replace(
        sensorless.engine, sensor_property=None, sensor_signal=None, sensor_units=None
    )
    without = fly(sensorless, plan_flight(scenario, sensorless, trim(sensorless, scenario.trim)))
    assert set(without) == set(clean) - {"rpm"}
    for name, values in without.items():
        np.testing.assert_array_equal(values, clean[name], err_msg=name)


def test_simulate_many_reports_progress_and_stops_on_a_failed_flight():
    calls = []
    good = Scenario(name="ok", run=RunSettings(duration_s=1.0))
    records = simulate_many(good, seeds=[0, 1, 2], processes=1, progress=lambda *c: calls.append(c))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    assert [r.attrs["aerofdi"]["seed"] for r in records] == [0, 1, 2]
    untrimmable = Scenario(name="bad", trim=TrimCondition(airspeed_kt=20.0), run=RunSettings(duration_s=1.0))
    with pytest.raises(TrimFailureError, match="airspeed_kt=20"):
        simulate_many([good, untrimmable], processes=2, mp_context="fork")
    with pytest.raises(InputValueError, match="mp_context"):
        simulate_many([good, good], processes=2, mp_context="thread")
