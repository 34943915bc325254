"""Monitors run over records too long for memory: overlapping windows, the in-memory results.

Every statistic here has a finite reach: the transmissibility residual at model sample ``k`` reads the
pseudo-sensors at ``k - r .. k + d`` (paper 1, eq. 21), which read the record through the decimation filter
and the central differences of the kinematic pseudo-sensors, and the trailing windowed norm (eq. 23) adds
``w`` samples before; the isolation bank's statistic adds the running mean, the whitener and the longest
matched filter to its residuals. So a record read as windows that carry that much context on each side
(:func:`aerofdi.data.stream.overlapping_windows`) gives, on the rows each window owns, the statistic of the
whole record, and the alarms, first alarms, maxima and the isolation decision follow exactly as in memory.
Memory is a few windows of the columns the monitor reads, whatever the length of the flight.

:func:`monitor_file` is :func:`aerofdi.monitoring.record_monitor.monitor_record` on a file (it calls that
function on each window); :func:`isolate_file` is :meth:`aerofdi.IsolationMonitor.evaluate` on a file. Their
results keep no per-sample arrays (``t``, ``residual``, ``norm``, ``statistics`` are empty); the
per-sample table of ``monitor`` goes to ``output`` chunk by chunk instead.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from aerofdi._validate import as_int
from aerofdi.data.stream import CHUNK_ROWS, FlightWriter, overlapping_windows
from aerofdi.errors import ConfigurationError, InsufficientDataError
from aerofdi.identification.record_model import DERIVED_SENSORS
from aerofdi.monitoring.isolation_report import IsolationReport
from aerofdi.monitoring.patterns import isolate
from aerofdi.monitoring.record_monitor import MonitorResult, as_record_model, monitor_record
from aerofdi.monitoring.thresholds import alarm_mask

__all__ = ["health_file", "isolate_file", "monitor_file"]

_MARGIN = 8  # rows of slack on each side of every reach


def _owned(t: np.ndarray, window: Any, dt: float) -> np.ndarray:
    """Mask of the (model-rate) times that fall on the record rows the window owns (``dt``: record step)."""
    first = float(window.record["t"].iloc[window.start - window.offset])
    last = float(window.record["t"].iloc[window.stop - 1 - window.offset])
    return (t >= first - 0.5 * dt) & (t < last + 0.5 * dt)


def monitor_file(
    path: str | os.PathLike[str],
    model: Any,
    *,
    w: int | None = None,
    far_per_hour: float = 0.01,
    threshold: float | None = None,
    persistence: int = 1,
    start_s: float | None = None,
    output: str | os.PathLike[str] | None = None,
    output_metadata: Callable[[MonitorResult], dict[str, Any]] | None = None,
    chunk_rows: int = CHUNK_ROWS,
) -> MonitorResult:
    """:func:`~aerofdi.monitoring.record_monitor.monitor_record` on a flight file read in windows.

    Parameters
    ----------
    path : path
        Flight record (Parquet or CSV).
    model, w, far_per_hour, threshold, persistence, start_s
        As :func:`~aerofdi.monitoring.record_monitor.monitor_record` (``start_s`` defaults alike, from the
        record's first sample).
    output : path, optional
        Write the per-sample table of :meth:`MonitorResult.to_table` there, chunk by chunk, atomically.
    output_metadata : callable, optional
        ``output_metadata(result)`` -> the output's metadata (default ``{"monitor": {"w", "thresholds"}}``).
    chunk_rows : int
        Record rows per window.

    Returns
    -------
    MonitorResult
        Alarms, start-up exceedances, thresholds, ``w``, ``start_s``, ``monitored_from_s`` and warnings as
        in memory; ``t``, ``residual`` and ``norm`` are empty.
    """
    pipeline = as_record_model(model)
    fitted = pipeline.transmissibility
    factor = pipeline.decimation.factor
    basis = fitted.statistics.get("monitoring", {}) or {}
    window_w = as_int("w", int(basis.get("w", 1000)) if w is None else w, minimum=1)
    persistence = as_int("persistence", persistence, minimum=1)
    derived = 2 if any(name in DERIVED_SENSORS for name in (*pipeline.inputs, *pipeline.outputs)) else 0
    reach = int(pipeline.decimation.half_width) + derived + _MARGIN
    before = factor * (fitted.r + window_w + 1) + reach
    after = factor * (fitted.d + 1) + reach
    columns = list(dict.fromkeys(_record_columns(pipeline)))
    _, _, windows = overlapping_windows(
        path, columns, before=before, after=after, chunk_rows=chunk_rows, align=factor
    )
    names = list(pipeline.outputs)
    alarms: list[dict[str, Any]] = []
    startup: list[dict[str, Any]] = []
    tails = [np.zeros(0) for _ in names]  # the last persistence - 1 norms of each output
    previous = {(name, kind): False for name in names for kind in ("monitored", "startup")}
    first: MonitorResult | None = None
    monitored_from: float | None = None
    writer: FlightWriter | None = None
    table_columns = ["t", *[f"{kind}_{name}" for name in names for kind in ("e", "E", "alarm")], "monitored"]
    settings = {"w": w, "far_per_hour": far_per_hour, "threshold": threshold, "persistence": persistence}
    try:
        for window in windows:
            # every window starts monitoring where the whole record does (the first window says where)
            start = start_s if first is None else (first.start_s if first.start_s is not None else first.t[0])
            part = monitor_record(window.record, model, **settings, start_s=start)
            first = part if first is None else first
            found = part.monitored_from_s
            if (
                monitored_from is None
                and found is not None
                and part.t.size
                and part.t[0] <= found <= part.t[-1]
            ):
                monitored_from = found  # the record's own time of it, from the window that holds it
            keep = _owned(part.t, window, float(np.median(np.diff(window.record["t"].to_numpy()))))
            t, residual, norm, monitored = (
                part.t[keep],
                part.residual[keep],
                part.norm[keep],
                part.monitored[keep],
            )
            for index, name in enumerate(names):
                # persistence counts samples across windows: the previous window's last norms lead in
                joined = np.concatenate((tails[index], norm[:, index]))
                mask = alarm_mask(joined, part.thresholds[name], persistence)[tails[index].size :]
                for kind, flags, found in (
                    ("monitored", mask & monitored, alarms),
                    ("startup", mask & ~monitored, startup),
                ):
                    rising = flags & ~np.concatenate(([previous[name, kind]], flags[:-1]))
                    found.extend({"signal": name, "t_s": float(t[k])} for k in np.flatnonzero(rising))
                    if flags.size:
                        previous[name, kind] = bool(flags[-1])
                tails[index] = (
                    joined[max(0, joined.size - (persistence - 1)) :] if persistence > 1 else joined[:0]
                )
            if output is not None and t.size:
                if writer is None:
                    booleans = [f"alarm_{name}" for name in names] + ["monitored"]
                    writer = FlightWriter(output, table_columns, None, booleans=booleans).__enter__()
                table: dict[str, np.ndarray] = {"t": t}
                for index, name in enumerate(names):
                    table[f"e_{name}"] = residual[:, index]
                    table[f"E_{name}"] = norm[:, index]
                    table[f"alarm_{name}"] = alarm_mask(norm[:, index], part.thresholds[name]) & monitored
                table["monitored"] = monitored
                writer.write(table)
        assert first is not None  # a file has at least one window (read_flight's checks)
        alarms.sort(key=lambda alarm: alarm["t_s"])
        startup.sort(key=lambda alarm: alarm["t_s"])
        empty = np.zeros((0, len(names)))
        result = MonitorResult(
            t=np.zeros(0),
            residual=empty,
            norm=empty,
            thresholds=first.thresholds,
            alarms=alarms,
            w=first.w,
            start_s=first.start_s,
            monitored_from_s=first.monitored_from_s if monitored_from is None else monitored_from,
            startup_alarms=startup,
            warnings=first.warnings,
        )
        if writer is not None:
            default = {
                "monitor": {
                    "w": result.w,
                    "thresholds": {k: v.to_dict() for k, v in result.thresholds.items()},
                }
            }
            writer.metadata = default if output_metadata is None else output_metadata(result)
    except BaseException as exc:
        if writer is not None:
            writer.__exit__(type(exc), exc, exc.__traceback__)
        raise
    if writer is not None:
        writer.__exit__(None, None, None)
    return result


def _record_columns(pipeline: Any) -> list[str]:
    from aerofdi.identification.kinematics import ATTITUDE_SIGNALS, KINEMATIC_SENSORS, RATE_SENSORS

    columns = []
    for name in (*pipeline.inputs, *pipeline.outputs):
        if name in KINEMATIC_SENSORS:
            columns += list(ATTITUDE_SIGNALS)
        elif name in RATE_SENSORS:
            columns.append(RATE_SENSORS[name])
        else:
            columns.append(name)
    return columns


def isolate_file(
    monitor: Any, path: str | os.PathLike[str], *, chunk_rows: int = CHUNK_ROWS
) -> IsolationReport:
    """:meth:`aerofdi.IsolationMonitor.evaluate` on a flight file read in windows (same report).

    The report's ``t`` and ``statistics`` are empty; every other field equals the in-memory one.
    """
    monitor._require()
    dt = float(monitor.dt)
    bank = monitor.bank
    reach_back = max((spec.r for spec in bank.specs), default=0) + 2
    before = (
        monitor._samples(monitor.warmup_s)
        + int(monitor.order)
        + reach_back
        + _integrator_reach(monitor.detector)
        + 2 * _MARGIN
    )
    after = int(monitor.latency) + 2 + _MARGIN
    columns = ["t", *monitor.sensors, *(("gnss_t",) if "gnss_t" in bank.columns else ())]
    _, _, windows = overlapping_windows(
        Path(path), columns, before=before, after=after, chunk_rows=chunk_rows
    )
    limits = np.asarray(monitor._limits(), dtype=float)
    hold = round(monitor.hold_s / dt)
    count = len(limits)
    maxima = np.full(count, -np.inf)
    firsts: list[float | None] = [None] * count
    defined = rows = 0
    held: list[tuple[np.ndarray, np.ndarray]] = []  # (t, statistic) rows from the first alarm on
    held_rows = 0
    alarm_row = 0  # file row of the first held row
    for window in windows:
        state = monitor.state(window.record)
        owned = slice(window.start - window.offset, window.stop - window.offset)
        statistic = state.statistic[owned]
        t = window.record["t"].to_numpy()[owned]
        rows = window.rows
        defined += int(np.count_nonzero(np.isfinite(statistic).any(axis=1)))
        with np.errstate(invalid="ignore"):
            above = statistic > limits[None, :]
            finite = np.where(np.isfinite(statistic), statistic, -np.inf)
        maxima = np.maximum(maxima, finite.max(axis=0, initial=-np.inf))
        for c in range(count):
            if firsts[c] is None:
                hits = np.flatnonzero(above[:, c])
                if hits.size:
                    firsts[c] = float(t[hits[0]] + monitor.latency * dt)
        start = 0
        if not held:
            hits = np.flatnonzero(above.any(axis=1))
            start = int(hits[0]) if hits.size else t.size
            alarm_row = window.start + start
        if (held and held_rows < hold + 1) or (not held and start < t.size):
            take = slice(start, start + hold + 1 - held_rows)
            held.append((t[take], statistic[take]))
            held_rows += held[-1][0].size
    if defined == 0:
        raise InsufficientDataError(
            f"record: {rows * dt:g} s long; nothing is monitored before the warm-up "
            f"(about {monitor.skip_s + monitor.mean_window_s / 2:g} s)"
        )
    lead = monitor.latency * dt
    fired: tuple[str, ...] = ()
    decision = None
    candidates: tuple[str, ...] = ()
    first_alarm = decision_s = None
    if held:
        times = np.concatenate([part[0] for part in held])
        values = np.concatenate([part[1] for part in held])
        by_hypotheses = monitor.isolation == "hypotheses"
        result = isolate(
            values, limits, bank, dt=dt, hold_s=monitor.hold_s, level=monitor.level, decide=not by_hypotheses
        )
        fired, decision, candidates = result.fired, result.sensor, result.candidates
        if by_hypotheses and result.alarm_index is not None:
            decision, candidates = _hypotheses_decision(
                monitor, Path(path), columns, alarm_row, result, before, chunk_rows
            )
        first_alarm = float(times[0] + lead)
        if result.decision_index is not None:
            decision_s = float(times[result.decision_index] + lead)
    return IsolationReport(
        t=np.zeros(0),
        statistics=np.zeros((0, count)),
        names=tuple(monitor.names),
        thresholds=tuple(float(v) for v in limits),
        maxima=tuple(float(m) if np.isfinite(m) else None for m in maxima),
        residual_first_alarm_s=tuple(firsts),
        first_alarm_s=first_alarm,
        fired=fired,
        decision=decision,
        candidates=candidates,
        decision_s=decision_s,
        latency_s=lead,
        monitored_s=float(defined * dt),
    )


def _integrator_reach(detector: Any) -> int:
    """Rows after which a channel's leaky integrator (:func:`aerofdi.monitoring.sequential.leaky_integrate`)
    has forgotten its state to 1e-13: its memory is infinite, so a window must carry that many rows more
    to give the in-memory statistic to rounding (at most 320 channel samples x 30, at the channel's rate)."""
    reach = 0
    for bank, stride in zip(detector.banks, detector.strides, strict=True):
        decay = bank.integrator
        if decay is not None and decay > 0.0:
            reach = max(reach, stride * math.ceil(math.log(1e-13) / math.log(decay)))
    return reach


def _hypotheses_decision(
    monitor: Any,
    path: Path,
    columns: list[str],
    alarm_row: int,
    result: Any,
    before: int,
    chunk_rows: int,
) -> tuple[str, tuple[str, ...]]:
    """The fault-hypothesis decision of :meth:`aerofdi.IsolationMonitor.evaluate` on the rows around an
    alarm: file rows from the earliest onset it tries (minus the filters' reach) to the decision (plus the
    residuals' latency), read again from the file. ``result`` is the isolation of the held statistics,
    whose row 0 is file row ``alarm_row``."""
    import pandas as pd

    from aerofdi.data.stream import iter_flight

    reach = max(monitor.windows, default=0) + max((s.r for s in monitor.bank.specs), default=0)
    lo = max(0, alarm_row - reach - monitor.latency - 4 - before)
    hi = alarm_row + int(result.decision_index) + int(monitor.latency) + 3 + _MARGIN
    _, metadata, chunks = iter_flight(path, columns, chunk_rows=chunk_rows)
    parts, row = [], 0
    for chunk in chunks:
        if row + len(chunk) > lo and row < hi:
            parts.append(chunk.iloc[max(0, lo - row) : hi - row])
        row += len(chunk)
        if row >= hi:
            break
    record = pd.concat(parts, ignore_index=True)
    record.attrs["aerofdi"] = metadata
    state = monitor.state(record)
    offset = alarm_row - lo
    return monitor._by_hypotheses(
        state.record,
        state.whitened,
        state.statistic[offset:],
        lambda c, k: state.correlations[c][k],
        offset,
        result,
        state.phases,
    )


def _health_reach_s(monitor: Any) -> float:
    """Seconds before a row that a health check's statistic at the row reads (a safe bound)."""
    from aerofdi.monitoring.health_checks import _H_DEV_WINDOW_S, FittedReconstruction, FittedResponse
    from aerofdi.monitoring.health_monitor import KINEMATIC_LAGS_S, FittedSensor

    dt = float(monitor.dt)
    statistic = 0.0
    residual = 2 * KINEMATIC_LAGS_S + 4 * dt  # the kinematic FIR, placed where it is known
    for fitted in monitor._fitted_checks():
        base = monitor.sensor_statistic if isinstance(fitted, FittedSensor) else monitor.statistic
        settings = base.with_windows(getattr(fitted.check, "windows_s", None))
        statistic = max(statistic, settings.gap_s + settings.mean_window_s + max(settings.windows_s))
        if isinstance(fitted, FittedResponse):
            residual = max(residual, fitted.check.max_lag_s() + _H_DEV_WINDOW_S + 2 * dt)
        elif isinstance(fitted, FittedReconstruction):
            check = fitted.check
            residual = max(residual, (2 * check.r + check.na + check.nb + 4) * dt)
    return monitor.skip_s + statistic + residual + 1.0


def health_file(monitor: Any, path: str | os.PathLike[str], *, chunk_rows: int = CHUNK_ROWS) -> Any:
    """:meth:`aerofdi.HealthMonitor.evaluate` on a flight file read in windows (the same report).

    Every health check is causal with a finite memory (lagged regressors, the ARX reconstruction window,
    the kinematic FIR placed where it is known, the change statistic's trailing windows), so each window
    carries :func:`_health_reach_s` seconds before the rows it owns. Alarm episodes that cross windows are
    joined; the decision is made on the rows from the first alarm to the end of the sensor hold.
    """
    from aerofdi.monitoring.health_checks import FRESH, refuse_leaks
    from aerofdi.monitoring.health_monitor import IMU_COLUMNS, RegimeTrack, _prepare, report_notes
    from aerofdi.monitoring.health_report import Alarm, CheckResult, HealthReport

    if not monitor.is_fitted:
        raise ConfigurationError("monitor: not fitted (call fit() or load a monitor file)")
    dt = float(monitor.dt)
    before = round(_health_reach_s(monitor) / dt) + _MARGIN
    _, _, windows = overlapping_windows(Path(path), None, before=before, after=_MARGIN, chunk_rows=chunk_rows)
    checks = monitor._fitted_checks()
    names = [f.check.name for f in checks]
    state = {
        name: {"finite": False, "peak": -np.inf, "first": None, "from": None, "open": None} for name in names
    }
    alarms: list[Any] = []
    first_alarm: float | None = None
    horizon = max(monitor.hold_s, monitor.sensor_hold_s)
    held_t: list[np.ndarray] = []
    held_ratio: dict[str, list[np.ndarray]] = {name: [] for name in names}
    repeated: dict[str, int] = {}
    missing: dict[str, list[str]] = {}
    t_first = t_last = None
    track = RegimeTrack(monitor.regime)
    unread: set[str] | None = None  # the regime variables no window could read
    for window in windows:
        p = _prepare(window.record, "record", dt)
        owned = slice(window.start - window.offset, window.stop - window.offset)
        t = p.t[owned]
        outside, regime_values, window_unread = monitor._regime_state(p)
        unread = set(window_unread) if unread is None else unread & set(window_unread)
        track.add_regime(t, outside[owned], {name: v[owned] for name, v in regime_values.items()})
        t_first = float(t[0]) if t_first is None else t_first
        t_last = float(t[-1])
        for group in IMU_COLUMNS:
            present = [c for c in group if c in p.columns]
            if len(present) >= 3:
                fresh_values = p.columns[FRESH + present[0]][owned]
                dropped = np.isnan(fresh_values) & np.isfinite(p.columns[present[0]][owned])
                repeated[present[0]] = repeated.get(present[0], 0) + int(np.count_nonzero(dropped))
        ratios: dict[str, np.ndarray] = {}
        for fitted in checks:
            name = fitted.check.name
            refuse_leaks(fitted.check.columns, p.leaks, f"check {name}")
            missing[name] = [c for c in fitted.check.columns if c not in p.columns]
            if missing[name]:
                continue
            raw = monitor._statistic(fitted, p) / monitor.thresholds[name].value
            gated, held_back = monitor._gate(fitted, raw, outside)
            if monitor._raises(fitted):
                track.add_held_back(name, t, held_back[owned], raw[owned])
            ratio = gated[owned]
            ratios[name] = ratio
            entry = state[name]
            finite = np.isfinite(ratio)
            if finite.any():
                entry["finite"] = True
                entry["peak"] = max(entry["peak"], float(np.nanmax(ratio)))
                if entry["from"] is None:
                    entry["from"] = float(t[np.flatnonzero(finite)[0]])
            above = np.nan_to_num(ratio, nan=0.0) > 1.0
            if entry["first"] is None and above.any():
                entry["first"] = float(t[np.flatnonzero(above)[0]])
            if not monitor._raises(fitted):
                continue
            for k in range(t.size) if above.any() or entry["open"] is not None else ():
                if above[k]:
                    if entry["open"] is None:
                        entry["open"] = [float(t[k]), float(t[k]), float(ratio[k])]
                    else:
                        entry["open"][1] = float(t[k])
                        entry["open"][2] = max(entry["open"][2], float(ratio[k]))
                elif entry["open"] is not None:
                    start, end, peak = entry["open"]
                    alarms.append(
                        Alarm(name, monitor._component(fitted), monitor._kind(fitted), start, end, peak)
                    )
                    entry["open"] = None
        raising = [n for f, n in zip(checks, names, strict=True) if n in ratios and monitor._raises(f)]
        if first_alarm is None and raising:
            hits = np.flatnonzero(
                (np.column_stack([np.nan_to_num(ratios[n], nan=0.0) for n in raising]) > 1.0).any(axis=1)
            )
            if hits.size:
                first_alarm = float(t[hits[0]])
        if first_alarm is not None:
            keep = (t >= first_alarm) & (t <= first_alarm + horizon + dt)
            if keep.any():
                held_t.append(t[keep])
                for name, ratio in ratios.items():
                    held_ratio[name].append(ratio[keep])
    assert t_first is not None
    assert t_last is not None
    for fitted, name in zip(checks, names, strict=True):  # episodes still open at the end of the flight
        if state[name]["open"] is not None:
            start, end, peak = state[name]["open"]
            alarms.append(Alarm(name, monitor._component(fitted), monitor._kind(fitted), start, end, peak))
    duration = t_last - t_first + dt
    results, columns_ran = [], []
    for fitted, name in zip(checks, names, strict=True):
        kind, component = monitor._kind(fitted), monitor._component(fitted)
        threshold = monitor.thresholds[name].value
        entry = state[name]
        if missing[name]:
            reason = f"the flight has no column {', '.join(missing[name])}"
            results.append(
                CheckResult(
                    name, component, kind, False, reason, threshold, raises_alarms=monitor._raises(fitted)
                )
            )
        elif not entry["finite"]:
            reason = (
                f"no statistic: the flight ({duration:.1f} s) is shorter than the warm-up or its columns are "
                "missing"
            )
            results.append(
                CheckResult(
                    name, component, kind, False, reason, threshold, raises_alarms=monitor._raises(fitted)
                )
            )
        else:
            results.append(
                CheckResult(
                    name,
                    component,
                    kind,
                    True,
                    "",
                    threshold,
                    entry["peak"],
                    entry["first"],
                    monitor._raises(fitted),
                )
            )
            columns_ran.append(
                (fitted, np.concatenate(held_ratio[name]) if held_ratio[name] else np.zeros(0))
            )
    if not columns_ran:
        raise InsufficientDataError(
            "record: no check can run (" + "; ".join(f"{r.name}: {r.reason}" for r in results) + ")"
        )
    decision = monitor._decide(
        columns_ran, 0 if first_alarm is not None else None, np.concatenate(held_t) if held_t else np.zeros(0)
    )
    monitored = [state[f.check.name]["from"] for f, _ in columns_ran]
    notes = report_notes(repeated, [name for name in monitor.regime if name in (unread or set())])
    return HealthReport(
        first_alarm_s=first_alarm,
        alarms=tuple(sorted(alarms, key=lambda a: (a.start_s, a.check))),
        decision=decision,
        checks=tuple(results),
        monitored_from_s=min(monitored) if monitored else None,
        duration_s=float(duration),
        notes=notes,
        outside_trained_regime=track.finish(),
        regime_margin=monitor.regime_margin,
    )
