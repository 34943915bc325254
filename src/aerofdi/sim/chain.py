"""The actuator fault chain (NumPy only): command -> linkage -> surface, and the linkage sensor.

Per channel (DESIGN.md, "Simulation"; paper 2, Section II, Table 1 and Fig. 1)::

    command --(linkage faults)--> linkage position l_act --(surface faults)--> effective deflection
                                      |
                                      +--(linkage-sensor faults)--> linkage sensor reading l_msmt

* ``command`` is ``delta_com`` (trim + excitation), deg; for the engine the normalized throttle (0–1).
* ``linkage`` (``l_act``) is clipped to the surface's physical range (the actuator stops; 0–1 for the
  throttle) after the linkage faults.
* ``effective`` (``delta_act``) is what the aerodynamic tables see; for the engine, the throttle setting the
  engine actually gets (``delta_T,act``). It is clipped to the same range.
* ``linkage_measured`` (``l_msmt``) is the linkage sensor's reading of ``l_act`` with its own faults (paper 2,
  Table 2). The engine has no linkage sensor: its sensor is the RPM (or N1) sensor, measured on the
  engine's response, so ``linkage_sensor`` faults on ``engine`` apply to that reading after the flight
  (see :func:`aerofdi.sim.flight.simulate`).

Because the commands are open loop (trim + excitation), the whole chain is a pure function of the command
history and is evaluated vectorized before the flight; the stepping loop only feeds the precomputed
effective deflections to JSBSim. A fault with ``reference = "trim"`` acts about the channel's trim value.
Where the faults of paper 2 land in Table 3: a linkage fault gives case 3, a surface fault case 4, a
linkage-sensor fault case 2, and faults in more than one component case 5.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerofdi.errors import ConfigurationError
from aerofdi.faults import LINKAGE_KINDS, LINKAGE_SENSOR_KINDS, SURFACE_KINDS, Fault

__all__ = [
    "CHANNELS",
    "COMPONENTS",
    "ActuatorFault",
    "ChannelOutput",
    "allowed_kinds",
    "evaluate_chain",
]

#: The chain's channels: three surfaces and the engine (throttle).
CHANNELS = ("aileron", "elevator", "rudder", "engine")
#: Where in a channel a fault sits.
COMPONENTS = ("linkage", "surface", "linkage_sensor")
_ALLOWED = {"linkage": LINKAGE_KINDS, "surface": SURFACE_KINDS, "linkage_sensor": LINKAGE_SENSOR_KINDS}
#: Paper 2, Table 3 case a single-component fault produces.
TABLE3_CASE = {"linkage_sensor": 2, "linkage": 3, "surface": 4}


def allowed_kinds(component: str) -> tuple[str, ...]:
    """Fault kinds a chain component can have (``linkage``, ``surface``, ``linkage_sensor``)."""
    if component not in COMPONENTS:
        raise ConfigurationError(
            f"component: unknown component {component!r} (expected one of: {', '.join(COMPONENTS)})"
        )
    return tuple(_ALLOWED[component])


@dataclass(frozen=True)
class ActuatorFault:
    """A fault placed in the chain: which channel, which component, which :class:`~aerofdi.faults.Fault`.

    Parameters
    ----------
    surface : str
        ``aileron``, ``elevator``, ``rudder`` or ``engine``.
    component : str
        ``linkage``, ``surface`` (for the engine: the engine itself) or ``linkage_sensor`` (for the engine:
        the RPM/N1 sensor).
    fault : Fault
        Its kind must suit the component (:data:`~aerofdi.faults.LINKAGE_KINDS`,
        :data:`~aerofdi.faults.SURFACE_KINDS`, :data:`~aerofdi.faults.LINKAGE_SENSOR_KINDS`).
    """

    surface: str
    component: str
    fault: Fault

    def __post_init__(self) -> None:
        if self.surface not in CHANNELS:
            raise ConfigurationError(
                f"surface: unknown channel {self.surface!r} (expected one of: {', '.join(CHANNELS)})"
            )
        if self.component not in COMPONENTS:
            raise ConfigurationError(
                f"component: unknown component {self.component!r} (expected one of: {', '.join(COMPONENTS)})"
            )
        if not isinstance(self.fault, Fault):
            raise ConfigurationError(f"fault: expected a Fault, got {type(self.fault).__name__}")
        allowed = _ALLOWED[self.component]
        if self.fault.kind not in allowed:
            raise ConfigurationError(
                f"kind: a {self.component} fault cannot be {self.fault.kind!r} "
                f"(expected one of: {', '.join(allowed)})"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description: ``surface``, ``component`` and the fault's fields."""
        return {"surface": self.surface, "component": self.component, **self.fault.to_dict()}


