"""Linear models at a trim point through ``jsbsim.FGLinearization``, in record units.

JSBSim linearizes numerically about the trimmed state: states ``Vt`` (ft/s), ``Alpha``, ``Theta`` (rad),
``Q`` (rad/s), ``Rpm0`` (rev/min, propeller engines), ``Beta``, ``Phi`` (rad), ``P`` (rad/s), ``Psi`` (rad),
``R`` (rad/s), ``Latitude``, ``Longitude`` (rad) and ``Alt`` (ft); inputs ``ThtlCmd``, ``DaCmd``, ``DeCmd``,
``DrCmd`` in normalized command units. aerofdi runs it with its surface override on (gain 1 deg per unit
command: see :mod:`aerofdi.sim.aircraft`), so the surface columns of B come out per degree of the deflection
the aerodynamics read, and the aircraft's own FCS (trim summers, yaw dampers) is bypassed exactly as in a
simulated flight. States are then scaled to record units (deg, deg/s, ft/s, ft). The columns of A for the
position states (latitude, longitude, altitude) are set to zero: JSBSim's finite differences with respect
to them are numerical noise (see ``_POSITION_STATES``), and dropping them makes the model match the
nonlinear response (a few percent RMS on ``v, p, r`` over 60 s; ``tests/test_sim_linearize.py``).

Outputs are linear functions of the state: any state, plus ``u = Vt cos(alpha) cos(beta)``,
``v = Vt sin(beta)``, ``w = Vt sin(alpha) cos(beta)`` (linearized about trim, ft/s) and ``vt_kt``; paper 2,
Section VI uses ``y = [u v p r]`` with inputs ``[da de dr]``. Everything is in deviations from trim; the
trim values are in :attr:`LinearModel.trim`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from aerofdi.errors import ConfigurationError, InputValueError, UnknownSignalError
from aerofdi.linear.model import LinearModel
from aerofdi.sim import _jsbsim
from aerofdi.sim.aircraft import SURFACES, Aircraft
from aerofdi.sim.trim import KT_TO_FPS, TrimCondition, TrimResult, trim

__all__ = ["OUTPUTS", "LinearModel", "linearize", "linearize_schedule"]

_STATE_NAMES = {
    "Vt": "vt",
    "Alpha": "alpha",
    "Theta": "theta",
    "Q": "q",
    "Beta": "beta",
    "Phi": "phi",
    "P": "p",
    "Psi": "psi",
    "R": "r",
    "Latitude": "lat",
    "Longitude": "lon",
    "Alt": "h",
}
# Position states do not feed back: JSBSim's numerical derivatives with respect to them are dominated by
# the convergence noise of its engine steady-state loop (e.g. 1.2 deg/s^2 of pitch acceleration per ft of
# altitude for the c172p); the physical effect, the density gradient, is negligible over a test flight.
_POSITION_STATES = ("lat", "lon", "h")
_UNIT_SCALE = {"rad": 180.0 / math.pi, "rad/s": 180.0 / math.pi}
_RECORD_UNIT = {"rad": "deg", "rad/s": "deg/s"}
_INPUTS = {"DaCmd": "da", "DeCmd": "de", "DrCmd": "dr", "ThtlCmd": "thr"}
#: Outputs :func:`linearize` can build besides the states themselves.
OUTPUTS = ("u", "v", "w", "vt_kt")


def _output_rows(
    outputs: Sequence[str], state_names: Sequence[str], x0: np.ndarray
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Rows of C (record units) for the requested outputs, their units and their trim values."""
    index = {name: i for i, name in enumerate(state_names)}
    n = len(state_names)
    vt, alpha, beta = x0[index["vt"]], math.radians(x0[index["alpha"]]), math.radians(x0[index["beta"]])
    per_deg = math.pi / 180.0
    rows, units, values = [], [], []
    from aerofdi.data.conventions import column_units

    for name in outputs:
        row = np.zeros(n)
        if name in index:
            row[index[name]] = 1.0
            value = x0[index[name]]
            unit = column_units(name) or {"vt": "ft/s", "lat": "deg", "lon": "deg"}.get(name, "")
        elif name == "u":
            row[index["vt"]] = math.cos(alpha) * math.cos(beta)
            row[index["alpha"]] = -vt * math.sin(alpha) * math.cos(beta) * per_deg
            row[index["beta"]] = -vt * math.cos(alpha) * math.sin(beta) * per_deg
            value, unit = vt * math.cos(alpha) * math.cos(beta), "ft/s"
        elif name == "v":
            row[index["vt"]] = math.sin(beta)
            row[index["beta"]] = vt * math.cos(beta) * per_deg
            value, unit = vt * math.sin(beta), "ft/s"
        elif name == "w":
            row[index["vt"]] = math.sin(alpha) * math.cos(beta)
            row[index["alpha"]] = vt * math.cos(alpha) * math.cos(beta) * per_deg
            row[index["beta"]] = -vt * math.sin(alpha) * math.sin(beta) * per_deg
            value, unit = vt * math.sin(alpha) * math.cos(beta), "ft/s"
        elif name == "vt_kt":
            row[index["vt"]] = 1.0 / KT_TO_FPS
            value, unit = vt / KT_TO_FPS, "kt"
        else:
            raise UnknownSignalError(
                f"outputs: unknown output {name!r} "
                f"(available: {', '.join(list(state_names) + list(OUTPUTS))})"
            )
        rows.append(row)
        units.append(unit)
        values.append(value)
    return np.array(rows).reshape(len(outputs), n), units, np.array(values)


