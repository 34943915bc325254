"""A health monitor trained on the user's own flights: which actuator or sensor failed, and when.

:class:`HealthMonitor` is fitted on the **healthy parts** of flight records -- every record without
faults, and ``t < onset`` of records whose metadata lists faults -- and run on a new flight
(``aerofdi health-fit FLIGHT... -o health.json``, ``aerofdi health FLIGHT --monitor health.json``). It
reports the first alarm, every alarm episode, and a decision: ``engine``, ``aileron``, ``rudder``,
``elevator``, a sensor by its column name (``q``, ``p_imu2``, ...) or ``undetermined``, with the evidence
in plain words (:mod:`aerofdi.monitoring.health_report`).

Checks (:mod:`aerofdi.monitoring.health_checks`)
-------------------------------------------------
* **Actuators: response checks.** Commanded-versus-measured models (Keipour, Mousaei & Scherer, ICRA
  2019): ``engine_thrust`` (``ax`` against the load factor, pitch rate, attitude and climb rate -- no
  command, so a new trajectory command cannot raise it), ``yaw_balance`` (``ay`` against the roll and yaw
  rates and the bank: the sideslip a stuck rudder makes), ``roll_response`` and ``pitch_response`` (``p``
  and ``q`` against the roll and pitch commands and their errors). On simulated records with surface
  commands (``da_cmd de_cmd dr_cmd thr_cmd``) the same roles are played by the surface-command checks.
* **Actuators: paper 2.** ``roll_reconstruction`` and ``pitch_reconstruction``: the l-delay input
  reconstruction of eq. (21) with Markov parameters identified from data (an ARX model from the command to
  the attitude and rate, its impulse response, the ERA estimate :math:`L_r` of eqs. 29-33) reconstructs
  the command from the aircraft's response; Table 3 says a surface that does not follow its command makes
  the two differ. On the ALFA flights these checks are noisier than the response checks (the attitude is
  effectively 2.5 Hz, the commands come from the closed guidance loop): measured with leave-one-flight-out
  they added no detection and one false alarm, so by default they inform the decision and the words but do
  not raise alarms (``reconstruction_alarms=True`` changes that).
* **Sensors.** Paper 1's transmissibility between two rigidly mounted gyro triads -- each IMU2 axis from
  the IMU1 triad (``p_imu2``, ``q_imu2``, ``r_imu2``; lags ``-d..r`` with ``r = d = 0``, eq. 12: the two
  IMUs sample together, so the operator is the constant alignment-and-scale matrix) -- and the kinematic
  residuals of :mod:`aerofdi.monitoring.bank` (``p``, ``q``, ``r``: each IMU1 gyro against the Euler-angle
  kinematics of the attitude). A gyro fault on IMU1 moves its pair residual and its kinematic residual, a
  fault on IMU2 its pair residual only, an attitude drift the kinematic residuals only. **Which IMU**: when
  a pair residual fires, the two gyros of that axis disagree and the attitude is the third witness
  (:meth:`HealthMonitor._attribute_imu`): each IMU's gyro is compared with the kinematic transmissibility
  of the attitude from just before the alarm on, and the IMU whose residual moved while the other's did not
  is named, by a sequential likelihood ratio against the healthy spread of that comparison (measured on the
  training flights per window length), within ``sensor_hold_s``; ``undetermined`` when neither or both
  moved. Other fired sets are named as the isolation monitor does
  (:func:`aerofdi.monitoring.patterns.learn_patterns`): reference biases and drifts are injected on every
  sensor of the training flights and the fired sets counted; the decision names the sensor that explains
  the fired set 5 times better than any other,
  else ``undetermined`` (:meth:`aerofdi.ResidualBank.decide`). An actuator failure changes the inputs of
  the aircraft, not these sensor-to-sensor relations, so it raises no sensor alarm (paper 1's separation).

Real data
---------
* **Repeated messages.** A sample whose six IMU values (rates and specific forces) all equal the previous
  sample's is a message received twice on the grid (the reader holds the last value; on some ALFA flights a
  quarter of the samples), not a measurement: it becomes missing (NaN) for every check, and the report
  counts it. Comparing a held IMU2 sample with a fresh IMU1 one in a 80-deg/s roll gave residuals of 35
  healthy standard deviations.
* **Missing signals.** A check whose columns the flight lacks does not run, and the report says so
  (``checks_not_run``): a flight without the second IMU is monitored by every other check. A check the
  training flights could not fit (no commands in simulated records, no IMU2) is left out of the monitor,
  with the reason (:attr:`HealthMonitor.left_out`).
* **Leaks.** No check reads a servo output, a throttle echo or a fault flag: the column names are refused
  when a check is defined and when a record lists them in ``metadata["ground_truth_leak_columns"]``
  (:class:`aerofdi.errors.GroundTruthLeakError`).

Thresholds
----------
Each check's threshold is ``margin`` times the largest statistic over the healthy parts of the training
flights, computed **cross-fitted**: the flights are split into ``folds`` groups and each group's statistics
come from models fitted without it, so the threshold sees the residuals of flights the model has not seen
(as the new flight will be). With ``n`` training flights a new healthy flight exceeds the largest of ``n``
such maxima of one check with probability about ``1/(n + 1)`` (exchangeable flights), so the false-alarm
rate per flight of the monitor is of the order of ``checks/(n + 1)``: train on as many healthy flights as
you have. The margin (1.0) and the statistic settings were chosen by leave-one-flight-out on the 22 ALFA
flights (``aerofdi bench alfa``; ``docs/real-flights.md`` gives the measured trade-off).

Trained regime
--------------
The actuator checks are linear models fitted at the operating points of the training flights; where a
flight goes beyond them their predictions extrapolate. The monitor file stores the range of the healthy
training samples of the regime variables (:data:`REGIME_VARIABLES`; by default the bank ``|phi|`` only,
:data:`DEFAULT_REGIME_VARIABLES`), and while a flight is beyond that range -- and for as long afterwards as
a check's statistic still reads such a sample: its regressors' longest lag plus its longest matched
window -- an actuator check alarms only above ``regime_margin`` (2) times its threshold. The report lists
these intervals under ``outside_trained_regime``, with what was exceeded and the exceedances held back, as
``aerofdi monitor`` lists its start-up transient (issue 13). Sensor checks are not gated: the gyro pair
does not depend on the manoeuvre (paper 1). Why the bank alone (measured with leave-one-flight-out on the
22 ALFA flights, ``docs/real-flights.md``): pitch attitude and speed leave their trained ranges within
0.4 s of an engine failure (an emergency pitch-down to -21 deg, airspeed 16 kt), which delayed that
detection from 0.67 to 1.27 s; the body rates leave theirs 0.3 s after a stuck rudder, which lost one
rudder detection and delayed the other to 3 s; the bank left its range in no failure before the
detection, and in the healthy flight whose steep slow turn (53 deg of bank) was the one false alarm.

Decision
--------
The first alarm is the first sample at which an alarm-raising check exceeds its threshold. Over the next
``hold_s`` seconds the checks' peaks (in units of their thresholds) are compared: if a sensor residual
fired, the decision is the sensor named by the fired set; otherwise the component whose checks peak
highest, unless another component's peak is within the factor ``ratio`` (then ``undetermined``).

Examples
--------
>>> import aerofdi as af                                             # doctest: +SKIP
>>> flights = [af.read_alfa(f) for f in folders]                    # doctest: +SKIP
>>> monitor = af.HealthMonitor().fit(flights)                       # doctest: +SKIP
>>> report = monitor.evaluate(af.read_alfa("new_flight"))          # doctest: +SKIP
>>> report.first_alarm_s, report.decision.component                 # doctest: +SKIP
(117.1, 'engine')
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerofdi._validate import as_int, as_positive_float
from aerofdi.data.columns import column_names, time_base
from aerofdi.data.model_file import read_model_file, write_model_file
from aerofdi.errors import (
    ConfigurationError,
    InputValueError,
    InsufficientDataError,
    TimeBaseError,
)
from aerofdi.faults import Fault
from aerofdi.identification.kinematics import body_rates_from_euler
from aerofdi.identification.transmissibility import Transmissibility
from aerofdi.monitoring.health_checks import (
    DEFAULT_RECONSTRUCTION_CHECKS,
    DEFAULT_RESPONSE_CHECKS,
    FRESH,
    FittedReconstruction,
    FittedResponse,
    ReconstructionCheck,
    ResponseCheck,
    StatisticSettings,
    change_statistic,
    fresh,
    leak_columns,
    least_squares,
    refuse_leaks,
    robust_sigma,
)
from aerofdi.monitoring.health_report import UNDETERMINED, Alarm, CheckResult, Decision, HealthReport
from aerofdi.monitoring.thresholds import Threshold

__all__ = [
    "DEFAULT_REGIME_VARIABLES",
    "DEFAULT_SENSOR_CHECKS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "IMU_COLUMNS",
    "REGIME_VARIABLES",
    "SURFACE_RESPONSE_CHECKS",
    "HealthMonitor",
    "SensorCheck",
    "healthy_mask",
]

FORMAT_NAME = "aerofdi.health_monitor"
FORMAT_VERSION = 1
#: The columns of one IMU message: a sample repeating all of them is a repeated message (module notes).
IMU_COLUMNS: tuple[tuple[str, ...], ...] = (
    ("p", "q", "r", "ax", "ay", "az"),
    ("p_imu2", "q_imu2", "r_imu2", "ax_imu2", "ay_imu2", "az_imu2"),
)
Progress = Callable[[str, float], None]

#: Response checks for records with surface commands (aerofdi's simulated flights).
SURFACE_RESPONSE_CHECKS: tuple[ResponseCheck, ...] = (
    ResponseCheck(
        "engine_thrust_command",
        "engine",
        "ax",
        ("thr_cmd", "thr_cmd@0.5", "thr_cmd@1", "az", "q", "theta", "az@0.3", "q@0.3", "theta@0.3"),
        sign=-1,
        description="the longitudinal specific force ax fell below what the throttle command implies",
    ),
    ResponseCheck(
        "roll_surface",
        "aileron",
        "p",
        ("da_cmd", "da_cmd@0.1", "da_cmd@0.2", "da_cmd@0.3", "da_cmd@0.5", "p@0.5", "p@0.6", "r@0.5"),
        description="the roll rate p did not follow the aileron command",
    ),
    ResponseCheck(
        "pitch_surface",
        "elevator",
        "q",
        ("de_cmd", "de_cmd@0.1", "de_cmd@0.2", "de_cmd@0.3", "de_cmd@0.5", "q@0.5", "q@0.6", "az@0.5"),
        description="the pitch rate q did not follow the elevator command",
    ),
    ResponseCheck(
        "yaw_surface",
        "rudder",
        "r",
        ("dr_cmd", "dr_cmd@0.1", "dr_cmd@0.2", "dr_cmd@0.3", "dr_cmd@0.5", "r@0.5", "r@0.6", "p@0.5"),
        description="the yaw rate r did not follow the rudder command",
    ),
)


@dataclass(frozen=True)
class SensorCheck:
    """A sensor residual (module notes).

    Parameters
    ----------
    name : str
        The residual's name: the sensor it is written for (``"p_imu2"``, ``"q"``).
    kind : {"pair", "kinematic"}
        ``"pair"``: ``target`` from ``inputs`` by paper 1's transmissibility with ``r = d = 0``;
        ``"kinematic"``: the gyro ``target`` minus its Euler-angle pseudo-rate (``inputs`` = the attitude).
    target : str
    inputs : tuple of str
    """

    name: str
    kind: str
    target: str
    inputs: tuple[str, ...]
    windows_s: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.windows_s is not None:
            object.__setattr__(self, "windows_s", tuple(float(w) for w in self.windows_s))
        if self.kind not in ("pair", "kinematic"):
            raise ConfigurationError(f"kind: expected 'pair' or 'kinematic', got {self.kind!r}")
        inputs = (self.inputs,) if isinstance(self.inputs, str) else tuple(self.inputs)
        if self.kind == "kinematic" and (inputs != ("phi", "theta", "psi") or self.target not in "pqr"):
            raise ConfigurationError("inputs: a kinematic residual checks p, q or r against phi, theta, psi")
        if not inputs or self.target in inputs:
            raise ConfigurationError(f"inputs: {self.name!r} needs inputs other than its target")
        object.__setattr__(self, "inputs", inputs)

    @property
    def columns(self) -> tuple[str, ...]:
        return (self.target, *self.inputs)

    @property
    def sensors(self) -> tuple[str, ...]:
        """The measured sensors the residual reads."""
        return self.columns

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "target": self.target,
            "inputs": list(self.inputs),
            "windows_s": None if self.windows_s is None else list(self.windows_s),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SensorCheck:
        windows = data.get("windows_s")
        return cls(
            str(data["name"]),
            str(data["kind"]),
            str(data["target"]),
            tuple(data["inputs"]),
            None if windows is None else tuple(windows),
        )


_PAIR_WINDOWS = (0.5, 1.0, 2.0)
# the attitude is effectively 2.5 Hz: its pseudo-rates are meaningful over seconds only
_KINEMATIC_WINDOWS = (1.0, 2.0, 4.0, 8.0)
#: The sensor residuals: each IMU2 gyro from the IMU1 triad, each IMU1 gyro against the kinematics.
DEFAULT_SENSOR_CHECKS: tuple[SensorCheck, ...] = (
    SensorCheck("p_imu2", "pair", "p_imu2", ("p", "q", "r"), _PAIR_WINDOWS),
    SensorCheck("q_imu2", "pair", "q_imu2", ("p", "q", "r"), _PAIR_WINDOWS),
    SensorCheck("r_imu2", "pair", "r_imu2", ("p", "q", "r"), _PAIR_WINDOWS),
    SensorCheck("p", "kinematic", "p", ("phi", "theta", "psi"), _KINEMATIC_WINDOWS),
    SensorCheck("q", "kinematic", "q", ("phi", "theta", "psi"), _KINEMATIC_WINDOWS),
    SensorCheck("r", "kinematic", "r", ("phi", "theta", "psi"), _KINEMATIC_WINDOWS),
)
_RATE_INDEX = {"p": 0, "q": 1, "r": 2}

#: The operating point that defines the trained regime of the actuator checks: bank magnitude, pitch
#: attitude, ground speed and (where logged) airspeed -- the conditions the linear response models were
#: fitted at (module notes). Name -> (column, description).
REGIME_VARIABLES: dict[str, tuple[str, str]] = {
    "abs_phi": ("phi", "bank |phi| (deg)"),
    "theta": ("theta", "pitch attitude theta (deg)"),
    "vg_kt": ("vg_kt", "ground speed vg_kt (kt)"),
    "vt_kt": ("vt_kt", "airspeed vt_kt (kt)"),
}


#: The regime variables the gate reads by default: the bank only (module notes: pitch attitude and speed
#: leave their trained ranges after an engine failure, rates after a rudder failure).
DEFAULT_REGIME_VARIABLES: tuple[str, ...] = ("abs_phi",)


def _regime_signal(columns: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    """The regime variable ``name`` on the record (``None`` when its column is absent or all missing)."""
    column = REGIME_VARIABLES[name][0]
    values = columns.get(column)
    if values is None or not np.isfinite(values).any():
        return None
    return np.abs(values) if name == "abs_phi" else values


_KINEMATIC_CACHE = "cache:kinematic_rates"


def _kinematic_rates(columns: Mapping[str, np.ndarray], dt: float) -> np.ndarray:
    """``p_kin q_kin r_kin`` (deg/s) on every stretch of finite attitude (NaN elsewhere).

    Kept in the mapping (under a private key) when it is a dict, so several residuals share one
    computation; whoever changes the attitude in a copy drops that key.
    """
    cached = columns.get(_KINEMATIC_CACHE)
    if cached is not None:
        return cached
    rates = _compute_kinematic_rates(columns, dt)
    if isinstance(columns, dict):
        columns[_KINEMATIC_CACHE] = rates
    return rates


def _compute_kinematic_rates(columns: Mapping[str, np.ndarray], dt: float) -> np.ndarray:
    phi, theta, psi = (columns[name] for name in ("phi", "theta", "psi"))
    n = phi.shape[0]
    out = np.full((n, 3), np.nan)
    finite = np.isfinite(phi) & np.isfinite(theta) & np.isfinite(psi)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], finite.astype(int), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if stop - start >= 3:
            out[start:stop] = body_rates_from_euler(
                phi[start:stop], theta[start:stop], np.unwrap(psi[start:stop], period=360.0), dt
            )
    return out


#: Lags of the kinematic transmissibility (s): the logged attitude lags the gyros by ~0.2 s and holds
#: each value ~0.4 s, so the gyro is predicted from the pseudo-rate up to this far ahead and behind.
KINEMATIC_LAGS_S = 0.8
#: Windows (s) at which the healthy spread of the IMU attribution's shift is measured (interpolated between).
ATTRIBUTION_WINDOWS_S = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0)
#: The IMU attribution averages from this long before the pair alarm (a bias is seen after ~0.5-1.5 s).
ATTRIBUTION_START_S = 0.5
_BASELINE_S, _BASELINE_GAP_S = 20.0, 1.0


def _window_mean(e: np.ndarray, width: int) -> np.ndarray:
    """Mean of the finite values of ``e[k - width + 1 .. k]`` (NaN with fewer than half finite)."""
    finite = np.isfinite(e)
    sums = np.concatenate(([0.0], np.cumsum(np.where(finite, e, 0.0))))
    counts = np.concatenate(([0.0], np.cumsum(finite, dtype=float)))
    k = np.arange(1, e.shape[0] + 1)
    low = np.maximum(k - width, 0)
    held = counts[k] - counts[low]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(held >= width / 2, (sums[k] - sums[low]) / held, np.nan)


def _baseline_mean(e: np.ndarray, dt: float) -> np.ndarray:
    """At row ``k``: the mean of ``e`` over the 20 s ending 1 s before the window that starts at ``k``."""
    width = max(1, round(_BASELINE_S / dt))
    gap = round(_BASELINE_GAP_S / dt)
    trailing = _window_mean(e, width)  # row j: mean of [j - width + 1, j]
    out = np.full(e.shape[0], np.nan)
    shift = gap + 1
    out[shift:] = trailing[: e.shape[0] - shift]
    return out


@dataclass
class FittedSensor:
    """A sensor residual with its fitted transmissibility and healthy spread.

    ``pair``: paper 1's transmissibility with ``r = d = 0`` (:class:`aerofdi.Transmissibility`);
    ``kinematic``: a noncausal FIR transmissibility (paper 1, eq. 12, lags ``-d..r`` of
    :data:`KINEMATIC_LAGS_S`) from the gyro's Euler-angle pseudo-rate to the gyro, identified by least
    squares on the healthy samples. A residual that needs ``d`` samples of the future is placed at the row
    where it becomes known (``d`` rows later), so every statistic stays causal.
    """

    check: SensorCheck
    model: Transmissibility | None
    sigma: float
    taps: np.ndarray | None = None

    @staticmethod
    def _kinematic_design(columns: Mapping[str, np.ndarray], target: str, dt: float) -> np.ndarray:
        kin = _kinematic_rates(columns, dt)[:, _RATE_INDEX[target]]
        lags = round(KINEMATIC_LAGS_S / dt)
        n = kin.shape[0]
        out = np.full((n, 2 * lags + 2), np.nan)
        for j in range(-lags, lags + 1):  # column j + lags holds kin(k + j)
            if j >= 0:
                out[: n - j, j + lags] = kin[j:]
            else:
                out[-j:, j + lags] = kin[: n + j]
        out[:, -1] = 1.0
        return out

    @classmethod
    def _raw(
        cls,
        check: SensorCheck,
        model: Transmissibility | None,
        taps: np.ndarray | None,
        columns: Mapping[str, np.ndarray],
        dt: float,
    ) -> np.ndarray:
        if check.kind == "kinematic":
            e = fresh(columns, check.target) - cls._kinematic_design(columns, check.target, dt) @ taps
            lead = round(KINEMATIC_LAGS_S / dt)
            out = np.full(e.shape[0], np.nan)
            out[lead:] = e[: e.shape[0] - lead]  # known lead samples later
            return out
        u = np.column_stack([fresh(columns, c) for c in check.inputs])
        y = fresh(columns, check.target)[:, None]
        return _recalibrated(model.residual(u, y)[:, 0], u, dt)  # type: ignore[union-attr]

    @classmethod
    def fit(
        cls,
        check: SensorCheck,
        blocks: Sequence[Mapping[str, np.ndarray]],
        masks: Sequence[np.ndarray],
        dt: float,
    ) -> FittedSensor:
        model, taps = None, None
        if check.kind == "pair":
            us, ys = [], []
            for columns, mask in zip(blocks, masks, strict=True):
                u = np.column_stack([fresh(columns, c) for c in check.inputs])
                y = fresh(columns, check.target)
                ok = mask & np.isfinite(u).all(axis=1) & np.isfinite(y)
                us.append(u[ok])
                ys.append(y[ok])
            u = np.vstack(us)
            y = np.concatenate(ys)[:, None]
            if y.shape[0] < 100:
                raise InsufficientDataError(
                    f"records: {y.shape[0]} healthy samples for the {check.name} residual"
                )
            model = Transmissibility(0, 0, detrend="mean")
            model.fit(u, y, input_names=list(check.inputs), output_names=[check.target], dt=dt)
        else:
            xs, ys = [], []
            for columns, mask in zip(blocks, masks, strict=True):
                x = cls._kinematic_design(columns, check.target, dt)
                y = fresh(columns, check.target)
                ok = mask & np.isfinite(x).all(axis=1) & np.isfinite(y)
                xs.append(x[ok])
                ys.append(y[ok])
            x = np.vstack(xs)
            y = np.concatenate(ys)
            if y.shape[0] < 10 * x.shape[1]:
                raise InsufficientDataError(
                    f"records: {y.shape[0]} healthy samples for the {check.name} residual"
                )
            taps = least_squares(x, y)
        pooled = np.concatenate(
            [cls._raw(check, model, taps, c, dt)[m] for c, m in zip(blocks, masks, strict=True)]
        )
        sigma = robust_sigma(pooled)
        if not np.isfinite(sigma) or sigma <= 0:
            raise InsufficientDataError(f"records: too few healthy samples for the {check.name} residual")
        return cls(check, model, sigma, taps)

    def residual(self, columns: Mapping[str, np.ndarray], dt: float) -> np.ndarray:
        return self._raw(self.check, self.model, self.taps, columns, dt) / self.sigma

    def to_dict(self) -> dict[str, Any]:
        return {
            "check": self.check.to_dict(),
            "model": None if self.model is None else self.model.to_dict(),
            "taps": None if self.taps is None else [float(v) for v in self.taps],
            "sigma": self.sigma,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FittedSensor:
        check = SensorCheck.from_dict(data["check"])
        model = None if data.get("model") is None else Transmissibility.from_dict(data["model"])
        taps = None if data.get("taps") is None else np.asarray(data["taps"], dtype=float)
        if (model is None) == (check.kind == "pair") or (taps is None) == (check.kind == "kinematic"):
            raise ConfigurationError(f"model: the {check.kind} residual {check.name!r} has the wrong model")
        return cls(check, model, as_positive_float("sigma", data["sigma"]), taps)


#: The gyro-pair residual is recalibrated on the flight's own last RECALIBRATION_S seconds (ending
#: RECALIBRATION_GAP_S before the sample); RECALIBRATION_PRIOR_DEG_S sets how much rotation a slope needs.
RECALIBRATION_S, RECALIBRATION_GAP_S, RECALIBRATION_PRIOR_DEG_S = 60.0, 1.0, 5.0


def _recalibrated(e: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    r"""The pair residual minus its regression on the input gyros over the flight's own trailing window.

    Two IMUs' scale factors and alignment differ slightly from flight to flight (on 2018-07-30-16-39-00
    ``r_imu2 - 1.019 r`` runs at -0.7 deg/s in a +20-deg/s yaw and +0.9 at -15 deg/s: about 4 %), which the
    transmissibility pooled over the training flights cannot know. At sample ``k`` the residual is regressed
    on ``[u, 1]`` over ``[k - gap - W, k - gap)`` by ridge least squares, the slopes shrunk towards 0 with
    a prior of ``N * s0^2`` (``s0 = RECALIBRATION_PRIOR_DEG_S``: a window whose rates vary by less than
    ``s0`` mostly keeps the pooled operator), and the correction :math:`\delta_k^T [u_k, 1]` removed.
    Causal (only samples before ``k - gap`` enter), so a fault that starts at ``k`` shows in full for
    ``gap`` seconds; after that the slopes may take up part of it (a step correlates with slowly varying
    rates), which the change statistic, comparing with its own trailing mean, would remove anyway.
    """
    n = e.shape[0]
    x = np.column_stack([u, np.ones(n)])
    ok = np.isfinite(e) & np.isfinite(x).all(axis=1)
    xz = np.where(ok[:, None], x, 0.0)
    ez = np.where(ok, e, 0.0)
    outer = np.cumsum(xz[:, :, None] * xz[:, None, :], axis=0)
    xx = np.concatenate((np.zeros((1, x.shape[1], x.shape[1])), outer))
    xe = np.concatenate((np.zeros((1, x.shape[1])), np.cumsum(xz * ez[:, None], axis=0)))
    counts = np.concatenate(([0.0], np.cumsum(ok, dtype=float)))
    width = max(1, round(RECALIBRATION_S / dt))
    gap = round(RECALIBRATION_GAP_S / dt)
    k = np.arange(n)
    end = np.maximum(k - gap, 0)
    start = np.maximum(end - width, 0)
    gram = xx[end] - xx[start]
    moment = xe[end] - xe[start]
    held = counts[end] - counts[start]
    prior = np.zeros(x.shape[1])
    prior[:-1] = RECALIBRATION_PRIOR_DEG_S**2
    gram = gram + held[:, None, None] * np.diag(prior)[None] + 1e-9 * np.eye(x.shape[1])[None]
    delta = np.linalg.solve(gram, moment[:, :, None])[:, :, 0]
    # the intercept is left to the change statistic's own trailing mean; only the slopes are corrected
    correction = np.einsum("ij,ij->i", np.where(np.isfinite(x), x, np.nan)[:, :-1], delta[:, :-1])
    usable = held >= width / 4
    return np.where(usable, e - correction, e)


def healthy_mask(record: Any, t: np.ndarray) -> np.ndarray:
    """Samples of ``record`` before its first fault onset (all of them without faults)."""
    attrs = getattr(record, "attrs", {}) or {}
    metadata = attrs.get("aerofdi", {}) if isinstance(attrs, Mapping) else {}
    faults = metadata.get("faults", []) if isinstance(metadata, Mapping) else []
    onsets = []
    for fault in faults or []:
        onset = fault.get("onset_s") if isinstance(fault, Mapping) else getattr(fault, "onset_s", None)
        if onset is not None and math.isfinite(float(onset)):
            onsets.append(float(onset))
    if not onsets:
        return np.ones(t.shape[0], dtype=bool)
    return t < min(onsets)


@dataclass
class _Prepared:
    columns: dict[str, np.ndarray]
    t: np.ndarray
    dt: float
    healthy: np.ndarray
    leaks: set[str]
    repeated: dict[str, int]


def _prepare(item: Any, what: str, dt: float | None) -> _Prepared:
    """A record's numeric columns as arrays, its time base, healthy part and repeated IMU messages."""
    if isinstance(item, str | os.PathLike):
        from aerofdi.data.io import read_flight

        item = read_flight(item)
    names = column_names(item, what)
    t, step = time_base(item, what)
    if dt is not None and abs(step - dt) > 1e-6 * dt:
        raise TimeBaseError(f"{what}: its sample step {step:g} s differs from the monitor's {dt:g} s")
    columns: dict[str, np.ndarray] = {}
    if hasattr(item, "select_dtypes"):
        numeric = item.select_dtypes(include=[np.number, "bool"])
        block = numeric.to_numpy(dtype=float, copy=True)
        columns = {str(name): block[:, j].copy() for j, name in enumerate(numeric.columns)}
    else:
        for name in names:
            try:
                values = np.asarray(item[name], dtype=float)
            except (TypeError, ValueError):
                continue
            if values.ndim == 1 and values.shape[0] == t.shape[0]:
                columns[name] = values.copy()
    repeated: dict[str, int] = {}
    for group in IMU_COLUMNS:
        present = [c for c in group if c in columns]
        if len(present) < 3:
            continue
        block = np.column_stack([columns[c] for c in present])
        same = np.zeros(t.shape[0], dtype=bool)
        same[1:] = np.all(block[1:] == block[:-1], axis=1) & np.isfinite(block[1:]).all(axis=1)
        for c in present:
            columns[FRESH + c] = np.where(same, np.nan, columns[c])
        repeated[present[0]] = int(same.sum())
    return _Prepared(columns, t, float(step), healthy_mask(item, t), leak_columns(item), repeated)


