"""Simulated flights: trim, excite, run the fault chain in the loop, log, fault the sensors.

:func:`simulate` runs one scenario and returns a flight record (a :class:`pandas.DataFrame`, columns in
:mod:`aerofdi.data.conventions`, metadata in ``record.attrs["aerofdi"]``). It works in three steps that can be
used on their own:

1. :func:`plan_flight` (NumPy only): the time grid, the commands (trim + excitation, paper 1 Section V /
   paper 2 Section VI) and the whole actuator fault chain, evaluated before the flight because the commands
   are open loop;
2. :func:`fly`: the JSBSim stepping loop. It sets the precomputed effective deflections through property
   nodes fetched once and logs a few raw properties through nodes into a flat buffer; everything else
   (angles in degrees, alpha, beta, airspeed, specific forces) is derived vectorized afterwards;
3. :func:`make_record`: flight-sensor faults and noise on the logged measurements (one clean flight can
   serve many sensor-fault cases: see :func:`apply_sensor_faults`), the record and its metadata.

Timing convention: row ``k`` is ``t_k = k dt``; it holds the state at ``t_k`` and the input applied from
``t_k`` to ``t_{k+1}`` (zero-order hold), and outputs such as the specific forces are evaluated at that
state and input. (JSBSim integrates at the start of each step, so the row-0 outputs come from a
zero-length evaluation with the first input.)

Randomness: everything random derives from the run's seed through independent
:class:`numpy.random.SeedSequence` streams (excitation jitter, pre-manoeuvre, JSBSim's turbulence
generator, the noise of each signal), so the same scenario and seed give the same bytes, in any process.
"""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from aerofdi.data.conventions import (
    COMMANDS,
    GNSS,
    GNSS_TIME,
    LINKS,
    MEASURED,
    REDUNDANT_GYROS,
    REDUNDANT_OF,
    column_units,
)
from aerofdi.errors import ConfigurationError, InputValueError, SimulationError
from aerofdi.faults import Fault, apply_faults, noise
from aerofdi.sim import _jsbsim
from aerofdi.sim.aircraft import SURFACE_SIGNALS, SURFACES, Aircraft
from aerofdi.sim.chain import ActuatorFault, ChannelOutput, evaluate_chain
from aerofdi.sim.gnss import GNSS_PROPERTIES, Gnss
from aerofdi.sim.scenario import Noise, Scenario, SensorFault, load_scenario
from aerofdi.sim.trim import KT_TO_FPS, TrimResult, trim

__all__ = [
    "FlightPlan",
    "apply_sensor_faults",
    "fly",
    "make_record",
    "plan_flight",
    "simulate",
    "simulate_many",
]

FORMAT = "aerofdi-flight"
FORMAT_VERSION = 1

_STREAM_EXCITATION, _STREAM_PREMANOEUVRE, _STREAM_TURBULENCE, _STREAM_JSBSIM = 1, 2, 3, 4
_STREAM_NOISE, _STREAM_SENSOR_FAULT, _STREAM_LINK_FAULT, _STREAM_GNSS = 5, 6, 7, 8
_ENGINE_SENSORS = ("rpm", "n1")
_NOISE_ORDER = MEASURED + LINKS + _ENGINE_SENSORS + REDUNDANT_GYROS  # appended: older streams unchanged
MP_CONTEXTS = ("spawn", "forkserver", "fork")  # how simulate_many may start its workers
#: Peak memory of an in-memory flight per record row (plan, log, record; measured ~670 B), with margin.
IN_MEMORY_BYTES_PER_ROW = 800

# Raw properties logged every step (converted afterwards).
_LOGGED = (
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "velocities/u-aero-fps",
    "velocities/v-aero-fps",
    "velocities/w-aero-fps",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
    "position/h-sl-ft",
    "forces/fbx-total-lbs",
    "forces/fby-total-lbs",
    "forces/fbz-total-lbs",
)


def _rng(seed: int, stream: int, sub: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream, sub)))


def _seed_int(seed: int, stream: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(stream,)).generate_state(1)[0] & 0x7FFFFFFF)


@dataclass(frozen=True)
class FlightPlan:
    """Everything about a flight that is known before JSBSim runs.

    Attributes
    ----------
    scenario : Scenario
    trim : TrimResult
    t : numpy.ndarray (N,)
        Record time, s.
    chain : dict
        Channel -> :class:`~aerofdi.sim.chain.ChannelOutput` (command, linkage, effective, linkage sensor).
    excitation : dict
        The realized excitation parameters (amplitudes, phases, multisine frequencies).
    premanoeuvre_deg : numpy.ndarray (M, 3)
        Absolute deflections of the random pre-manoeuvre flown before t = 0 (``M = 0``: none).
    premanoeuvre : dict
        Its realized amplitudes.
    turbulence_seed, jsbsim_seed : int
        Seeds given to JSBSim (``atmosphere/randomseed``, ``simulation/randomseed``).
    """

    scenario: Scenario
    trim: TrimResult
    t: np.ndarray
    chain: dict[str, ChannelOutput]
    excitation: dict[str, Any]
    premanoeuvre_deg: np.ndarray
    premanoeuvre: dict[str, Any]
    turbulence_seed: int
    jsbsim_seed: int

    @property
    def seed(self) -> int:
        """The run's seed."""
        return self.scenario.run.seed


