"""Fault cases of the detection benchmark: kinds x sensors x magnitudes, applied after the flight."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerofdi.faults import Fault

__all__ = ["FAULT_KINDS", "RATE_SENSORS", "FaultCase", "SensorScale", "fault_cases"]

#: The sensor fault kinds of the benchmark (issue 7).
FAULT_KINDS = ("bias", "drift", "stuck", "scale", "saturation", "rate_saturation", "deadzone", "jam")
#: Sensors whose drift is a slope in deg/s^2 (the others, angles, drift in deg/s).
RATE_SENSORS = ("p", "q", "r")


@dataclass(frozen=True)
class SensorScale:
    """Per-sensor scales from paper 1's flight: clean std (``amplitude``), mean (``center``), noise std."""

    amplitude: float
    center: float
    noise: float


def _round(value: float) -> float:
    return float(f"{value:.3g}")


def _magnitudes(kind: str, scale: SensorScale, full: bool) -> list[float | None]:
    """Fault sizes in the sensor's units (the ``magnitude`` of a case)."""
    a = scale.amplitude
    table: dict[str, list[float | None]] = {
        "bias": [_round(3 * scale.noise), _round(10 * scale.noise)],  # 3 and 10 noise stds
        "drift": [0.05, 0.02],  # deg/s^2 (rates) or deg/s (angles); 0.05: paper 1, Section V
        "stuck": [None],  # frozen at its reading at the onset
        "scale": [1.2, 0.8],  # gain error about zero
        "saturation": [_round(1.0 * a), _round(0.5 * a)],  # limit about the trim value
        "rate_saturation": [_round(2.0 * a), _round(0.5 * a)],  # slew limit, units per second
        "deadzone": [_round(0.2 * a), _round(0.5 * a)],  # half width about the trim value
        "jam": [0.0],  # a dead channel reading zero
    }
    values = table[kind]
    return values if full else values[:1]


@dataclass(frozen=True)
class FaultCase:
    """One fault case: kind, sensor, magnitude (sensor units; ``None`` for ``stuck``) and its reference."""

    kind: str
    sensor: str
    magnitude: float | None
    reference: float

    def fault(self, onset_s: float) -> Fault:
        """The :class:`aerofdi.faults.Fault` starting at ``onset_s``."""
        m = self.magnitude
        params: dict[str, Any]
        if self.kind == "bias":
            params = {"value": m}
        elif self.kind == "drift":
            params = {"slope": m}
        elif self.kind == "stuck":
            params = {}
        elif self.kind == "scale":
            params = {"factor": m}
        elif self.kind == "saturation":
            params = {"limit": m, "reference": self.reference}
        elif self.kind == "rate_saturation":
            params = {"rate": m}
        elif self.kind == "deadzone":
            params = {"width": m, "reference": self.reference}
        else:
            params = {"value": m}
        return Fault(self.kind, onset_s=onset_s, params=params)

    def apply(self, t: np.ndarray, x: np.ndarray, onset_s: float) -> np.ndarray:
        """The faulty reading of the noisy signal ``x`` (fault after noise, as a real sensor would)."""
        return self.fault(onset_s).apply(t, x)

    def label(self) -> str:
        return f"{self.kind} {self.sensor} {self.magnitude}"


def fault_cases(
    sensors: Sequence[str],
    scales: dict[str, SensorScale],
    kinds: Sequence[str] = FAULT_KINDS,
    *,
    full: bool = True,
) -> list[FaultCase]:
    """Every kind x sensor x magnitude (``full=False``: the first magnitude of each kind)."""
    cases = []
    for kind in kinds:
        for sensor in sensors:
            for magnitude in _magnitudes(kind, scales[sensor], full):
                cases.append(FaultCase(kind, sensor, magnitude, scales[sensor].center))
    return cases
