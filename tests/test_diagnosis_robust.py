"""aerofdi's Table 3 diagnosis in noise and off trim (issue 18): its parts against independent truth."""

import json
import math

import numpy as np
import pytest

from aerofdi import errors
from aerofdi.diagnosis.decision import decide
from aerofdi.diagnosis.reconstruction import InputReconstructor
from aerofdi.diagnosis.robust import RobustSettings, noise_level, offtrim_error, resample_model
from aerofdi.diagnosis.scoring import false_verdict_starts, online_persistent, score_run
from aerofdi.diagnosis.trajectory import KINEMATIC_STATES, trajectory_correction
from aerofdi.linear.lti import markov_parameters, zoh_discretize
from aerofdi.linear.model import LinearModel


def test_noise_level_recovers_white_noise_under_a_smooth_signal_with_jumps():
    rng = np.random.default_rng(3)
    t = np.arange(20000) * 0.01
    smooth = 5 * np.sin(2 * np.pi * 0.2 * t) + np.where(np.mod(t, 8.0) < 4.0, 2.0, -2.0)  # square jumps
    sigma = np.array([0.1, 0.0, 0.02])
    x = smooth[:, None] + sigma * rng.standard_normal((t.size, 3))
    estimate = noise_level(x)
    assert estimate[0] == pytest.approx(0.1, rel=0.05)
    assert estimate[2] == pytest.approx(0.02, rel=0.05)
    assert estimate[1] < 1e-3  # the sinusoid's own second difference is ~1e-4
    with pytest.raises(errors.InsufficientDataError):
        noise_level(np.zeros(2))


def test_resample_model_is_the_zero_order_hold_at_the_longer_period():
    A = np.array([[-0.5, 1.0, 0.0], [-1.0, -0.4, 0.2], [0.0, 0.3, -2.0]])
    B = np.array([[0.0], [1.0], [0.5]])
    C = np.eye(3)
    D = np.zeros((3, 1))
    fine = zoh_discretize(A, B, C, D, 0.01)
    coarse = zoh_discretize(A, B, C, D, 0.05)
    model = LinearModel(
        *fine, dt=0.01, state_names=("a", "b", "c"), input_names=("da",), output_names=("p", "q", "r")
    )
    resampled = resample_model(model, 5)
    assert resampled.dt == pytest.approx(0.05)
    np.testing.assert_allclose(resampled.A, coarse[0], atol=1e-12)
    np.testing.assert_allclose(resampled.B, coarse[1], atol=1e-12)
    assert resample_model(model, 1) is model


def _random_system(seed, n=4, p=3, m=1, q=1):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= 0.8 / np.max(np.abs(np.linalg.eigvals(A)))
    return A, rng.standard_normal((n, m)), rng.standard_normal((n, q)), rng.standard_normal((p, n))


def test_known_input_taps_remove_a_known_input_exactly():
    A, B, E, C = _random_system(1)
    rng = np.random.default_rng(2)
    u, w = rng.standard_normal((400, 1)), rng.standard_normal((400, 1))
    x, y = np.zeros(4), np.empty((400, 3))
    for k in range(400):
        y[k] = C @ x
        x = A @ x + B @ u[k] + E @ w[k]
    H = markov_parameters(A, B, C, np.zeros((3, 1)), 12)
    H_w = markov_parameters(A, E, C, np.zeros((3, 1)), 12)
    rec = InputReconstructor.from_system(A, B, C, np.zeros((3, 1)), r=10, l=1)
    j = rec.position("auto")
    taps = rec.known_input_taps(H_w, j)
    raw = rec.reconstruct(y, position=j)
    correction = np.full_like(raw, np.nan)
    filtered = np.array([sum(taps[i] @ w[k + i] for i in range(11)) for k in range(400 - 10)])
    correction[j : j + filtered.shape[0]] = filtered
    corrected = raw - correction
    valid = np.isfinite(corrected[:, 0])
    assert np.max(np.abs(corrected[valid] - u[valid])) < 1e-8
    assert np.max(np.abs(raw[valid] - u[valid])) > 0.1  # without it the known input spoils the estimate
    assert H.shape == H_w.shape


