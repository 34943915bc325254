"""Paper 2 on flight records: reconstruct a record's control-surface deflections and run Table 3 on it.

A flight record is a :class:`pandas.DataFrame` with a uniform time column ``t`` and one column per signal
(commands ``*_cmd``, linkage-sensor readings ``*_link``, measured outputs by plain name). These functions
pick and check the columns of a record, run the l-delay reconstruction of eq. (21) with a linear model
(:class:`aerofdi.linear.model.LinearModel`) and compare commanded, reconstructed and measured deflections
per Table 3.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from aerofdi._validate import as_int, as_positive_float
from aerofdi.data.columns import column, column_names, record_dt, record_signals, span_mask
from aerofdi.diagnosis.reconstruction import InputReconstructor
from aerofdi.diagnosis.table3 import ENGINE_COMPONENTS, TableThreeResult, table3
from aerofdi.errors import ConfigurationError, TimeBaseError, UnknownSignalError
from aerofdi.linear.lti import markov_parameters

__all__ = [
    "INPUT_SURFACES",
    "METHODS",
    "SURFACE_INPUTS",
    "DiagnosisReport",
    "diagnose_record",
    "reconstruct_record",
    "reconstructor_for",
]

#: Linear-model input name -> chain channel (paper 2 Section VI: aileron, elevator, rudder; engine).
INPUT_SURFACES = {"da": "aileron", "de": "elevator", "dr": "rudder", "thr": "engine"}
#: Chain channel -> linear-model input name.
SURFACE_INPUTS = {surface: name for name, surface in INPUT_SURFACES.items()}
_ENGINE_SENSORS = ("rpm", "n1")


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
        from aerofdi.diagnosis.reconstruction import _check_window_size

        _check_window_size(r, np.shape(model.C)[0], np.shape(model.B)[1])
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
    if getattr(model, "dt", None) is None:
        raise ConfigurationError(
            "model: a discrete-time model is required (discretize it at the record's dt)"
        )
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
    table = pd.DataFrame({"t": column(record, "t")})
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
    """Table 3 on a record: one :class:`~aerofdi.diagnosis.table3.TableThreeResult` per channel.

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


#: Diagnosis methods of :func:`diagnose_record`.
METHODS = ("aerofdi", "paper2")
_PAPER_HEALTHY = (0.0, 10.0)


def diagnose_record(
    record: pd.DataFrame,
    model: Any,
    *,
    method: str = "aerofdi",
    r: int = 20,
    l: int = 2,
    window_s: float = 0.5,
    healthy: tuple[float, float] | str | None = "default",
    spread: Mapping[str, Any] | None = None,
    threshold: float = 4.0,
    atol: float = 0.05,
    reconstructor: InputReconstructor | None = None,
    settings: Any = None,
) -> DiagnosisReport:
    """Table 3 for every surface (and the engine) of a record.

    For each model input ``da, de, dr`` (and ``thr``) the command ``<x>_cmd``, the reconstruction
    and the linkage sensor ``<x>_link`` are compared. The engine's sensor is the RPM (or N1) reading mapped
    to throttle units by the model's static engine gain or a straight-line fit on the healthy span
    (paper 2, Fig. 2).

    Parameters
    ----------
    record : DataFrame
    model : LinearModel
        Discrete model at the record's dt, inputs among ``da de dr thr``. ``aerofdi`` also takes a sequence
        of them: an airspeed schedule (:mod:`aerofdi.diagnosis.schedule`).
    method : {"aerofdi", "paper2"}
        ``"aerofdi"`` (default): :func:`aerofdi.diagnosis.robust.robust_diagnosis` — trajectory
        correction, common low-pass, spreads from the record's noise level, latched verdicts and
        secondary discrepancies (issue 18; ``settings`` are its :class:`~aerofdi.diagnosis.robust.
        RobustSettings`, and ``r, l, window_s, threshold, atol, spread, reconstructor`` do not apply).
        ``"paper2"``: paper 2's method as published — eq. (21) at the record's rate on the raw outputs
        (:func:`reconstruct_record`) and :func:`aerofdi.diagnosis.table3.table3` with spreads from the
        healthy span; ``results[...].cases`` are the per-sample cases and the verdict the persistent case.
    r, l : int
        Window and delay of the reconstruction (paper 2 Section VI: 20 and 2).
    window_s : float
        Discrepancy window (s).
    healthy : (start, end) seconds, None or "default"
        Span assumed healthy. ``paper2``: the discrepancies' spreads (default the first 10 s); ``aerofdi``:
        a lower bound of the spreads (default none: the record's noise level sets them).
    spread : mapping, optional
        ``paper2``: channel -> 3 spreads from a healthy flight; overrides ``healthy``.
    threshold, atol : float
        ``paper2``: see :func:`aerofdi.diagnosis.table3.table3` (``atol`` in deg).
    settings : RobustSettings, optional
        ``aerofdi``: its settings (default :class:`~aerofdi.diagnosis.robust.RobustSettings()`).
    """
    if method not in METHODS:
        raise ConfigurationError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if isinstance(healthy, str):
        if healthy != "default":
            raise ConfigurationError(f"healthy: expected (start, end), None or 'default', got {healthy!r}")
        healthy = _PAPER_HEALTHY if method == "paper2" else None
    if method == "aerofdi":
        from aerofdi.diagnosis.robust import robust_diagnosis

        return robust_diagnosis(record, model, settings, healthy=healthy)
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
