"""The methods applied to flight records (pandas tables): the layer under the CLI and the studies.

A flight record is a :class:`pandas.DataFrame` with a uniform time column ``t`` and one column per signal
(DESIGN.md, "Conventions"): measured signals carry the plain name (``p q r beta ...``), commands end in
``_cmd``, linkage-sensor readings in ``_link``. These functions pick and check the columns, convert
between a record and the arrays of the math core, and run fit / monitor / reconstruct / diagnose on any
record — simulated or a user's own flight.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from aerofdi._columns import column_names, signals, time_base
from aerofdi._validate import as_int, as_positive_float
from aerofdi.detection import Threshold, alarm_mask, alarm_onsets, calibrate_threshold, segment_maxima
from aerofdi.diagnosis import ENGINE_COMPONENTS, TableThreeResult, table3
from aerofdi.errors import (
    ConfigurationError,
    InputValueError,
    TimeBaseError,
    UnknownSignalError,
)
from aerofdi.lti import markov_parameters
from aerofdi.reconstruction import InputReconstructor
from aerofdi.residuals import windowed_norm
from aerofdi.transmissibility import Transmissibility

__all__ = [
    "INPUT_SURFACES",
    "SURFACE_INPUTS",
    "DiagnosisReport",
    "MonitorResult",
    "as_record_model",
    "diagnose_record",
    "fit_record",
    "monitor_record",
    "parse_lags",
    "parse_names",
    "parse_span",
    "reconstruct_record",
    "reconstructor_for",
    "record_dt",
    "record_signals",
    "span_mask",
    "thresholds_from_model",
]

#: Linear-model input name -> chain channel (paper 2 Section VI: aileron, elevator, rudder; engine).
INPUT_SURFACES = {"da": "aileron", "de": "elevator", "dr": "rudder", "thr": "engine"}
#: Chain channel -> linear-model input name.
SURFACE_INPUTS = {surface: name for name, surface in INPUT_SURFACES.items()}
_ENGINE_SENSORS = ("rpm", "n1")


def parse_names(text: str | Sequence[str], what: str) -> list[str]:
    """``"p,q,beta"`` -> ``["p", "q", "beta"]`` (a sequence passes through); empty or repeated names fail."""
    names = [part.strip() for part in text.split(",")] if isinstance(text, str) else [str(n) for n in text]
    names = [name for name in names if name]
    if not names:
        raise InputValueError(f"{what}: give at least one signal name")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise InputValueError(f"{what}: repeated signal name(s) {', '.join(repeated)}")
    return names


def parse_span(text: str | None, what: str) -> tuple[float, float] | None:
    """``"25:200"`` -> ``(25.0, 200.0)`` seconds; ``None`` passes through; ``"25:"`` means to the end."""
    if text is None:
        return None
    parts = text.split(":")
    if len(parts) != 2:
        raise InputValueError(f"{what}: expected START:END in seconds (e.g. 25:200), got {text!r}")
    try:
        start = float(parts[0]) if parts[0].strip() else -np.inf
        end = float(parts[1]) if parts[1].strip() else np.inf
    except ValueError:
        raise InputValueError(f"{what}: expected numbers in START:END, got {text!r}") from None
    if not start < end:
        raise InputValueError(f"{what}: START must be before END, got {text!r}")
    return start, end


def parse_lags(text: str) -> tuple[int, int]:
    """``"-50:50"`` -> ``(d, r) = (50, 50)``: lags ``-d .. r`` of paper 1 eq. (12)."""
    parts = text.split(":")
    try:
        low, high = (int(part) for part in parts)
    except ValueError:
        raise InputValueError(f"lags: expected -D:R with integers (e.g. -50:50), got {text!r}") from None
    if len(parts) != 2 or low > 0 or high < 0:
        raise InputValueError(f"lags: expected -D:R with D >= 0 and R >= 0 (e.g. -50:50), got {text!r}")
    return -low, high


#: The named columns as a finite ``(N, len(names))`` array (:func:`aerofdi._columns.signals`).
record_signals = signals


def record_dt(record: Any) -> float:
    """The record's uniform sample step (s), checked against the ``t`` column."""
    return time_base(record, "t")[1]


def span_mask(t: np.ndarray, span: tuple[float, float] | None, what: str = "span") -> np.ndarray:
    """Boolean mask of ``span[0] <= t <= span[1]`` (all True for ``None``); an empty span fails."""
    if span is None:
        return np.ones(len(t), dtype=bool)
    mask = (t >= span[0]) & (t <= span[1])
    if not mask.any():
        raise InputValueError(
            f"{what}: {span[0]:g}:{span[1]:g} s holds no sample (the record spans {t[0]:g}..{t[-1]:g} s)"
        )
    return mask


