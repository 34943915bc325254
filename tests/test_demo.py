"""`aerofdi demo --quick`: both studies, report.html, figures and the summary.json schema of DESIGN.md."""

import json

import pytest
from typer.testing import CliRunner

from aerofdi.cli import app


@pytest.fixture(scope="module")
def demo_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demo")
    result = CliRunner().invoke(app, ["demo", "--quick", "--out", str(folder)])
    assert result.exit_code == 0, result.output
    return folder


def test_summary_schema(demo_folder):
    summary = json.loads((demo_folder / "summary.json").read_text())
    cases = summary["transmissibility"]["cases"]
    assert {case["sensor"] for case in cases if case["fault"] == "drift"} == {"p", "q", "r"}
    for case in cases:
        assert {"fault", "sensor", "onset_s", "detected_s", "delay_s", "false_alarms_before_onset"} <= set(
            case
        )
    for case in summary["reconstruction"]["cases"]:
        assert {"name", "markov", "rms_error_deg", "diagnosis", "injected"} <= set(case)
        assert case["markov"] in ("exact", "perturbed")
        assert set(case["rms_error_deg"]) == {"da", "de", "dr"}
        for verdict in case["diagnosis"].values():
            assert {"case", "linkage_sensor", "linkage", "surface"} <= set(verdict)
        for item in case["injected"]:
            assert set(item) == {"surface", "component", "kind", "onset_s"}
    settings = summary["settings"]
    assert {"r", "d", "w", "snr", "snr_kind", "threshold"} <= set(settings["transmissibility"])
    assert {"r", "l"} <= set(settings["reconstruction"])
    assert settings["transmissibility"]["snr_kind"] in ("std", "power")


def test_drift_detected_after_onset_and_verdicts_right(demo_folder):
    summary = json.loads((demo_folder / "summary.json").read_text())
    for case in summary["transmissibility"]["cases"]:
        assert case["false_alarms_before_onset"] == 0
        if case["fault"] == "drift":
            assert case["detected_s"] is not None
            assert case["detected_s"] >= case["onset_s"]
    assert summary["reconstruction"]["all_correct"]["linear/exact/paper"] is True


def test_report_is_written_with_figures(demo_folder):
    text = (demo_folder / "report.html").read_text()
    assert text.count("data:image/png;base64,") >= 10
    pngs = list(demo_folder.glob("*.png"))
    assert len(pngs) >= 10
    assert "Table 3" in text
    assert "Paper 1" in text