def linearize(
    aircraft: str | Aircraft = "c172p",
    trim_point: TrimCondition | TrimResult | Mapping[str, Any] | None = None,
    outputs: Sequence[str] = ("u", "v", "p", "r"),
    *,
    include_throttle: bool = False,
    states: Sequence[str] | None = None,
    dt: float | None = None,
) -> LinearModel:
    """Linearize an aircraft at a trim point with ``jsbsim.FGLinearization``.

    Parameters
    ----------
    aircraft : str or Aircraft
        Aircraft name (a fresh copy is loaded; an :class:`Aircraft` contributes its name and step).
    trim_point : TrimCondition, TrimResult or mapping, optional
        Where to trim (default paper 1's 8000 ft, 100.58 kt, level).
    outputs : sequence of str
        Output signals (default paper 2's ``u, v, p, r``): any state name or ``u v w vt_kt``.
    include_throttle : bool
        Add the throttle (normalized) as a fourth input after ``da, de, dr``.
    states : sequence of str, optional
        Keep only these states (truncation; default all of JSBSim's states).
    dt : float, optional
        Return the zero-order-hold discretization at ``dt`` instead of the continuous model.

    Returns
    -------
    LinearModel
        Inputs ``da, de, dr`` in deg (plus ``thr``), states and outputs in record units, deviations
        from trim.

    Raises
    ------
    aerofdi.errors.UnknownSignalError
        Unknown output or state names.
    aerofdi.errors.TrimFailureError
        The aircraft cannot be trimmed there.
    """
    name = aircraft.name if isinstance(aircraft, Aircraft) else aircraft
    step = aircraft.dt if isinstance(aircraft, Aircraft) else 0.01
    if isinstance(trim_point, TrimResult):
        condition = trim_point.condition
    elif isinstance(trim_point, Mapping):
        condition = TrimCondition(**trim_point)
    elif trim_point is None:
        condition = TrimCondition()
    elif isinstance(trim_point, TrimCondition):
        condition = trim_point
    else:
        raise InputValueError(
            f"trim_point: expected a TrimCondition, TrimResult or mapping, got {trim_point!r}"
        )
    if isinstance(outputs, str):
        outputs = [part.strip() for part in outputs.split(",") if part.strip()]
    if not outputs:
        raise InputValueError("outputs: at least one output is required")
    model = Aircraft(name, dt=step, override="all")
    model.require_surfaces()
    trimmed = trim(model, condition)
    module = _jsbsim.jsbsim()
    with _jsbsim.quiet():
        for surface in SURFACES:
            info = model.surfaces[surface]
            offset = (
                math.radians(trimmed.deflections_deg[info.signal])
                - math.radians(1.0) * model[info.command_property]
            )
            model[f"aerofdi/{surface}/offset-rad"] = offset
        model.set_override(True, gain_deg_per_unit=1.0)
        model.evaluate()
        linearization = module.FGLinearization(model.fdm)
        A = np.array(linearization.system_matrix, dtype=float)
        B = np.array(linearization.input_matrix, dtype=float)
        x_names = list(linearization.x_names)
        x_units = list(linearization.x_units)
        u_names = list(linearization.u_names)
        x0 = np.array(linearization.x0, dtype=float)
    names, units, scales = [], [], []
    for jsb_name, unit in zip(x_names, x_units, strict=True):
        names.append(_STATE_NAMES.get(jsb_name, jsb_name.lower()))
        scales.append(_UNIT_SCALE.get(unit, 1.0))
        units.append(_RECORD_UNIT.get(unit, unit))
    names = [("rpm" if n == "rpm0" else n) for n in names]
    scale = np.array(scales)
    A = A * scale[:, None] / scale[None, :]
    B = B * scale[:, None]
    for position in _POSITION_STATES:
        if position in names:
            A[:, names.index(position)] = 0.0
    x0 = x0 * scale
    wanted = ["da", "de", "dr"] + (["thr"] if include_throttle else [])
    columns = []
    for input_name in wanted:
        jsb_input = next(key for key, value in _INPUTS.items() if value == input_name)
        columns.append(u_names.index(jsb_input))
    B = B[:, columns]
    if states is not None:
        missing = [s for s in states if s not in names]
        if missing:
            raise UnknownSignalError(
                f"states: unknown {', '.join(missing)} (JSBSim states: {', '.join(names)})"
            )
        keep = [names.index(s) for s in states]
        if any(o in ("u", "v", "w", "vt_kt") for o in outputs):
            absent = [s for s in ("vt", "alpha", "beta") if s not in states]
            if absent:
                raise ConfigurationError(
                    f"states: outputs {list(outputs)} need the states {', '.join(absent)}"
                )
        A, B, x0 = A[np.ix_(keep, keep)], B[keep], x0[keep]
        names = [names[i] for i in keep]
        units = [units[i] for i in keep]
    C, output_units, y0 = _output_rows(outputs, names, x0)
    D = np.zeros((C.shape[0], B.shape[1]))
    u0 = [trimmed.deflections_deg[s] for s in ("da", "de", "dr")] + (
        [trimmed.throttle] if include_throttle else []
    )
    trim_data = {
        **trimmed.to_dict(),
        "x0": dict(zip(names, x0.tolist(), strict=True)),
        "u0": dict(zip(wanted, [float(v) for v in u0], strict=True)),
        "y0": dict(zip(list(outputs), y0.tolist(), strict=True)),
    }
    result = LinearModel(
        A=A,
        B=B,
        C=C,
        D=D,
        dt=None,
        state_names=tuple(names),
        input_names=tuple(wanted),
        output_names=tuple(outputs),
        state_units=tuple(units),
        input_units=("deg", "deg", "deg") + (("1 (normalized throttle, 0-1)",) if include_throttle else ()),
        output_units=tuple(output_units),
        trim=trim_data,
    )
    return result if dt is None else result.discretize(dt)


