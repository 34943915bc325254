"""The two monitors of the detection benchmark: paper 1 as published, aerofdi's bank with sequential tests.

Each method is fitted once, gives a statistic on a healthy flight (for the threshold and the false
alarms) and evaluates a fault case on a flight cheaply: a sensor fault changes the residuals only from
its onset on and only those whose support holds the faulty sensor, so only those are recomputed, on a
window around the onset, and — for aerofdi's linear chain — only the fault's own response passes through
the whitener and the matched filters (:meth:`aerofdi.SequentialDetector.response`); aerofdi's steps are
those of :class:`aerofdi.IsolationMonitor`.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerofdi.errors import CalibrationWarning
from aerofdi.identification.residuals import windowed_norm
from aerofdi.identification.transmissibility import Transmissibility
from aerofdi.monitoring.isolation_monitor import IsolationMonitor
from aerofdi.monitoring.patterns import BankState
from aerofdi.monitoring.thresholds import Threshold, alarm_onsets, calibrate_threshold

__all__ = ["AerofdiMethod", "Outcome", "Paper1Method", "Paper1State", "block_maxima"]


@dataclass(frozen=True)
class Outcome:
    """One fault run: detection delay (``None``: not detected within the horizon) and the decision."""

    delay_s: float | None
    sensor: str | None


def block_maxima(statistic: np.ndarray, block: int) -> np.ndarray:
    """Maxima over consecutive blocks of ``block`` samples (NaN-aware), per column."""
    values = statistic if statistic.ndim == 2 else statistic[:, None]
    count = values.shape[0] // block
    shaped = values[: count * block].reshape(count, block, values.shape[1])
    with np.errstate(invalid="ignore"):
        out = np.fmax.reduce(shaped, axis=1)
    return out if statistic.ndim == 2 else out[:, 0]


def episodes(mask: np.ndarray) -> int:
    """Alarm episodes (rising edges) of a boolean mask."""
    return int(alarm_onsets(mask).size)


@dataclass(frozen=True)
class Paper1State:
    """Paper 1's residual and trailing E(k) on a healthy flight."""

    e: np.ndarray
    statistic: np.ndarray


class Paper1Method:
    """Paper 1, Section V: ``(p, q, beta) -> r``, r = d = 50, trailing E(k) with w = 1000, one threshold.

    Identified by least squares on samples 2500-20000 of paper 1's flight (noisy, as the paper); the
    residual of eq. (21) enters the trailing windowed norm of eq. (23) from sample 2500 on; the alarm for
    sample ``k`` is known at ``t_k + d dt`` (the noncausal part). No isolation.
    """

    name = "paper1"
    inputs = ("p", "q", "beta")
    output = "r"

    def __init__(
        self,
        r: int = 50,
        d: int = 50,
        w: int = 1000,
        train: tuple[int, int] = (2500, 20000),
        monitor_from: int = 2500,
    ) -> None:
        self.r, self.d, self.w = r, d, w
        self.train = train
        self.monitor_from = monitor_from
        self.model: Transmissibility | None = None

    @property
    def support(self) -> tuple[str, ...]:
        return (*self.inputs, self.output)

    @property
    def latency(self) -> int:
        return self.d

    def fit(self, measured: dict[str, np.ndarray], dt: float) -> Paper1Method:
        first, last = self.train
        u = np.column_stack([measured[n][first : last + 1] for n in self.inputs])
        y = measured[self.output][first : last + 1, None]
        self.model = Transmissibility(self.r, self.d).fit(
            u, y, input_names=list(self.inputs), output_names=[self.output], dt=dt
        )
        return self

    def _residual(self, measured: dict[str, np.ndarray], rows: slice = slice(None)) -> np.ndarray:
        assert self.model is not None
        u = np.column_stack([measured[n][rows] for n in self.inputs])
        return self.model.residual(u, measured[self.output][rows, None])[:, 0]

    def healthy(self, measured: dict[str, np.ndarray]) -> Paper1State:
        e = self._residual(measured)
        e[: self.monitor_from] = np.nan
        return Paper1State(e, windowed_norm(e, self.w, align="trailing"))

    @staticmethod
    def calibrate(
        maxima: Sequence[np.ndarray], block_s: float, duration_s: float, far: float, method: str
    ) -> Threshold:
        return calibrate_threshold(list(maxima), block_s, far, method=method, segment_s=duration_s)

    def false_alarms(self, state: Paper1State, threshold: Threshold) -> int:
        with np.errstate(invalid="ignore"):
            return episodes(state.statistic > threshold.value)

    def evaluate(
        self,
        measured: dict[str, np.ndarray],
        state: Paper1State,
        case: Any,
        onset_s: float,
        threshold: Threshold,
        dt: float,
        horizon: int,
    ) -> Outcome:
        t = measured["t"]
        onset = int(np.searchsorted(t, onset_s - 1e-9))
        first = onset - self.latency  # the first sample whose alarm is known at or after the onset
        end = min(t.size - self.d - 1, onset + horizon - self.latency + 1)
        if case.sensor in self.support:
            lo = first - self.w - self.r - 2
            hi = end + self.d + 1
            faulty = {n: measured[n][lo:hi] for n in self.support}
            a = onset - 1 - lo
            faulty[case.sensor] = faulty[case.sensor].copy()
            faulty[case.sensor][a:] = case.apply(t[lo + a : hi], faulty[case.sensor][a:], onset_s)
            e = self._residual(faulty)
            statistic = windowed_norm(e, self.w, align="trailing")[first - lo : end - lo]
        else:
            statistic = state.statistic[first:end]
        with np.errstate(invalid="ignore"):
            hits = np.flatnonzero(statistic > threshold.value)
        if hits.size == 0:
            return Outcome(None, None)
        return Outcome(float(t[first + int(hits[0])] + self.latency * dt - onset_s), None)


