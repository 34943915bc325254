"""The checks of the health monitor: response models of the aircraft, their residuals and statistics.

:class:`aerofdi.monitoring.health_monitor.HealthMonitor` watches an aircraft with three kinds of check, all
identified on the user's own healthy flights:

* **response checks** (:class:`ResponseCheck`): a linear least-squares model that predicts one measured
  response (``ax``, ``ay``, ``p``, ``q`` ...) from other measurements and, where the check says so, from
  the autopilot's commands; the residual is the measured value minus the prediction. They are the
  *commanded-versus-measured* models of Keipour, Mousaei & Scherer (ICRA 2019), written as fixed
  regressions of physically chosen terms (the thrust check reads no command at all, so a new trajectory
  command cannot raise it);
* **reconstruction checks** (:class:`ReconstructionCheck`): paper 2's l-delay input reconstruction
  (Fu et al., eq. 21) with Markov parameters identified from data -- an ARX model from one command to the
  responses it drives, its impulse response (the Markov parameters, eq. 3), the ERA estimate
  :math:`L_r` of the observability matrix (eqs. 29-33) -- comparing the command with the command
  reconstructed from the aircraft's response (Table 3: a surface that does not do what it is commanded
  makes them differ);
* **sensor checks** (the isolation bank of :mod:`aerofdi.monitoring.isolation_monitor`: paper 1's
  transmissibility between two gyro triads and the kinematic residuals), in the monitor module.

Every residual is divided by its healthy standard deviation and turned into a **statistic** by
:func:`change_statistic`: the mean of the residual over the previous ``mean_window_s`` seconds (ending
``gap_s`` before the sample) is removed -- a flight's own slow offsets (an accelerometer bias, a
throttle setting) vanish -- and the largest standardized windowed mean over ``windows_s`` (a matched
filter for a step of unknown onset, Basseville & Nikiforov 1993, eq. 2.4.40, with white noise) is the
statistic. ``sign = -1`` keeps only decreases (an engine can only lose thrust), ``+1`` only increases,
``0`` both. With ``adaptive`` the windowed mean is divided by the residual's own spread over the same
trailing window (floored at ``floor``): a flight that manoeuvres hard raises its own bar. The standardized
residual is first clipped to ``+-clip`` (a winsorized test): on real logs single samples go wrong (one IMU
a message ahead of the other in a fast roll gives 20-35 deg/s for one sample), and a fault is a
persistent change, which the windows accumulate whatever the clipping.

Residuals are standardized by a robust spread, :math:`1.4826\\,\\mathrm{MAD}` of the healthy residual
(:func:`robust_sigma`), which such outliers do not inflate.

Terms
-----
A regressor term is a column name, optionally with a lag in seconds after ``@`` (``"ay@0.5"``: ``ay``
0.5 s earlier), or a derived signal: ``abs_phi`` (:math:`|\\phi|`), ``roll_error`` (``phi_cmd - phi``),
``pitch_error`` (``theta_cmd - theta``), ``heading_error`` (``psi_cmd - psi``), ``bank_load``
(:math:`1/\\cos\\phi - 1`: the extra lift a banked turn needs, for which ArduPlane's TECS adds throttle and
its pitch loop adds pitch rate), ``turn_pitch_rate`` (:func:`turn_pitch_rate`: the pitch rate
:math:`(g/V)\\tan\\phi\\sin\\phi\\cos\\theta` of a level turn, which ArduPlane's pitch loop feeds
forward and the pitch check reads), ``tecs_speed_error`` (``vt_kt_cmd - vt_kt``, 0 on a flight that logs no
airspeed: ArduPlane's TECS throttles on the airspeed error only when it has an airspeed sensor; without
one its throttle follows the pitch demand, ``theta_cmd``) -- :data:`DERIVED` lists them. Lags are converted
with the record's sample step, so the same check runs on 10-Hz ALFA flights and 100-Hz simulated ones.

The engine check (``engine_thrust``) is a model of the throttle the autopilot calls for -- pitch demand,
bank, airspeed error -- and of the specific force ``ax`` that throttle gives: a healthy throttle cut (an
overspeed, a roll-out, a pitch-down) is predicted, an engine that stops is not. The commands enter as
regressors only: the alarm is ``ax`` (the response) falling short of the model, so an emergency
trajectory, which commands a descent and less throttle, lowers the prediction rather than raising an
alarm.

Leaks
-----
A column that is recorded after a fault acts on it (servo outputs, a throttle echo, the fault flags)
leaks the ground truth (issue 14). :func:`leak_columns` lists a record's: those named in
``metadata["ground_truth_leak_columns"]`` (the ALFA reader's list) and any column whose name says it is a
servo output, a throttle echo, a fault flag or a simulator's true value (``pwm_*``, ``*servo*``,
``throttle_hud``, ``*failure*``, ``*fault*``, ``*_true``). :func:`refuse_leaks` raises
:class:`aerofdi.errors.GroundTruthLeakError` when a check would
read one.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerofdi._validate import as_int, as_positive_float
from aerofdi.errors import ConfigurationError, GroundTruthLeakError, InsufficientDataError

__all__ = [
    "COMPONENTS",
    "DEFAULT_RECONSTRUCTION_CHECKS",
    "DEFAULT_RESPONSE_CHECKS",
    "DERIVED",
    "FRESH",
    "FittedReconstruction",
    "FittedResponse",
    "ReconstructionCheck",
    "ResponseCheck",
    "StatisticSettings",
    "change_statistic",
    "fresh",
    "leak_columns",
    "least_squares",
    "refuse_leaks",
    "robust_sigma",
    "term_columns",
]

#: The actuator components a decision can name (besides a sensor column and "undetermined").
COMPONENTS = ("engine", "aileron", "rudder", "elevator")

#: Derived signals a term may name: name -> (columns read, description).
DERIVED: dict[str, tuple[tuple[str, ...], str]] = {
    "abs_phi": (("phi",), "|phi|"),
    "roll_error": (("phi_cmd", "phi"), "phi_cmd - phi"),
    "pitch_error": (("theta_cmd", "theta"), "theta_cmd - theta"),
    "heading_error": (("psi_cmd", "psi"), "psi_cmd - psi"),
    "speed_error": (("vt_kt_cmd", "vt_kt"), "vt_kt_cmd - vt_kt"),
    "h_dev": (("h",), "h minus its mean over the previous 30 s"),
    "bank_load": (("phi",), "1/cos(phi) - 1: the extra lift, drag and throttle a banked turn needs"),
    "turn_pitch_rate": (
        ("phi", "theta", "vg_kt"),
        "(g / V) tan(phi) sin(phi) cos(theta), deg/s: the pitch rate a level banked turn needs at speed V "
        "(airspeed vt_kt where logged, else the ground speed vg_kt), which ArduPlane's pitch loop feeds "
        "forward",
    ),
    "tecs_speed_error": (
        ("vt_kt_cmd",),
        "vt_kt_cmd - vt_kt; 0 on a flight that logs no airspeed (an autopilot without airspeed does not "
        "throttle on a speed error)",
    ),
}
_H_DEV_WINDOW_S = 30.0
_COMMAND = re.compile(r"_cmd$")
_LEAK_NAME = re.compile(r"(^pwm_|servo|^throttle_hud$|failure|fault|^rc_out|rcout|_true$)", re.IGNORECASE)


def leak_columns(record: Any) -> set[str]:
    """The columns of ``record`` that leak the ground truth (module notes)."""
    names = [str(c) for c in getattr(record, "columns", record if isinstance(record, Mapping) else ())]
    attrs = getattr(record, "attrs", {}) or {}
    metadata = attrs.get("aerofdi", {}) if isinstance(attrs, Mapping) else {}
    listed = metadata.get("ground_truth_leak_columns", []) if isinstance(metadata, Mapping) else []
    out = {str(name) for name in listed} if isinstance(listed, list | tuple) else set()
    out.update(name for name in names if _LEAK_NAME.search(name))
    return out


def refuse_leaks(columns: Sequence[str], leaks: set[str], what: str) -> None:
    """Raise :class:`GroundTruthLeakError` when ``columns`` holds a column of ``leaks``."""
    bad = sorted(set(columns) & leaks)
    if bad:
        raise GroundTruthLeakError(
            f"{what}: reads {', '.join(bad)}, recorded after a fault acts on it (servo outputs, throttle "
            "echoes and fault flags leak the ground truth, issue 14); a health monitor must not use it"
        )


def robust_sigma(values: np.ndarray) -> float:
    """:math:`1.4826\\,\\mathrm{median}|x - \\mathrm{median}(x)|` of the finite values (the std for Gaussian
    data, unmoved by a few outliers); the plain std if the MAD is zero."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan")
    mad = float(np.median(np.abs(x - np.median(x))))
    return 1.4826 * mad if mad > 0 else float(np.std(x))