def _limits(aircraft: Aircraft) -> dict[str, tuple[float, float]]:
    limits = {s: (aircraft.surfaces[s].lower_deg, aircraft.surfaces[s].upper_deg) for s in SURFACES}
    limits["engine"] = (0.0, 1.0)
    return limits


def plan_flight(scenario: Scenario, aircraft: Aircraft, trim_result: TrimResult) -> FlightPlan:
    """Commands and fault chain of ``scenario`` for an aircraft trimmed at ``trim_result`` (no JSBSim run).

    Raises
    ------
    aerofdi.errors.ConfigurationError
        The aircraft cannot drive all three surfaces, or a fault does not fit the flight.
    """
    _check_flight(scenario, aircraft)
    run = scenario.run
    seed = run.seed
    _check_size(scenario)
    t = np.arange(run.samples) * run.dt_s
    realized = scenario.excitation.realize(_rng(seed, _STREAM_EXCITATION))
    trims = _trims(trim_result)
    commands = _commands(scenario, t, realized, trims)
    limits = _limits(aircraft)
    _check_commands(aircraft, limits, commands)
    chain = evaluate_chain(
        t,
        commands,
        scenario.actuator_faults,
        limits=limits,
        trim=trims,
        rng=_rng(seed, _STREAM_LINK_FAULT),
    )
    pre, premanoeuvre = _premanoeuvre(scenario, trims)
    return FlightPlan(
        scenario=scenario,
        trim=trim_result,
        t=t,
        chain=chain,
        excitation=realized,
        premanoeuvre_deg=pre,
        premanoeuvre=premanoeuvre,
        turbulence_seed=_seed_int(seed, _STREAM_TURBULENCE),
        jsbsim_seed=_seed_int(seed, _STREAM_JSBSIM),
    )


def _check_flight(scenario: Scenario, aircraft: Aircraft) -> None:
    """The aircraft can fly the scenario: three surfaces, and the engine sensor its noise and faults name."""
    aircraft.require_surfaces()
    sensor = aircraft.engine.sensor_signal
    for name in scenario.noise.signals if scenario.noise.active else ():
        if name in _ENGINE_SENSORS and name != sensor:
            raise ConfigurationError(
                f"noise: signal {name!r} does not exist on the {aircraft.name} "
                f"(its engine sensor is {sensor!r})"
            )
    if sensor is None and any(
        item.surface == "engine" and item.component == "linkage_sensor" for item in scenario.actuator_faults
    ):
        raise ConfigurationError(f"actuator_fault: the {aircraft.name} has no engine speed sensor to fault")


def _check_size(scenario: Scenario) -> None:
    """A flight held in memory: its record must fit (long flights stream to disk instead)."""
    from aerofdi.data._budget import array_bytes, check_memory

    run = scenario.run
    check_memory(
        "duration_s",
        array_bytes(run.samples, IN_MEMORY_BYTES_PER_ROW, itemsize=1),
        f"a {run.duration_s:g}-s flight at dt_s = {run.dt_s:g} s ({run.samples:.3g} rows) held in memory",
        hint="Long flights stream to disk: aerofdi simulate -o FILE, or aerofdi.sim.simulate_to_file",
    )


def _trims(trim_result: TrimResult) -> dict[str, float]:
    trims = {s: float(trim_result.deflections_deg[SURFACE_SIGNALS[s]]) for s in SURFACES}
    trims["engine"] = trim_result.throttle
    return trims


def _commands(
    scenario: Scenario, t: np.ndarray, realized: Mapping[str, Any], trims: Mapping[str, float]
) -> dict[str, np.ndarray]:
    """Trim + excitation per channel at times ``t`` (the throttle stays at trim)."""
    deviation = scenario.excitation.signals(t, realized)
    commands = {s: trims[s] + deviation[:, i] for i, s in enumerate(SURFACES)}
    commands["engine"] = np.full(t.shape[0], trims["engine"])
    return commands


def _check_commands(
    aircraft: Aircraft, limits: Mapping[str, tuple[float, float]], commands: Mapping[str, np.ndarray]
) -> None:
    for surface in SURFACES:
        low, high = limits[surface]
        command = commands[surface]
        if command.min() < low - 1e-9 or command.max() > high + 1e-9:
            raise ConfigurationError(
                f"excitation: the {surface} command spans [{command.min():.3g}, {command.max():.3g}] deg but "
                f"the {aircraft.name} {surface} reaches only [{low:.3g}, {high:.3g}] deg"
            )