def test_tikhonov_zero_is_eq_21_and_a_weight_lowers_the_noise_gain():
    A, B, _, C = _random_system(4)
    D = np.zeros((3, 1))
    plain = InputReconstructor.from_system(A, B, C, D, r=12, l=1)
    zero = InputReconstructor.from_system(A, B, C, D, r=12, l=1, regularization=0.0)
    np.testing.assert_allclose(zero.gain, plain.gain)
    smooth = InputReconstructor.from_system(A, B, C, D, r=12, l=1, regularization=0.3)
    j = plain.position("auto")
    assert np.linalg.norm(smooth._taps(j)) < 0.9 * np.linalg.norm(plain._taps(j))
    with pytest.raises(errors.InputValueError):
        InputReconstructor.from_system(A, B, C, D, r=12, l=1, regularization=-1.0)


def _kinematic_model():
    names = ("vt", "alpha", "theta", "q", "beta", "phi", "p", "psi", "r")
    n = len(names)
    x0 = dict.fromkeys(names, 0.0)
    x0.update(vt=300.0, alpha=4.0, theta=4.0)
    return LinearModel(
        A=np.eye(n),
        B=np.zeros((n, 1)),
        C=np.zeros((3, n)),
        D=np.zeros((3, 1)),
        dt=0.01,
        state_names=names,
        input_names=("da",),
        output_names=("u", "w", "q"),
        trim={"x0": x0},
    )


def test_trajectory_correction_is_zero_at_trim_and_the_exact_gravity_remainder_in_a_bank():
    model = _kinematic_model()
    vt_kt = 300.0 / 1.6878098571011957
    n = 3
    record = {
        "t": np.arange(n) * 0.01,
        "vt_kt": np.full(n, vt_kt),
        "alpha": np.full(n, 4.0),
        "beta": np.zeros(n),
        "theta": np.full(n, 4.0),
        "phi": np.array([0.0, 30.0, -30.0]),
        "p": np.zeros(n),
        "q": np.zeros(n),
        "r": np.zeros(n),
    }
    correction = trajectory_correction(record, model)
    names = list(model.state_names)
    assert np.max(np.abs(correction.known_input[0])) < 1e-9  # at trim
    g, alpha, theta = 32.174, math.radians(4.0), math.radians(4.0)
    for row, phi in ((1, math.radians(30.0)), (2, math.radians(-30.0))):
        # alpha' = ... + g/V (cos a cos phi cos th + sin a sin th): linearized at phi = 0, no phi term
        alpha_rate = g / 300.0 * math.cos(alpha) * math.cos(theta) * (math.cos(phi) - 1.0)
        assert correction.known_input[row, names.index("alpha")] == pytest.approx(
            math.degrees(alpha_rate) * 0.01, rel=1e-6
        )
        beta_rate = g / 300.0 * math.cos(theta) * (math.sin(phi) - phi)
        assert correction.known_input[row, names.index("beta")] == pytest.approx(
            math.degrees(beta_rate) * 0.01, rel=1e-5
        )
    assert np.all(correction.output[:, 2] == 0)  # q is not an air-data output
    assert correction.output[1, 0] == pytest.approx(0.0, abs=1e-9)  # u, w unchanged at trim alpha, V
    del record["phi"]
    with pytest.raises(errors.ConfigurationError, match="record column phi"):
        trajectory_correction(record, model)
    assert len(KINEMATIC_STATES) == 8


def test_decisions_latch_and_explain_secondary_discrepancies():
    n = 400
    aileron = np.ones(n, dtype=int)
    aileron[20:] = 3
    aileron[60:80] = 1  # the stuck value crossed: the tests see equality for a while
    aileron[150:] = 5  # off trim the estimate leaves the linkage sensor too: its own fault explains it
    elevator = np.ones(n, dtype=int)
    elevator[100:] = 4  # off trim, long after the aileron's fault
    rudder = np.ones(n, dtype=int)
    rudder[25:] = 4  # a surface fault of its own, within the grace time
    decided = decide({"aileron": aileron, "elevator": elevator, "rudder": rudder}, 10, grace=10)
    assert decided["aileron"].first_declared == 29
    assert decided["aileron"].evidence_start == 20
    assert np.all(decided["aileron"].cases[29:] == 3)  # latched through the crossing and off trim
    assert decided["aileron"].secondary[150:].all()
    assert decided["aileron"].explained_by == "rudder"  # the other flight-changing fault is named
    assert np.all(decided["aileron"].cases[:29] == 1)
    assert np.all(decided["elevator"].cases == 1)
    assert decided["elevator"].explained_by == "aileron"
    assert decided["elevator"].secondary[100:].all()
    assert not decided["elevator"].secondary[:100].any()
    assert decided["rudder"].cases[-1] == 4
    assert decided["rudder"].explained_by is None
    alone = decide({"aileron": aileron, "elevator": elevator}, 10, secondary=False)
    assert alone["elevator"].cases[-1] == 4
    assert alone["aileron"].cases[-1] == 5  # the most persistent evidence, 250 samples against 110
    sensor_fault = np.where(np.arange(n) >= 20, 2, 1)  # a linkage-sensor fault does not change the flight
    decided = decide({"aileron": sensor_fault, "elevator": elevator}, 10, grace=10)
    assert decided["elevator"].cases[-1] == 4


