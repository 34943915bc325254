"""``aerofdi bench detection``: the JSON schema of issues 7 and 16, the table, the plot, honest numbers (on a
run smaller than ``--quick``: two turbulence levels, 300-s flights, three fault kinds)."""

from __future__ import annotations

import json
import math

import pytest
from typer.testing import CliRunner

from aerofdi.benchmarks import DetectionBenchmarkSettings, run_detection_benchmark, write_outputs
from aerofdi.cli import app
from aerofdi.errors import ConfigurationError

CASE_KEYS = {
    "fault",
    "sensor",
    "magnitude",
    "excitation",
    "turbulence",
    "runs",
    "detected",
    "delay_median_s",
    "delay_p95_s",
    "isolated_correct",
    "isolated_wrong",
}
METHOD_KEYS = {"healthy_flight_hours", "false_alarms", "false_alarms_per_hour", "by_setting", "cases"}
SETTING_KEYS = {"excitation", "turbulence", "healthy_flight_hours", "false_alarms"}
KINDS = {"bias", "drift", "stuck"}
SMALL = {
    "turbulences": ("none", "light"),
    "calibration_flights": 5,
    "heldout_flights": 3,
    "runs": 3,
    "duration_s": 300.0,
    "onset_range_s": (80.0, 150.0),
    "kinds": tuple(sorted(KINDS)),
    "processes": 2,
}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bench")
    result = run_detection_benchmark(DetectionBenchmarkSettings.quick(**SMALL))
    write_outputs(result, folder)
    return folder, json.loads((folder / "detection.json").read_text())


