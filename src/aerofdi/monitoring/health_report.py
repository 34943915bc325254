"""What the health monitor found on one flight: alarms, the decision and the evidence in words.

:class:`HealthReport` is the result of :meth:`aerofdi.HealthMonitor.evaluate`: the first alarm, every
alarm episode (:class:`Alarm`), the decision (:class:`Decision`: ``engine``, ``aileron``, ``rudder``,
``elevator``, a sensor by its column name, or ``undetermined``), what each check saw, and which checks
could not run on this flight and why. ``to_dict()`` is what ``aerofdi health --json`` prints; ``text``
is the plain-words summary the command prints without ``--json``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["UNDETERMINED", "Alarm", "CheckResult", "Decision", "HealthReport", "describe_component"]

#: The decision when the evidence does not name one component or sensor.
UNDETERMINED = "undetermined"

_WORDS = {
    "engine": "engine (thrust lost)",
    "aileron": "aileron",
    "rudder": "rudder",
    "elevator": "elevator",
    "p": "p gyro (IMU1 roll rate)",
    "q": "q gyro (IMU1 pitch rate)",
    "r": "r gyro (IMU1 yaw rate)",
    "p_imu2": "p_imu2 gyro (IMU2 roll rate)",
    "q_imu2": "q_imu2 gyro (IMU2 pitch rate)",
    "r_imu2": "r_imu2 gyro (IMU2 yaw rate)",
    "phi": "phi (roll attitude)",
    "theta": "theta (pitch attitude)",
    "psi": "psi (heading)",
}


def describe_component(component: str | None, candidates: Sequence[str] = ()) -> str:
    """The decision in words: ``"engine (thrust lost)"``, ``"undetermined between p and phi"``."""
    if component is None:
        return "no alarm"
    if component != UNDETERMINED:
        return _WORDS.get(component, component)
    names = [str(c) for c in candidates]
    if not names:
        return "undetermined"
    listed = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return f"undetermined between {listed}"


@dataclass(frozen=True)
class Alarm:
    """One alarm episode of one check: from ``start_s`` to ``end_s`` above its threshold.

    Attributes
    ----------
    check : str
        The check's name.
    component : str
        What the check watches (an actuator component or a sensor column).
    kind : str
        ``"actuator"`` or ``"sensor"``.
    start_s, end_s : float
        Record time of the first and last sample above the threshold.
    peak : float
        Largest statistic over the episode, in units of the threshold.
    """

    check: str
    component: str
    kind: str
    start_s: float
    end_s: float
    peak: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "check": self.check,
            "component": self.component,
            "kind": self.kind,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "peak": self.peak,
        }


@dataclass(frozen=True)
class CheckResult:
    """What one check saw on the flight.

    Attributes
    ----------
    name, component, kind : str
    ran : bool
        Whether it ran (``False``: ``reason`` says why not).
    reason : str
        Why it did not run ("the flight has no column p_imu2"), else ``""``.
    threshold : float or None
        Its threshold (statistic units).
    peak : float or None
        Its largest statistic over the flight, in units of the threshold.
    first_alarm_s : float or None
    raises_alarms : bool
        Whether it can raise the alarm (evidence-only checks inform the decision and the words).
    """

    name: str
    component: str
    kind: str
    ran: bool
    reason: str = ""
    threshold: float | None = None
    peak: float | None = None
    first_alarm_s: float | None = None
    raises_alarms: bool = True

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "component": self.component,
            "kind": self.kind,
            "ran": self.ran,
            "reason": self.reason,
            "threshold": self.threshold,
            "peak": self.peak,
            "first_alarm_s": self.first_alarm_s,
            "raises_alarms": self.raises_alarms,
        }


@dataclass(frozen=True)
class Decision:
    """The monitor's verdict.

    Attributes
    ----------
    component : str or None
        ``engine``, ``aileron``, ``rudder``, ``elevator``, a sensor column, ``undetermined``; ``None``
        without an alarm.
    kind : str or None
        ``"actuator"``, ``"sensor"`` or ``None``.
    decided_s : float or None
        When the decision is made (first alarm + the hold time).
    candidates : tuple of str
        Components or sensors that explain the evidence, best first.
    evidence : tuple of str
        Sentences: what was seen, by which check, how far above its healthy bound.
    """

    component: str | None
    kind: str | None
    decided_s: float | None
    candidates: tuple[str, ...] = ()
    evidence: tuple[str, ...] = ()

    @property
    def text(self) -> str:
        return describe_component(self.component, self.candidates)

    def to_dict(self) -> dict[str, Any]:
        return {
            "component": self.component,
            "kind": self.kind,
            "text": self.text,
            "decided_s": self.decided_s,
            "candidates": list(self.candidates),
            "evidence": list(self.evidence),
        }


@dataclass(frozen=True)
class HealthReport:
    """The health monitor run on one flight (:meth:`aerofdi.HealthMonitor.evaluate`).

    Times are on the record's ``t`` axis and are when the monitor *knows* (every check is causal: the
    statistic at ``t`` uses samples up to ``t``).

    Attributes
    ----------
    first_alarm_s : float or None
        The first alarm of any alarm-raising check.
    alarms : tuple of Alarm
        Every alarm episode, in time order.
    decision : Decision
    checks : tuple of CheckResult
        One per check of the monitor, run or not.
    monitored_from_s : float or None
        First time any check had a statistic (the warm-up before it).
    duration_s : float
    notes : tuple of str
        What the data preparation did (repeated IMU messages set missing, ...).
    outside_trained_regime : tuple of dict
        The intervals in which the flight was outside the trained regime (bank, pitch attitude or speed
        beyond the healthy training range: the actuator checks' models extrapolate there), each with
        ``start_s``, ``end_s``, ``reason`` (what was exceeded, in words) and ``exceedances``: the actuator
        checks above their threshold there that did not alarm (``signal``, ``t_s``, ``peak``), as
        ``aerofdi monitor`` lists its start-up exceedances under the same name.
    regime_margin : float or None
        The factor over its threshold an actuator check needed to alarm in those intervals.
    """

    first_alarm_s: float | None
    alarms: tuple[Alarm, ...]
    decision: Decision
    checks: tuple[CheckResult, ...]
    monitored_from_s: float | None
    duration_s: float
    notes: tuple[str, ...] = field(default=())
    outside_trained_regime: tuple[dict[str, Any], ...] = field(default=())
    regime_margin: float | None = None

    @property
    def not_run(self) -> tuple[CheckResult, ...]:
        """The checks that could not run on this flight."""
        return tuple(c for c in self.checks if not c.ran)

    @property
    def text(self) -> str:
        """The result in plain words (what ``aerofdi health`` prints)."""
        lines = []
        if self.first_alarm_s is None:
            lines.append(f"no alarm over {self.duration_s:.1f} s of flight")
        else:
            lines.append(f"first alarm at {self.first_alarm_s:.1f} s; decision: {self.decision.text}")
            lines.extend(f"  - {sentence}" for sentence in self.decision.evidence)
            lines.append(f"{len(self.alarms)} alarm episode(s):")
            for alarm in self.alarms:
                lines.append(
                    f"  {alarm.start_s:7.1f} .. {alarm.end_s:7.1f} s  {alarm.check} ({alarm.component}), "
                    f"peak {alarm.peak:.2f} x threshold"
                )
        skipped = self.not_run
        if skipped:
            lines.append("checks that could not run:")
            lines.extend(f"  {c.name}: {c.reason}" for c in skipped)
        if self.outside_trained_regime:
            lines.append(
                "outside the trained regime (actuator checks alarm only above "
                f"{self.regime_margin:g} x threshold there):"
            )
            for interval in self.outside_trained_regime:
                seen = interval["exceedances"]
                lines.append(
                    f"  {interval['start_s']:7.1f} .. {interval['end_s']:7.1f} s  {interval['reason']}"
                    + (
                        "; above threshold, not alarms: "
                        + ", ".join(f"{e['signal']} at {e['t_s']:.1f} s ({e['peak']:.2f}x)" for e in seen)
                        if seen
                        else ""
                    )
                )
        lines.extend(f"note: {note}" for note in self.notes)
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (what ``aerofdi health --json`` prints)."""
        return {
            "first_alarm_s": self.first_alarm_s,
            "decision": self.decision.to_dict(),
            "alarms": [a.to_dict() for a in self.alarms],
            "checks": [c.to_dict() for c in self.checks],
            "checks_not_run": [{"name": c.name, "reason": c.reason} for c in self.not_run],
            "monitored_from_s": self.monitored_from_s,
            "duration_s": self.duration_s,
            "notes": list(self.notes),
            "outside_trained_regime": {
                "reason": "bank, pitch attitude or speed beyond the range of the healthy training flights: "
                "the actuator checks' models extrapolate",
                "regime_margin": self.regime_margin,
                "intervals": [dict(interval) for interval in self.outside_trained_regime],
            },
        }
