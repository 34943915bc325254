"""The JSBSim flight test bed: aircraft, trim, excitation, the fault chain in the loop, linearization.

``import aerofdi.sim`` is cheap: JSBSim itself is imported by the first :class:`Aircraft`.

Main entry points
-----------------
:func:`simulate`
    Fly a scenario (a shipped name, a TOML file or a :class:`Scenario`) and get a flight record.
:func:`simulate_to_file`
    Fly a scenario into a Parquet/CSV file; long flights stream to disk in bounded memory.
:func:`simulate_many`
    Many flights (scenarios or seeds) in parallel processes.
:func:`linearize`
    Continuous (and discretized) state-space model at a trim point, inputs in degrees.
:class:`Aircraft`, :func:`trim`
    Load any aircraft shipped in the ``jsbsim`` package quietly and trim it.
:func:`load_scenario`, :func:`list_scenarios`
    The TOML scenarios shipped in ``aerofdi/scenarios``.
"""

from __future__ import annotations

from aerofdi.data.conventions import COMMANDS, GNSS, LINKS, MEASURED, column_units
from aerofdi.sim.aircraft import (
    SURFACE_SIGNALS,
    SURFACES,
    Aircraft,
    EngineInfo,
    SurfaceMap,
    available_aircraft,
)
from aerofdi.sim.chain import CHANNELS, COMPONENTS, ActuatorFault, ChannelOutput, evaluate_chain
from aerofdi.sim.excitation import EXCITATION_KINDS, Excitation
from aerofdi.sim.flight import (
    FlightPlan,
    apply_sensor_faults,
    fly,
    make_record,
    plan_flight,
    simulate,
    simulate_many,
)
from aerofdi.sim.gnss import Gnss
from aerofdi.sim.linearize import LinearModel, linearize, linearize_schedule
from aerofdi.sim.scenario import (
    Noise,
    RunSettings,
    Scenario,
    SensorFault,
    list_scenarios,
    load_scenario,
    scenario_names,
)
from aerofdi.sim.stream import simulate_to_file
from aerofdi.sim.trim import TrimCondition, TrimResult, trim
from aerofdi.sim.turbulence import TURBULENCE_LEVELS, Turbulence

__all__ = [
    "CHANNELS",
    "COMMANDS",
    "COMPONENTS",
    "EXCITATION_KINDS",
    "GNSS",
    "LINKS",
    "MEASURED",
    "SURFACES",
    "SURFACE_SIGNALS",
    "TURBULENCE_LEVELS",
    "ActuatorFault",
    "Aircraft",
    "ChannelOutput",
    "EngineInfo",
    "Excitation",
    "FlightPlan",
    "Gnss",
    "LinearModel",
    "Noise",
    "RunSettings",
    "Scenario",
    "SensorFault",
    "SurfaceMap",
    "TrimCondition",
    "TrimResult",
    "Turbulence",
    "apply_sensor_faults",
    "available_aircraft",
    "column_units",
    "evaluate_chain",
    "fly",
    "linearize",
    "linearize_schedule",
    "list_scenarios",
    "load_scenario",
    "make_record",
    "plan_flight",
    "scenario_names",
    "simulate",
    "simulate_many",
    "simulate_to_file",
    "trim",
]