def _premanoeuvre(scenario: Scenario, trims: Mapping[str, float]) -> tuple[np.ndarray, dict[str, Any]]:
    """The random smooth surface pulse flown before t = 0 (``(M, 3)`` deflections) and its description."""
    run = scenario.run
    steps = round(run.initial_perturbation_s / run.dt_s) if run.initial_perturbation_deg > 0 else 0
    amplitudes = _rng(run.seed, _STREAM_PREMANOEUVRE).uniform(-1.0, 1.0, 3) * run.initial_perturbation_deg
    tau = np.arange(steps) * run.dt_s
    bump = np.sin(math.pi * tau / run.initial_perturbation_s) ** 2
    pre = (
        np.column_stack([trims[s] + amplitudes[i] * bump for i, s in enumerate(SURFACES)])
        if steps
        else np.zeros((0, 3))
    )
    premanoeuvre = {
        "amplitude_deg": run.initial_perturbation_deg,
        "duration_s": run.initial_perturbation_s if steps else 0.0,
        "realized_deg": amplitudes.tolist() if steps else [0.0, 0.0, 0.0],
    }
    return pre, premanoeuvre


def fly(
    aircraft: Aircraft, plan: FlightPlan, progress: Callable[[int, int], None] | None = None
) -> dict[str, np.ndarray]:
    """Run JSBSim through ``plan`` (the aircraft must be trimmed at ``plan.trim``).

    Parameters
    ----------
    aircraft : Aircraft
    plan : FlightPlan
    progress : callable, optional
        Called as ``progress(done_rows, total_rows)`` about 200 times.

    Returns
    -------
    dict
        The true (clean) measured signals in record units (:data:`~aerofdi.data.conventions.MEASURED`, plus
        the engine sensor ``rpm``/``n1`` when the aircraft has one), each ``(N,)``; for a scenario with a
        GNSS receiver also JSBSim's inertial states at every step, ``v_north v_east v_down`` (ft/s) and
        ``lat lon`` (deg), which :class:`~aerofdi.sim.gnss.Gnss` samples.

    Raises
    ------
    aerofdi.errors.SimulationError
        JSBSim failed or the flight diverged (non-finite values).
    """
    fdm = aircraft.fdm
    total = plan.t.shape[0]
    sensor = aircraft.engine.sensor_property
    # Always 14 nodes, so that one spelled-out loop serves every aircraft: without an engine sensor the last
    # one is the simulation clock, whose column is dropped. A GNSS receiver adds its 5 inertial states, in a
    # loop of its own (flights without one keep the 14-read loop).
    gnss = plan.scenario.gnss is not None
    names = (*_LOGGED, sensor or "simulation/sim-time-sec", *(GNSS_PROPERTIES if gnss else ()))
    nodes = [aircraft.node(name) for name in names]
    step_and_log = _step_and_log_gnss if gnss else _step_and_log
    get = type(nodes[0]).get_double_value
    throttle_setters = [aircraft.node(p).set_double_value for p in aircraft.engine.throttle_properties]
    throttle = plan.chain["engine"].effective
    # One row of 14 (19) doubles per step, packed into a preallocated buffer (no per-value append).
    row = struct.Struct(f"={len(nodes)}d")
    buffer = bytearray(total * row.size)
    run = fdm.run
    done = 0
    with _jsbsim.quiet():
        try:
            plan.scenario.turbulence.configure(aircraft, plan.turbulence_seed)
            fdm["simulation/randomseed"] = float(plan.jsbsim_seed)
            (set_da, to_da), (set_de, to_de), (set_dr, to_dr) = drives = aircraft.surface_drives()
            setters = tuple(setter for setter, _ in drives)
            for setter in throttle_setters:
                setter(float(throttle[0]))
            pre = plan.premanoeuvre_deg
            for a, e, r in zip(
                to_da(pre[:, 0]).tolist(), to_de(pre[:, 1]).tolist(), to_dr(pre[:, 2]).tolist(), strict=True
            ):
                set_da(a)
                set_de(e)
                set_dr(r)
                run()
            commands = (
                to_da(plan.chain["aileron"].effective).tolist(),
                to_de(plan.chain["elevator"].effective).tolist(),
                to_dr(plan.chain["rudder"].effective).tolist(),
            )
            for setter, first in zip(setters, commands, strict=True):
                setter(first[0])
            aircraft.evaluate()
            row.pack_into(buffer, 0, *map(get, nodes))
            mass_start = fdm["inertia/mass-slugs"]
            if np.any(throttle != throttle[0]):
                run = _run_with_throttle(fdm, throttle_setters, throttle[1:].tolist())
            chunk = max(1, total // 200)
            for start in range(1, total, chunk):
                stop = min(total, start + chunk)
                offsets = range(start * row.size, stop * row.size, row.size)
                step_and_log(
                    run,
                    setters,
                    [c[start:stop] for c in commands],
                    get,
                    nodes,
                    row.pack_into,
                    buffer,
                    offsets,
                )
                done = stop
                if progress is not None:
                    progress(done, total)
            mass_end = fdm["inertia/mass-slugs"]
        except SimulationError:
            raise
        except Exception as exc:  # JSBSim raises its own exception types
            at = plan.t[min(done, total - 1)]
            raise SimulationError(f"plan: JSBSim failed near t = {at:.2f} s ({exc})") from None
    if progress is not None and total == 1:
        progress(1, 1)
    raw = np.frombuffer(buffer, dtype=float).reshape(total, len(nodes))
    return _convert(raw, plan.t, mass_start, mass_end, aircraft.engine.sensor_signal)


def _step_and_log_gnss(
    run: Callable[[], object],
    setters: Sequence[Callable[[float], object]],
    commands: Sequence[Sequence[float]],
    get: Callable[[Any], float],
    nodes: Sequence[Any],
    pack_into: Callable[..., None],
    buffer: bytearray,
    offsets: Iterable[int],
) -> None:
    """:func:`_step_and_log` for a flight with a GNSS receiver: 19 nodes (its 5 inertial states added)."""
    p, q, r, u, v, w, phi, theta, psi, h, fx, fy, fz, engine, vn, ve, vd, lat, lon = nodes
    set_da, set_de, set_dr = setters
    for da, de, dr, offset in zip(*commands, offsets, strict=True):
        set_da(da)
        set_de(de)
        set_dr(dr)
        run()
        pack_into(
            buffer, offset, get(p), get(q), get(r), get(u), get(v), get(w), get(phi), get(theta), get(psi),
            get(h), get(fx), get(fy), get(fz), get(engine), get(vn), get(ve), get(vd), get(lat), get(lon)
        )  # fmt: skip


def _step_and_log(
    run: Callable[[], object],
    setters: Sequence[Callable[[float], object]],
    commands: Sequence[Sequence[float]],
    get: Callable[[Any], float],
    nodes: Sequence[Any],
    pack_into: Callable[..., None],
    buffer: bytearray,
    offsets: Iterable[int],
) -> None:
    """For each row of ``commands``: set the three surface drives, step JSBSim once, log the 14 nodes.

    This loop is the flight's cost floor (``bench/simulate.py``), so each step does as little as Python
    allows: the reads are spelled out (``get(node)`` from bytecode is cheaper than ``map(get, nodes)``), and
    their values go straight into ``buffer`` at the next offset through one ``struct`` call, with no tuple and
    no growing array (``array.extend`` costs about 30 ns per value; ``pack_into`` about 10).
    """
    p, q, r, u, v, w, phi, theta, psi, h, fx, fy, fz, engine = nodes
    set_da, set_de, set_dr = setters
    for da, de, dr, offset in zip(*commands, offsets, strict=True):
        set_da(da)
        set_de(de)
        set_dr(dr)
        run()
        pack_into(
            buffer, offset, get(p), get(q), get(r), get(u), get(v), get(w), get(phi), get(theta), get(psi),
            get(h), get(fx), get(fy), get(fz), get(engine)
        )  # fmt: skip


def _run_with_throttle(
    fdm: Any, setters: Sequence[Callable[[float], object]], values: Sequence[float]
) -> Callable[[], object]:
    """``fdm.run`` preceded by setting the next throttle value on every engine (for engine-chain faults)."""
    rows = iter(values)
    run = fdm.run

    def run_with_throttle() -> object:
        value = next(rows)
        for setter in setters:
            setter(value)
        return run()

    return run_with_throttle


def _convert(
    raw: np.ndarray,
    t: np.ndarray,
    mass_start: float,
    mass_end: float,
    sensor_signal: str | None,
    *,
    span: tuple[float, float] | None = None,
    psi: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Logged raw rows -> record units. A part of a flight passes the flight's time ``span`` (mass
    interpolation) and its ``psi`` (rad, unwrapped across parts)."""
    if not np.all(np.isfinite(raw)):
        row = int(np.argwhere(~np.isfinite(raw))[0][0])
        raise SimulationError(f"plan: the flight diverged (non-finite JSBSim state from t = {t[row]:.2f} s)")
    # Column views of the row-major log; each ufunc writes a fresh contiguous column (no transpose).
    to_deg = 180.0 / math.pi
    u, v, w, h = (raw[:, k].copy() for k in (3, 4, 5, 9))
    speed = np.sqrt(u * u + v * v + w * w)
    first, last = (float(t[0]), float(t[-1])) if span is None else span
    inverse_mass = 1.0 / (mass_start + (mass_end - mass_start) * (t - first) / max(last - first, 1e-12))
    if psi is None:
        psi = raw[:, 8]
        psi = np.unwrap(psi) if np.any(np.abs(np.diff(psi)) > math.pi) else psi
    clean = {
        "p": raw[:, 0] * to_deg,
        "q": raw[:, 1] * to_deg,
        "r": raw[:, 2] * to_deg,
        "beta": np.arcsin(v / speed) * to_deg,  # = atan2(v, hypot(u, w)), one pass cheaper
        "alpha": np.arctan2(w, u) * to_deg,
        "u": u,
        "v": v,
        "w": w,
        "phi": raw[:, 6] * to_deg,
        "theta": raw[:, 7] * to_deg,
        "psi": psi * to_deg,
        "vt_kt": speed * (1.0 / KT_TO_FPS),
        "h": h,
        "ax": raw[:, 10] * inverse_mass,  # specific forces
        "ay": raw[:, 11] * inverse_mass,
        "az": raw[:, 12] * inverse_mass,
    }
    if sensor_signal is not None:
        clean[sensor_signal] = raw[:, 13].copy()
    if raw.shape[1] > 14:  # a GNSS receiver's inertial states
        for column, name in enumerate(("v_north", "v_east", "v_down", "lat", "lon"), start=14):
            clean[name] = raw[:, column].copy()
    return clean


# --------------------------------------------------------------------------------------------------
# sensors and the record


def _reading(
    t: np.ndarray,
    true: np.ndarray,
    faults: Sequence[Fault],
    noise_settings: Noise,
    signal: str,
    seed: int,
    fault_stream: int,
) -> np.ndarray:
    """A sensor's output: faults applied to (true + intrinsic noise); may return ``true`` itself.

    A redundant gyro (``p_2`` ...) gets noise when its primary does, from a stream of its own.
    """
    value = true
    if noise_settings.active and REDUNDANT_OF.get(signal, signal) in noise_settings.signals:
        rng = _rng(seed, _STREAM_NOISE, _NOISE_ORDER.index(signal))
        value = noise(t, true, rng=rng, snr=noise_settings.snr, snr_kind=noise_settings.kind)
    if faults:
        value = apply_faults(t, value, faults, rng=_rng(seed, fault_stream, _NOISE_ORDER.index(signal)))
    return value


def _sensor_reading(
    t: np.ndarray,
    true: np.ndarray,
    name: str,
    sensor_faults: Sequence[SensorFault],
    noise_settings: Noise,
    seed: int,
) -> np.ndarray:
    """A flight sensor's output (a redundant gyro reads its primary's true rate): its noise and the
    scenario's faults on it, a ``reference = "trim"`` resolved to its first true value."""
    faults = [item.fault.resolved(float(true[0])) for item in sensor_faults if item.signal == name]
    return _reading(t, true, faults, noise_settings, name, seed, _STREAM_SENSOR_FAULT)


