"""TOML scenarios (aerofdi.sim.scenario): the shipped set, the schema and clear errors on bad input."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from aerofdi.errors import ScenarioError
from aerofdi.sim import list_scenarios, load_scenario, scenario_names, simulate
from aerofdi.sim.chain import TABLE3_CASE

PAPER2_FIGURES = {8, 9, 10, 11, 12, 13, 14, 15, 16, 17}


def test_shipped_scenarios_cover_both_papers():
    names = scenario_names()
    for name in ("seed1-healthy", "seed1-drift-p", "seed1-drift-q", "seed1-drift-r", "healthy-737"):
        assert name in names
    figures = {int(name[len("seed2-fig") :][:2]) for name in names if name.startswith("seed2-fig")}
    assert figures == PAPER2_FIGURES
    assert all(description for _, description in list_scenarios())


def test_seed1_drift_scenarios_match_paper1_section5():
    for signal in ("p", "q", "r"):
        scenario = load_scenario(f"seed1-drift-{signal}")
        assert scenario.aircraft == "c172p"
        assert scenario.trim.altitude_ft == 8000.0
        assert scenario.trim.airspeed_kt == 100.58
        assert scenario.run.duration_s == 500.0
        assert scenario.run.dt_s == 0.01
        assert scenario.excitation.kind == "seed1"
        assert scenario.noise.snr == 50.0
        assert scenario.noise.signals == ("p", "q", "r", "beta")
        (fault,) = scenario.sensor_faults
        assert fault.signal == signal
        assert fault.fault.kind == "drift"
        assert fault.fault.onset_s == 300.0
        assert fault.fault.params == {"slope": 0.05}


def test_paper2_scenarios_place_each_fault_in_the_chain():
    fig12 = load_scenario("seed2-fig12-linkages-stuck-staggered")
    onsets = {item.surface: item.fault.onset_s for item in fig12.actuator_faults}
    assert onsets == {"aileron": 16.0, "elevator": 12.0, "rudder": 18.0}
    fig17 = load_scenario("seed2-fig17-aileron-stuck-elevator-saturation-rudder-scale")
    kinds = {(item.surface, item.component): item.fault.kind for item in fig17.actuator_faults}
    assert kinds == {
        ("aileron", "linkage"): "stuck",
        ("elevator", "linkage"): "saturation",
        ("rudder", "linkage"): "scale",
    }
    components = set()
    for name in scenario_names():
        for item in load_scenario(name).actuator_faults:
            components.add(item.component)
    assert components == set(TABLE3_CASE)  # linkage sensor (case 2), linkage (3), surface (4)


@pytest.mark.parametrize(
    "name", ["seed2-fig14-aileron-saturation-rudder-stuck", "seed2-extra-elevator-surface-stuck"]
)
def test_shipped_seed2_scenarios_fly(name):
    record = simulate(name)
    assert len(record) == 4001
    assert record.attrs["aerofdi"]["scenario"] == name


def _write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_a_user_file_is_loaded_with_its_name(tmp_path):
    path = _write(
        tmp_path,
        """
        description = "mine"
        [run]
        duration_s = 2.0
        [[sensor_fault]]
        signal = "q"
        kind = "bias"
        onset_s = 1.0
        value = 0.2
        """,
    )
    scenario = load_scenario(path)
    assert scenario.name == "case"
    assert scenario.run.duration_s == 2.0
    assert scenario.sensor_faults[0].fault.params == {"value": 0.2}
    assert load_scenario(str(path)).source == str(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[run]\nduration_s = 10.0\n[run.extra]\n", "unknown key"),
        ("aircarft = 'c172p'\n", "'aircarft'"),
        ("[run]\nduraton_s = 10.0\n", "'duraton_s'"),
        ("[run]\nduration_s = -1.0\n", "duration_s"),
        ("[run]\nseed = 1.5\n", "seed"),
        ("[excitation]\nkind = 'square'\n", "square"),
        ("[noise]\nsnr = 50.0\nkind = 'amplitude'\n", "amplitude"),
        ("[noise]\nsnr = 50.0\nsignals = ['pitch']\n", "pitch"),
        ("[turbulence]\nlevel = 'stormy'\n", "stormy"),
        ("[[sensor_fault]]\nsignal = 'gyro'\nkind = 'bias'\nonset_s = 1.0\nvalue = 1.0\n", "gyro"),
        (
            "[[sensor_fault]]\nsignal = 'da_link'\nkind = 'bias'\nonset_s = 1.0\nvalue = 1.0\n",
            "linkage_sensor",
        ),
        ("[[sensor_fault]]\nsignal = 'p'\nkind = 'melt'\nonset_s = 1.0\n", "melt"),
        ("[[sensor_fault]]\nsignal = 'p'\nkind = 'drift'\nonset_s = 1.0\n", "slope"),
        ("[[sensor_fault]]\nsignal = 'p'\nkind = 'drift'\nslope = 1.0\n", "onset_s"),
        (
            "[[sensor_fault]]\nsignal = 'p'\nkind = 'drift'\nonset_s = 900.0\nslope = 1.0\n",
            "outside the flight",
        ),
        (
            "[[sensor_fault]]\nsignal = 'p'\nkind = 'drift'\nonset_s = -1.0\nslope = 1.0\n",
            "outside the flight",
        ),
        (
            "[[actuator_fault]]\nsurface = 'flap'\ncomponent = 'linkage'\nkind = 'stuck'\nonset_s = 1.0\n",
            "flap",
        ),
        (
            "[[actuator_fault]]\nsurface = 'rudder'\ncomponent = 'hinge'\nkind = 'stuck'\nonset_s = 1.0\n",
            "hinge",
        ),
        (
            "[[actuator_fault]]\nsurface = 'rudder'\ncomponent = 'linkage'\nkind = 'drift'\nonset_s = 1.0\n",
            "drift",
        ),
        ("[trim]\nairspeed_kt = 0.0\n", "airspeed_kt"),
        ("this is = = not toml", "malformed TOML"),
    ],
)
def test_bad_scenarios_raise_scenario_errors_naming_the_key(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError, match=match):
        load_scenario(path)


def test_unknown_scenario_name_lists_the_shipped_ones():
    with pytest.raises(ScenarioError, match="seed1-healthy"):
        load_scenario("seed3-nothing")


def test_user_excitation_from_csv_next_to_the_toml(tmp_path):
    (tmp_path / "deflections.csv").write_text("t,da,de,dr\n0,0,0,0\n2,1,0,0\n")
    path = _write(
        tmp_path,
        """
        [run]
        duration_s = 2.0
        [excitation]
        kind = "user"
        file = "deflections.csv"
        """,
    )
    scenario = load_scenario(path)
    assert scenario.excitation.kind == "user"
    record = simulate(scenario)
    trim = record.attrs["aerofdi"]["trim"]["deflections_deg"]
    assert record["da_cmd"].iloc[-1] - trim["da"] == pytest.approx(1.0)


ISSUE_EXAMPLE = """
aircraft = "c172p"
[trim]
altitude_ft = 8000.0
airspeed_kt = 100.58
[run]
duration_s = 500.0
dt_s = 0.01
seed = 0
[excitation]
kind = "seed1"          # seed1 | seed2 | multisine | chirp | doublet | none
amplitude_deg = 1.0
[noise]
snr = 50.0
kind = "std"            # std | power
signals = ["p", "q", "r", "beta"]
[turbulence]
level = "none"
[[sensor_fault]]
signal = "p"
kind = "drift"          # bias | drift | stuck | scale | saturation | rate_saturation | deadzone | jam
onset_s = 300.0
slope = 0.05            # per kind: value, slope, factor, limit, rate, width ...
[[actuator_fault]]
surface = "aileron"     # aileron | elevator | rudder | engine
component = "linkage"   # linkage | surface | linkage_sensor
kind = "stuck"
onset_s = 16.0
"""


def test_the_issue_schema_example_parses(tmp_path):
    scenario = load_scenario(_write(tmp_path, ISSUE_EXAMPLE, "issue.toml"))
    assert scenario.sensor_faults[0].fault.params == {"slope": 0.05}
    assert scenario.actuator_faults[0].component == "linkage"
    assert scenario.noise.kind == "std"


def test_healthy_737_scenario_flies():
    scenario = load_scenario("healthy-737")
    assert scenario.aircraft == "737"
    record = simulate(scenario)
    assert record["vt_kt_true"].iloc[0] == pytest.approx(460.0, abs=1e-6)
    assert record["h_true"].iloc[0] == pytest.approx(30000.0, abs=1e-6)
    assert "n1" in record.columns
    assert np.isfinite(record.to_numpy()).all()


def test_engine_sensor_name_must_match_the_aircraft(tmp_path):
    path = _write(
        tmp_path,
        """
        aircraft = "737"
        [trim]
        altitude_ft = 8000.0
        airspeed_kt = 250.0
        [run]
        duration_s = 1.0
        [noise]
        snr = 50.0
        signals = ["rpm"]
        """,
    )
    with pytest.raises(ValueError, match="n1"):
        simulate(path)