def _trim_values(model: Any, names: Sequence[str], key: str) -> np.ndarray | None:
    trim = getattr(model, "trim", None) or {}
    values = trim.get(key) if isinstance(trim, Mapping) else None
    if not isinstance(values, Mapping) or not all(name in values for name in names):
        return None
    return np.array([float(values[name]) for name in names])


def reconstructor_for(
    model: Any,
    r: int,
    l: int,
    *,
    markov: np.ndarray | None = None,
    order: int | None = None,
) -> InputReconstructor:
    """The l-delay reconstructor of paper 2 Section VI for a discrete linear model.

    Markov parameters ``H_0 .. H_{2r+1}`` of ``model`` (or the given ``markov``, e.g. perturbed ones) and
    the ERA estimate ``L_r`` of the observability matrix (eq. 33) in place of ``Gamma_r``.
    """
    if getattr(model, "dt", None) is None:
        raise ConfigurationError(
            "model: a discrete-time model is required (discretize it at the record's dt)"
        )
    r = as_int("r", r, minimum=1)
    l = as_int("l", l, minimum=0)
    if markov is None:
        markov = markov_parameters(model.A, model.B, model.C, model.D, 2 * r + 2)
    return InputReconstructor.from_markov(markov, r=r, l=l, order=order)


def reconstruct_record(
    record: pd.DataFrame,
    model: Any,
    *,
    r: int = 20,
    l: int = 2,
    position: str | int = "auto",
    reconstructor: InputReconstructor | None = None,
) -> pd.DataFrame:
    """Reconstruct the model's inputs (control-surface deflections) from a record's sensors.

    The model (an :class:`aerofdi.sim.LinearModel` or anything with ``A, B, C, D, dt``, ``input_names``,
    ``output_names`` and optionally ``trim``) works in deviations from trim: the outputs' trim values
    (``model.trim["y0"]``) are subtracted from the record's columns and the inputs' trim values
    (``model.trim["u0"]``) added back, so the result is in the record's units, comparable with ``*_cmd``.
    Without trim values the mean of the record's first second serves as the outputs' operating point and
    the inputs are returned as deviations.

    Returns
    -------
    pandas.DataFrame
        ``t`` and one column ``<input>_hat`` per model input, NaN where not yet reconstructable (eq. 21).
    """
    outputs = list(model.output_names)
    inputs = list(model.input_names)
    dt = record_dt(record)
    if abs(dt - float(model.dt)) > 1e-9 * dt:
        raise TimeBaseError(f"model: its dt = {model.dt:g} s differs from the record's {dt:g} s")
    y = record_signals(record, outputs, "model outputs")
    y0 = _trim_values(model, outputs, "y0")
    if y0 is None:
        y0 = y[: max(1, round(1.0 / dt))].mean(axis=0)
    rec = reconstructor if reconstructor is not None else reconstructor_for(model, r, l)
    estimate = rec.reconstruct(y - y0, position=position)
    u0 = _trim_values(model, inputs, "u0")
    if u0 is not None:
        estimate = estimate + u0[None, :]
    table = pd.DataFrame({"t": record["t"].to_numpy(dtype=float)})
    for index, name in enumerate(inputs):
        table[f"{name}_hat"] = estimate[:, index]
    table.attrs["aerofdi"] = {
        "reconstruction": {
            "r": rec.r,
            "l": rec.l,
            "position": position if position == "mean" else rec.position(position),
            "delay_samples": rec.delay(position),
            "order": rec.n,
            "outputs": outputs,
            "zeros": [complex(z).real if complex(z).imag == 0 else str(complex(z)) for z in rec.zeros],
        }
    }
    return table


@dataclass(frozen=True)
class DiagnosisReport:
    """Table 3 on a record: one :class:`~aerofdi.diagnosis.TableThreeResult` per channel.

    Attributes
    ----------
    t : ndarray
    results : dict
        Channel (``aileron``, ``elevator``, ``rudder``, ``engine``) -> result.
    estimates : pandas.DataFrame
        The reconstruction (:func:`reconstruct_record`).
    window : int
        Samples in the discrepancy window.
    """

    t: np.ndarray
    results: dict[str, TableThreeResult]
    estimates: pd.DataFrame
    window: int

    def summary(self) -> dict[str, dict[str, Any]]:
        """Channel -> ``{case, <component>: verdict, first_fault_s}``."""
        out = {}
        for channel, result in self.results.items():
            first = result.first_fault_index
            out[channel] = {
                **result.to_dict(),
                "first_fault_s": None if first is None else float(self.t[first]),
            }
        return out

    def cases_table(self) -> pd.DataFrame:
        """``t`` and the Table 3 case of every channel at each sample."""
        table = pd.DataFrame({"t": self.t})
        for channel, result in self.results.items():
            table[f"{channel}_case"] = result.cases
        return table