def _linkage_sensor_faults(faults: Iterable[ActuatorFault], channel: str, trim_value: float) -> list[Fault]:
    return [
        item.fault.resolved(trim_value)
        for item in faults
        if item.surface == channel and item.component == "linkage_sensor"
    ]


def _metadata(plan: FlightPlan, aircraft: Aircraft, columns: Sequence[str]) -> dict[str, Any]:
    from aerofdi._version import package_version

    scenario = plan.scenario
    surfaces = {
        SURFACE_SIGNALS[s]: {
            "surface": s,
            "property": aircraft.surfaces[s].position_property,
            "lower_deg": aircraft.surfaces[s].lower_deg,
            "upper_deg": aircraft.surfaces[s].upper_deg,
        }
        for s in SURFACES
    }
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "aerofdi_version": package_version(),
        "jsbsim_version": _jsbsim.jsbsim().__version__,
        "source": "simulation",
        "scenario": scenario.name,
        "description": scenario.description,
        "scenario_source": scenario.source,
        "aircraft": aircraft.name,
        "trim": plan.trim.to_dict(),
        "dt_s": scenario.run.dt_s,
        "duration_s": scenario.run.duration_s,
        "samples": int(plan.t.shape[0]),
        "seed": scenario.run.seed,
        "excitation": {**scenario.excitation.to_dict(), "realized": plan.excitation},
        "initial_perturbation": plan.premanoeuvre,
        "noise": scenario.noise.to_dict(),
        "turbulence": {**scenario.turbulence.to_dict(), "seed": plan.turbulence_seed},
        "gnss": None if scenario.gnss is None else scenario.gnss.to_dict(),
        "redundant_gyros": list(REDUNDANT_GYROS) if scenario.redundant_gyros else [],
        "jsbsim_seed": plan.jsbsim_seed,
        "faults": scenario.faults,
        "surfaces": surfaces,
        "engine": {
            "count": aircraft.engine.count,
            "sensor": aircraft.engine.sensor_signal,
            "sensor_property": aircraft.engine.sensor_property,
        },
        "units": {name: column_units(name) for name in columns},
        "conventions": {
            "deflections": "da de dr: total deflection (trim + excitation) the aerodynamic tables read, deg",
            "timing": "row k: state at t_k and the input held from t_k to t_k+1",
            "snr": "SNR s: noise std = std(clean signal) / s (snr_kind 'std'); variance ratio for 'power'",
            "true_columns": "*_true: before sensor faults and noise; da_link_true: true linkage position; "
            "da_true: effective deflection the aerodynamics used",
            **(
                {
                    "gnss": "gnss_*: a value only in the row where a fix is delivered (NaN elsewhere); "
                    "gnss_t: the time of that fix (t minus the latency)"
                }
                if scenario.gnss is not None
                else {}
            ),
        },
    }


