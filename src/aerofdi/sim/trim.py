"""Trimming an aircraft in level or steadily climbing flight (JSBSim's full trim).

The default condition is paper 1's (Section V): level flight at 8000 ft and 100.58 kt true airspeed,
heading 45 deg. JSBSim trims in a few milliseconds; with jsbsim 1.3.3 the ``c172p`` trims at alpha 1.37 deg
and elevator 2.88 deg (throttle 0.835), the ``737`` at FL300 / 460 kt with gear up at alpha 1.93 deg.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from aerofdi._validate import as_finite_float
from aerofdi.errors import InputValueError, TrimFailureError
from aerofdi.sim import _jsbsim

if TYPE_CHECKING:
    from aerofdi.sim.aircraft import Aircraft

__all__ = ["KT_TO_FPS", "TrimCondition", "TrimResult", "trim"]

#: Feet per second in one knot (1852 m / 3600 s / 0.3048 m).
KT_TO_FPS = 1852.0 / 3600.0 / 0.3048


@dataclass(frozen=True)
class TrimCondition:
    """A flight condition to trim at.

    Parameters
    ----------
    altitude_ft : float
        Altitude above sea level, ft (> 0).
    airspeed_kt : float
        True airspeed, kt (> 0).
    gamma_deg : float
        Flight-path angle, deg (0: level; positive: climbing), within +/- 30.
    heading_deg : float
        True heading, deg (paper 1: 45).
    gear_up : bool
        Retract the landing gear (ignored by fixed-gear aircraft).
    """

    altitude_ft: float = 8000.0
    airspeed_kt: float = 100.58
    gamma_deg: float = 0.0
    heading_deg: float = 45.0
    gear_up: bool = True

    def __post_init__(self) -> None:
        for name in ("altitude_ft", "airspeed_kt", "gamma_deg", "heading_deg"):
            object.__setattr__(self, name, as_finite_float(name, getattr(self, name)))
        if self.altitude_ft <= 0:
            raise InputValueError(f"altitude_ft: must be > 0, got {self.altitude_ft}")
        if self.airspeed_kt <= 0:
            raise InputValueError(f"airspeed_kt: must be > 0, got {self.airspeed_kt}")
        if abs(self.gamma_deg) > 30:
            raise InputValueError(f"gamma_deg: must be within +/-30 deg, got {self.gamma_deg}")
        if not isinstance(self.gear_up, bool):
            raise InputValueError(f"gear_up: expected true or false, got {self.gear_up!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return asdict(self)

    def describe(self) -> str:
        """``altitude_ft=8000, airspeed_kt=100.58, gamma_deg=0`` (for messages)."""
        return (
            f"altitude_ft={self.altitude_ft:g}, airspeed_kt={self.airspeed_kt:g}, "
            f"gamma_deg={self.gamma_deg:g}"
        )


@dataclass(frozen=True)
class TrimResult:
    """The trimmed state, in record units (deg, deg/s, ft/s, ft).

    Attributes
    ----------
    aircraft : str
    condition : TrimCondition
    alpha_deg, beta_deg, theta_deg, phi_deg, psi_deg : float
    vt_fps, u_fps, v_fps, w_fps : float
        True airspeed and air-relative body velocities.
    h_ft : float
    deflections_deg : mapping
        ``{"da": ..., "de": ..., "dr": ...}``: the trim deflections the aerodynamics read.
    throttle : float
        Normalized throttle (0..1) of engine 0 (all engines trim to the same setting).
    engine_sensor : float or None
        Engine speed at trim (``rpm`` in rev/min or ``n1`` in percent, see :class:`EngineInfo`).
    commands : mapping
        JSBSim's normalized trim commands (property -> value).
    residuals : mapping
        State derivatives left by the trim: ``udot``, ``vdot``, ``wdot`` (ft/s^2) and ``pdot``,
        ``qdot``, ``rdot`` (deg/s^2).
    """

    aircraft: str
    condition: TrimCondition
    alpha_deg: float
    beta_deg: float
    theta_deg: float
    phi_deg: float
    psi_deg: float
    vt_fps: float
    u_fps: float
    v_fps: float
    w_fps: float
    h_ft: float
    deflections_deg: Mapping[str, float]
    throttle: float
    engine_sensor: float | None
    commands: Mapping[str, float] = field(default_factory=dict)
    residuals: Mapping[str, float] = field(default_factory=dict)

    @property
    def vt_kt(self) -> float:
        """True airspeed, kt."""
        return self.vt_fps / KT_TO_FPS

    def to_dict(self) -> dict[str, Any]:
        """Plain-data (JSON-ready) form."""
        data = asdict(self)
        data["condition"] = self.condition.to_dict()
        data["deflections_deg"] = dict(self.deflections_deg)
        data["commands"] = dict(self.commands)
        data["residuals"] = dict(self.residuals)
        data["vt_kt"] = self.vt_kt
        return data


def _failure_report() -> str:
    lines = [line for line in _jsbsim.recent_messages(40) if "Failed" in line or "Sorry" in line]
    return "; ".join(" ".join(line.split()) for line in lines[-6:]) or "no report from JSBSim"


def trim(aircraft: Aircraft, condition: TrimCondition | None = None) -> TrimResult:
    """Trim ``aircraft`` at ``condition`` with JSBSim's full trim (``do_trim(1)``).

    The aircraft is re-initialized at the condition (body rates zero, wings level, all stick and trim
    commands zero, engines running, aerofdi's surface override off) before trimming.

    Parameters
    ----------
    aircraft : Aircraft
    condition : TrimCondition, optional
        Default: paper 1's 8000 ft, 100.58 kt, level.

    Returns
    -------
    TrimResult

    Raises
    ------
    aerofdi.errors.TrimFailureError
        JSBSim cannot trim there; the message gives the condition and JSBSim's report.
    """
    condition = TrimCondition() if condition is None else condition
    if not isinstance(condition, TrimCondition):
        raise InputValueError(f"condition: expected a TrimCondition, got {type(condition).__name__}")
    fdm = aircraft.fdm
    module = _jsbsim.jsbsim()
    with _jsbsim.quiet():
        _jsbsim.clear_messages()
        aircraft.set_override(False)
        for surface in aircraft.surfaces.values():
            fdm[surface.command_property] = 0.0
            fdm[surface.trim_command_property] = 0.0
        fdm["ic/h-sl-ft"] = condition.altitude_ft
        fdm["ic/vt-kts"] = condition.airspeed_kt
        fdm["ic/gamma-deg"] = condition.gamma_deg
        fdm["ic/psi-true-deg"] = condition.heading_deg
        fdm["ic/beta-deg"] = 0.0
        fdm["ic/phi-deg"] = 0.0
        for rate in ("ic/p-rad_sec", "ic/q-rad_sec", "ic/r-rad_sec"):
            fdm[rate] = 0.0
        fdm["gear/gear-cmd-norm"] = 0.0 if condition.gear_up else 1.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        try:
            fdm.do_trim(1)
        except (module.TrimFailureError, module.BaseError, RuntimeError) as exc:
            raise TrimFailureError(
                f"condition: JSBSim could not trim the {aircraft.name} at {condition.describe()} "
                f"({exc}: {_failure_report()})"
            ) from None
    return read_trim(aircraft, condition)


def read_trim(aircraft: Aircraft, condition: TrimCondition) -> TrimResult:
    """Read the current (trimmed) state of ``aircraft`` as a :class:`TrimResult`."""
    fdm = aircraft.fdm
    deflections = {
        surface.signal: math.degrees(fdm[surface.position_property]) for surface in aircraft.surfaces.values()
    }
    commands = {}
    for surface in aircraft.surfaces.values():
        commands[surface.command_property] = float(fdm[surface.command_property])
        commands[surface.trim_command_property] = float(fdm[surface.trim_command_property])
    for prop in aircraft.engine.throttle_properties:
        commands[prop] = float(fdm[prop])
    sensor = aircraft.engine.sensor_property
    residuals = {
        "udot": fdm["accelerations/udot-ft_sec2"],
        "vdot": fdm["accelerations/vdot-ft_sec2"],
        "wdot": fdm["accelerations/wdot-ft_sec2"],
        "pdot": math.degrees(fdm["accelerations/pdot-rad_sec2"]),
        "qdot": math.degrees(fdm["accelerations/qdot-rad_sec2"]),
        "rdot": math.degrees(fdm["accelerations/rdot-rad_sec2"]),
    }
    throttle = fdm[aircraft.engine.throttle_properties[0]] if aircraft.engine.count else 0.0
    return TrimResult(
        aircraft=aircraft.name,
        condition=condition,
        alpha_deg=fdm["aero/alpha-deg"],
        beta_deg=fdm["aero/beta-deg"],
        theta_deg=fdm["attitude/theta-deg"],
        phi_deg=fdm["attitude/phi-deg"],
        psi_deg=fdm["attitude/psi-deg"],
        vt_fps=fdm["velocities/vtrue-fps"],
        u_fps=fdm["velocities/u-aero-fps"],
        v_fps=fdm["velocities/v-aero-fps"],
        w_fps=fdm["velocities/w-aero-fps"],
        h_ft=fdm["position/h-sl-ft"],
        deflections_deg=deflections,
        throttle=float(throttle),
        engine_sensor=None if sensor is None else float(fdm[sensor]),
        commands=commands,
        residuals={k: float(v) for k, v in residuals.items()},
    )