def test_online_persistent_and_scores():
    raw = np.array([0, 0, 1, 1, 3, 3, 1, 3, 3, 3, 3, 1])
    np.testing.assert_array_equal(online_persistent(raw, 3), [0, 0, 1, 1, 1, 1, 1, 1, 1, 3, 3, 1])
    assert false_verdict_starts(np.array([1, 3, 3, 1, 4, 4, 5])) == 3
    t = np.arange(10.0)
    verdicts = {"aileron": np.array([1, 1, 1, 1, 1, 3, 3, 3, 3, 3]), "elevator": np.ones(10, dtype=int)}
    score = score_run(t, verdicts, {"aileron": 3, "elevator": 1}, {"aileron": 4.0})
    expected = {"right_fraction": 5 / 6, "time_s": 1.0, "healthy_surface_wrong": False, "early": False}
    assert score == {**expected, "scored_fraction": 1.0, "unscored": False}
    inside = np.arange(10) < 8  # the aircraft left its envelope at t = 8: the rest is not scored
    score = score_run(t, verdicts, {"aileron": 3, "elevator": 1}, {"aileron": 4.0}, inside)
    assert score["right_fraction"] == 3 / 4
    assert score["scored_fraction"] == 4 / 6
    # the aircraft left its envelope at t = 3, before the onset at 4: the run says nothing about the fault
    score = score_run(t, verdicts, {"aileron": 3, "elevator": 1}, {"aileron": 4.0}, np.arange(10) < 3)
    assert score["unscored"]
    assert score["right_fraction"] is None
    assert score["time_s"] is None
    assert score["scored_fraction"] == 0.0
    verdicts["elevator"][7] = 4
    assert score_run(t, verdicts, {"aileron": 3, "elevator": 1}, {"aileron": 4.0})["healthy_surface_wrong"]


def test_a_fault_is_scored_from_when_it_acts_and_one_that_never_acts_is_dormant():
    from aerofdi.benchmarks.diagnosis import ACTS_DEG, DiagnosisCase, _aggregate, acting_onsets

    t = np.round(np.arange(0.0, 10.0, 0.1), 10)
    command = np.sin(2 * np.pi * t / 10.0)
    record = {"t": t}
    for prefix in ("da", "de", "dr"):
        record.update({f"{prefix}_cmd": command, f"{prefix}_link_true": command.copy()})
        record.update({f"{prefix}_link": command.copy(), f"{prefix}_true": command.copy()})
    record["da_link_true"] = command + np.where(t >= 6.0, 2 * ACTS_DEG, 0.0)  # the linkage departs at 6 s
    record["da_true"] = record["da_link_true"].copy()  # the surface follows its linkage: no surface fault
    record["da_link"] = record["da_link_true"].copy()
    record["de_link"] = command + np.where(t >= 7.3, 0.5, 0.0)  # the sensor departs at 7.3 s
    record["dr_true"] = command + np.where(t >= 5.5, 0.5 * ACTS_DEG, 0.0)  # below the tolerance
    linkage = DiagnosisCase((("aileron", "linkage", "rate_saturation", 0.5),))
    assert acting_onsets(record, linkage, 5.0) == ({"aileron": 6.0}, [])
    assert acting_onsets(record, linkage, 6.5) == ({"aileron": 6.5}, [])  # acting already: the onset
    faults = (("elevator", "linkage_sensor", "bias", 0.5), ("rudder", "surface", "scale", 1.5))
    double = DiagnosisCase(faults, 0.5)
    assert acting_onsets(record, double, 5.0) == ({"elevator": 7.3}, ["rudder"])
    surface = DiagnosisCase((("aileron", "surface", "stuck", None),))
    assert acting_onsets(record, surface, 5.0) == ({}, ["aileron"])  # da_true == da_link_true throughout
    run = {"healthy_surface_wrong": False, "early": False, "unscored": False}
    entries = [
        {**run, "right_fraction": 0.9, "time_s": 1.0, "scored_fraction": 1.0, "dormant": False},
        {**run, "right_fraction": None, "time_s": None, "scored_fraction": None, "dormant": True},
    ]
    out = _aggregate(entries)
    assert (out["runs"], out["scored_runs"], out["dormant"], out["unscored"]) == (2, 1, 0.5, 0.0)
    assert (out["right_fraction"], out["never_right"], out["scored_fraction"]) == (0.9, 0.0, 1.0)


