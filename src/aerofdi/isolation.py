"""Fault isolation with a bank of structured transmissibility residuals: which sensor failed.

Paper 1 detects that *some* sensor of its residual ``r - T(p, q, beta)`` failed but "does not identify
which sensor has failed" (Section V). A residual of eq. (21), :math:`e = y_o - \\mathcal T(q) y_i`, is
moved by a fault on its pseudo-output (with gain 1) and on any of its pseudo-inputs (through
:math:`\\mathcal T`), and by nothing else: its **support** is the set of measured sensors it reads
(derived pseudo-sensors count as the sensors they are computed from, e.g. ``p_kin`` as ``phi theta psi``).
A **bank** of residuals with different supports gives every sensor a **signature**, the set of residuals
whose support holds it (Gertler, *Fault Detection and Diagnosis in Engineering Systems*, 1998, Ch. 8,
"structured residuals"): a fault on sensor ``j`` can only fire residuals of its signature. Two sensors
with the same signature cannot be told apart by the bank (:meth:`ResidualBank.isolable_groups`).

The default bank (:data:`DEFAULT_BANK`) predicts each monitored sensor from sensors *outside* the
monitored set, so that a fault on one of them moves one residual only:

* ``p``, ``q``, ``r`` from their kinematic pseudo-sensors ``p_kin q_kin r_kin`` (Euler-angle rates of
  :mod:`aerofdi.kinematics`). That transmissibility is known exactly — the identity — so it is not
  identified: the residual is the low-passed difference (``kind="kinematic"``). It holds whatever drives
  the aircraft (surfaces, gusts), in turbulence too, and carries no model error; least squares would
  instead return the noise-shrunk operator of the errors-in-variables problem (:mod:`aerofdi.eiv`);
* ``beta`` from the kinematic rates, ``ay``, ``phi``, ``theta`` and ``vt_kt`` (the side-force equation)
  and ``alpha`` from the kinematic rates, ``az``, ``ax``, ``phi``, ``theta``, ``vt_kt`` and ``h_rate`` (the
  normal-force equation and the flight path), both identified FIR transmissibilities: air-relative
  angles, whose gust component no inertial sensor sees, so these residuals degrade in turbulence, and
  their model error grows in large manoeuvres (``docs/isolation.md``).

Decision logic (:func:`isolate`): the first sample at which any residual's statistic exceeds its
threshold is the alarm; the residuals whose statistic exceeds ``level`` times its threshold within
``hold_s`` seconds of it form the **fired set** :math:`F`. The decision names sensor ``j`` if ``j`` is the
only candidate sensor whose signature equals :math:`F`, and says ``"undetermined"`` otherwise (no
signature matches, or several sensors share it).

Examples
--------
>>> import aerofdi as af
>>> bank = af.ResidualBank([af.ResidualSpec("p", ("p_kin", "r_kin")), af.ResidualSpec("q", ("q_kin",))])
>>> sorted(bank.signature_of("p")), sorted(bank.signature_of("phi"))
([0], [0, 1])
>>> bank.decide({0})
'p'
>>> bank.decide({0, 1})     # phi, theta and psi all fire both residuals
'undetermined'
>>> bank.isolable_groups()["theta"]
('phi', 'theta', 'psi')
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerofdi._validate import as_float_array, as_int, as_positive_float
from aerofdi.detection import Threshold
from aerofdi.errors import (
    ConfigurationError,
    InputValueError,
    InsufficientDataError,
    ShapeError,
    UnknownSignalError,
)
from aerofdi.kinematics import ATTITUDE_SIGNALS, KINEMATIC_SENSORS, RATE_SENSORS, derived_columns
from aerofdi.transmissibility import Transmissibility

__all__ = [
    "DEFAULT_BANK",
    "UNDETERMINED",
    "IsolationResult",
    "ResidualBank",
    "ResidualSpec",
    "isolate",
    "sources_of",
]

#: The decision when the fired residuals do not name one sensor.
UNDETERMINED = "undetermined"
_DERIVED = (*KINEMATIC_SENSORS, *RATE_SENSORS)
#: Difference scheme of the derived pseudo-sensors (exact for JSBSim's timing, see aerofdi.kinematics).
DIFFERENCE_METHOD = "forward"


def sources_of(name: str) -> tuple[str, ...]:
    """The measured sensors a pseudo-input is read from (a derived pseudo-sensor: its sources)."""
    if name in KINEMATIC_SENSORS:
        return ATTITUDE_SIGNALS
    if name in RATE_SENSORS:
        return (RATE_SENSORS[name],)
    return (name,)


_KINDS = ("fir", "kinematic")


@dataclass(frozen=True)
class ResidualSpec:
    """One structured residual: a pseudo-output predicted from pseudo-inputs.

    Parameters
    ----------
    output : str
        The measured sensor predicted (the residual's name).
    inputs : sequence of str
        Record columns or derived pseudo-sensors (``p_kin q_kin r_kin psi_rate h_rate``).
    r, d : int
        Causal and noncausal lags (the residual at ``k`` needs samples up to ``k + d``).
    kind : {"fir", "kinematic"}
        ``"fir"``: a noncausal FIR transmissibility identified by least squares (paper 1, eqs. 12-21).
        ``"kinematic"``: the transmissibility is known exactly — the identity from the gyro's kinematic
        pseudo-sensor (``p`` from ``p_kin``, :mod:`aerofdi.kinematics`) — so nothing is identified and
        the residual is :math:`e = F(q)(y_o - y_i)` with :math:`F` a fixed zero-phase low-pass
        (windowed sinc of ``2 d + 1`` taps, unit DC gain, ``cutoff_hz``) that removes the
        differentiated attitude noise above the band where the aircraft moves.
    cutoff_hz : float
        Cutoff of :math:`F` for ``kind="kinematic"``.
    """

    output: str
    inputs: tuple[str, ...]
    r: int = 50
    d: int = 25
    kind: str = "fir"
    cutoff_hz: float = 2.0

    def __post_init__(self) -> None:
        if not isinstance(self.output, str) or not self.output:
            raise ConfigurationError(f"output: expected a signal name, got {self.output!r}")
        if self.output in _DERIVED:
            raise ConfigurationError(
                f"output: {self.output!r} is derived; a residual checks a measured sensor"
            )
        inputs = (self.inputs,) if isinstance(self.inputs, str) else tuple(self.inputs)
        if not inputs:
            raise ConfigurationError(f"inputs: the residual of {self.output!r} needs pseudo-inputs")
        if len(set(inputs)) != len(inputs):
            raise ConfigurationError(f"inputs: listed twice in {inputs}")
        if any(self.output in sources_of(name) for name in inputs):
            raise ConfigurationError(f"inputs: {inputs} read the pseudo-output {self.output!r} itself")
        if self.kind not in _KINDS:
            raise ConfigurationError(f"kind: expected one of {', '.join(_KINDS)}, got {self.kind!r}")
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "d", as_int("d", self.d, minimum=0))
        object.__setattr__(self, "cutoff_hz", as_positive_float("cutoff_hz", self.cutoff_hz))
        if self.kind == "kinematic":
            if inputs != (f"{self.output}_kin",) or inputs[0] not in KINEMATIC_SENSORS:
                raise ConfigurationError(
                    f"inputs: a kinematic residual of {self.output!r} reads its kinematic pseudo-sensor "
                    f"only ({self.output}_kin), got {inputs}"
                )
            object.__setattr__(self, "r", self.d)  # the prefilter is symmetric
        else:
            object.__setattr__(self, "r", as_int("r", self.r, minimum=0))

    @property
    def support(self) -> frozenset[str]:
        """The measured sensors this residual reads."""
        return frozenset((self.output, *(s for name in self.inputs for s in sources_of(name))))

    @property
    def latency(self) -> int:
        """Samples after ``k`` needed for the residual at ``k``: ``d`` (+1 for a forward difference)."""
        return self.d + (1 if any(name in _DERIVED for name in self.inputs) else 0)

    def prefilter(self, dt: float) -> np.ndarray:
        """The taps of :math:`F` (``kind="kinematic"``): ``2 d + 1`` taps, unit DC gain."""
        import scipy.signal

        taps = 2 * self.d + 1
        nyquist = 0.5 / as_positive_float("dt", dt)
        if taps == 1 or self.cutoff_hz >= nyquist:
            return np.ones(1) if taps == 1 else scipy.signal.unit_impulse(taps, "mid")
        return scipy.signal.firwin(taps, self.cutoff_hz, fs=2.0 * nyquist)


#: The default bank (module notes): p, q, r from the attitude kinematics (exact, not identified);
#: beta and alpha from the force equations (identified FIR, lags -25..300 and -25..50 at 100 Hz).
DEFAULT_BANK: tuple[ResidualSpec, ...] = (
    ResidualSpec("p", ("p_kin",), d=25, kind="kinematic"),
    ResidualSpec("q", ("q_kin",), d=25, kind="kinematic"),
    ResidualSpec("r", ("r_kin",), d=25, kind="kinematic"),
    ResidualSpec("beta", (*KINEMATIC_SENSORS, "ay", "phi", "theta", "vt_kt"), r=300, d=25),
    ResidualSpec("alpha", (*KINEMATIC_SENSORS, "az", "ax", "phi", "theta", "vt_kt", "h_rate"), r=50, d=25),
)


def _column(record: Any, name: str) -> np.ndarray:
    try:
        values = np.asarray(record[name], dtype=float)
    except (KeyError, IndexError):
        raise UnknownSignalError(f"record: has no column {name!r}") from None
    if values.ndim != 1:
        raise ShapeError(f"record: column {name!r} must be 1-D, got shape {values.shape}")
    return values


def _record_dt(record: Any) -> tuple[np.ndarray, float]:
    t = _column(record, "t")
    if t.size < 3 or not np.all(np.isfinite(t)):
        raise InsufficientDataError("record: column 't' needs at least 3 finite samples")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0 or np.max(np.abs(steps - dt)) > 1e-6 * max(dt, 1.0):
        raise InputValueError("record: 't' is not uniform and increasing")
    return t, dt


class ResidualBank:
    """A bank of structured transmissibility residuals over a record's sensors.

    Parameters
    ----------
    specs : sequence of ResidualSpec
        The residuals (default :data:`DEFAULT_BANK`).
    detrend : {"mean", None}
        Passed to every :class:`aerofdi.Transmissibility` (``"mean"``: an intercept, for pseudo-outputs
        such as ``alpha`` whose trim value the FIR's DC gain need not explain).
    regularization : {None, "ridge", "tc"}
        Passed to every :class:`aerofdi.Transmissibility`.

    Attributes
    ----------
    models : list of Transmissibility or None
        After :meth:`fit`, one per residual (``models[i]`` predicts ``specs[i].output``; ``None`` for a
        kinematic residual, which has nothing to identify).
    dt : float or None
        Sample step of the training records.
    """

    def __init__(
        self,
        specs: Sequence[ResidualSpec] = DEFAULT_BANK,
        *,
        detrend: str | None = "mean",
        regularization: str | None = None,
    ) -> None:
        specs = tuple(specs)
        if not specs:
            raise ConfigurationError("specs: a bank needs at least one residual")
        for spec in specs:
            if not isinstance(spec, ResidualSpec):
                raise ConfigurationError(f"specs: expected ResidualSpec objects, got {type(spec).__name__}")
        outputs = [spec.output for spec in specs]
        if len(set(outputs)) != len(outputs):
            raise ConfigurationError(f"specs: two residuals predict the same sensor ({outputs})")
        self.specs = specs
        self.detrend = detrend
        self.regularization = regularization
        self.models: list[Transmissibility | None] = []
        self.dt: float | None = None

    # -- structure -----------------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Residual names (their pseudo-outputs)."""
        return [spec.output for spec in self.specs]

    @property
    def sensors(self) -> list[str]:
        """Every measured sensor some residual reads, in first-use order."""
        seen: list[str] = []
        for spec in self.specs:
            for sensor in (spec.output, *(s for n in spec.inputs for s in sources_of(n))):
                if sensor not in seen:
                    seen.append(sensor)
        return seen

    @property
    def columns(self) -> list[str]:
        """Record columns and derived pseudo-sensors the bank reads."""
        seen: list[str] = []
        for spec in self.specs:
            for name in (*spec.inputs, spec.output):
                if name not in seen:
                    seen.append(name)
        return seen

    @property
    def latency(self) -> int:
        """Samples after ``k`` needed before every residual at ``k`` exists."""
        return max(spec.latency for spec in self.specs)

    def signature_matrix(self) -> np.ndarray:
        """Boolean ``(residuals, sensors)``: entry ``(i, j)`` when residual ``i`` reads sensor ``j``."""
        sensors = self.sensors
        matrix = np.zeros((len(self.specs), len(sensors)), dtype=bool)
        for i, spec in enumerate(self.specs):
            for sensor in spec.support:
                matrix[i, sensors.index(sensor)] = True
        return matrix

    def signature_of(self, sensor: str) -> frozenset[int]:
        """Indices of the residuals a fault on ``sensor`` can move."""
        if sensor not in self.sensors:
            raise UnknownSignalError(f"sensor: {sensor!r} is read by no residual of the bank")
        return frozenset(i for i, spec in enumerate(self.specs) if sensor in spec.support)

    def isolable_groups(self) -> dict[str, tuple[str, ...]]:
        """Per sensor, the sensors with its signature (itself alone when the bank isolates it)."""
        signatures = {sensor: self.signature_of(sensor) for sensor in self.sensors}
        return {
            sensor: tuple(other for other in self.sensors if signatures[other] == signature)
            for sensor, signature in signatures.items()
        }

    def candidates(self, fired: Any, among: Sequence[str] | None = None) -> tuple[str, ...]:
        """Sensors whose signature equals the fired set (``among``: the fault hypotheses, default all)."""
        indices = self._fired_indices(fired)
        pool = self.sensors if among is None else [str(s) for s in among]
        unknown = [s for s in pool if s not in self.sensors]
        if unknown:
            raise UnknownSignalError(f"among: {unknown} are read by no residual of the bank")
        return tuple(sensor for sensor in pool if self.signature_of(sensor) == indices)

    def decide(self, fired: Any, among: Sequence[str] | None = None) -> str:
        """The faulty sensor named by a fired set, or :data:`UNDETERMINED`."""
        names = self.candidates(fired, among)
        return names[0] if len(names) == 1 else UNDETERMINED

    def _fired_indices(self, fired: Any) -> frozenset[int]:
        if isinstance(fired, np.ndarray) and fired.dtype == bool:
            if fired.shape != (len(self.specs),):
                raise ShapeError(f"fired: expected {len(self.specs)} flags, got shape {fired.shape}")
            return frozenset(int(i) for i in np.flatnonzero(fired))
        indices = set()
        for item in fired:
            if isinstance(item, str):
                if item not in self.names:
                    raise UnknownSignalError(f"fired: no residual named {item!r} (have {self.names})")
                indices.add(self.names.index(item))
            else:
                indices.add(as_int("fired", item, 0, len(self.specs) - 1))
        return frozenset(indices)

    # -- data ----------------------------------------------------------------------------------------
    def signals(self, record: Any) -> dict[str, np.ndarray]:
        """The bank's columns of a record (derived pseudo-sensors computed once).

        Parameters
        ----------
        record : pandas.DataFrame or mapping
            Column ``t`` (uniform) and the measured sensors the bank reads.
        """
        _, dt = _record_dt(record)
        derived = [name for name in self.columns if name in _DERIVED]
        out = {name: _column(record, name) for name in self.columns if name not in _DERIVED}
        if derived:
            out.update(derived_columns(record, derived, dt, method=DIFFERENCE_METHOD))
        return out

    def fit(self, records: Sequence[Any], *, skip_s: float = 25.0) -> ResidualBank:
        """Identify every residual's transmissibility by least squares (eq. 19) on healthy records.

        The records' samples after the first ``skip_s`` seconds are stacked (the few rows whose lag
        window spans two records are kept: ``r + d`` of tens of thousands per record).

        Parameters
        ----------
        records : sequence of records
            Healthy training flights (neither the threshold calibration flights nor the flights that
            count false alarms).
        skip_s : float
            Start-up seconds dropped from each record (paper 1: 25 s).
        """
        records = list(records)
        if not records:
            raise InsufficientDataError("records: no training records given")
        skip = as_positive_float("skip_s", skip_s, allow_zero=True)
        blocks = []
        dt = None
        for record in records:
            _, step = _record_dt(record)
            if dt is not None and abs(step - dt) > 1e-9 * dt:
                raise InputValueError(f"records: sample steps differ ({dt:g} and {step:g} s)")
            dt = step
            first = round(skip / step)
            columns = self.signals(record)
            blocks.append({name: values[first:] for name, values in columns.items()})
        self.dt = dt
        models: list[Transmissibility | None] = []
        for spec in self.specs:
            if spec.kind == "kinematic":
                models.append(None)
                continue
            u = np.vstack([np.column_stack([b[name] for name in spec.inputs]) for b in blocks])
            y = np.concatenate([b[spec.output] for b in blocks])[:, None]
            model = Transmissibility(spec.r, spec.d, regularization=self.regularization, detrend=self.detrend)
            model.fit(u, y, input_names=list(spec.inputs), output_names=[spec.output], dt=dt)
            models.append(model)
        self.models = models
        return self

    def _fitted(self) -> list[Transmissibility | None]:
        if not self.models or self.dt is None:
            raise ConfigurationError("bank: not fitted (call fit() first)")
        return self.models

    def residuals(self, record: Any, *, signals: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """Every residual on a record: ``(N, residuals)``, NaN where a window is incomplete.

        Parameters
        ----------
        record : pandas.DataFrame or mapping
        signals : mapping, optional
            The output of :meth:`signals` for this record (saves recomputing the derived sensors).
        """
        self._fitted()
        columns = self.signals(record) if signals is None else signals
        return np.column_stack([self.residual(i, columns) for i in range(len(self.specs))])

    def residual(
        self, index: int, signals: Mapping[str, np.ndarray], rows: slice | None = None
    ) -> np.ndarray:
        """One residual from precomputed signals (:meth:`signals`), optionally on a row range.

        ``kind="fir"``: eq. (21) of paper 1 with the identified FIR; ``kind="kinematic"``:
        :math:`F(q)(y_o - y_i)`. NaN in the first ``r`` and last ``d`` rows of the range.
        """
        models = self._fitted()
        index = as_int("index", index, 0, len(self.specs) - 1)
        spec = self.specs[index]
        part = slice(None) if rows is None else rows
        y = np.asarray(signals[spec.output], dtype=float)[part]
        if spec.kind == "kinematic":
            taps = spec.prefilter(float(self.dt))  # type: ignore[arg-type]
            difference = y - np.asarray(signals[spec.inputs[0]], dtype=float)[part]
            out = np.full(y.shape[0], np.nan)
            if y.shape[0] >= taps.size:
                out[spec.d : y.shape[0] - spec.d] = np.convolve(difference, taps, mode="valid")
            return out
        u = np.column_stack([np.asarray(signals[name], dtype=float)[part] for name in spec.inputs])
        return models[index].residual(u, y[:, None])[:, 0]  # type: ignore[union-attr]

    def describe(self) -> list[dict[str, Any]]:
        """JSON-ready description of every residual (inputs, support, lags, signature)."""
        groups = self.isolable_groups()
        return [
            {
                "residual": spec.output,
                "inputs": list(spec.inputs),
                "support": sorted(spec.support),
                "kind": spec.kind,
                "lags": [-spec.d, spec.r],
                "isolates": [s for s in spec.support if groups[s] == (s,) and self.signature_of(s) == {i}],
            }
            for i, spec in enumerate(self.specs)
        ]


@dataclass(frozen=True)
class IsolationResult:
    """Outcome of :func:`isolate` on one record.

    Attributes
    ----------
    alarm_index : int or None
        First sample (at or after ``start``) at which a residual exceeded its threshold.
    fired : tuple of str
        Residuals above ``level`` times their threshold within the hold time.
    sensor : str or None
        The named faulty sensor, :data:`UNDETERMINED`, or ``None`` without an alarm.
    candidates : tuple of str
        Sensors whose signature equals the fired set.
    decision_index : int or None
        Sample at which the decision is made (alarm + hold).
    """

    alarm_index: int | None
    fired: tuple[str, ...] = ()
    sensor: str | None = None
    candidates: tuple[str, ...] = field(default_factory=tuple)
    decision_index: int | None = None


def isolate(
    statistics: Any,
    thresholds: Sequence[float | Threshold] | np.ndarray,
    bank: ResidualBank,
    *,
    dt: float,
    hold_s: float = 1.0,
    level: float = 1.0,
    start: int = 0,
    among: Sequence[str] | None = None,
) -> IsolationResult:
    """Alarm and isolation decision from per-residual statistics (module notes).

    Parameters
    ----------
    statistics : array_like, shape (N, residuals)
        One statistic per residual (e.g. :meth:`aerofdi.SequentialDetector.statistic`), NaN where
        undefined.
    thresholds : sequence
        One threshold per residual (floats or :class:`aerofdi.detection.Threshold`).
    bank : ResidualBank
        Gives the signatures.
    dt : float
        Sample step (s).
    hold_s : float
        Seconds after the alarm during which further residuals may join the fired set.
    level : float
        A residual joins the fired set above ``level`` times its threshold (``0 < level <= 1``).
    start : int
        First sample at which an alarm counts (e.g. the fault onset when measuring a detection delay).
    among : sequence of str, optional
        Fault hypotheses (default: every sensor of the bank).
    """
    values = as_float_array("statistics", statistics, finite=False)
    if values.ndim != 2 or values.shape[1] != len(bank.specs):
        raise ShapeError(f"statistics: expected shape (N, {len(bank.specs)}), got {values.shape}")
    limits = np.array([t.value if isinstance(t, Threshold) else float(t) for t in thresholds], dtype=float)
    if limits.shape != (len(bank.specs),):
        raise ShapeError(f"thresholds: expected {len(bank.specs)} values, got {limits.size}")
    step = as_positive_float("dt", dt)
    hold = round(as_positive_float("hold_s", hold_s, allow_zero=True) / step)
    ratio = as_positive_float("level", level)
    if ratio > 1.0:
        raise ConfigurationError(f"level: must be in (0, 1], got {level}")
    first = as_int("start", start, minimum=0)
    with np.errstate(invalid="ignore"):
        above = values[first:] > limits[None, :]
    hits = np.flatnonzero(above.any(axis=1))
    if hits.size == 0:
        return IsolationResult(None)
    alarm = first + int(hits[0])
    stop = min(values.shape[0], alarm + hold + 1)
    with np.errstate(invalid="ignore"):
        joined = (values[alarm:stop] > ratio * limits[None, :]).any(axis=0)
    fired = tuple(name for name, flag in zip(bank.names, joined, strict=True) if flag)
    names = bank.candidates(joined, among)
    sensor = names[0] if len(names) == 1 else UNDETERMINED
    return IsolationResult(alarm, fired, sensor, names, stop - 1)