def make_record(plan: FlightPlan, clean: Mapping[str, np.ndarray], aircraft: Aircraft) -> pd.DataFrame:
    """Apply sensor noise and faults to a flown plan and assemble the record.

    Columns as in :mod:`aerofdi.data.conventions`, metadata in ``record.attrs["aerofdi"]``.
    """
    scenario = plan.scenario
    t = plan.t
    seed = scenario.run.seed
    sensor = aircraft.engine.sensor_signal
    measured_names = MEASURED + ((sensor,) if sensor else ())
    data: dict[str, np.ndarray] = {"t": t}
    twins = REDUNDANT_GYROS if scenario.redundant_gyros else ()
    for name in (*MEASURED, *twins):
        true = clean[REDUNDANT_OF.get(name, name)]
        data[name] = _sensor_reading(t, true, name, scenario.sensor_faults, scenario.noise, seed)
    if sensor:
        faults = _linkage_sensor_faults(scenario.actuator_faults, "engine", float(clean[sensor][0]))
        data[sensor] = _reading(t, clean[sensor], faults, scenario.noise, sensor, seed, _STREAM_SENSOR_FAULT)
    for surface, command in zip(SURFACES, COMMANDS[:3], strict=True):
        data[command] = plan.chain[surface].command
    data["thr_cmd"] = plan.chain["engine"].command
    gnss_true: dict[str, np.ndarray] = {}
    if scenario.gnss is not None:
        gnss_true = scenario.gnss.sample(clean, t, scenario.run.dt_s)
        data.update(_gnss_readings(scenario.gnss, gnss_true, scenario.sensor_faults, seed))
    trims = {s: float(plan.trim.deflections_deg[SURFACE_SIGNALS[s]]) for s in SURFACES}
    for surface, link in zip(SURFACES, LINKS, strict=True):
        output = plan.chain[surface]
        if scenario.noise.active and link in scenario.noise.signals:
            faults = _linkage_sensor_faults(scenario.actuator_faults, surface, trims[surface])
            data[link] = _reading(t, output.linkage, faults, scenario.noise, link, seed, _STREAM_LINK_FAULT)
        else:
            data[link] = output.linkage_measured
    for name in measured_names:
        data[f"{name}_true"] = clean[name]
    for name in twins:
        data[f"{name}_true"] = clean[REDUNDANT_OF[name]]
    for name in GNSS if gnss_true else ():
        data[f"{name}_true"] = gnss_true[name]
    for surface, link in zip(SURFACES, LINKS, strict=True):
        data[f"{link}_true"] = plan.chain[surface].linkage
    data["thr_link_true"] = plan.chain["engine"].linkage
    for surface in SURFACES:
        data[f"{SURFACE_SIGNALS[surface]}_true"] = plan.chain[surface].effective
    data["thr_true"] = plan.chain["engine"].effective
    names = list(data)
    block = np.empty((t.shape[0], len(names)), order="F")  # one block, no copy in the DataFrame
    for column, name in enumerate(names):
        block[:, column] = data[name]
    record = pd.DataFrame(block, columns=names, copy=False)
    record.attrs["aerofdi"] = _metadata(plan, aircraft, list(record.columns))
    return record