def _engine_sensor_in_command_units(
    record: Any, model: Any, command: np.ndarray, healthy: np.ndarray
) -> tuple[np.ndarray, str] | None:
    """The RPM (N1) reading in throttle units: by the model's static engine gain, else a healthy fit.

    With the engine speed among the model's states (JSBSim's ``Rpm0``) the static map is the engine row of
    the discrete model, ``rpm = rpm0 + B[rpm, thr] / (1 - A[rpm, rpm]) (thr - thr0)``; otherwise a straight
    line fitted on the healthy span, which needs the throttle to move there.
    """
    sensor = next((name for name in _ENGINE_SENSORS if name in column_names(record)), None)
    if sensor is None:
        return None
    reading = record_signals(record, [sensor], "engine sensor")[:, 0]
    states = list(getattr(model, "state_names", ()))
    x0 = _trim_values(model, [sensor], "x0") if sensor in states else None
    u0 = _trim_values(model, ["thr"], "u0")
    if x0 is not None and u0 is not None:
        i, j = states.index(sensor), list(model.input_names).index("thr")
        gain = float(model.B[i, j] / (1.0 - model.A[i, i]))
        if gain != 0.0:
            return u0[0] + (reading - x0[0]) / gain, sensor
    if np.ptp(command[healthy]) == 0 or np.ptp(reading[healthy]) == 0:
        raise ConfigurationError(
            f"model: cannot map the {sensor} sensor to throttle units: the model has no {sensor} state and "
            "the throttle does not move in the healthy span"
        )
    slope, intercept = np.polyfit(reading[healthy], command[healthy], 1)
    return slope * reading + intercept, sensor


def diagnose_record(
    record: pd.DataFrame,
    model: Any,
    *,
    r: int = 20,
    l: int = 2,
    window_s: float = 0.5,
    healthy: tuple[float, float] | None = (0.0, 10.0),
    spread: Mapping[str, Any] | None = None,
    threshold: float = 4.0,
    atol: float = 0.05,
    reconstructor: InputReconstructor | None = None,
) -> DiagnosisReport:
    """Paper 2 Table 3 for every surface (and the engine) of a record.

    For each model input ``da, de, dr`` (and ``thr``) the command ``<x>_cmd``, the reconstruction
    (:func:`reconstruct_record`) and the linkage sensor ``<x>_link`` are compared with
    :func:`aerofdi.diagnosis.table3`. The engine's sensor is the RPM (or N1) reading mapped to throttle units
    by a straight-line fit on the healthy span (paper 2, Fig. 2).

    Parameters
    ----------
    record : DataFrame
    model : LinearModel
        Discrete model at the record's dt, inputs among ``da de dr thr``.
    r, l : int
        Window and delay of the reconstruction (paper 2 Section VI: 20 and 2).
    window_s : float
        Discrepancy window (s).
    healthy : (start, end) seconds or None
        Span assumed healthy, used for the discrepancies' spreads (default the first 10 s).
    spread : mapping, optional
        Channel -> 3 spreads from a healthy flight; overrides ``healthy``.
    threshold, atol : float
        See :func:`aerofdi.diagnosis.table3` (``atol`` in deg).
    """
    dt = record_dt(record)
    window = max(1, round(as_positive_float("window_s", window_s) / dt))
    estimates = reconstruct_record(record, model, r=r, l=l, reconstructor=reconstructor)
    t = estimates["t"].to_numpy()
    healthy_mask = span_mask(t, healthy, "healthy") if healthy is not None else None
    results = {}
    for name in model.input_names:
        channel = INPUT_SURFACES.get(name)
        if channel is None:
            raise UnknownSignalError(
                f"model: input {name!r} is not a control channel ({', '.join(INPUT_SURFACES)})"
            )
        command = record_signals(record, [f"{name}_cmd"], f"{channel} command")[:, 0]
        estimate = estimates[f"{name}_hat"].to_numpy()
        components = None
        if channel == "engine":
            mask = healthy_mask if healthy_mask is not None else np.ones(len(t), dtype=bool)
            mapped = _engine_sensor_in_command_units(record, model, command, mask)
            if mapped is None:
                continue
            sensor, components = mapped[0], ENGINE_COMPONENTS
        else:
            sensor = record_signals(record, [f"{name}_link"], f"{channel} linkage sensor")[:, 0]
        kwargs: dict[str, Any] = {"window": window, "threshold": threshold, "atol": atol}
        if components is not None:
            kwargs["components"] = components
        if spread is not None and channel in spread:
            kwargs["spread"] = spread[channel]
        elif healthy_mask is not None:
            usable = healthy_mask & np.isfinite(estimate)
            if np.count_nonzero(usable) >= 2:
                kwargs["healthy"] = usable
        results[channel] = table3(command, estimate, sensor, **kwargs)
    return DiagnosisReport(t=t, results=results, estimates=estimates, window=window)


