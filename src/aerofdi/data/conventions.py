"""Flight-record columns: names, units and meanings (DESIGN.md, "Conventions").

A record has a time column ``t`` and one column per signal:

* measured flight sensors (plain names, :data:`MEASURED`): after sensor faults and noise;
* commands ``*_cmd``: ``da_cmd de_cmd dr_cmd`` (deg, total = trim + excitation) and ``thr_cmd``
  (normalized throttle 0–1);
* linkage-sensor readings ``*_link`` (``da_link de_link dr_link``, deg) and the engine speed sensor
  (``rpm`` in rev/min for piston engines, ``n1`` in percent for turbines);
* in simulated records the true values ``*_true``: every measured signal before its sensor faults and noise
  (``p_true`` ... ``az_true``, ``rpm_true``), the true linkage positions ``da_link_true de_link_true
  dr_link_true thr_link_true`` and the effective deflections the aerodynamics used ``da_true de_true
  dr_true`` and the throttle setting the engines got ``thr_true``.

Signal definitions (all from JSBSim; body axes x forward, y right, z down):

``p q r``  body angular rates relative to the Earth (``velocities/p-rad_sec`` ...), deg/s (paper 1, Sec. V);
``alpha beta``  angle of attack ``atan2(w, u)`` and sideslip ``atan2(v, sqrt(u^2 + w^2))``, deg;
``u v w``  air-relative body velocities (``velocities/u-aero-fps`` ...), ft/s (paper 2, Sec. VI);
``vt_kt``  true airspeed ``sqrt(u^2 + v^2 + w^2)``, kt;
``phi theta psi``  Euler angles, deg (``psi`` unwrapped: continuous through north);
``h``  altitude above sea level, ft;
``ax ay az``  specific force at the centre of gravity, body axes, ft/s^2 (what accelerometers sense: total
force without gravity over mass; about ``az = -32.2`` in level flight).

GNSS receiver columns (:data:`GNSS`, opt-in: a record without a receiver has none of them). A receiver
samples at its own rate (e.g. 10 Hz) and delivers each fix after a latency, so on the record's grid
these columns hold a value only in the row where a fix is *delivered* and are NaN in every other row
(no value is held or interpolated):

``gnss_vn gnss_ve gnss_vd``  velocity relative to the Earth in the local north-east-down frame, ft/s
(JSBSim ``velocities/v-north-fps`` ...), whatever the wind;
``gnss_lat gnss_lon``  geodetic latitude and longitude, deg; ``gnss_alt``  altitude above sea level, ft;
``gnss_t``  the time of the fix (s, on the record's clock ``t``): the row's ``t`` minus the latency.

Redundant rate-gyro columns (:data:`REDUNDANT_GYROS`, opt-in: a second rate-gyro triad, as an
autopilot's second IMU or an airliner's second inertial reference unit carries): ``p_2 q_2 r_2`` read the
same body rates as ``p q r`` (deg/s) with their own noise and faults.
"""

from __future__ import annotations

__all__ = [
    "COMMANDS",
    "DEFLECTIONS",
    "GNSS",
    "GNSS_TIME",
    "GNSS_VELOCITY",
    "LINKS",
    "MEASURED",
    "REDUNDANT_GYROS",
    "REDUNDANT_OF",
    "column_units",
]

MEASURED = (
    "p",
    "q",
    "r",
    "beta",
    "alpha",
    "u",
    "v",
    "w",
    "phi",
    "theta",
    "psi",
    "vt_kt",
    "h",
    "ax",
    "ay",
    "az",
)
#: GNSS receiver readings (opt-in columns, NaN in the rows without a delivered fix).
GNSS_VELOCITY = ("gnss_vn", "gnss_ve", "gnss_vd")
GNSS = (*GNSS_VELOCITY, "gnss_lat", "gnss_lon", "gnss_alt")
#: The fix time of each delivered GNSS reading (s, on the record's clock).
GNSS_TIME = "gnss_t"
#: The second rate-gyro triad (opt-in columns) and the primary gyro each one duplicates.
REDUNDANT_GYROS = ("p_2", "q_2", "r_2")
REDUNDANT_OF = {"p_2": "p", "q_2": "q", "r_2": "r"}
DEFLECTIONS = ("da", "de", "dr")
COMMANDS = ("da_cmd", "de_cmd", "dr_cmd", "thr_cmd")
LINKS = ("da_link", "de_link", "dr_link")

_UNITS = {
    "t": "s",
    "p": "deg/s",
    "q": "deg/s",
    "r": "deg/s",
    "p_2": "deg/s",
    "q_2": "deg/s",
    "r_2": "deg/s",
    "beta": "deg",
    "alpha": "deg",
    "u": "ft/s",
    "v": "ft/s",
    "w": "ft/s",
    "phi": "deg",
    "theta": "deg",
    "psi": "deg",
    "vt_kt": "kt",
    "h": "ft",
    "ax": "ft/s^2",
    "ay": "ft/s^2",
    "az": "ft/s^2",
    "gnss_vn": "ft/s",
    "gnss_ve": "ft/s",
    "gnss_vd": "ft/s",
    "gnss_lat": "deg",
    "gnss_lon": "deg",
    "gnss_alt": "ft",
    "gnss_t": "s",
    "rpm": "rev/min",
    "n1": "percent",
    "da": "deg",
    "de": "deg",
    "dr": "deg",
    "thr": "1 (normalized throttle, 0-1)",
}


def column_units(name: str) -> str | None:
    """Units of a record column (``None`` if unknown), e.g. ``column_units("da_link_true") == "deg"``."""
    base = name
    for suffix in ("_true", "_cmd", "_link"):
        if base.endswith(suffix):
            base = base[: -len(suffix)]
    return _UNITS.get(base)