def test_unscored_runs_are_left_out_of_right_and_time_but_counted():
    from aerofdi.benchmarks.diagnosis import _aggregate

    run = {"healthy_surface_wrong": False, "early": False, "scored_fraction": 1.0, "unscored": False}
    entries = [
        {**run, "right_fraction": 0.9, "time_s": 1.0},
        {**run, "right_fraction": 0.5, "time_s": None},
        {**run, "right_fraction": 0.7, "time_s": 3.0},
        {**run, "right_fraction": None, "time_s": None, "scored_fraction": 0.0, "unscored": True},
    ]
    out = _aggregate(entries)
    assert (out["runs"], out["scored_runs"], out["unscored"]) == (4, 3, 0.25)
    assert out["right_fraction"] == pytest.approx(0.7)
    assert out["time_to_verdict_median_s"] == 3.0  # 1, 3, never: the never-right run is the latest
    assert out["never_right"] == pytest.approx(1 / 3)
    assert _aggregate(entries[3:])["right_fraction"] is None


def test_offtrim_error_is_the_dynamic_pressure_fraction_of_the_deflection():
    # 10 % faster than trim: qbar is 1.21 times the model's, a 1-deg deflection reads 0.21 deg off
    count, window = 200, 50
    trim = np.array([160.0, 0.0, 12.0])
    velocity = np.tile(1.1 * trim, (count, 1))
    deflection = np.where(np.arange(count) % 2 == 0, 1.0, -1.0)
    error = offtrim_error(velocity, trim, deflection, window)
    assert np.all(np.isnan(error[: window - 1]))
    assert error[window:] == pytest.approx(0.21, rel=1e-9)
    assert offtrim_error(np.tile(trim, (count, 1)), trim, deflection, window)[-1] == pytest.approx(0.0)
    slow = offtrim_error(np.tile(0.9 * trim, (count, 1)), trim, deflection, window, weight=2.0)
    assert slow[-1] == pytest.approx(2 * 0.19, rel=1e-9)
    with pytest.raises(errors.InsufficientDataError):
        offtrim_error(velocity[:, :2], trim, deflection, window)
    with pytest.raises(errors.ConfigurationError):
        offtrim_error(velocity, np.zeros(3), deflection, window)
    with pytest.raises(errors.InputValueError):
        offtrim_error(velocity, trim, deflection, window, weight=-1.0)


def test_settings_are_checked():
    with pytest.raises(errors.ConfigurationError):
        RobustSettings(r=2, l=3)
    with pytest.raises(errors.InputValueError):
        RobustSettings(threshold=0)
    assert RobustSettings().to_dict()["cutoff_hz"] == 2.0
    from aerofdi.benchmarks.diagnosis import DiagnosisBenchmarkSettings

    with pytest.raises(errors.ConfigurationError, match=r"^variants: no-gusts given more than once$"):
        DiagnosisBenchmarkSettings(variants=("no-gusts", "cutoff-1hz", "no-gusts"))
    with pytest.raises(errors.ConfigurationError, match=r"^aircraft: 737 given more than once$"):
        DiagnosisBenchmarkSettings(aircraft=("737", "737"))


# --- issue 18's three 737 flights through the command line -----------------------------------------

ISSUE_CASES = {
    "diag-737-aileron-linkage-stuck-snr50": {"aileron": 3, "elevator": 1, "rudder": 1},
    "diag-737-aileron-linkage-stuck": {"aileron": 3, "elevator": 1, "rudder": 1},
    "diag-737-rudder-surface-stuck": {"aileron": 1, "elevator": 1, "rudder": 4},
}


def _invoke(*args):
    from typer.testing import CliRunner

    from aerofdi.cli import app

    result = CliRunner().invoke(app, [str(a) for a in args])
    return result.exit_code, result.output