def report_notes(repeated: Mapping[str, int], unread: Sequence[str]) -> tuple[str, ...]:
    """The report's notes on the data: repeated IMU messages per group, and the trained regime's variables
    the flight cannot give (``unread``, in the monitor's order)."""
    return tuple(
        f"{count} repeated IMU messages ({name} group) were treated as missing samples"
        for name, count in repeated.items()
        if count
    ) + tuple(
        f"the trained regime's {REGIME_VARIABLES[name][1]} could not be checked: the flight has no such data"
        for name in unread
    )


class RegimeTrack:
    """The intervals outside the trained regime and the exceedances the gate held back, built block by block
    (consecutive rows; one block for a flight in memory, one per window for a file read in windows).

    Parameters
    ----------
    regime : dict
        :attr:`HealthMonitor.regime`.
    """

    def __init__(self, regime: Mapping[str, Sequence[float]]) -> None:
        self.regime = {name: (float(b[0]), float(b[1])) for name, b in regime.items()}
        self.intervals: list[dict[str, Any]] = []
        self._open: dict[str, Any] | None = None
        self._episodes: dict[str, list[float]] = {}
        self._held: list[dict[str, Any]] = []

    def _close(self) -> None:
        interval, self._open = self._open, None
        words = []
        for name, (low, high) in self.regime.items():
            if name in interval["exceeded"]:
                top, bottom = interval["extremes"][name]
                extreme = top if top > high else bottom
                words.append(
                    f"{REGIME_VARIABLES[name][1]} reached {extreme:.1f}, trained range {low:.1f} .. "
                    f"{high:.1f}"
                )
        self.intervals.append(
            {"start_s": interval["start_s"], "end_s": interval["end_s"], "reason": "; ".join(words)}
        )

    def add_regime(self, t: np.ndarray, outside: np.ndarray, values: Mapping[str, np.ndarray]) -> None:
        """The next rows: their times, where they are outside, the regime variables there."""
        if self._open is not None and not (outside.size and outside[0]):
            self._close()
        edges = np.flatnonzero(np.diff(np.concatenate(([0], outside.astype(int), [0]))))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            if self._open is None:
                self._open = {"start_s": float(t[start]), "extremes": {}, "exceeded": set()}
            self._open["end_s"] = float(t[stop - 1])
            for name, x in values.items():
                block = x[start:stop]
                if not np.isfinite(block).any():
                    continue
                top, bottom = float(np.nanmax(block)), float(np.nanmin(block))
                low, high = self.regime[name]
                if top > high or bottom < low:
                    self._open["exceeded"].add(name)
                old = self._open["extremes"].get(name)
                self._open["extremes"][name] = (
                    (top, bottom) if old is None else (max(old[0], top), min(old[1], bottom))
                )
            if stop < outside.size:
                self._close()

    def add_held_back(self, name: str, t: np.ndarray, held: np.ndarray, ratio: np.ndarray) -> None:
        """The next rows of one check: where the gate held an exceedance back, and the statistic there."""
        episode = self._episodes.pop(name, None)
        if episode is not None and held.size and held[0]:
            self._episodes[name] = episode
        elif episode is not None:
            self._held.append({"signal": name, "t_s": episode[0], "peak": episode[1]})
        edges = np.flatnonzero(np.diff(np.concatenate(([0], held.astype(int), [0]))))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            peak = float(np.nanmax(ratio[start:stop]))
            current = self._episodes.get(name)
            if current is None:
                self._episodes[name] = [float(t[start]), peak]
            else:
                current[1] = max(current[1], peak)
            if stop < held.size:
                first, top = self._episodes.pop(name)
                self._held.append({"signal": name, "t_s": first, "peak": top})

    def finish(self) -> tuple[dict[str, Any], ...]:
        """The intervals, each with the exceedances held back that began in it or in the hold after it."""
        if self._open is not None:
            self._close()
        for name in list(self._episodes):
            first, top = self._episodes.pop(name)
            self._held.append({"signal": name, "t_s": first, "peak": top})
        out = [{**interval, "exceedances": []} for interval in self.intervals]
        for item in sorted(self._held, key=lambda e: (e["t_s"], e["signal"])):
            home = next((iv for iv in reversed(out) if iv["start_s"] <= item["t_s"]), None)
            if home is not None:
                home["exceedances"].append(item)
        return tuple(out)


