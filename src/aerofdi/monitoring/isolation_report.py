"""What the isolation monitor found on a flight, in numbers and in words.

:class:`IsolationReport` is one flight's result (:meth:`aerofdi.IsolationMonitor.evaluate`): per residual
its statistic, threshold, maximum and first alarm, then the fired set and the decision; :class:`FaultOutcome`
is the result of a fault injected on a healthy flight (:meth:`aerofdi.IsolationMonitor.evaluate_fault`);
:func:`describe_decision` says the decision as a user reads it ("q gyro", "undetermined between phi and p").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerofdi.monitoring.bank import UNDETERMINED

__all__ = ["FaultOutcome", "IsolationReport", "describe_decision"]

_SENSOR_WORDS = {
    "p": "p gyro",
    "q": "q gyro",
    "r": "r gyro",
    "ax": "ax accelerometer",
    "ay": "ay accelerometer",
    "az": "az accelerometer",
    "phi": "phi (roll angle)",
    "theta": "theta (pitch angle)",
    "psi": "psi (heading)",
    "alpha": "alpha (angle-of-attack vane)",
    "beta": "beta (sideslip vane)",
    "vt_kt": "vt_kt (airspeed)",
}


def describe_decision(decision: str | None, candidates: Sequence[str] = ()) -> str:
    """The decision in plain words: ``"q gyro"``, ``"undetermined between phi and p"``, ``"no alarm"``."""
    if decision is None:
        return "no alarm"
    if decision != UNDETERMINED:
        return _SENSOR_WORDS.get(decision, decision)
    names = [str(name) for name in candidates]
    if not names:
        return "undetermined (no sensor explains the fired residuals)"
    listed = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return f"undetermined between {listed}"


@dataclass(frozen=True)
class FaultOutcome:
    """A fault injected on a healthy flight (:meth:`IsolationMonitor.evaluate_fault`).

    Attributes
    ----------
    delay_s : float or None
        Alarm time minus onset (``None``: no alarm within the horizon).
    decision : str or None
        The named sensor, ``"undetermined"``, or ``None`` without an alarm.
    fired, candidates : tuple of str
        As :class:`aerofdi.IsolationResult`.
    """

    delay_s: float | None
    decision: str | None
    fired: tuple[str, ...] = ()
    candidates: tuple[str, ...] = ()


@dataclass(frozen=True)
class IsolationReport:
    """The monitor run on one flight (:meth:`IsolationMonitor.evaluate`).

    Times are those of the record's ``t`` column, taken when the monitor *knows* (an alarm on the
    residual sample ``k`` is raised at ``t_k + latency_s``: the noncausal windows need later samples).

    Attributes
    ----------
    t : ndarray, shape (N,)
        The record's time.
    statistics : ndarray, shape (N, residuals)
        Per residual the detector's statistic (whitened units, NaN during the warm-up).
    names : tuple of str
        Residual names.
    thresholds : tuple of float
        One per residual.
    maxima : tuple of float or None
        Largest statistic per residual (``None`` if never defined).
    residual_first_alarm_s : tuple of float or None
        Per residual, the first time its statistic exceeds its threshold.
    first_alarm_s : float or None
        The first alarm (any residual).
    fired : tuple of str
        Residuals above ``level`` x threshold within ``hold_s`` of the first alarm.
    decision : str or None
        The faulty sensor named, ``"undetermined"``, or ``None`` without an alarm.
    candidates : tuple of str
        Sensors whose learned patterns (or signature) explain the fired set, best first.
    decision_s : float or None
        When the decision is made (first alarm + hold).
    latency_s : float
        The residuals' look-ahead.
    monitored_s : float
        Seconds of the record with a defined statistic.
    frozen_from_s : float or None
        When the named sensor's reading stopped carrying its noise (stuck, clipped or rate limited:
        :mod:`aerofdi.monitoring.frozen`), if that named it; ``None`` when the hypotheses did.
    """

    t: np.ndarray
    statistics: np.ndarray
    names: tuple[str, ...]
    thresholds: tuple[float, ...]
    maxima: tuple[float | None, ...]
    residual_first_alarm_s: tuple[float | None, ...]
    first_alarm_s: float | None
    fired: tuple[str, ...]
    decision: str | None
    candidates: tuple[str, ...]
    decision_s: float | None
    latency_s: float
    monitored_s: float
    frozen_from_s: float | None = None

    @property
    def text(self) -> str:
        """The decision in plain words (:func:`describe_decision`)."""
        return describe_decision(self.decision, self.candidates)

    def to_dict(self) -> dict[str, Any]:
        """``{"first_alarm_s", "fired", "decision", "candidates", "frozen_from_s", "residuals": [{"name",
        "threshold", "max", "first_alarm_s"}]}`` (JSON-ready; what ``aerofdi isolate --json`` prints)."""
        return {
            "first_alarm_s": self.first_alarm_s,
            "fired": list(self.fired),
            "decision": self.decision,
            "candidates": list(self.candidates),
            "frozen_from_s": self.frozen_from_s,
            "residuals": [
                {"name": name, "threshold": threshold, "max": maximum, "first_alarm_s": first}
                for name, threshold, maximum, first in zip(
                    self.names, self.thresholds, self.maxima, self.residual_first_alarm_s, strict=True
                )
            ],
        }