def test_schema_of_detection_json(quick_run) -> None:
    folder, data = quick_run
    assert set(data) == {"scenario", "methods"}
    assert isinstance(data["scenario"], dict)
    assert set(data["methods"]) == {"paper1", "aerofdi", "aerofdi-no-gnss", "aerofdi-single-gyros"}
    settings = DetectionBenchmarkSettings.quick(**SMALL)
    for name, method in data["methods"].items():
        assert set(method) == METHOD_KEYS
        assert {(s["excitation"], s["turbulence"]) for s in method["by_setting"]} == {
            (e, t) for e in ("paper", "varied") for t in ("none", "light")
        }
        for entry in method["by_setting"]:
            assert set(entry) == SETTING_KEYS
            assert entry["healthy_flight_hours"] == pytest.approx(
                settings.heldout_flights * 300 / 3600, rel=1e-3
            )
            assert isinstance(entry["false_alarms"], int)
            assert entry["false_alarms"] >= 0
        assert method["healthy_flight_hours"] == pytest.approx(
            sum(s["healthy_flight_hours"] for s in method["by_setting"])
        )
        assert method["false_alarms"] == sum(s["false_alarms"] for s in method["by_setting"])
        assert method["false_alarms_per_hour"] == pytest.approx(
            method["false_alarms"] / method["healthy_flight_hours"]
        )
        assert {c["fault"] for c in method["cases"]} == KINDS
        # settings x kinds x p, q, r, p_2 (one magnitude); the single-triad monitor has no p_2 to fault
        sensors = {"p", "q", "r"} if name == "aerofdi-single-gyros" else {"p", "q", "r", "p_2"}
        assert {c["sensor"] for c in method["cases"]} == sensors
        assert len(method["cases"]) == 4 * len(KINDS) * len(sensors)
        for case in method["cases"]:
            assert set(case) == CASE_KEYS
            assert case["runs"] == settings.runs
            assert 0.0 <= case["detected"] <= 1.0
            if case["detected"] > 0:
                assert 0.0 <= case["delay_median_s"] <= case["delay_p95_s"] <= settings.horizon_s
            else:
                assert case["delay_median_s"] is None
                assert case["delay_p95_s"] is None
            if name == "paper1":
                assert case["isolated_correct"] is None  # paper 1 does not isolate
                assert case["isolated_wrong"] is None
            else:
                named = case["isolated_correct"] + case["isolated_wrong"]
                assert 0.0 <= named <= case["detected"] + 1e-12
            assert case["magnitude"] is None if case["fault"] == "stuck" else math.isfinite(case["magnitude"])
    assert (folder / "detection.md").read_text().startswith("# Monte Carlo detection benchmark")
    assert (folder / "detection.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_quick_numbers_are_those_of_the_methods(quick_run) -> None:
    """Even small, the run shows what the full one measures: aerofdi detects gyro drifts in every setting
    within seconds and names the gyro (or says "undetermined", never another sensor); paper 1 sees its
    drifts only on its own sinusoid."""
    _, data = quick_run
    cases = {
        (m, c["fault"], c["sensor"], c["excitation"], c["turbulence"]): c
        for m, block in data["methods"].items()
        for c in block["cases"]
    }
    for method in ("aerofdi", "aerofdi-no-gnss", "aerofdi-single-gyros"):
        others = {
            (d["fault"], d["sensor"], d["excitation"], d["turbulence"]): d["named"]
            for d in data["scenario"]["other_decisions"][method]
        }
        for excitation in ("paper", "varied"):
            for turbulence in ("none", "light"):
                twins = ("p_2",) if method != "aerofdi-single-gyros" else ()
                for sensor in ("p", "q", "r", *twins):
                    drift = cases[(method, "drift", sensor, excitation, turbulence)]
                    assert drift["detected"] == 1.0
                    assert drift["delay_median_s"] < 4.0
                    assert drift["isolated_wrong"] == 0.0
                    if turbulence == "none":
                        assert drift["isolated_correct"] >= 0.6
                    named = others.get(("drift", sensor, excitation, turbulence), {})
                    assert set(named) <= {"undetermined"}, named
    # the default monitor reads the receiver and the second gyro triad; the others one of them each
    variants = [m for m in data["methods"] if m != "paper1"]
    banks = {m: [r["residual"] for r in data["scenario"]["methods"][m]["bank"]] for m in variants}
    assert banks["aerofdi"][-6:] == ["gnss_x", "gnss_y", "gnss_z", "p_dual", "q_dual", "r_dual"]
    assert banks["aerofdi-no-gnss"] == [*banks["aerofdi-single-gyros"][:6], "p_dual", "q_dual", "r_dual"]
    assert banks["aerofdi-single-gyros"][-3:] == ["gnss_x", "gnss_y", "gnss_z"]
    # the second triad sees a roll-gyro drift against gyro noise, not the differentiated roll angle's
    for excitation in ("paper", "varied"):
        dual = cases[("aerofdi", "drift", "p", excitation, "none")]["delay_median_s"]
        single = cases[("aerofdi-single-gyros", "drift", "p", excitation, "none")]["delay_median_s"]
        assert dual < 0.8 * single, (excitation, dual, single)
    paper_drift = cases[("paper1", "drift", "q", "paper", "none")]
    assert paper_drift["detected"] == 1.0
    assert paper_drift["delay_median_s"] > 5.0
    assert cases[("paper1", "drift", "q", "varied", "none")]["detected"] == 0.0  # its model does not hold
    scenario = data["scenario"]
    assert scenario["noise"]["snr"] == 50.0
    assert scenario["noise"]["snr_kind"] == "std"
    assert scenario["methods"]["paper1"]["isolation"].startswith("none")


def test_settings_reject_inconsistent_sizes() -> None:
    with pytest.raises(ConfigurationError, match=r"^runs:"):
        DetectionBenchmarkSettings(runs=20, heldout_flights=10)
    with pytest.raises(ConfigurationError, match=r"^calibration_flights:"):
        DetectionBenchmarkSettings(calibration_flights=3)
    with pytest.raises(ConfigurationError, match=r"^onset_range_s:"):
        DetectionBenchmarkSettings(onset_range_s=(150.0, 450.0))
    with pytest.raises(ConfigurationError, match=r"^kinds:"):
        DetectionBenchmarkSettings(kinds=("bias", "melt"))
    with pytest.raises(ConfigurationError, match=r"^turbulences:"):
        DetectionBenchmarkSettings(turbulences=("severe",))
    with pytest.raises(ConfigurationError, match=r"^sensors: .*'p_3'"):
        DetectionBenchmarkSettings(sensors=("p", "p_3"))
    with pytest.raises(ConfigurationError, match=r"^sensors: q given more than once$"):
        DetectionBenchmarkSettings(sensors=("q", "p", "q"))
    with pytest.raises(ConfigurationError, match=r"^turbulences: light given more than once$"):
        DetectionBenchmarkSettings(turbulences=("light", "none", "light"))
    with pytest.raises(ConfigurationError, match=r"^kinds: bias given more than once$"):
        DetectionBenchmarkSettings(kinds=("bias", "bias"))


def test_command_line_help_names_the_settings() -> None:
    result = CliRunner().invoke(app, ["bench", "detection", "--help"])
    assert result.exit_code == 0
    for option in ("--quick", "--turbulences", "--calibration-flights", "--heldout-flights", "--runs"):
        assert option in result.output


def test_command_line_sizes_are_checked_before_any_flight(tmp_path) -> None:
    result = CliRunner().invoke(
        app, ["bench", "detection", "--out", str(tmp_path), "--heldout-flights", "10", "--runs", "20"]
    )
    assert result.exit_code != 0
    assert "runs: 20 runs need as many held-out flights (have 10)" in result.output
    result = CliRunner().invoke(
        app, ["bench", "detection", "--out", str(tmp_path), "--turbulences", "severe"]
    )
    assert result.exit_code != 0
    assert "turbulences:" in result.output