@pytest.fixture(scope="module")
def issue_flights(tmp_path_factory):
    folder = tmp_path_factory.mktemp("issue18")
    system = folder / "linear.npz"
    code, out = _invoke("linearize", "diag-737-healthy", "--outputs", "u,v,w,p,q,r", "-o", system)
    assert code == 0, out
    flights = {}
    for name in ISSUE_CASES:
        flights[name] = folder / f"{name}.parquet"
        code, out = _invoke("simulate", name, "-o", flights[name])
        assert code == 0, out
    return system, flights


def _verdicts(system, flight, *extra):
    import json

    code, out = _invoke("diagnose", flight, "--system", system, "--json", *extra)
    assert code == 0, out
    return json.loads(out)


@pytest.mark.parametrize("name", list(ISSUE_CASES))
def test_issue_18_cases_get_the_right_verdicts_through_the_cli(issue_flights, name):
    system, flights = issue_flights
    verdicts = _verdicts(system, flights[name])
    assert {surface: verdicts[surface]["case"] for surface in ISSUE_CASES[name]} == ISSUE_CASES[name]
    onset = 20.0 if "aileron" in name else 25.0
    faulty = "aileron" if "aileron" in name else "rudder"
    assert onset < verdicts[faulty]["first_fault_s"] < onset + 2.0
    for surface, case in ISSUE_CASES[name].items():
        if case == 1:
            assert verdicts[surface]["first_fault_s"] is None


def test_paper_2s_method_fails_the_noisy_case(issue_flights):
    """The contrast of issue 18: with SNR-50 noise the published method never sees the stuck aileron."""
    system, flights = issue_flights
    verdicts = _verdicts(system, flights["diag-737-aileron-linkage-stuck-snr50"], "--method", "paper2")
    assert verdicts["aileron"]["case"] != 3
    code, out = _invoke(
        "diagnose", flights["diag-737-aileron-linkage-stuck"], "--system", system, "--method", "x"
    )
    assert code != 0
    assert "--method" in out


def test_gust_inputs_zeros_at_one_leave_the_surfaces_alone(issue_flights):
    """The gust channels add invariant zeros at z = 1; their directions carry (almost) no surface input."""
    from aerofdi.data.io import read_linear_model
    from aerofdi.linear.zeros import minimal_realization

    model = read_linear_model(issue_flights[0])
    states = list(model.state_names)
    gust = np.zeros((len(states), 3))
    for column, name in enumerate(("vt", "alpha", "beta")):
        gust[states.index(name), column] = model.dt
    A, B, C, D = minimal_realization(model.A, np.hstack([model.B, gust]), model.C, np.zeros((6, 6)))
    n = A.shape[0]
    pencil = np.block([[A - np.eye(n), B], [C, D]])
    _, singular, right = np.linalg.svd(pencil)
    directions = right[singular < 1e-6 * singular[0]]
    assert len(directions) >= 2  # the zeros at 1
    for direction in directions:  # inputs: surfaces in deg, gusts in ft/s^2 and deg/s (per-step rates)
        surfaces, gusts = np.abs(direction[n : n + 3]), np.abs(direction[n + 3 :])
        assert surfaces.max() < 0.05 * gusts.max()  # a wind trend of 1 ft/s per s: < 0.05 deg


# --- the benchmark on one case -----------------------------------------------------------------------

CASE_KEYS = {
    "aircraft",
    "surface",
    "component",
    "kind",
    "magnitude",
    "excitation",
    "noise",
    "turbulence",
    "runs",
    "right_fraction",
    "time_to_verdict_median_s",
    "healthy_surface_wrong",
    "faults",
    "stagger_s",
    "never_right",
    "early_verdict",
    "scored_fraction",
    "scored_runs",
    "unscored",
    "dormant",
}


