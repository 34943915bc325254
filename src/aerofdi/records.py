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

from aerofdi._validate import as_int, as_positive_float
from aerofdi.diagnosis import ENGINE_COMPONENTS, TableThreeResult, table3
from aerofdi.errors import (
    ConfigurationError,
    InputValueError,
    InsufficientDataError,
    NonFiniteError,
    TimeBaseError,
    UnknownSignalError,
)
from aerofdi.lti import markov_parameters
from aerofdi.reconstruction import InputReconstructor

__all__ = [
    "INPUT_SURFACES",
    "SURFACE_INPUTS",
    "DiagnosisReport",
    "diagnose_record",
    "parse_names",
    "parse_span",
    "reconstruct_record",
    "reconstructor_for",
    "record_dt",
    "record_signals",
    "span_mask",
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


def record_signals(record: pd.DataFrame, names: Sequence[str], what: str = "signals") -> np.ndarray:
    """The named columns as a finite ``(N, len(names))`` float array.

    Raises
    ------
    UnknownSignalError
        A name the record does not have (the message lists the record's columns).
    NonFiniteError
        NaN or infinity in a requested column.
    """
    if not isinstance(record, pd.DataFrame):
        raise InputValueError(f"record: expected a pandas DataFrame, got {type(record).__name__}")
    missing = [name for name in names if name not in record.columns]
    if missing:
        available = ", ".join(str(c) for c in record.columns)
        raise UnknownSignalError(
            f"{what}: the record has no column {', '.join(missing)} (it has: {available})"
        )
    try:
        values = record[list(names)].to_numpy(dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputValueError(f"{what}: columns {', '.join(names)} are not numeric ({exc})") from None
    if not np.all(np.isfinite(values)):
        bad = [name for name, ok in zip(names, np.all(np.isfinite(values), axis=0), strict=True) if not ok]
        raise NonFiniteError(f"{what}: column(s) {', '.join(bad)} contain NaN or infinite values")
    return values


def record_dt(record: pd.DataFrame) -> float:
    """The record's uniform sample step (s), checked against the ``t`` column."""
    t = record_signals(record, ["t"], "t")[:, 0]
    if t.size < 2:
        raise InsufficientDataError(f"t: a record needs at least 2 samples, got {t.size}")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > 1e-6 * max(dt, 1.0):
        raise TimeBaseError(
            f"t: not uniform and increasing (steps from {steps.min():.6g} to {steps.max():.6g} s)"
        )
    return dt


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
    record: pd.DataFrame, command: np.ndarray, healthy: np.ndarray
) -> tuple[np.ndarray, str] | None:
    sensor = next((name for name in _ENGINE_SENSORS if name in record.columns), None)
    if sensor is None:
        return None
    reading = record_signals(record, [sensor], "engine sensor")[:, 0]
    x = reading[healthy]
    if np.ptp(x) == 0 or np.ptp(command[healthy]) == 0:
        # a constant throttle: the sensor maps to the command by its healthy mean
        return command[healthy].mean() + (reading - x.mean()), sensor
    slope, intercept = np.polyfit(x, command[healthy], 1)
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
            mapped = _engine_sensor_in_command_units(record, command, mask)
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