class AerofdiMethod:
    """aerofdi's monitor, one :class:`aerofdi.IsolationMonitor` per threshold group (e.g. calm air and
    each turbulence level): a structured bank (:data:`aerofdi.monitoring.bank.GNSS_BANK` with a GNSS
    receiver, :data:`~aerofdi.monitoring.bank.DEFAULT_BANK` without; its force-equation constants fitted
    once, on the calm training flights), per-group whiteners, Gumbel thresholds per residual and the
    isolation decision. Every step is the monitor's own (:meth:`IsolationMonitor.fit_bank`,
    ``fit_detector``, ``state``, ``calibrate``, ``evaluate_fault``): the benchmark measures exactly what
    ``aerofdi isolate-fit`` / ``isolate`` run.
    """

    def __init__(self, name: str = "aerofdi", **settings: Any) -> None:
        """``settings``: keyword arguments of :class:`aerofdi.IsolationMonitor` (its defaults otherwise)."""
        self.name = name
        self.settings: dict[str, Any] = settings
        self.monitors: dict[int, IsolationMonitor] = {}
        self.monitor = IsolationMonitor(**self.settings)

    @property
    def patterns(self) -> dict[int, dict[str, dict[frozenset[int], int]]]:
        """Per threshold group, the learned fault patterns."""
        return {group: monitor.bank.patterns for group, monitor in self.monitors.items()}

    def fit(
        self, training: dict[int, Sequence[dict[str, np.ndarray]]], calm: Sequence[dict[str, np.ndarray]]
    ) -> AerofdiMethod:
        """Fit the bank on the calm-air training flights and one monitor (whiteners) per threshold group.

        ``training`` maps a group to its training flights: the whiteners of a group learn the residual
        spectra of its conditions (in turbulence the force-equation residuals are gust-driven). The bank's
        force-equation parameters (local gravity, Coriolis) come from ``calm`` (gusts would bias them).
        """
        base = IsolationMonitor(**self.settings).fit_bank(calm)
        for group, measured_flights in training.items():
            self.monitors[group] = copy.deepcopy(base).fit_detector(measured_flights)
        self.use(next(iter(training)))
        return self

    def use(self, group: int) -> AerofdiMethod:
        """Select the monitor (detector, thresholds, fault patterns) of a threshold group."""
        self.monitor = self.monitors[group]
        return self

    def healthy(self, measured: dict[str, np.ndarray]) -> BankState:
        return self.monitor.state(measured)

    def shared_channels(self, other: AerofdiMethod) -> list[int] | None:
        """The channels of ``other``'s selected monitor that are exactly this one's (same specs, constants
        and detector channels: the no-GNSS bank is the GNSS bank's first six residuals), else ``None``."""
        mine, theirs = self.monitor, other.monitor
        key = (id(mine), id(theirs))
        cache = self.__dict__.setdefault("_shared", {})
        if key not in cache:
            count = len(mine.bank.specs)
            same = (
                mine.dt == theirs.dt
                and tuple(theirs.bank.specs[:count]) == tuple(mine.bank.specs)
                and np.array_equal(mine.bank.force_parameters, theirs.bank.force_parameters)
                and mine.detector is not None
                and theirs.detector is not None
                and mine.detector.mean_window == theirs.detector.mean_window
                and mine.detector.to_dict()["channels"] == theirs.detector.to_dict()["channels"][:count]
            )
            cache[key] = list(range(count)) if same else None
        return cache[key]

    def healthy_from(self, state: BankState, channels: list[int]) -> BankState:
        """This monitor's healthy state taken from a state of a monitor that holds its channels (the
        same numbers :meth:`healthy` computes, without computing them twice)."""
        return BankState(
            state.record,
            state.signals,
            state.residuals[:, channels],
            [state.correlations[c] for c in channels],
            state.statistic[:, channels],
            {i: state.phases[c] for i, c in enumerate(channels) if c in state.phases},
            None if state.whitened is None else state.whitened[:, channels],
        )

    def calibrate(
        self,
        group: int,
        maxima: Sequence[np.ndarray],
        block_s: float,
        duration_s: float,
        far: float,
        method: str,
    ) -> list[Threshold]:
        """The group's thresholds from 1-s block maxima of its calibration flights (per-flight maxima).

        The benchmark counts its false alarms on held-out flights, so the calibration set's size needs no
        warning here (:class:`aerofdi.errors.CalibrationWarning` is silenced).
        """
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CalibrationWarning)
            return self.monitors[group].calibrate(
                maxima, far_per_hour=far, dt=block_s, segment_s=duration_s, method=method
            )

    def false_alarms(self, state: BankState, thresholds: Sequence[Threshold]) -> int:
        limits = np.array([th.value for th in thresholds])
        with np.errstate(invalid="ignore"):
            return episodes((state.statistic > limits[None, :]).any(axis=1))

    def learn(
        self, states: Sequence[BankState], scales: dict[str, float], onsets_s: Sequence[float]
    ) -> dict[str, dict[frozenset[int], int]]:
        """Fault patterns of the reference faults on training flights (:meth:`IsolationMonitor.learn`)."""
        return self.monitor.learn(states, onsets_s=onsets_s, scales=scales)

    def set_scales(self, scales: dict[str, float]) -> None:
        """Every group monitor's noise stds (the unit of the fault hypotheses' probes)."""
        for monitor in self.monitors.values():
            monitor.reference_scales = {name: float(scales[name]) for name in monitor.sensors}

    def evaluate(
        self,
        measured: dict[str, np.ndarray],
        state: BankState,
        case: Any,
        onset_s: float,
        thresholds: Sequence[Threshold],
        dt: float,
        horizon: int,
    ) -> Outcome:
        """One fault run (:meth:`IsolationMonitor.evaluate_fault`; ``thresholds`` are the selected
        monitor's own, set by :meth:`calibrate`). A fault on a sensor the monitor does not read is
        invisible to it: not detected (its healthy flight's own alarms count as false alarms)."""
        if case.sensor not in self.monitor.sensors:
            return Outcome(None, None)
        outcome = self.monitor.evaluate_fault(state, case.sensor, case.fault(onset_s), horizon_s=horizon * dt)
        return Outcome(outcome.delay_s, outcome.decision)