def test_benchmark_schema_and_numbers_on_one_case(tmp_path):
    from aerofdi.benchmarks.diagnosis import (
        DiagnosisBenchmarkSettings,
        DiagnosisCase,
        run_diagnosis_benchmark,
        write_diagnosis_outputs,
    )

    case = DiagnosisCase((("aileron", "linkage", "stuck", None),))
    settings = DiagnosisBenchmarkSettings.demo(
        cases=(case,),
        duration_s=40.0,
        onset_range_s=(15.0, 18.0),
        healthy_duration_s=30.0,
        processes=1,
        cache_dir=str(tmp_path / "cache"),
    )
    result = run_diagnosis_benchmark(settings)
    assert set(result) == {"scenario", "methods", "targets"}
    assert set(result["methods"]) == {"aerofdi", "paper2"}
    for method in result["methods"].values():
        assert {"cases", "by_setting", "healthy", "totals"} <= set(method)
        assert len(method["cases"]) == 2  # one case x noise none / snr50
        for entry in method["cases"]:
            assert set(entry) == CASE_KEYS
            assert entry["runs"] == 1
        for entry in method["healthy"]:
            assert entry["flight_hours"] == pytest.approx(30.0 / 3600, rel=1e-2)
    noisy = {
        name: next(c for c in m["cases"] if c["noise"] == "snr50") for name, m in result["methods"].items()
    }
    assert noisy["aerofdi"]["right_fraction"] > 0.9
    assert noisy["aerofdi"]["time_to_verdict_median_s"] < 3.0
    assert noisy["aerofdi"]["healthy_surface_wrong"] == 0
    assert noisy["paper2"]["right_fraction"] < noisy["aerofdi"]["right_fraction"]
    assert result["methods"]["aerofdi"]["totals"]["false_verdicts"] == 0
    paths = write_diagnosis_outputs(result, tmp_path / "out")
    assert "## Targets" in paths["markdown"].read_text()
    assert paths["plot"].stat().st_size > 1000
    assert json.loads(paths["json"].read_text())["methods"]["aerofdi"]["cases"][0]["kind"] == "stuck"


def test_a_small_linkage_sensor_bias_is_found_by_the_model_free_test(issue_flights, tmp_path):
    """The command-linkage-sensor test involves no model: its floor is not the model-error floor.

    A 0.15-deg linkage-sensor bias on the healthy elevator stays under 4 x 0.075 deg (the model-error
    floor that every pair had before ``link_atol``), so it was never seen; with the default floor of the
    model-free pair it is declared case 2 soon after it starts, and the surfaces keep their verdicts.
    """
    from aerofdi.data.io import read_flight, write_flight

    system, flights = issue_flights
    record = read_flight(flights["diag-737-rudder-surface-stuck"])
    start = 40.0
    record.loc[record["t"] >= start, "de_link"] += 0.15
    biased = tmp_path / "elevator-sensor-bias.parquet"
    write_flight(biased, record)
    verdicts = _verdicts(system, biased)
    assert verdicts["elevator"]["case"] == 2
    assert start < verdicts["elevator"]["first_fault_s"] < start + 2.0
    assert verdicts["rudder"]["case"] == 4
    assert verdicts["aileron"]["case"] == 1
    old_floor = _verdicts(system, biased, "--link-atol", "0.075")
    assert old_floor["elevator"]["case"] == 1
    code, out = _invoke("diagnose", biased, "--system", system, "--method", "paper2", "--link-atol", "0.02")
    assert code != 0
    assert "--link-atol" in out


def test_an_airspeed_schedule_through_the_cli(issue_flights, tmp_path):
    """'linearize --airspeeds --throttle' writes one model per airspeed; 'diagnose' blends them with the
    throttle known and keeps the issue's verdicts; a schedule with paper2 or an unknown input is refused."""
    _, flights = issue_flights
    stem = tmp_path / "sched.npz"
    code, out = _invoke(
        "linearize", "diag-737-healthy", "--outputs", "u,v,w,p,q,r", "--throttle",
        "--airspeeds", "225,250,275", "-o", stem,
    )  # fmt: skip
    assert code == 0, out
    members = [tmp_path / f"sched-{speed}kt.npz" for speed in (225, 250, 275)]
    assert all(path.exists() for path in members), out
    systems = [arg for path in members for arg in ("--system", path)]
    name = "diag-737-aileron-linkage-stuck-snr50"
    verdicts = _verdicts(systems[1], flights[name], *systems[2:], "--known-input", "thr")
    assert {surface: verdicts[surface]["case"] for surface in ISSUE_CASES[name]} == ISSUE_CASES[name]
    assert "engine" not in verdicts  # the known throttle is not diagnosed
    assert 20.0 < verdicts["aileron"]["first_fault_s"] < 22.0
    code, out = _invoke("diagnose", flights[name], *systems, "--method", "paper2")
    assert code != 0
    assert "paper2 takes one model" in out
    code, out = _invoke("diagnose", flights[name], *systems, "--known-input", "flaps")
    assert code != 0
    assert "--known-input" in out
    assert "flaps" in out