def linearize_schedule(
    aircraft: str | Aircraft,
    trim_point: TrimCondition,
    outputs: Sequence[str],
    airspeeds_kt: Sequence[float],
    *,
    include_throttle: bool = False,
    dt: float | None = None,
) -> tuple[list[LinearModel], list[tuple[float, str]]]:
    """Linearize an aircraft at several airspeeds of one trim condition: an airspeed schedule.

    The members share the condition's altitude, flight-path angle and heading; for the diagnosis's blend
    of them by the measured airspeed see :mod:`aerofdi.diagnosis.schedule`.

    Parameters
    ----------
    aircraft, outputs, include_throttle, dt
        As for :func:`linearize`.
    trim_point : TrimCondition
        The condition whose airspeed is replaced by each of ``airspeeds_kt``.
    airspeeds_kt : sequence of float
        True airspeeds (kt), at least one, positive and distinct.

    Returns
    -------
    models : list of LinearModel
        One per airspeed at which the aircraft trims, in increasing airspeed.
    skipped : list of (float, str)
        The airspeeds at which it does not, with JSBSim's reason (none is dropped silently: the caller
        reports them).

    Raises
    ------
    aerofdi.errors.InputValueError
        No, non-positive or repeated airspeeds, or a trim point that is not a :class:`TrimCondition`.
    aerofdi.errors.TrimFailureError
        The aircraft trims at none of them.
    """
    from dataclasses import replace

    from aerofdi.errors import TrimFailureError

    if not isinstance(trim_point, TrimCondition):
        raise InputValueError(f"trim_point: expected a TrimCondition, got {type(trim_point).__name__}")
    speeds = sorted(float(v) for v in airspeeds_kt)
    if not speeds or not all(np.isfinite(v) and v > 0.0 for v in speeds):
        raise InputValueError(f"airspeeds_kt: expected positive airspeeds, got {list(airspeeds_kt)}")
    if any(b - a <= 1e-6 * b for a, b in itertools.pairwise(speeds)):
        raise InputValueError(f"airspeeds_kt: the airspeeds must be distinct, got {list(airspeeds_kt)}")
    models, skipped = [], []
    for speed in speeds:
        condition = replace(trim_point, airspeed_kt=speed)
        try:
            models.append(linearize(aircraft, condition, outputs, include_throttle=include_throttle, dt=dt))
        except TrimFailureError as exc:
            skipped.append((speed, str(exc)))
    if not models:
        raise TrimFailureError(f"airspeeds_kt: the aircraft trims at none of {speeds} kt ({skipped[0][1]})")
    return models, skipped