#: Prefix of the "fresh" copy of a column in a column mapping: the same values with repeated messages
#: missing (the health monitor's data preparation). A check's *target* -- the sample it judges -- reads
#: the fresh copy; its regressors read the held values (a repeated message is then a 0.1-s-old value).
FRESH = "fresh:"


def fresh(columns: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    """The fresh copy of ``name`` if the mapping has one, else the column itself."""
    return columns.get(FRESH + name, columns[name])


def least_squares(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares coefficients of ``y ~ x`` by the normal equations of the column-scaled regressors
    (a fraction of the cost of an SVD for these tall, well-conditioned problems; SVD if singular)."""
    scale = np.sqrt(np.mean(x * x, axis=0))
    scale[scale == 0] = 1.0
    xs = x / scale
    gram = xs.T @ xs
    try:
        solution = np.linalg.solve(
            gram + 1e-10 * np.trace(gram) / gram.shape[0] * np.eye(gram.shape[0]), xs.T @ y
        )
    except np.linalg.LinAlgError:
        solution, *_ = np.linalg.lstsq(xs, y, rcond=None)
    return (solution.T / scale).T


def _parse_term(term: str) -> tuple[str, float]:
    name, _, lag = term.partition("@")
    if not name:
        raise ConfigurationError(f"terms: empty term {term!r}")
    if not lag:
        return name, 0.0
    try:
        seconds = float(lag)
    except ValueError:
        raise ConfigurationError(f"terms: the lag of {term!r} is not a number of seconds") from None
    if not math.isfinite(seconds) or seconds < 0:
        raise ConfigurationError(f"terms: the lag of {term!r} must be >= 0 s")
    return name, seconds


def term_columns(term: str) -> tuple[str, ...]:
    """The record columns a term reads."""
    name, _ = _parse_term(term)
    return DERIVED[name][0] if name in DERIVED else (name,)


def _lagged(x: np.ndarray, samples: int) -> np.ndarray:
    if samples == 0:
        return x
    out = np.full(x.shape[0], np.nan)
    if samples < x.shape[0]:
        out[samples:] = x[:-samples]
    return out


def _trailing_mean(x: np.ndarray, width: int) -> np.ndarray:
    finite = np.isfinite(x)
    sums = np.concatenate(([0.0], np.cumsum(np.where(finite, x, 0.0))))
    counts = np.concatenate(([0.0], np.cumsum(finite, dtype=float)))
    k = np.arange(1, x.shape[0] + 1)
    low = np.maximum(k - width, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (sums[k] - sums[low]) / (counts[k] - counts[low])


def _signal(columns: Mapping[str, np.ndarray], name: str, dt: float) -> np.ndarray:
    if name == "h_dev":
        h = columns["h"]
        return h - _trailing_mean(h, max(1, round(_H_DEV_WINDOW_S / dt)))
    if name == "speed_error":
        return columns["vt_kt_cmd"] - columns["vt_kt"]
    if name == "tecs_speed_error":
        airspeed = columns.get("vt_kt")
        if airspeed is None or not np.isfinite(airspeed).any():
            return np.where(np.isfinite(columns["vt_kt_cmd"]), 0.0, np.nan)
        return columns["vt_kt_cmd"] - airspeed
    if name == "turn_pitch_rate":
        return turn_pitch_rate(columns)
    if name == "abs_phi":
        return np.abs(columns["phi"])
    if name == "bank_load":
        return 1.0 / np.cos(np.radians(np.clip(columns["phi"], -80.0, 80.0))) - 1.0
    if name == "roll_error":
        return columns["phi_cmd"] - columns["phi"]
    if name == "pitch_error":
        return columns["theta_cmd"] - columns["theta"]
    if name == "heading_error":
        return columns["psi_cmd"] - columns["psi"]
    return columns[name]


#: Standard gravity (ft/s^2) and knots to ft/s.
_G_FT_S2, _KT_FT_S = 32.174, 1.6878099
#: The speed below which the turn pitch rate is not extrapolated (kt): ArduPlane floors its airspeed too.
TURN_MIN_SPEED_KT = 15.0


def turn_pitch_rate(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    r"""The pitch rate (deg/s) of a level turn at the flight's bank, pitch attitude and speed.

    In a coordinated level turn the heading rate is :math:`\dot\psi = g \tan\phi / V`, of which the body
    axes see :math:`q = \dot\psi \sin\phi \cos\theta` (the Euler-angle kinematics of
    :mod:`aerofdi.identification.kinematics` with :math:`\dot\theta = 0`); ArduPlane's pitch controller
    feeds this rate forward (its roll-coordination offset, scaled by the ``PTCH2SRV_RLL`` gain, with the
    airspeed floored at its minimum), so a steep turn at low speed pulls a pitch rate that the pitch error
    alone does not explain. ``V`` is the airspeed ``vt_kt`` where it is
    logged (finite), else the ground speed ``vg_kt``; it is floored at :data:`TURN_MIN_SPEED_KT` and the
    bank clipped to +-80 deg. NaN where the attitude or both speeds are missing.
    """
    speed = columns["vg_kt"]
    airspeed = columns.get("vt_kt")
    if airspeed is not None:
        speed = np.where(np.isfinite(airspeed), airspeed, speed)
    v = np.maximum(speed, TURN_MIN_SPEED_KT) * _KT_FT_S
    phi = np.radians(np.clip(columns["phi"], -80.0, 80.0))
    theta = np.radians(columns["theta"])
    return np.degrees(_G_FT_S2 / v * np.tan(phi) * np.sin(phi) * np.cos(theta))


def _term(columns: Mapping[str, np.ndarray], term: str, dt: float) -> np.ndarray:
    name, seconds = _parse_term(term)
    return _lagged(_signal(columns, name, dt), round(seconds / dt))


@dataclass(frozen=True)
class ResponseCheck:
    """A response model: ``target`` predicted by least squares from ``terms`` (module notes).

    Parameters
    ----------
    name : str
        The check's name (``"engine_thrust"``).
    component : str
        The component a failure of which it reveals (:data:`COMPONENTS`).
    target : str
        The measured column predicted.
    terms : sequence of str
        Regressor terms (module notes); an intercept is always added.
    sign : {-1, 0, 1}
        Which changes of the residual count (``-1``: the target falls below the model).
    description : str
        What a large residual means, in plain words ("ax below what the attitude and load factor imply:
        thrust lost").
    """

    name: str
    component: str
    target: str
    terms: tuple[str, ...]
    sign: int = 0
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigurationError(f"name: expected a check name, got {self.name!r}")
        if self.component not in COMPONENTS:
            raise ConfigurationError(
                f"component: expected one of {', '.join(COMPONENTS)}, got {self.component!r}"
            )
        terms = (self.terms,) if isinstance(self.terms, str) else tuple(self.terms)
        if not terms:
            raise ConfigurationError(f"terms: the check {self.name!r} needs regressors")
        for term in terms:
            _parse_term(term)
        if any(self.target in term_columns(t) and _parse_term(t)[1] == 0 for t in terms):
            raise ConfigurationError(f"terms: {self.name!r} predicts {self.target} from itself")
        object.__setattr__(self, "terms", terms)
        if self.sign not in (-1, 0, 1):
            raise ConfigurationError(f"sign: expected -1, 0 or 1, got {self.sign!r}")

    @property
    def columns(self) -> tuple[str, ...]:
        """Every record column the check reads (target first)."""
        seen = [self.target]
        for term in self.terms:
            seen.extend(c for c in term_columns(term) if c not in seen)
        return tuple(seen)

    @property
    def uses_commands(self) -> bool:
        """Whether a command (``*_cmd``) is among the regressors."""
        return any(_COMMAND.search(c) for c in self.columns)

    def max_lag_s(self) -> float:
        """The longest lag of a term (s)."""
        return max(_parse_term(t)[1] for t in self.terms)

    def design(self, columns: Mapping[str, np.ndarray], dt: float) -> np.ndarray:
        """The regressor matrix ``(N, terms + 1)`` (intercept last); NaN rows where a term is missing."""
        n = columns[self.target].shape[0]
        return np.column_stack([_term(columns, term, dt) for term in self.terms] + [np.ones(n)])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "name": self.name,
            "component": self.component,
            "target": self.target,
            "terms": list(self.terms),
            "sign": self.sign,
            "description": self.description,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ResponseCheck:
        """Inverse of :meth:`to_dict`."""
        return cls(
            str(data["name"]),
            str(data["component"]),
            str(data["target"]),
            tuple(str(t) for t in data["terms"]),
            sign=int(data["sign"]),
            description=str(data.get("description", "")),
        )


#: The default response checks (ALFA-style records: attitude commands, IMU, NED velocity).
DEFAULT_RESPONSE_CHECKS: tuple[ResponseCheck, ...] = (
    ResponseCheck(
        "engine_thrust",
        "engine",
        "ax",
        (
            "az",
            "q",
            "theta",
            "v_d",
            "abs_phi",
            "az@0.3",
            "q@0.3",
            "theta@0.3",
            "ax@1.5",
            "az@1.5",
            "q@1.5",
            "theta@1.5",
            "theta_cmd",
            "theta_cmd@0.5",
            "theta_cmd@1",
            "theta_cmd@1.5",
            "tecs_speed_error",
            "tecs_speed_error@1",
            "tecs_speed_error@2",
            "tecs_speed_error@3",
            "theta_cmd@2",
            "theta_cmd@2.5",
            "bank_load",
            "bank_load@0.5",
            "bank_load@1",
            "bank_load@1.5",
        ),
        sign=-1,
        description=(
            "the longitudinal specific force ax fell below what its value 1.5 s earlier, the changes of "
            "load factor, pitch rate, attitude and climb rate since, and the throttle the autopilot's pitch "
            "demand, bank and airspeed error call for imply: thrust was lost"
        ),
    ),
    ResponseCheck(
        "yaw_balance",
        "rudder",
        "ay",
        ("p", "r", "phi", "p@0.2", "r@0.2"),
        sign=0,
        description=(
            "the side force ay left what the roll and yaw rates and the bank imply: a sideslip no "
            "coordinated turn makes (a rudder that does not follow its command)"
        ),
    ),
    ResponseCheck(
        "roll_response",
        "aileron",
        "p",
        (
            "roll_error",
            "roll_error@0.2",
            "roll_error@0.4",
            "roll_error@0.6",
            "p@0.5",
            "p@0.6",
            "phi_cmd",
            "phi_cmd@0.3",
        ),
        sign=0,
        description="the roll rate p did not follow the roll command as it does in healthy flight",
    ),
    ResponseCheck(
        "pitch_response",
        "elevator",
        "q",
        (
            "pitch_error",
            "pitch_error@0.2",
            "pitch_error@0.4",
            "pitch_error@0.6",
            "q@0.5",
            "q@0.6",
            "theta_cmd",
            "theta_cmd@0.3",
            "az@0.5",
            "turn_pitch_rate",
        ),
        sign=0,
        description="the pitch rate q did not follow the pitch command as it does in healthy flight",
    ),
)


@dataclass(frozen=True)
class ReconstructionCheck:
    """Paper 2's input reconstruction of one command from the responses it drives (module notes).

    Parameters
    ----------
    name, component, description : str
        As :class:`ResponseCheck`.
    command : str
        The command column reconstructed (``phi_cmd``).
    outputs : sequence of str
        The measured responses the reconstruction reads (``phi``, ``p``).
    na, nb : int
        ARX orders (output lags, input lags 1..nb: a response cannot move with the command's own
        sample).
    r, l : int
        Window and delay of the reconstruction (paper 2, eq. 21), samples.
    order : int
        ERA order (eq. 31).
    """

    name: str
    component: str
    command: str
    outputs: tuple[str, ...]
    na: int = 4
    nb: int = 6
    r: int = 20
    l: int = 8
    order: int = 4
    description: str = ""

    def __post_init__(self) -> None:
        if self.component not in COMPONENTS:
            raise ConfigurationError(
                f"component: expected one of {', '.join(COMPONENTS)}, got {self.component!r}"
            )
        outputs = (self.outputs,) if isinstance(self.outputs, str) else tuple(self.outputs)
        if not outputs or self.command in outputs:
            raise ConfigurationError(f"outputs: {self.name!r} needs responses other than its command")
        object.__setattr__(self, "outputs", outputs)
        for key, low in (("na", 0), ("nb", 1), ("r", 1), ("l", 0), ("order", 1)):
            object.__setattr__(self, key, as_int(key, getattr(self, key), minimum=low))
        if self.l > self.r:
            raise ConfigurationError(f"l: the delay {self.l} exceeds the window r = {self.r}")

    @property
    def columns(self) -> tuple[str, ...]:
        return (self.command, *self.outputs)

    @property
    def uses_commands(self) -> bool:
        return True

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "component": self.component,
            "command": self.command,
            "outputs": list(self.outputs),
            "na": self.na,
            "nb": self.nb,
            "r": self.r,
            "l": self.l,
            "order": self.order,
            "description": self.description,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ReconstructionCheck:
        return cls(
            str(data["name"]),
            str(data["component"]),
            str(data["command"]),
            tuple(str(o) for o in data["outputs"]),
            na=data["na"],
            nb=data["nb"],
            r=data["r"],
            l=data["l"],
            order=data["order"],
            description=str(data.get("description", "")),
        )


#: The default reconstruction checks: the roll and pitch commands from the attitude and rates.
DEFAULT_RECONSTRUCTION_CHECKS: tuple[ReconstructionCheck, ...] = (
    ReconstructionCheck(
        "roll_reconstruction",
        "aileron",
        "phi_cmd",
        ("phi", "p"),
        description="the roll command reconstructed from the roll response differs from the one given",
    ),
    ReconstructionCheck(
        "pitch_reconstruction",
        "elevator",
        "theta_cmd",
        ("theta", "q"),
        description="the pitch command reconstructed from the pitch response differs from the one given",
    ),
)


@dataclass
class FittedResponse:
    """A response check with its least-squares coefficients and healthy residual spread."""

    check: ResponseCheck
    coefficients: np.ndarray
    sigma: float
    samples: int

    @classmethod
    def fit(
        cls,
        check: ResponseCheck,
        blocks: Sequence[Mapping[str, np.ndarray]],
        masks: Sequence[np.ndarray],
        dt: float,
    ) -> FittedResponse:
        """Least squares over the healthy samples (``masks``) of every block."""
        xs, ys = [], []
        for columns, mask in zip(blocks, masks, strict=True):
            x = check.design(columns, dt)
            y = fresh(columns, check.target)
            ok = mask & np.isfinite(x).all(axis=1) & np.isfinite(y)
            xs.append(x[ok])
            ys.append(y[ok])
        x = np.vstack(xs)
        y = np.concatenate(ys)
        if y.size < 10 * x.shape[1]:
            raise InsufficientDataError(
                f"records: {y.size} healthy samples for the {check.name} check's {x.shape[1]} coefficients; "
                f"needs at least {10 * x.shape[1]}"
            )
        coefficients = least_squares(x, y)
        sigma = robust_sigma(y - x @ coefficients)
        if not sigma > 0:
            raise InsufficientDataError(f"records: the {check.name} check fits its data exactly (no noise)")
        return cls(check, coefficients, sigma, int(y.size))

    def residual(self, columns: Mapping[str, np.ndarray], dt: float) -> np.ndarray:
        """Measured minus predicted, in units of the healthy spread (NaN where a term is missing)."""
        x = self.check.design(columns, dt)
        return (fresh(columns, self.check.target) - x @ self.coefficients) / self.sigma

    def to_dict(self) -> dict[str, Any]:
        return {
            "check": self.check.to_dict(),
            "coefficients": [float(v) for v in self.coefficients],
            "sigma": self.sigma,
            "samples": self.samples,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FittedResponse:
        check = ResponseCheck.from_dict(data["check"])
        coefficients = np.asarray(data["coefficients"], dtype=float)
        if coefficients.shape != (len(check.terms) + 1,):
            raise ConfigurationError(f"coefficients: {check.name} needs {len(check.terms) + 1} values")
        return cls(check, coefficients, as_positive_float("sigma", data["sigma"]), int(data["samples"]))


def _arx_markov(
    blocks: Sequence[np.ndarray], masks: Sequence[np.ndarray], na: int, nb: int, count: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ARX ``y_k = sum_i A_i y_{k-i} + sum_j B_j u_{k-j} + c`` by least squares; its Markov parameters.

    ``blocks[i]`` holds the command in column 0 and the outputs after it. Returns ``(H, y_offset,
    u_offset)``: ``H`` of shape ``(count, p, 1)`` (the impulse response, eq. 3 of paper 2) and the
    operating point about which the linear model holds.
    """
    xs, ys = [], []
    for block, mask in zip(blocks, masks, strict=True):
        u, y = block[:, :1], block[:, 1:]
        columns = [_lagged(y[:, j], i) for i in range(1, na + 1) for j in range(y.shape[1])]
        columns += [_lagged(u[:, 0], i) for i in range(1, nb + 1)]
        x = np.column_stack([*columns, np.ones(block.shape[0])])
        ok = mask & np.isfinite(x).all(axis=1) & np.isfinite(y).all(axis=1)
        xs.append(x[ok])
        ys.append(y[ok])
    x = np.vstack(xs)
    y = np.vstack(ys)
    if y.shape[0] < 10 * x.shape[1]:
        raise InsufficientDataError(f"records: {y.shape[0]} healthy samples for an ARX of {x.shape[1]} terms")
    theta = least_squares(x, y)
    p = y.shape[1]
    a = theta[: na * p].reshape(na, p, p).transpose(0, 2, 1)
    b = theta[na * p : na * p + nb].reshape(nb, 1, p).transpose(0, 2, 1)
    c = theta[-1]
    h = np.zeros((count, p, 1))
    for k in range(1, count):
        acc = b[k - 1].copy() if k <= nb else np.zeros((p, 1))
        for i in range(1, min(na, k) + 1):
            acc += a[i - 1] @ h[k - i]
        h[k] = acc
    # operating point: y* = (I - sum A)^-1 (sum B u* + c) with u* the mean command
    u_mean = float(np.mean(np.concatenate([blk[m, 0] for blk, m in zip(blocks, masks, strict=True)])))
    gain = np.eye(p) - a.sum(axis=0) if na else np.eye(p)
    y_offset = np.linalg.solve(gain, b.sum(axis=0)[:, 0] * u_mean + c)
    return h, y_offset, np.array([u_mean])


@dataclass
class FittedReconstruction:
    """A reconstruction check: Markov parameters, the reconstructor and the healthy discrepancy spread."""

    check: ReconstructionCheck
    markov: np.ndarray
    y_offset: np.ndarray
    u_offset: np.ndarray
    sigma: float
    samples: int
    _reconstructor: Any = field(default=None, repr=False)

    @property
    def reconstructor(self) -> Any:
        """The :class:`aerofdi.InputReconstructor` (built from the Markov parameters on first use)."""
        if self._reconstructor is None:
            import warnings

            from aerofdi.diagnosis.reconstruction import InputReconstructor
            from aerofdi.errors import IllConditionedWarning, UnitCircleZeroWarning

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UnitCircleZeroWarning)
                warnings.simplefilter("ignore", IllConditionedWarning)
                self._reconstructor = InputReconstructor.from_markov(
                    self.markov, r=self.check.r, l=self.check.l, order=self.check.order
                )
        return self._reconstructor

    @classmethod
    def fit(
        cls,
        check: ReconstructionCheck,
        blocks: Sequence[Mapping[str, np.ndarray]],
        masks: Sequence[np.ndarray],
        dt: float,
    ) -> FittedReconstruction:
        arrays = [np.column_stack([b[c] for c in check.columns]) for b in blocks]
        count = check.r + 40
        h, y_offset, u_offset = _arx_markov(arrays, masks, check.na, check.nb, count)
        fitted = cls(check, h, y_offset, u_offset, 1.0, 0)
        discrepancies = [fitted._discrepancy(a) for a in arrays]
        pooled = np.concatenate([d[m] for d, m in zip(discrepancies, masks, strict=True)])
        pooled = pooled[np.isfinite(pooled)]
        if pooled.size < 100:
            raise InsufficientDataError(f"records: too few healthy samples for the {check.name} check")
        fitted.sigma = robust_sigma(pooled)
        fitted.samples = int(pooled.size)
        return fitted

    def _discrepancy(self, block: np.ndarray) -> np.ndarray:
        """Command minus reconstructed command, aligned causally (row ``k`` uses data up to ``k``)."""
        rec = self.reconstructor
        u = block[:, 0] - self.u_offset[0]
        y = block[:, 1:] - self.y_offset
        n = block.shape[0]
        out = np.full(n, np.nan)
        if n < rec.r + 1:
            return out
        finite = np.isfinite(y).all(axis=1)
        estimate = rec.reconstruct(np.where(finite[:, None], y, 0.0))[:, 0]
        # a window touching a missing sample gives no estimate
        bad = np.convolve((~finite).astype(float), np.ones(rec.r + 1), mode="full")[:n]
        delay = rec.delay()
        shifted = np.full(n, np.nan)
        shifted[delay:] = (u - estimate)[: n - delay]
        bad_shift = np.zeros(n, dtype=bool)
        bad_shift[:] = bad > 0
        out = np.where(bad_shift, np.nan, shifted)
        return out

    def residual(self, columns: Mapping[str, np.ndarray], dt: float) -> np.ndarray:
        block = np.column_stack([columns[c] for c in self.check.columns])
        return self._discrepancy(block) / self.sigma

    def to_dict(self) -> dict[str, Any]:
        return {
            "check": self.check.to_dict(),
            "markov": self.markov.tolist(),
            "y_offset": [float(v) for v in self.y_offset],
            "u_offset": [float(v) for v in self.u_offset],
            "sigma": self.sigma,
            "samples": self.samples,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FittedReconstruction:
        check = ReconstructionCheck.from_dict(data["check"])
        markov = np.asarray(data["markov"], dtype=float)
        if markov.ndim != 3 or markov.shape[1:] != (len(check.outputs), 1):
            raise ConfigurationError(f"markov: {check.name} needs (count, {len(check.outputs)}, 1) values")
        return cls(
            check,
            markov,
            np.asarray(data["y_offset"], dtype=float),
            np.asarray(data["u_offset"], dtype=float),
            as_positive_float("sigma", data["sigma"]),
            int(data["samples"]),
        )


@dataclass(frozen=True)
class StatisticSettings:
    """Settings of :func:`change_statistic` (seconds)."""

    mean_window_s: float = 20.0
    gap_s: float = 1.0
    windows_s: tuple[float, ...] = (0.1, 0.3, 0.5, 1.0)
    adaptive: bool = True
    floor: float = 0.7
    clip: float | None = None

    def __post_init__(self) -> None:
        as_positive_float("mean_window_s", self.mean_window_s)
        as_positive_float("gap_s", self.gap_s, allow_zero=True)
        windows = tuple(as_positive_float("windows_s", w) for w in self.windows_s)
        if not windows:
            raise ConfigurationError("windows_s: needs at least one window")
        object.__setattr__(self, "windows_s", windows)
        as_positive_float("floor", self.floor)
        if self.clip is not None:
            object.__setattr__(self, "clip", as_positive_float("clip", self.clip))

    def with_windows(self, windows_s: Sequence[float] | None) -> StatisticSettings:
        """The same settings with other matched-filter windows (``None``: unchanged)."""
        if windows_s is None:
            return self
        return StatisticSettings(
            self.mean_window_s, self.gap_s, tuple(windows_s), self.adaptive, self.floor, self.clip
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "mean_window_s": self.mean_window_s,
            "gap_s": self.gap_s,
            "windows_s": list(self.windows_s),
            "adaptive": self.adaptive,
            "floor": self.floor,
            "clip": self.clip,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StatisticSettings:
        return cls(
            float(data["mean_window_s"]),
            float(data["gap_s"]),
            tuple(float(w) for w in data["windows_s"]),
            bool(data["adaptive"]),
            float(data["floor"]),
            None if data.get("clip") is None else float(data["clip"]),
        )


def _trailing_median(e: np.ndarray, width: int, gap: int, every: int = 10) -> np.ndarray:
    """Median of the finite ``e`` over ``[k - gap - width, k - gap)``, evaluated every ``every`` samples and
    held until the next evaluation (causal); NaN with fewer than a quarter of the window finite."""
    n = e.shape[0]
    out = np.full(n, np.nan)
    for k in range(0, n, every):
        stop = max(k - gap, 0)
        block = e[max(stop - width, 0) : stop]
        block = block[np.isfinite(block)]
        if block.size >= width / 4:
            out[k : k + every] = np.median(block)
    return out


def change_statistic(e: np.ndarray, dt: float, sign: int, settings: StatisticSettings) -> np.ndarray:
    """The change statistic of a standardized residual (module notes); NaN where undefined.

    At sample ``k``: :math:`z_j = e_j - \\bar e` with :math:`\\bar e` (and, with ``adaptive``, the spread
    :math:`s`) over ``[k - gap - W, k - gap)``; the statistic is :math:`\\max_w \\sqrt{w}\\,
    \\mathrm{mean}(z_{k-w+1..k}) / s`, signed by ``sign`` (absolute value for ``0``). It needs half the
    trailing window finite, a finite residual at ``k`` and half of each matched window finite (a missing
    sample -- a gap, a repeated message -- shortens the window it falls in; the mean is over the finite
    samples and scaled by the square root of their count).
    """
    e = np.asarray(e, dtype=float)
    n = e.shape[0]
    width = max(1, round(settings.mean_window_s / dt))
    gap = round(settings.gap_s / dt)
    if settings.clip is not None:
        # clipped about the flight's own level (the trailing median), not about zero: two IMUs that differ
        # by a constant 3 spreads on this flight would otherwise see a fault towards that side clipped away
        level = _trailing_median(e, width, gap)
        level = np.where(np.isfinite(level), level, 0.0)
        e = level + np.clip(e - level, -settings.clip, settings.clip)
    finite = np.isfinite(e)
    values = np.where(finite, e, 0.0)
    sums = np.concatenate(([0.0], np.cumsum(values)))
    squares = np.concatenate(([0.0], np.cumsum(values * values)))
    counts = np.concatenate(([0.0], np.cumsum(finite, dtype=float)))
    k = np.arange(n)
    end = np.maximum(k - gap, 0)
    start = np.maximum(end - width, 0)
    count = counts[end] - counts[start]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (sums[end] - sums[start]) / count
        spread = np.sqrt(np.maximum((squares[end] - squares[start]) / count - mean * mean, 0.0))
    defined = count >= width / 4
    scale = np.maximum(spread, settings.floor) if settings.adaptive else np.ones(n)
    best = np.full(n, -np.inf)
    for window_s in settings.windows_s:
        w = max(1, round(window_s / dt))
        low = np.maximum(k - w + 1, 0)
        held = counts[k + 1] - counts[low]
        with np.errstate(invalid="ignore", divide="ignore"):
            windowed = ((sums[k + 1] - sums[low]) / held - mean) * np.sqrt(held) / scale
        value = sign * windowed if sign else np.abs(windowed)
        usable = (held >= max(1.0, w / 2)) & finite & defined & np.isfinite(value)
        best = np.where(usable, np.maximum(best, value), best)
    best[~np.isfinite(best)] = np.nan
    return best