def _decide_sensor(
    fired: frozenset[str],
    patterns: Mapping[str, Mapping[frozenset[str], int]],
    min_share: float,
    min_ratio: float,
) -> tuple[str, tuple[str, ...]]:
    """:meth:`aerofdi.ResidualBank.decide` on learned patterns keyed by residual names."""
    shares = {}
    for sensor, counts in patterns.items():
        total = sum(counts.values())
        if total:
            shares[sensor] = counts.get(fired, 0) / total
    ranked = sorted((s for s, v in shares.items() if v >= min_share), key=lambda s: -shares[s])
    if not ranked:
        return UNDETERMINED, ()
    if len(ranked) == 1 or shares[ranked[0]] >= min_ratio * shares[ranked[1]]:
        return ranked[0], tuple(ranked)
    return UNDETERMINED, tuple(ranked)


class HealthMonitor:
    """Actuator and sensor health monitor trained on healthy flights (module notes).

    Parameters
    ----------
    response_checks : sequence of ResponseCheck
        Default :data:`aerofdi.monitoring.health_checks.DEFAULT_RESPONSE_CHECKS` plus
        :data:`SURFACE_RESPONSE_CHECKS`; the fit keeps those the training flights can feed.
    reconstruction_checks : sequence of ReconstructionCheck
        Paper 2's checks (default :data:`aerofdi.monitoring.health_checks.DEFAULT_RECONSTRUCTION_CHECKS`).
    sensor_checks : sequence of SensorCheck
        Default :data:`DEFAULT_SENSOR_CHECKS`.
    statistic : StatisticSettings
        Settings of :func:`aerofdi.monitoring.health_checks.change_statistic` for the actuator checks.
    sensor_statistic : StatisticSettings
        The same for the sensor residuals (default: clipped at 4 robust spreads about the flight's own level,
        since one IMU a message ahead of the other gives single-sample outliers; the windows are the sensor
        checks' own).
    skip_s : float
        Start-up seconds of every record that neither train nor are monitored.
    margin : float
        Threshold factor over the largest cross-fitted healthy statistic.
    folds : int
        Cross-fitting folds (at most the number of training flights).
    hold_s : float
        Seconds after the first alarm over which the decision compares the checks.
    ratio : float
        A component is named when its peak is at least ``ratio`` times any other's.
    reconstruction_alarms : bool
        Whether the reconstruction checks raise alarms (module notes: off by default).
    reference_bias, reference_drift : float
        Reference sensor faults for the isolation patterns: a bias of this many healthy residual spreads
        and a drift of this many spreads per second.
    sensor_hold_s : float
        When the sensor residuals that fired within ``hold_s`` do not name one sensor (two gyros that
        disagree tell the axis, not which IMU), the decision waits up to this long for the kinematic
        residuals.
    sensor_margin, kinematic_margin : float
        Threshold factors of the gyro-pair and of the kinematic residuals (the kinematic ones read the
        2.5-Hz attitude, which lags the gyros in violent manoeuvres: they serve to say which IMU failed, and
        a wider margin keeps an actuator failure's manoeuvre from firing them).
    attribution_llr : float
        The log-likelihood ratio at which the IMU attribution names one IMU of a disagreeing pair (3: odds
        of 20 to 1; module notes).
    regime_variables : sequence of str
        The variables of :data:`REGIME_VARIABLES` that define the trained regime (default
        :data:`DEFAULT_REGIME_VARIABLES`: the bank).
    regime_margin : float
        Where the flight is outside the trained regime (bank, pitch attitude or speed beyond the range of
        the healthy training samples; module notes), an actuator check alarms only above this many times
        its threshold (finite; a large value keeps them from alarming there at all, 1 turns the gate off).
        Sensor checks are not gated.

    Attributes
    ----------
    responses, reconstructions, sensors : list
        The fitted checks.
    thresholds : dict
        Check name -> :class:`aerofdi.monitoring.thresholds.Threshold`.
    patterns : dict
        Sensor -> {fired set of sensor residuals: count}.
    left_out : dict
        Check name -> why the training flights could not fit it.
    regime : dict
        Regime variable (:data:`REGIME_VARIABLES`) -> ``[low, high]`` over the healthy training samples.
    training : dict
        What the fit used.
    """

    def __init__(
        self,
        response_checks: Sequence[ResponseCheck] = DEFAULT_RESPONSE_CHECKS + SURFACE_RESPONSE_CHECKS,
        reconstruction_checks: Sequence[ReconstructionCheck] = DEFAULT_RECONSTRUCTION_CHECKS,
        sensor_checks: Sequence[SensorCheck] = DEFAULT_SENSOR_CHECKS,
        *,
        statistic: StatisticSettings | None = None,
        sensor_statistic: StatisticSettings | None = None,
        skip_s: float = 15.0,
        margin: float = 1.0,
        folds: int = 5,
        hold_s: float = 1.0,
        ratio: float = 1.2,
        reconstruction_alarms: bool = False,
        reference_bias: float = 4.0,
        reference_drift: float = 1.0,
        sensor_hold_s: float = 8.0,
        sensor_margin: float = 1.35,
        kinematic_margin: float = 2.0,
        attribution_llr: float = 3.0,
        regime_margin: float = 2.0,
        regime_variables: Sequence[str] = DEFAULT_REGIME_VARIABLES,
    ) -> None:
        self.response_checks = tuple(response_checks)
        self.reconstruction_checks = tuple(reconstruction_checks)
        self.sensor_checks = tuple(sensor_checks)
        for group in (self.response_checks, self.reconstruction_checks, self.sensor_checks):
            for check in group:
                refuse_leaks(check.columns, leak_columns(dict.fromkeys(check.columns)), f"check {check.name}")
        names = [c.name for c in (*self.response_checks, *self.reconstruction_checks, *self.sensor_checks)]
        if len(set(names)) != len(names):
            raise ConfigurationError(f"checks: two checks share a name ({names})")
        self.statistic = statistic if statistic is not None else StatisticSettings()
        self.sensor_statistic = (
            sensor_statistic if sensor_statistic is not None else StatisticSettings(clip=4.0)
        )
        self.skip_s = as_positive_float("skip_s", skip_s, allow_zero=True)
        self.margin = as_positive_float("margin", margin)
        self.folds = as_int("folds", folds, minimum=2)
        self.hold_s = as_positive_float("hold_s", hold_s, allow_zero=True)
        self.ratio = as_positive_float("ratio", ratio)
        if self.ratio < 1.0:
            raise ConfigurationError(f"ratio: must be >= 1, got {ratio}")
        self.reconstruction_alarms = bool(reconstruction_alarms)
        self.reference_bias = as_positive_float("reference_bias", reference_bias)
        self.reference_drift = as_positive_float("reference_drift", reference_drift)
        self.sensor_hold_s = as_positive_float("sensor_hold_s", sensor_hold_s, allow_zero=True)
        self.sensor_margin = as_positive_float("sensor_margin", sensor_margin)
        self.kinematic_margin = as_positive_float("kinematic_margin", kinematic_margin)
        self.attribution_llr = as_positive_float("attribution_llr", attribution_llr)
        self.regime_margin = as_positive_float("regime_margin", regime_margin)
        if self.regime_margin < 1.0:
            raise ConfigurationError(f"regime_margin: must be >= 1, got {regime_margin}")
        names = (regime_variables,) if isinstance(regime_variables, str) else tuple(regime_variables)
        unknown = [n for n in names if n not in REGIME_VARIABLES]
        if unknown:
            raise ConfigurationError(
                f"regime_variables: unknown {', '.join(map(repr, unknown))}; expected names of "
                f"{', '.join(REGIME_VARIABLES)}"
            )
        self.regime_variables = tuple(dict.fromkeys(names))
        #: regime variable -> [low, high] over the healthy training samples (module notes)
        self.regime: dict[str, list[float]] = {}
        #: axis -> spread (deg/s) of the windowed kinematic-residual shift for each of ATTRIBUTION_WINDOWS_S
        self.attribution: dict[str, list[float]] = {}
        self.responses: list[FittedResponse] = []
        self.reconstructions: list[FittedReconstruction] = []
        self.sensors: list[FittedSensor] = []
        self.thresholds: dict[str, Threshold] = {}
        self.patterns: dict[str, dict[frozenset[str], int]] = {}
        self.left_out: dict[str, str] = {}
        self.dt: float | None = None
        self.training: dict[str, Any] = {}

    # -- structure -----------------------------------------------------------------------------------
    @property
    def is_fitted(self) -> bool:
        return self.dt is not None and bool(self.thresholds)

    def _fitted_checks(self) -> list[Any]:
        return [*self.responses, *self.reconstructions, *self.sensors]

    @staticmethod
    def _kind(fitted: Any) -> str:
        return "sensor" if isinstance(fitted, FittedSensor) else "actuator"

    @staticmethod
    def _component(fitted: Any) -> str:
        return fitted.check.name if isinstance(fitted, FittedSensor) else fitted.check.component

    def _sign(self, fitted: Any) -> int:
        return fitted.check.sign if isinstance(fitted, FittedResponse) else 0

    def _raises(self, fitted: Any) -> bool:
        return not isinstance(fitted, FittedReconstruction) or self.reconstruction_alarms

    def settings(self) -> dict[str, Any]:
        return {
            "statistic": self.statistic.to_dict(),
            "sensor_statistic": self.sensor_statistic.to_dict(),
            "skip_s": self.skip_s,
            "margin": self.margin,
            "folds": self.folds,
            "hold_s": self.hold_s,
            "ratio": self.ratio,
            "reconstruction_alarms": self.reconstruction_alarms,
            "reference_bias": self.reference_bias,
            "reference_drift": self.reference_drift,
            "sensor_hold_s": self.sensor_hold_s,
            "sensor_margin": self.sensor_margin,
            "kinematic_margin": self.kinematic_margin,
            "attribution_llr": self.attribution_llr,
            "regime_margin": self.regime_margin,
            "regime_variables": list(self.regime_variables),
        }

    def __repr__(self) -> str:
        if not self.is_fitted:
            return "HealthMonitor(not fitted)"
        return f"HealthMonitor(checks {', '.join(c.check.name for c in self._fitted_checks())})"

    # -- fitting -------------------------------------------------------------------------------------
    def _train_mask(self, prepared: _Prepared) -> np.ndarray:
        return prepared.healthy & (prepared.t - prepared.t[0] >= self.skip_s)

    def _statistic(self, fitted: Any, prepared: _Prepared) -> np.ndarray:
        e = fitted.residual(prepared.columns, prepared.dt)
        e = np.where(prepared.t - prepared.t[0] >= self.skip_s, e, np.nan)
        base = self.sensor_statistic if isinstance(fitted, FittedSensor) else self.statistic
        settings = base.with_windows(getattr(fitted.check, "windows_s", None))
        return change_statistic(e, prepared.dt, self._sign(fitted), settings)

    def fit(self, records: Sequence[Any], *, progress: Progress | None = None) -> HealthMonitor:
        """Fit every check on the healthy parts of ``records`` (module notes).

        Parameters
        ----------
        records : sequence of records or paths
            Flights of the aircraft (``aerofdi.read_flight`` / ``aerofdi.read_alfa`` records); faults in
            their metadata mark where their healthy part ends.
        progress : callable, optional
            ``progress(message, fraction)``.

        Raises
        ------
        InsufficientDataError
            Fewer than 2 flights, or no check that the flights can feed.
        TimeBaseError
            Flights at different sample steps.
        GroundTruthLeakError
            A check reads a column a record lists as leaking the ground truth.
        """
        say = progress or (lambda message, fraction: None)
        if isinstance(records, str | os.PathLike | Mapping) or hasattr(records, "columns"):
            raise InputValueError("records: expected a sequence of flight records, got a single record")
        items = list(records)
        if len(items) < 2:
            raise InsufficientDataError(f"records: {len(items)} flight(s) given; the fit needs at least 2")
        prepared: list[_Prepared] = []
        dt: float | None = None
        for index, item in enumerate(items):
            say(f"reading flight {index + 1}/{len(items)}", 0.1 * index / len(items))
            p = _prepare(item, f"records[{index}]", dt)
            dt = p.dt if dt is None else dt
            prepared.append(p)
        self.dt = dt
        self.left_out = {}
        self.responses, self.reconstructions, self.sensors = [], [], []
        self.thresholds = {}
        groups: list[tuple[Any, Any]] = [
            *((c, FittedResponse) for c in self.response_checks),
            *((c, FittedReconstruction) for c in self.reconstruction_checks),
            *((c, FittedSensor) for c in self.sensor_checks),
        ]
        for number, (check, kind) in enumerate(groups):
            say(f"fitting {check.name}", 0.1 + 0.7 * number / len(groups))
            for index, p in enumerate(prepared):
                refuse_leaks(check.columns, p.leaks, f"check {check.name} on records[{index}]")
            usable = [
                p
                for p in prepared
                if all(c in p.columns for c in check.columns) and self._train_mask(p).any()
            ]
            missing = sorted({c for p in prepared for c in check.columns if c not in p.columns})
            if len(usable) < 2:
                why = f"no column {', '.join(missing)}" if missing else "no healthy samples after skip_s"
                self.left_out[check.name] = f"fewer than 2 training flights can feed it ({why})"
                continue
            try:
                fitted, statistics = self._cross_fit(check, kind, usable)
            except (InsufficientDataError, np.linalg.LinAlgError) as exc:
                self.left_out[check.name] = str(exc)
                continue
            healthy = [s[p.healthy] for s, p in zip(statistics, usable, strict=True)]
            healthy = [s for s in healthy if np.isfinite(s).any()]
            if not healthy:
                self.left_out[check.name] = "no healthy statistic (flights shorter than the warm-up)"
                continue
            maxima = [float(np.nanmax(s)) for s in healthy]
            margin = self.margin
            if kind is FittedSensor:
                margin = self.kinematic_margin if check.kind == "kinematic" else self.sensor_margin
            threshold = Threshold(
                value=margin * max(maxima),
                method="margin",
                far_per_hour=None,
                healthy_hours=sum(float(np.count_nonzero(np.isfinite(s))) for s in healthy)
                * float(dt)
                / 3600.0,
                segments=len(maxima),
                segment_s=0.0,
                parameters={"observed_max": max(maxima), "margin": margin, "flights": float(len(maxima))},
            )
            self.thresholds[check.name] = threshold
            {
                FittedResponse: self.responses,
                FittedReconstruction: self.reconstructions,
                FittedSensor: self.sensors,
            }[kind].append(fitted)
        if not self.thresholds:
            raise InsufficientDataError(
                "records: no check could be fitted: "
                + "; ".join(f"{k}: {v}" for k, v in self.left_out.items())
            )
        self.regime = self._regime_envelope(prepared)
        say("learning the sensor fault patterns", 0.85)
        self.patterns = self._learn_patterns(prepared) if self.sensors else {}
        self.attribution = self._attribution_spreads(prepared) if self.sensors else {}
        self.training = {
            "flights": len(prepared),
            "healthy_hours": sum(float(np.count_nonzero(self._train_mask(p))) for p in prepared)
            * float(dt)
            / 3600.0,
            "repeated_imu_samples": sum(sum(p.repeated.values()) for p in prepared),
        }
        say("done", 1.0)
        return self

    def _regime_envelope(self, prepared: Sequence[_Prepared]) -> dict[str, list[float]]:
        """Range of each regime variable over the healthy training samples (those the checks fit on)."""
        out: dict[str, list[float]] = {}
        for name in self.regime_variables:
            pooled = []
            for p in prepared:
                values = _regime_signal(p.columns, name)
                if values is not None:
                    values = values[self._train_mask(p)]
                    pooled.append(values[np.isfinite(values)])
            values = np.concatenate(pooled) if pooled else np.empty(0)
            if values.size:
                out[name] = [float(values.min()), float(values.max())]
        return out

    def _regime_state(self, p: _Prepared) -> tuple[np.ndarray, dict[str, np.ndarray], list[str]]:
        """Samples at which ``p`` is outside the trained regime, the regime variables read, and those the
        flight cannot give (no column, or no finite value).

        A sample is outside when any regime variable the monitor and the flight both have lies beyond its
        training range (after the ``skip_s`` warm-up, as every check).
        """
        outside = np.zeros(p.t.shape[0], dtype=bool)
        values: dict[str, np.ndarray] = {}
        unread = []
        for name, (low, high) in self.regime.items():
            signal = _regime_signal(p.columns, name)
            if signal is None:
                unread.append(name)
                continue
            values[name] = signal
            with np.errstate(invalid="ignore"):
                outside |= (signal < low) | (signal > high)
        outside &= p.t - p.t[0] >= self.skip_s
        return outside, values, unread

    def _gate(self, fitted: Any, ratio: np.ndarray, outside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The statistic (threshold units) as the alarm reads it, and the samples above 1 the gate held back.

        An actuator check whose statistic has read a sample outside the trained regime (within
        :meth:`_regime_hold_s` of it) alarms only above ``regime_margin``; sensor checks are not gated.
        """
        none = np.zeros(ratio.shape[0], dtype=bool)
        if self._kind(fitted) != "actuator" or self.regime_margin <= 1.0 or not outside.any():
            return ratio, none
        hold = round(self._regime_hold_s(fitted) / float(self.dt))  # type: ignore[arg-type]
        gated = np.convolve(outside.astype(float), np.ones(hold + 1))[: ratio.shape[0]] > 0
        effective = np.where(gated, ratio / self.regime_margin, ratio)
        above = np.nan_to_num(ratio, nan=0.0) > 1.0
        return effective, above & ~(np.nan_to_num(effective, nan=0.0) > 1.0)

    def _regime_hold_s(self, fitted: Any) -> float:
        """How long after an outside sample a check's statistic still reads it: its regressors' longest lag
        plus the longest matched window (plus the reconstruction window for paper 2's checks)."""
        check = fitted.check
        window = max(self.statistic.windows_s)
        if isinstance(fitted, FittedResponse):
            return check.max_lag_s() + window
        return check.r * float(self.dt) + window  # type: ignore[arg-type]

    def _cross_fit(self, check: Any, kind: Any, usable: Sequence[_Prepared]) -> tuple[Any, list[np.ndarray]]:
        """The model fitted on every flight, and each flight's statistic from a model that did not see it."""
        dt = float(self.dt)  # type: ignore[arg-type]
        folds = min(self.folds, len(usable))
        statistics: list[np.ndarray | None] = [None] * len(usable)
        for fold in range(folds):
            held = [i for i in range(len(usable)) if i % folds == fold]
            train = [p for i, p in enumerate(usable) if i % folds != fold]
            model = kind.fit(check, [p.columns for p in train], [self._train_mask(p) for p in train], dt)
            for i in held:
                statistics[i] = self._statistic(model, usable[i])
        fitted = kind.fit(check, [p.columns for p in usable], [self._train_mask(p) for p in usable], dt)
        return fitted, statistics  # type: ignore[return-value]

    def _sensor_statistics(
        self,
        columns: Mapping[str, np.ndarray],
        prepared: _Prepared,
        baseline: np.ndarray | None = None,
        only: Sequence[int] | None = None,
    ) -> np.ndarray:
        """Sensor statistics in units of their thresholds (``only``: recompute these, the rest from
        ``baseline``)."""
        view = _Prepared(dict(columns), prepared.t, prepared.dt, prepared.healthy, prepared.leaks, {})
        out = np.empty((prepared.t.shape[0], len(self.sensors))) if baseline is None else baseline.copy()
        for index, fitted in enumerate(self.sensors):
            if only is None or index in only:
                out[:, index] = self._statistic(fitted, view) / self.thresholds[fitted.check.name].value
        return out

    def _learn_patterns(self, prepared: Sequence[_Prepared]) -> dict[str, dict[frozenset[str], int]]:
        """Reference faults on every sensor of the training flights: which sensor residuals they fire.

        Biases of ``reference_bias`` and drifts of ``reference_drift`` healthy spreads (of the sensor's
        own residual) per second on every gyro, drifts on the attitude (a constant attitude bias is
        invisible to the kinematics, which differentiate it), at onsets every 20 s of each healthy part;
        a fault counts if it is detected within 10 s, and its fired set is what fired within ``hold_s``
        (the isolation monitor's learning, :func:`aerofdi.monitoring.patterns.learn_patterns`, on these
        residuals).
        """
        names = [s.check.name for s in self.sensors]
        sensors: list[str] = []
        for s in self.sensors:
            for c in s.check.sensors:
                if c not in sensors:
                    sensors.append(c)
        spread: dict[str, float] = {}
        for s in self.sensors:
            spread.setdefault(s.check.target, s.sigma)
        horizon = 10.0
        counts: dict[str, dict[frozenset[str], int]] = {name: {} for name in sensors}
        usable = [p for p in prepared if all(c in p.columns for c in sensors)]
        for p in usable:
            t = p.t - p.t[0]
            if not p.healthy.any():
                continue
            healthy_end = float(t[p.healthy][-1])
            start = self.skip_s + self.statistic.mean_window_s
            onsets = np.arange(start, healthy_end - horizon - self.hold_s, 20.0)
            if not onsets.size:
                continue
            baseline = self._sensor_statistics(p.columns, p)
            for sensor in sensors:
                affected = [i for i, s in enumerate(self.sensors) if sensor in s.check.columns]
                unit = spread.get(sensor, min(spread.values()))
                kinds = ["drift"] if sensor in ("phi", "theta", "psi") else ["bias", "drift"]
                for onset in onsets:
                    for kind in kinds:
                        params = (
                            {"value": self.reference_bias * unit}
                            if kind == "bias"
                            else {"slope": self.reference_drift * unit}
                        )
                        fault = Fault(kind, onset_s=float(onset), params=params)
                        columns = {k: v for k, v in p.columns.items() if k != _KINEMATIC_CACHE}
                        if sensor not in ("phi", "theta", "psi") and _KINEMATIC_CACHE in p.columns:
                            columns[_KINEMATIC_CACHE] = p.columns[_KINEMATIC_CACHE]
                        for key in (sensor, FRESH + sensor):
                            if key in columns:
                                x = columns[key]
                                finite = np.isfinite(x)
                                faulty = x.copy()
                                faulty[finite] = fault.apply(t[finite], x[finite])
                                columns[key] = faulty
                        stat = self._sensor_statistics(columns, p, baseline, affected)
                        window = (t >= onset) & (t <= onset + horizon)
                        above = np.flatnonzero(window & (np.nan_to_num(stat, nan=0.0) > 1.0).any(axis=1))
                        if not above.size:
                            continue
                        hold = (t >= t[above[0]]) & (t <= t[above[0]] + self.hold_s)
                        peak = np.nanmax(np.where(np.isnan(stat[hold]), 0.0, stat[hold]), axis=0)
                        fired = frozenset(n for n, v in zip(names, peak, strict=True) if v > 1.0)
                        counts[sensor][fired] = counts[sensor].get(fired, 0) + 1
        return counts

    # -- running it ----------------------------------------------------------------------------------
    def evaluate(self, record: Any) -> HealthReport:
        """Run the monitor on one flight (module notes).

        Parameters
        ----------
        record : pandas.DataFrame, mapping or path
            A flight at the monitor's sample step. Checks whose columns it lacks do not run (the report
            says which and why).

        Raises
        ------
        TimeBaseError
            Another sample step.
        GroundTruthLeakError
            A check would read a column the record lists as leaking the ground truth.
        InsufficientDataError
            No check can run on the record.
        """
        if not self.is_fitted:
            raise ConfigurationError("monitor: not fitted (call fit() or load a monitor file)")
        p = _prepare(record, "record", self.dt)
        t = p.t
        outside, regime_values, regime_unread = self._regime_state(p)
        track = RegimeTrack(self.regime)
        track.add_regime(t, outside, regime_values)
        results: list[CheckResult] = []
        columns_ran: list[tuple[Any, np.ndarray]] = []
        for fitted in self._fitted_checks():
            check = fitted.check
            refuse_leaks(check.columns, p.leaks, f"check {check.name}")
            threshold = self.thresholds[check.name].value
            kind, component = self._kind(fitted), self._component(fitted)
            missing = [c for c in check.columns if c not in p.columns]
            if missing:
                results.append(
                    CheckResult(
                        check.name,
                        component,
                        kind,
                        False,
                        f"the flight has no column {', '.join(missing)}",
                        threshold,
                        raises_alarms=self._raises(fitted),
                    )
                )
                continue
            raw = self._statistic(fitted, p) / threshold
            ratio, held_back = self._gate(fitted, raw, outside)
            if self._raises(fitted):
                track.add_held_back(check.name, t, held_back, raw)
            if not np.isfinite(ratio).any():
                results.append(
                    CheckResult(
                        check.name,
                        component,
                        kind,
                        False,
                        f"no statistic: the flight ({t[-1] - t[0] + p.dt:.1f} s) is shorter than the warm-up "
                        f"or its columns are missing",
                        threshold,
                        raises_alarms=self._raises(fitted),
                    )
                )
                continue
            above = np.flatnonzero(np.nan_to_num(ratio, nan=0.0) > 1.0)
            results.append(
                CheckResult(
                    check.name,
                    component,
                    kind,
                    True,
                    "",
                    threshold,
                    float(np.nanmax(ratio)),
                    float(t[above[0]]) if above.size else None,
                    self._raises(fitted),
                )
            )
            columns_ran.append((fitted, ratio))
        if not columns_ran:
            raise InsufficientDataError(
                "record: no check can run (" + "; ".join(f"{r.name}: {r.reason}" for r in results) + ")"
            )
        alarms = self._alarms(columns_ran, t, p.dt)
        raising = [(f, r) for f, r in columns_ran if self._raises(f)]
        first = None
        if raising:
            stacked = np.column_stack([np.nan_to_num(r, nan=0.0) for _, r in raising])
            hits = np.flatnonzero((stacked > 1.0).any(axis=1))
            first = int(hits[0]) if hits.size else None
        decision = self._decide(columns_ran, first, t, p)
        monitored = [float(t[np.flatnonzero(np.isfinite(r))[0]]) for _, r in columns_ran]
        notes = report_notes(p.repeated, regime_unread)
        return HealthReport(
            first_alarm_s=None if first is None else float(t[first]),
            alarms=tuple(alarms),
            decision=decision,
            checks=tuple(results),
            monitored_from_s=min(monitored) if monitored else None,
            duration_s=float(t[-1] - t[0] + p.dt),
            notes=notes,
            outside_trained_regime=track.finish(),
            regime_margin=self.regime_margin,
        )

    def _alarms(self, columns_ran: Sequence[tuple[Any, np.ndarray]], t: np.ndarray, dt: float) -> list[Alarm]:
        alarms = []
        for fitted, ratio in columns_ran:
            if not self._raises(fitted):
                continue
            above = np.nan_to_num(ratio, nan=0.0) > 1.0
            edges = np.flatnonzero(np.diff(np.concatenate(([0], above.astype(int), [0]))))
            for start, stop in zip(edges[::2], edges[1::2], strict=True):
                alarms.append(
                    Alarm(
                        fitted.check.name,
                        self._component(fitted),
                        self._kind(fitted),
                        float(t[start]),
                        float(t[stop - 1]),
                        float(np.nanmax(ratio[start:stop])),
                    )
                )
        return sorted(alarms, key=lambda a: (a.start_s, a.check))

    def _decide(
        self,
        columns_ran: Sequence[tuple[Any, np.ndarray]],
        first: int | None,
        t: np.ndarray,
        prepared: _Prepared | None = None,
    ) -> Decision:
        if first is None:
            return Decision(None, None, None)
        window = (t >= t[first]) & (t <= t[first] + self.hold_s)
        decided = float(t[window][-1])
        peaks = {}
        for fitted, ratio in columns_ran:
            values = ratio[window]
            peaks[fitted.check.name] = (
                fitted,
                float(np.nanmax(values)) if np.isfinite(values).any() else 0.0,
            )
        sensor_fired = frozenset(
            name for name, (f, v) in peaks.items() if isinstance(f, FittedSensor) and v > 1.0
        )
        evidence = []
        for name, (fitted, value) in sorted(peaks.items(), key=lambda kv: -kv[1][1]):
            if value > 1.0 and self._raises(fitted):
                evidence.append(
                    f"{name}: {getattr(fitted.check, 'description', '') or 'residual above its bound'}"
                    " "
                    f"({value:.2f}x its healthy bound)"
                )
        for name, (fitted, value) in peaks.items():
            if isinstance(fitted, FittedReconstruction):
                verdict = "differs from" if value > 1.0 else "agrees with"
                evidence.append(
                    f"{name} (paper 2, Table 3): the {fitted.check.command} reconstructed from "
                    f"{', '.join(fitted.check.outputs)} {verdict} the command "
                    f"({value:.2f}x its healthy bound)"
                )
        actuator_peak = max(
            (v for f, v in peaks.values() if not isinstance(f, FittedSensor) and self._raises(f)), default=0.0
        )
        sensor_peak = max((v for f, v in peaks.values() if isinstance(f, FittedSensor)), default=0.0)
        pair_fired = any(
            isinstance(f, FittedSensor) and f.check.kind == "pair" and v > 1.0 for f, v in peaks.values()
        )
        if sensor_fired and not pair_fired and actuator_peak > sensor_peak:
            # the kinematic residuals alone, weaker than the actuator checks: a violent manoeuvre after an
            # actuator failure (the 2.5-Hz attitude lags the gyros), not a sensor fault
            evidence.append(
                f"the kinematic residuals {', '.join(sorted(sensor_fired))} moved too (peak "
                f"{sensor_peak:.2f}x, below the actuator checks' {actuator_peak:.2f}x) while the two gyro "
                "triads agree: read as the "
                "manoeuvre, not a gyro fault"
            )
            sensor_fired = frozenset()
        pairs_fired = sorted(
            (
                (v, f.check.target)
                for f, v in peaks.values()
                if isinstance(f, FittedSensor) and f.check.kind == "pair" and v > 1.0
            ),
            reverse=True,
        )
        if pairs_fired and prepared is not None:
            axis = pairs_fired[0][1].removesuffix("_imu2")
            attributed = self._attribute_imu(prepared, axis, first)
            if attributed is not None:
                sensor, decided_at, words = attributed
                evidence.insert(0, words)
                candidates = (sensor,) if sensor != UNDETERMINED else (axis, axis + "_imu2")
                return Decision(sensor, "sensor", decided_at, candidates, tuple(evidence))
        if sensor_fired:
            sensor, candidates = _decide_sensor(sensor_fired, self.patterns, 0.05, 5.0)
            if sensor == UNDETERMINED and self.sensor_hold_s > self.hold_s:
                # two gyros that disagree tell the axis, not which IMU: wait for the slower kinematic
                # residuals (the attitude is effectively 2.5 Hz), up to sensor_hold_s after the alarm
                later = np.flatnonzero((t > t[first] + self.hold_s) & (t <= t[first] + self.sensor_hold_s))
                sensor_ratios = [(f.check.name, r) for f, r in columns_ran if isinstance(f, FittedSensor)]
                fired_now = set(sensor_fired)
                for index in later:
                    fired_now.update(n for n, r in sensor_ratios if r[index] > 1.0)
                    if frozenset(fired_now) == sensor_fired:
                        continue
                    late, late_candidates = _decide_sensor(frozenset(fired_now), self.patterns, 0.05, 5.0)
                    if late != UNDETERMINED:
                        sensor, candidates, sensor_fired = late, late_candidates, frozenset(fired_now)
                        decided = float(t[index])
                        break
            evidence.insert(
                0,
                f"sensor residuals {', '.join(sorted(sensor_fired))} fired: "
                + (
                    "no learned pattern matches"
                    if not candidates
                    else f"explained by {', '.join(candidates)}"
                ),
            )
            return Decision(sensor, "sensor", decided, candidates, tuple(evidence))
        by_component: dict[str, float] = {}
        for fitted, value in peaks.values():
            if isinstance(fitted, FittedSensor):
                continue
            if isinstance(fitted, FittedReconstruction) and not self.reconstruction_alarms:
                continue
            by_component[fitted.check.component] = max(by_component.get(fitted.check.component, 0.0), value)
        ranked = sorted(by_component, key=lambda c: -by_component[c])
        if not ranked:
            return Decision(UNDETERMINED, None, decided, (), tuple(evidence))
        if len(ranked) > 1 and by_component[ranked[0]] < self.ratio * by_component[ranked[1]]:
            close = tuple(c for c in ranked if by_component[c] * self.ratio >= by_component[ranked[0]])
            return Decision(UNDETERMINED, "actuator", decided, close, tuple(evidence))
        return Decision(ranked[0], "actuator", decided, tuple(ranked[:1]), tuple(evidence))

    def _imu_kinematic_residuals(
        self, prepared: _Prepared, axis: str
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Each IMU's ``axis`` gyro minus the kinematic transmissibility of the attitude (deg/s, placed where
        known), or ``None`` when the monitor has no kinematic residual for the axis or the flight no IMU2."""
        fitted = next(
            (s for s in self.sensors if s.check.kind == "kinematic" and s.check.target == axis), None
        )
        second = axis + "_imu2"
        if fitted is None or second not in prepared.columns:
            return None
        if any(c not in prepared.columns for c in fitted.check.columns):
            return None
        columns = prepared.columns
        first = FittedSensor._raw(fitted.check, None, fitted.taps, columns, prepared.dt)
        swapped = dict(columns)
        swapped[axis] = columns[second]
        swapped[FRESH + axis] = columns.get(FRESH + second, columns[second])
        other = FittedSensor._raw(fitted.check, None, fitted.taps, swapped, prepared.dt)
        return first, other

    def _attribution_spreads(self, prepared: Sequence[_Prepared]) -> dict[str, list[float]]:
        """Healthy spread of the windowed kinematic-residual shift :func:`_window_shift`, per axis and window.

        Pooled over both IMUs and every healthy stretch of the training flights (windows started every
        0.7 s), robust spread (:func:`robust_sigma`); :meth:`_attribute_imu` divides by it.
        """
        dt = float(self.dt)  # type: ignore[arg-type]
        out: dict[str, list[float]] = {}
        for axis in ("p", "q", "r"):
            shifts: list[list[float]] = [[] for _ in ATTRIBUTION_WINDOWS_S]
            for p in prepared:
                pair = self._imu_kinematic_residuals(p, axis)
                if pair is None:
                    continue
                mask = self._train_mask(p)
                for e in pair:
                    e = np.where(mask, e, np.nan)
                    base = _baseline_mean(e, dt)
                    for j, window_s in enumerate(ATTRIBUTION_WINDOWS_S):
                        width = max(1, round(window_s / dt))
                        shift = np.full(e.shape[0], np.nan)
                        ends = _window_mean(e, width)[width - 1 :]
                        shift[width - 1 :] = ends - base[: e.shape[0] - width + 1]
                        shift = shift[width :: max(1, round(0.7 / dt))]
                        shifts[j].extend(shift[np.isfinite(shift)].tolist())
            if all(len(v) >= 50 for v in shifts):
                out[axis] = [robust_sigma(np.asarray(v)) for v in shifts]
        return out

    def _attribute_imu(self, prepared: _Prepared, axis: str, first: int) -> tuple[str, float, str] | None:
        r"""Which IMU's ``axis`` gyro failed when the two disagree: the attitude is the third witness.

        From ``ATTRIBUTION_START_S`` before the pair alarm on, each IMU's kinematic residual (its gyro
        against the kinematic transmissibility of the logged attitude) is averaged and its mean over the
        preceding 20 s removed: :math:`D_1, D_2`. A fault on one IMU shifts its own :math:`D` by the fault and
        the other's not at all, while what the attitude cannot follow (its 2.5-Hz updates, its lag) moves both
        alike: :math:`D_1 = n + d,\ D_2 = n` (IMU1 failed) or :math:`D_1 = n,\ D_2 = n - d` (IMU2), with
        the common part :math:`n \sim N(0, \sigma_T^2)` of spread ``attribution[axis]`` (healthy flights,
        window ``T``). The log-likelihood ratio of the two is :math:`(D_1^2 - D_2^2) / (2\sigma_T^2)`; the
        sample at which it first passes ``+-attribution_llr`` names the IMU, sequentially up to
        ``sensor_hold_s`` after the alarm; else ``undetermined``.
        Returns ``(sensor, decided_s, words)`` or ``None`` when it cannot run.
        """
        spreads = self.attribution.get(axis)
        residuals = self._imu_kinematic_residuals(prepared, axis)
        if spreads is None or residuals is None:
            return None
        t, dt = prepared.t, prepared.dt
        start = int(np.searchsorted(t, t[first] - ATTRIBUTION_START_S + KINEMATIC_LAGS_S))
        bases = [_baseline_mean(e, dt)[start] for e in residuals]
        if not all(np.isfinite(b) for b in bases):
            return None
        sums = [np.nancumsum(np.where(np.arange(t.shape[0]) >= start, e, np.nan)) for e in residuals]
        counts = [np.cumsum(np.isfinite(e) & (np.arange(t.shape[0]) >= start)) for e in residuals]
        windows = np.asarray(ATTRIBUTION_WINDOWS_S)
        last = int(np.searchsorted(t, t[first] + self.sensor_hold_s, side="right"))
        d1 = d2 = llr = 0.0
        for k in range(first, min(last, t.shape[0])):
            length = (k - start + 1) * dt
            if length < windows[0] or min(counts[0][k], counts[1][k]) < 0.5 * length / dt:
                continue
            d1 = sums[0][k] / counts[0][k] - bases[0]
            d2 = sums[1][k] / counts[1][k] - bases[1]
            sigma = float(np.interp(length, windows, spreads))
            llr = (d1 * d1 - d2 * d2) / (2.0 * sigma * sigma)
            if abs(llr) >= self.attribution_llr:
                sensor = axis if llr > 0 else axis + "_imu2"
                other = axis + "_imu2" if llr > 0 else axis
                words = (
                    f"the two {axis} gyros disagree; against the attitude's kinematics {sensor} moved "
                    f"{(d1 if llr > 0 else d2):+.2f} deg/s and {other} {(d2 if llr > 0 else d1):+.2f} deg/s "
                    f"over {length:.1f} s (spread {sigma:.2f}): {sensor} failed (log-likelihood ratio "
                    f"{abs(llr):.1f})"
                )
                return sensor, float(t[k]), words
        words = (
            f"the two {axis} gyros disagree, but the attitude's kinematics do not say which: shifts "
            f"{d1:+.2f} ({axis}) and {d2:+.2f} deg/s ({axis}_imu2), log-likelihood ratio {llr:+.1f} "
            f"within +-{self.attribution_llr:g} after {self.sensor_hold_s:g} s"
        )
        return UNDETERMINED, float(t[min(last, t.shape[0]) - 1]), words

    # -- the file ------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The monitor file's content (JSON-ready; every float round-trips exactly)."""
        from aerofdi._version import package_version

        if not self.is_fitted:
            raise ConfigurationError("monitor: not fitted (call fit() first)")
        return {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "aerofdi_version": package_version(),
            "dt": self.dt,
            "settings": self.settings(),
            "responses": [f.to_dict() for f in self.responses],
            "reconstructions": [f.to_dict() for f in self.reconstructions],
            "sensors": [f.to_dict() for f in self.sensors],
            "thresholds": {name: th.to_dict() for name, th in self.thresholds.items()},
            "patterns": {
                sensor: [{"fired": sorted(fired), "count": int(count)} for fired, count in counts.items()]
                for sensor, counts in self.patterns.items()
            },
            "attribution": {axis: [float(v) for v in values] for axis, values in self.attribution.items()},
            "regime": {name: [float(v) for v in bounds] for name, bounds in self.regime.items()},
            "left_out": dict(self.left_out),
            "training": copy.deepcopy(self.training),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> HealthMonitor:
        """Inverse of :meth:`to_dict` (checked for consistency)."""
        if not isinstance(data, Mapping) or data.get("format") != FORMAT_NAME:
            raise InputValueError("data: not an aerofdi health monitor")
        settings = dict(data["settings"])
        statistic = StatisticSettings.from_dict(settings.pop("statistic"))
        sensor_statistic = StatisticSettings.from_dict(settings.pop("sensor_statistic"))
        responses = [FittedResponse.from_dict(d) for d in data["responses"]]
        reconstructions = [FittedReconstruction.from_dict(d) for d in data["reconstructions"]]
        sensors = [FittedSensor.from_dict(d) for d in data["sensors"]]
        monitor = cls(
            [f.check for f in responses],
            [f.check for f in reconstructions],
            [f.check for f in sensors],
            statistic=statistic,
            sensor_statistic=sensor_statistic,
            **settings,
        )
        monitor.responses, monitor.reconstructions, monitor.sensors = responses, reconstructions, sensors
        monitor.dt = as_positive_float("dt", data["dt"])
        thresholds = data["thresholds"]
        names = [f.check.name for f in monitor._fitted_checks()]
        if not isinstance(thresholds, Mapping) or set(thresholds) != set(names):
            raise InputValueError("thresholds: expected one per fitted check")
        monitor.thresholds = {name: Threshold.from_dict(thresholds[name]) for name in names}
        sensor_names = {f.check.name for f in sensors}
        patterns: dict[str, dict[frozenset[str], int]] = {}
        for sensor, entries in dict(data.get("patterns", {})).items():
            counts: dict[frozenset[str], int] = {}
            for entry in entries:
                fired = frozenset(str(n) for n in entry["fired"])
                if not fired <= sensor_names:
                    raise InputValueError(f"patterns: {sensor!r} names residuals the monitor does not have")
                counts[fired] = as_int("count", entry["count"], minimum=1)
            patterns[str(sensor)] = counts
        monitor.patterns = patterns
        attribution = dict(data.get("attribution", {}))
        for axis, values in attribution.items():
            if axis not in ("p", "q", "r") or len(values) != len(ATTRIBUTION_WINDOWS_S):
                raise InputValueError(
                    f"attribution: expected {len(ATTRIBUTION_WINDOWS_S)} spreads per gyro axis (p, q, r)"
                )
        monitor.attribution = {
            str(axis): [as_positive_float("attribution", v) for v in values]
            for axis, values in attribution.items()
        }
        regime: dict[str, list[float]] = {}
        for name, bounds in dict(data.get("regime", {})).items():
            valid = len(bounds) == 2 and float(bounds[0]) <= float(bounds[1])
            if name not in monitor.regime_variables or not valid:
                raise InputValueError(
                    f"regime: expected [low, high] for each of {', '.join(monitor.regime_variables)}, got "
                    f"{name!r}"
                )
            regime[str(name)] = [float(bounds[0]), float(bounds[1])]
        monitor.regime = regime  # a file without it (written before the regime gate): no gate
        monitor.left_out = {str(k): str(v) for k, v in dict(data.get("left_out", {})).items()}
        monitor.training = copy.deepcopy(dict(data.get("training", {})))
        return monitor

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the monitor file (versioned JSON, format ``aerofdi.health_monitor``, atomically)."""
        write_model_file(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> HealthMonitor:
        """Read a monitor file written by :meth:`save` (:class:`aerofdi.errors.ModelFileError` otherwise)."""
        return read_model_file(
            path,
            format_name=FORMAT_NAME,
            format_version=FORMAT_VERSION,
            kind="health monitor",
            build=cls.from_dict,
        )
