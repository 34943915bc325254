"""Aircraft loading and trim (aerofdi.sim.aircraft, aerofdi.sim.trim) on JSBSim."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from aerofdi.errors import TrimFailureError, UnknownAircraftError
from aerofdi.sim import Aircraft, available_aircraft, simulate
from aerofdi.sim.aircraft import _sanitized_model
from aerofdi.sim.scenario import RunSettings, Scenario
from aerofdi.sim.trim import KT_TO_FPS, TrimCondition


def _sockets() -> set[str]:
    folder = Path("/proc/self/fd")
    links = set()
    for entry in folder.iterdir():
        try:
            target = os.readlink(entry)
        except OSError:
            continue
        if target.startswith("socket:"):
            links.add(target)
    return links


@pytest.fixture(scope="module")
def c172p_trim():
    return Aircraft("c172p").trim(altitude_ft=8000.0, airspeed_kt=100.58)


def test_c172p_trims_at_paper1_condition(c172p_trim):
    trim = c172p_trim
    # Paper 1 Sec. V flight condition; jsbsim 1.3.3 gives alpha 1.366 deg, elevator 2.876 deg
    assert trim.alpha_deg == pytest.approx(1.37, abs=0.05)
    assert trim.deflections_deg["de"] == pytest.approx(2.88, abs=0.05)
    assert trim.vt_kt == pytest.approx(100.58, abs=1e-6)
    assert trim.h_ft == pytest.approx(8000.0, abs=1e-6)
    assert trim.theta_deg == pytest.approx(trim.alpha_deg, abs=0.01)  # level flight: gamma = 0
    assert trim.psi_deg == pytest.approx(45.0, abs=1e-9)
    assert 0.5 < trim.throttle < 1.0
    for name in ("udot", "vdot", "wdot"):
        assert abs(trim.residuals[name]) < 1e-2, name  # ft/s^2
    for name in ("pdot", "qdot", "rdot"):
        assert abs(trim.residuals[name]) < 1e-2, name  # deg/s^2
    assert trim.vt_fps == pytest.approx(100.58 * KT_TO_FPS, rel=1e-9)


def test_737_trims_at_fl300_460kt_gear_up():
    aircraft = Aircraft("737")
    trim = aircraft.trim(altitude_ft=30000.0, airspeed_kt=460.0)
    assert trim.vt_kt == pytest.approx(460.0, abs=1e-6)
    assert 0.0 < trim.alpha_deg < 5.0
    assert aircraft["gear/gear-pos-norm"] == 0.0
    assert aircraft.engine.count == 2
    assert aircraft.engine.sensor_signal == "n1"
    drives = {surface: mapping.drive for surface, mapping in aircraft.surfaces.items()}
    assert drives == {"aileron": "command", "elevator": "command", "rudder": "override"}  # yaw damper
    for name in ("udot", "vdot", "wdot"):
        assert abs(trim.residuals[name]) < 1e-2, name


def test_climbing_trim_has_flight_path_angle():
    trim = Aircraft("c172p").trim(altitude_ft=5000.0, airspeed_kt=80.0, gamma_deg=2.0)
    assert trim.theta_deg - trim.alpha_deg == pytest.approx(2.0, abs=0.05)


def test_c172p_surface_mapping_matches_its_fcs_xml():
    # c172p.xml: aerosurface_scale with gain 0.01745 rad/deg and ranges -28/+23 (elevator),
    # -20/+15 (left aileron), -16/+16 (rudder); two-sided: positive commands scale to the upper limit.
    gain = 0.01745 * 180.0 / math.pi
    aircraft = Aircraft("c172p")
    expected = {"elevator": (-28.0, 23.0), "aileron": (-20.0, 15.0), "rudder": (-16.0, 16.0)}
    for surface, (low, high) in expected.items():
        mapping = aircraft.surfaces[surface]
        assert mapping.drive == "command"  # static FCS path: driven through the stick command
        assert mapping.lower_deg == pytest.approx(low * gain, rel=1e-9)
        assert mapping.upper_deg == pytest.approx(high * gain, rel=1e-9)
        assert float(mapping.deflection_deg(0.5)) == pytest.approx(0.5 * high * gain, rel=1e-9)
        assert float(mapping.deflection_deg(-0.5)) == pytest.approx(0.5 * low * gain, rel=1e-9)
        assert float(mapping.command(mapping.deflection_deg(0.3))) == pytest.approx(0.3, abs=1e-12)
        assert float(mapping.command(mapping.deflection_deg(-0.7))) == pytest.approx(-0.7, abs=1e-12)
    assert aircraft.surfaces["aileron"].position_property == "fcs/left-aileron-pos-rad"


def test_trim_deflection_is_the_mapping_of_jsbsims_trim_commands(c172p_trim):
    aircraft = Aircraft("c172p")
    trim = aircraft.trim()
    elevator = aircraft.surfaces["elevator"]
    total = trim.commands[elevator.command_property] + trim.commands[elevator.trim_command_property]
    assert float(elevator.deflection_deg(total)) == pytest.approx(trim.deflections_deg["de"], abs=1e-9)
    assert trim == c172p_trim  # deterministic


def test_unknown_aircraft_lists_the_available_ones():
    with pytest.raises(UnknownAircraftError, match="c172p") as info:
        Aircraft("cessna-9000")
    assert "737" in str(info.value)
    assert "cessna-9000" in str(info.value)
    assert "c172p" in available_aircraft()
    assert "737" in available_aircraft()


def test_untrimmable_condition_names_the_condition():
    with pytest.raises(TrimFailureError, match="airspeed_kt=300"):
        Aircraft("c172p").trim(altitude_ft=8000.0, airspeed_kt=300.0)


def test_bad_trim_conditions_are_rejected():
    with pytest.raises(ValueError, match="airspeed_kt"):
        TrimCondition(airspeed_kt=-5.0)
    with pytest.raises(ValueError, match="gamma_deg"):
        TrimCondition(gamma_deg=60.0)


def test_sanitized_737_has_no_sockets_and_no_file_outputs():
    text, surfaces = _sanitized_model("737")
    assert b"port=" not in text
    assert b"<output name" not in text
    assert [(surface, drive) for surface, _, drive in surfaces] == [
        ("aileron", "command"),
        ("elevator", "command"),
        ("rudder", "override"),
    ]
    assert b"aerofdi/rudder/switch" in text
    assert b"aerofdi/elevator/switch" not in text


def test_737_and_c172p_in_one_process_quietly_without_files_or_sockets(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    before = _sockets()
    first = simulate(Scenario(name="a", run=RunSettings(duration_s=5.0)))
    jet = simulate(
        Scenario(
            name="b",
            aircraft="737",
            trim=TrimCondition(altitude_ft=8000.0, airspeed_kt=250.0),
            run=RunSettings(duration_s=5.0),
        )
    )
    second = simulate(Scenario(name="a", run=RunSettings(duration_s=5.0)))
    after = _sockets()
    captured = capfd.readouterr()
    assert captured.out == ""
    assert captured.err == ""
    assert list(tmp_path.iterdir()) == []
    assert after <= before
    assert first["p_true"].to_numpy().tobytes() == second["p_true"].to_numpy().tobytes()
    assert jet.attrs["aerofdi"]["aircraft"] == "737"
    assert "n1" in jet.columns
    assert "rpm" not in jet.columns
    assert jet["vt_kt_true"].iloc[0] == pytest.approx(250.0, abs=1e-6)
    assert first["vt_kt_true"].iloc[0] == pytest.approx(100.58, abs=1e-6)