_MONITORING = "monitoring"


def as_record_model(model: Any) -> Any:
    """The :class:`~aerofdi.record_model.RecordModel` of a transmissibility (plain columns), or itself."""
    from aerofdi.record_model import RecordModel

    if isinstance(model, RecordModel):
        return model
    if isinstance(model, Transmissibility):
        return RecordModel(model, model.input_names or [], model.output_names or [])
    raise InputValueError(f"model: expected a Transmissibility or RecordModel, got {type(model).__name__}")


def _trailing_norms(model: Transmissibility, record: Any, w: int) -> np.ndarray:
    """Per-output trailing windowed residual norm ``(N, q)`` (eq. 23 over samples k-w..k)."""
    return as_record_model(model).statistic(record, w)[1]


def fit_record(
    record: pd.DataFrame,
    inputs: Sequence[str],
    outputs: Sequence[str],
    *,
    r: int = 50,
    d: int = 50,
    train: tuple[float, float] | None = None,
    validate: tuple[float, float] | None = None,
    w: int = 1000,
    regularization: str | None = None,
    calibration: Sequence[pd.DataFrame] = (),
    segment_s: float = 60.0,
) -> Transmissibility:
    """Identify a transmissibility (paper 1, eqs. 12–19) on a record and store its healthy statistics.

    Parameters
    ----------
    record : DataFrame
        Healthy flight.
    inputs, outputs : sequence of str
        Pseudo-input and pseudo-output columns.
    r, d : int
        Lags ``-d .. r``.
    train : (start, end) seconds, optional
        Identification span; default the first half of the record.
    validate : (start, end) seconds, optional
        Healthy validation span (default: the rest of the record after ``train``).
    w : int
        Window of the monitoring statistic (trailing windowed norm, eq. 23).
    regularization : None, "ridge" or "tc"
    calibration : sequence of DataFrame
        Further healthy flights (other trajectories): their statistics join the threshold basis, which is
        what makes a false-alarm rate trustworthy (DESIGN.md, "Monte Carlo and false alarms").
    segment_s : float
        Segment length of the per-segment maxima saved for thresholds (:mod:`aerofdi.detection`).

    Returns
    -------
    Transmissibility
        With ``statistics["validation"]`` and ``statistics["monitoring"]`` (per-output segment maxima of
        the trailing windowed norm on the validation span and the calibration flights).
    """
    dt = record_dt(record)
    t = record_signals(record, ["t"], "t")[:, 0]
    if train is None:
        train = (t[0], t[0] + 0.5 * (t[-1] - t[0]))
    train_mask = span_mask(t, train, "train")
    validate_mask = t > t[train_mask][-1] if validate is None else span_mask(t, validate, "validate")
    y_in = record_signals(record, inputs, "inputs")
    y_out = record_signals(record, outputs, "outputs")
    units = record.attrs.get("aerofdi", {}).get("units", {}) if isinstance(record.attrs, dict) else {}
    model = Transmissibility(r=r, d=d, regularization=regularization)
    model.fit(
        y_in[train_mask],
        y_out[train_mask],
        input_names=list(inputs),
        output_names=list(outputs),
        input_units=[units.get(name) for name in inputs] if units else None,
        output_units=[units.get(name) for name in outputs] if units else None,
        dt=dt,
        t0=float(t[train_mask][0]),
        w=w,
    )
    maxima: dict[str, list[float]] = {name: [] for name in outputs}
    hours = 0.0
    sources = []
    healthy = [(record, validate_mask, "validation span")]
    healthy += [(flight, None, f"calibration flight {i + 1}") for i, flight in enumerate(calibration)]
    for flight, mask, label in healthy:
        if mask is not None and np.count_nonzero(mask) <= w + r + d:
            continue
        part = flight if mask is None else flight.loc[mask].reset_index(drop=True)
        if mask is not None:
            model.validate(
                record_signals(part, inputs, "inputs"), record_signals(part, outputs, "outputs"), w=w
            )
        norms = _trailing_norms(model, part, w)
        for index, name in enumerate(outputs):
            values, _, part_hours = segment_maxima(norms[:, index], dt, segment_s)
            maxima[name].extend(values.tolist())
        hours += part_hours
        sources.append(label)
    model.statistics[_MONITORING] = {
        "w": w,
        "align": "trailing",
        "dt": dt,
        "segment_s": float(segment_s),
        "maxima": maxima,
        "healthy_hours": hours,
        "sources": sources,
    }
    return model