def _gnss_readings(
    gnss: Any, true: Mapping[str, np.ndarray], sensor_faults: Sequence[SensorFault], seed: int
) -> dict[str, np.ndarray]:
    """The receiver's readings (noise and faults on its fix series) and ``gnss_t``."""
    faults: dict[str, list[Fault]] = {}
    for item in sensor_faults:
        if item.signal in GNSS:
            rows = np.flatnonzero(np.isfinite(true[item.signal]))
            first = float(true[item.signal][rows[0]]) if rows.size else 0.0
            faults.setdefault(item.signal, []).append(item.fault.resolved(first))
    return gnss.readings(true, _rng(seed, _STREAM_GNSS), faults, fault_rng=_rng(seed, _STREAM_GNSS, 1))


def apply_sensor_faults(
    record: pd.DataFrame,
    sensor_faults: Sequence[SensorFault] = (),
    *,
    noise_settings: Noise | None = None,
    seed: int = 0,
    gnss: Gnss | None = None,
) -> pd.DataFrame:
    """Recompute a simulated record's measured flight-sensor columns from its ``*_true`` columns.

    One clean flight then serves many sensor-fault cases (DESIGN.md, "Simulation"). Linkage-sensor
    columns and everything else are kept; the metadata's ``faults`` (sensor part), ``noise`` and
    ``sensor_seed`` are updated.

    Parameters
    ----------
    record : pandas.DataFrame
        A simulated record (it needs ``t`` and ``<signal>_true`` for every measured signal).
    sensor_faults : sequence of SensorFault
    noise_settings : Noise, optional
        Default: no noise.
    seed : int
        Seeds the noise (same streams as :func:`simulate`, so the same seed gives the same noise).
    gnss : Gnss, optional
        Recompute the GNSS readings too (from ``gnss_*_true``) with this receiver's noise. By default they
        are recomputed only when ``sensor_faults`` fault a GNSS reading, with the receiver of the record's
        metadata; otherwise they are kept.
    """
    noise_settings = Noise() if noise_settings is None else noise_settings
    missing = [f"{name}_true" for name in MEASURED if f"{name}_true" not in record.columns]
    if "t" not in record.columns or missing:
        raise InputValueError(
            f"record: not a simulated record (missing {', '.join(['t', *missing][:4])} ...)"
        )
    for item in sensor_faults:
        if not isinstance(item, SensorFault):
            raise InputValueError(f"sensor_faults: expected SensorFault objects, got {type(item).__name__}")
    t = record["t"].to_numpy(float)
    out = record.copy()
    redundant = [name for name in REDUNDANT_GYROS if f"{name}_true" in record.columns]
    unread = sorted(
        {item.signal for item in sensor_faults if item.signal in REDUNDANT_GYROS} - set(redundant)
    )
    if unread:
        raise InputValueError(
            f"sensor_faults: the record has no redundant gyro {unread[0]!r} ({unread[0]}_true)"
        )
    for name in (*MEASURED, *redundant):
        true = record[f"{name}_true"].to_numpy(float)
        out[name] = _sensor_reading(t, true, name, sensor_faults, noise_settings, seed)
    metadata = dict(record.attrs.get("aerofdi", {}))
    if gnss is not None or any(item.signal in GNSS for item in sensor_faults):
        needed = [f"{name}_true" for name in GNSS] + [GNSS_TIME]
        absent = [name for name in needed if name not in record.columns]
        if absent:
            raise InputValueError(f"record: no GNSS receiver columns ({', '.join(absent[:3])} ...)")
        receiver = gnss
        if receiver is None:
            if not isinstance(metadata.get("gnss"), Mapping):
                raise InputValueError("gnss: the record's metadata names no receiver; give one")
            receiver = Gnss.from_dict(metadata["gnss"])
        true_columns = {name: record[f"{name}_true"].to_numpy(float) for name in GNSS}
        true_columns[GNSS_TIME] = record[GNSS_TIME].to_numpy(float)
        for name, values in _gnss_readings(receiver, true_columns, sensor_faults, seed).items():
            out[name] = values
        metadata["gnss"] = receiver.to_dict()
    kept = [f for f in metadata.get("faults", []) if f.get("component") != "sensor"]
    metadata["faults"] = [item.to_dict() for item in sensor_faults] + kept
    metadata["noise"] = noise_settings.to_dict()
    metadata["sensor_seed"] = seed
    out.attrs["aerofdi"] = metadata
    return out