@dataclass(frozen=True)
class ChannelOutput:
    """The chain's signals for one channel, each ``(N,)``.

    Attributes
    ----------
    command : numpy.ndarray
        ``delta_com`` (deg; throttle normalized).
    linkage : numpy.ndarray
        True linkage position ``l_act``.
    effective : numpy.ndarray
        Effective deflection ``delta_act`` sent to JSBSim.
    linkage_measured : numpy.ndarray or None
        Linkage sensor reading ``l_msmt`` (``None`` for the engine).
    """

    command: np.ndarray
    linkage: np.ndarray
    effective: np.ndarray
    linkage_measured: np.ndarray | None


def _resolve(faults: Sequence[ActuatorFault], trim_value: float) -> list[Fault]:
    return [item.fault.resolved(trim_value) for item in faults]


def evaluate_chain(
    t: Any,
    commands: Mapping[str, Any],
    faults: Sequence[ActuatorFault] = (),
    *,
    limits: Mapping[str, tuple[float, float]],
    trim: Mapping[str, float],
    rng: np.random.Generator | None = None,
) -> dict[str, ChannelOutput]:
    """Evaluate the chain for every channel in ``commands``.

    Parameters
    ----------
    t : array_like (N,)
        Time, s.
    commands : mapping
        Channel name -> command ``(N,)`` (deg; throttle normalized).
    faults : sequence of ActuatorFault
        Applied in the given order within each component.
    limits : mapping
        Channel -> (lower, upper) physical range; linkage and effective deflection are clipped to it.
    trim : mapping
        Channel -> trim value (resolves ``reference = "trim"``).
    rng : numpy.random.Generator, optional
        For linkage-sensor noise faults.

    Returns
    -------
    dict
        Channel -> :class:`ChannelOutput`.

    Raises
    ------
    aerofdi.errors.ConfigurationError
        A fault on a channel missing from ``commands``.
    """
    t = np.asarray(t, dtype=float)
    for item in faults:
        if item.surface not in commands:
            raise ConfigurationError(f"faults: a fault on {item.surface!r}, which this flight does not drive")
    outputs: dict[str, ChannelOutput] = {}
    for channel, command in commands.items():
        command = np.asarray(command, dtype=float)
        lower, upper = limits[channel]
        trim_value = float(trim[channel])
        mine = [item for item in faults if item.surface == channel]
        linkage = command.copy()
        for fault in _resolve([f for f in mine if f.component == "linkage"], trim_value):
            linkage = fault.apply(t, linkage)
        linkage = np.clip(linkage, lower, upper)
        effective = linkage.copy()
        for fault in _resolve([f for f in mine if f.component == "surface"], trim_value):
            effective = fault.apply(t, effective)
        effective = np.clip(effective, lower, upper)
        measured = None
        if channel != "engine":
            measured = linkage.copy()
            for fault in _resolve([f for f in mine if f.component == "linkage_sensor"], trim_value):
                measured = fault.apply(t, measured, rng=rng)
        outputs[channel] = ChannelOutput(command, linkage, effective, measured)
    return outputs