def thresholds_from_model(
    model: Transmissibility, far_per_hour: float = 0.01, *, method: str = "gumbel"
) -> dict[str, Threshold]:
    """Per-output thresholds from the healthy statistics saved by :func:`fit_record`.

    Raises
    ------
    ConfigurationError
        The model carries no monitoring statistics (fit it with :func:`fit_record` or give a threshold).
    """
    basis = model.statistics.get(_MONITORING)
    if not basis or not any(basis.get("maxima", {}).values()):
        raise ConfigurationError(
            "model: it carries no healthy monitoring statistics; fit it with 'aerofdi fit' on a flight with "
            "a validation span (or pass --threshold)"
        )
    thresholds = {}
    for name in model.output_names:
        values = [np.array([value]) for value in basis["maxima"][name]]
        segment = float(basis["segment_s"])
        thresholds[name] = calibrate_threshold(
            values, segment, far_per_hour, method=method, segment_s=segment
        )
    return thresholds


@dataclass(frozen=True)
class MonitorResult:
    """A transmissibility monitor run over a record.

    Attributes
    ----------
    t : ndarray (N,)
    residual : ndarray (N, q)
        One-step residual (paper 1 eq. 21), NaN where the window is incomplete.
    norm : ndarray (N, q)
        Trailing windowed norm per output (eq. 23 over samples k-w..k).
    thresholds : dict
        Output -> :class:`~aerofdi.detection.Threshold`.
    alarms : list of dict
        ``{"signal", "t_s"}`` for every alarm episode (its start).
    """

    t: np.ndarray
    residual: np.ndarray
    norm: np.ndarray
    thresholds: dict[str, Threshold]
    alarms: list[dict[str, Any]]
    w: int

    @property
    def first_alarm_s(self) -> float | None:
        """Time of the first alarm, None if none."""
        return min((alarm["t_s"] for alarm in self.alarms), default=None)

    def to_table(self, names: Sequence[str]) -> pd.DataFrame:
        """``t``, ``e_<output>``, ``E_<output>`` and ``alarm_<output>`` columns."""
        table = pd.DataFrame({"t": self.t})
        for index, name in enumerate(names):
            table[f"e_{name}"] = self.residual[:, index]
            table[f"E_{name}"] = self.norm[:, index]
            table[f"alarm_{name}"] = alarm_mask(self.norm[:, index], self.thresholds[name])
        return table


def monitor_record(
    record: Any,
    model: Any,
    *,
    w: int | None = None,
    far_per_hour: float = 0.01,
    threshold: float | None = None,
    persistence: int = 1,
) -> MonitorResult:
    """Run a fitted transmissibility over a record: residual, trailing windowed norm, alarms.

    ``model`` is a :class:`~aerofdi.transmissibility.Transmissibility` on record columns or a
    :class:`~aerofdi.record_model.RecordModel` (derived pseudo-sensors, decimation): its residual and
    times are at the model's rate. The threshold is ``threshold`` if given, else set for ``far_per_hour``
    from the healthy statistics saved in the model (:func:`thresholds_from_model`; the same ``w``).
    """
    pipeline = as_record_model(model)
    fitted = pipeline.transmissibility
    basis = fitted.statistics.get(_MONITORING, {})
    if w is None:
        w = int(basis.get("w", 1000))
    w = as_int("w", w, minimum=1)
    if threshold is not None:
        thresholds = {name: Threshold.given(threshold) for name in pipeline.outputs}
    else:
        if basis and int(basis.get("w", w)) != w:
            raise ConfigurationError(
                f"w: the model's healthy statistics are for w = {basis['w']}, not {w}; pass --threshold"
            )
        thresholds = thresholds_from_model(fitted, far_per_hour)
    t, residual = pipeline.residual(record)
    norm = windowed_norm(residual, w, align="trailing", per_column=True)
    alarms = []
    for index, name in enumerate(pipeline.outputs):
        mask = alarm_mask(norm[:, index], thresholds[name], persistence)
        alarms.extend({"signal": name, "t_s": float(t[k])} for k in alarm_onsets(mask))
    alarms.sort(key=lambda alarm: alarm["t_s"])
    return MonitorResult(t=t, residual=residual, norm=norm, thresholds=thresholds, alarms=alarms, w=w)