# --------------------------------------------------------------------------------------------------
# entry points


def simulate(
    scenario: Scenario | str | os.PathLike[str] = "seed1-healthy",
    *,
    seed: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> pd.DataFrame:
    """Fly a scenario in JSBSim and return its flight record.

    Parameters
    ----------
    scenario : Scenario, str or path
        A :class:`~aerofdi.sim.scenario.Scenario`, a shipped scenario name (``aerofdi scenarios``) or a TOML
        file.
    seed : int, optional
        Overrides the scenario's ``[run] seed``.
    progress : callable, optional
        ``progress(done_rows, total_rows)``.

    Returns
    -------
    pandas.DataFrame
        Column ``t`` and the signals of :mod:`aerofdi.data.conventions`; metadata (aircraft, trim, dt, seed,
        excitation, noise with its SNR kind, turbulence, every injected fault with its component, kind,
        parameters, onset and end) in ``record.attrs["aerofdi"]``.

    Raises
    ------
    aerofdi.errors.ScenarioError, aerofdi.errors.UnknownAircraftError, aerofdi.errors.TrimFailureError,
    aerofdi.errors.ConfigurationError, aerofdi.errors.SimulationError

    Examples
    --------
    >>> from aerofdi.sim import simulate
    >>> record = simulate("seed2-fig09-aileron-linkage-stuck")  # doctest: +SKIP
    >>> record[["t", "da_cmd", "da_link", "da_true"]].tail(1)  # doctest: +SKIP
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if seed is not None:
        scenario = scenario.with_seed(seed)
    _check_size(scenario)  # before JSBSim loads and trims
    aircraft = Aircraft(scenario.aircraft, dt=scenario.run.dt_s)
    aircraft.require_surfaces()
    trim_result = trim(aircraft, scenario.trim)
    plan = plan_flight(scenario, aircraft, trim_result)
    clean = fly(aircraft, plan, progress)
    return make_record(plan, clean, aircraft)


def _job(scenario: Scenario, output: str | None) -> pd.DataFrame | str:
    if output is None:
        return simulate(scenario)
    from aerofdi.sim.stream import simulate_to_file  # long flights stream to the file

    simulate_to_file(scenario, output)
    return output


def _dask_job(scenario: Scenario, output: str | None) -> pd.DataFrame | str:
    from aerofdi.sim.montecarlo import one_thread_per_process

    one_thread_per_process()
    return _job(scenario, output)


def _fly_on_client(
    client: Any,
    scenarios: Sequence[Scenario],
    outputs: Sequence[str | None],
    progress: Callable[[int, int], None] | None,
) -> list[Any]:
    """One Dask task per flight; the first failed flight stops the set with its own error."""
    from distributed import as_completed as dask_completed

    futures = client.map(_dask_job, list(scenarios), list(outputs), pure=False)
    try:
        for done, future in enumerate(dask_completed(futures), start=1):
            future.result()  # raises the flight's own exception
            if progress is not None:
                progress(done, len(futures))
        return client.gather(futures)
    except BaseException:
        client.cancel(futures)
        raise


def _simulate_on_client(
    client: Any,
    scenarios: Any,
    seeds: Sequence[int] | None,
    processes: int | None,
    output_dir: str | os.PathLike[str] | None,
    progress: Callable[[int, int], None] | None,
) -> list[Any]:
    """:func:`simulate_many` with a Dask client: the same jobs, one task each (:func:`_fly_on_client`)."""
    from aerofdi.sim.montecarlo import _jobs, _scenarios, count_jobs

    if processes is not None:
        raise InputValueError("processes: a Dask client brings its own workers; give one or the other")
    loaded = _scenarios(scenarios)
    count_jobs(loaded, seeds)
    folder = None
    if output_dir is not None:
        folder = Path(output_dir)
        if not folder.is_dir():
            raise InputValueError(f"output_dir: {str(folder)!r} is not a folder")
    jobs = list(_jobs(loaded, seeds, folder))
    results = _fly_on_client(client, [job[0] for job in jobs], [job[1] for job in jobs], progress)
    if output_dir is not None:
        return [Path(str(result)) for result in results]
    return results


def simulate_many(
    scenarios: Scenario | str | Sequence[Scenario | str],
    *,
    seeds: Sequence[int] | None = None,
    processes: int | None = None,
    output_dir: str | os.PathLike[str] | None = None,
    mp_context: str = "spawn",
    progress: Callable[[int, int], None] | None = None,
    client: Any = None,
) -> list[pd.DataFrame] | list[Path]:
    """Fly many scenarios (or one scenario with many seeds) in parallel processes or as Dask tasks.

    JSBSim runs single-threaded and separate processes give bit-identical records, so flights scale with
    the number of cores (threads would not). With a Dask ``client`` each flight is one task on its
    cluster (one machine or many): the records are the same bytes whichever engine flew them, because
    everything random derives from the scenario's seed (module notes).

    Parameters
    ----------
    scenarios : Scenario, name, path or a sequence of them
    seeds : sequence of int, optional
        With one scenario: fly it once per seed (any sequence, e.g. a ``range``: jobs are made lazily,
        :func:`aerofdi.sim.montecarlo.simulate_iter`). With several: one seed per scenario.
    processes : int, optional
        Worker processes (default: ``os.cpu_count()``); 1 runs in this process.
    output_dir : path, optional
        Write each record to ``<output_dir>/<scenario>-seed<seed>.parquet`` and return the paths instead
        of the records (keeps memory flat for hundreds of flights).
    mp_context : str
        ``"spawn"`` (default, safe everywhere), ``"forkserver"`` or ``"fork"`` (fastest start, Linux).
    progress : callable, optional
        Called as ``progress(flights_done, flights_total)`` each time a flight finishes.
    client : distributed.Client, optional
        Fly the flights as tasks of this Dask client's cluster instead of local processes
        (``processes`` and ``mp_context`` then do not apply). With ``output_dir`` the workers write the
        records there, so it must be a folder they share; without it the records come back to the
        client.

    Returns
    -------
    list
        Records (or paths) in the order of the jobs.

    Raises
    ------
    aerofdi.errors.ResourceLimitError
        The records (without ``output_dir``) or the list of paths would not fit in memory.
    aerofdi.errors.InputValueError
        Bad ``seeds``, ``processes``, ``mp_context`` or ``output_dir``; ``processes`` with ``client``.
    aerofdi.errors.AerofdiError
        The first failed flight's own error (the pending flights are cancelled).
    """
    from aerofdi.sim.montecarlo import collect  # lazy scheduling: memory does not grow with the seeds

    if client is not None:
        return _simulate_on_client(client, scenarios, seeds, processes, output_dir, progress)

    return collect(
        scenarios,
        seeds=seeds,
        processes=processes,
        output_dir=output_dir,
        mp_context=mp_context,
        progress=progress,
    )
