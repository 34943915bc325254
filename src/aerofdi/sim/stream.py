"""Flights too long for memory, flown straight into a file (Parquet row groups or CSV blocks).

:func:`simulate_to_file` is :func:`aerofdi.sim.simulate` followed by :func:`aerofdi.write_flight` for a
short flight (the same bytes), and for a long one (more than :data:`STREAM_ROWS` rows) a streamed flight
whose memory does not grow with its duration: the plan, the stepping loop and the sensor model all work
on chunks of :data:`~aerofdi.data.stream.CHUNK_ROWS` rows.

How a chunked flight stays the flight :func:`~aerofdi.sim.flight.simulate` would fly (the record equals
the in-memory one to rounding, ``tests/test_stream.py`` checks it on every kind of fault):

* commands are pure functions of time (the excitation is evaluated on ``[0, chunk, t_end]`` so that a
  chirp sees the flight's span), so each chunk's plan is computed when it is flown;
* every fault of the chain and of the sensors is causal with a one-sample memory: a frozen value, a
  rate-limited output and a point-wise fault all continue exactly from the previous output sample, so each
  fault is applied to its chunk preceded by its own last output (and that sample is dropped again);
* noise draws every sample, so a generator is positioned where the whole-flight draw would stand at the
  start of the fault's draws, and draws chunk by chunk (the same numbers); a level given as an SNR needs
  the standard deviation of the whole signal, computed in a pass over the chunks before the draws;
* the stepping loop writes its raw rows to an unnamed temporary file beside the output; the unit
  conversion, which needs the mass at the end of the flight, and the sensor model run after the flight
  in further passes over that file, and the record goes to the output chunk by chunk.

Memory: about 60 MB whatever the duration (a 20,000-s flight peaks near the 500-s in-memory flight).
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aerofdi.data._budget import array_bytes, check_disk
from aerofdi.data.conventions import COMMANDS, LINKS, MEASURED
from aerofdi.data.io import _kind, write_flight
from aerofdi.data.stream import CHUNK_ROWS, FlightWriter
from aerofdi.errors import NotExcitedError, SimulationError
from aerofdi.faults import Fault, noise
from aerofdi.sim import _jsbsim
from aerofdi.sim.aircraft import SURFACE_SIGNALS, SURFACES, Aircraft
from aerofdi.sim.chain import CHANNELS
from aerofdi.sim.flight import (
    _LOGGED,
    _NOISE_ORDER,
    _STREAM_EXCITATION,
    _STREAM_JSBSIM,
    _STREAM_LINK_FAULT,
    _STREAM_NOISE,
    _STREAM_SENSOR_FAULT,
    _STREAM_TURBULENCE,
    FlightPlan,
    _check_commands,
    _check_flight,
    _commands,
    _convert,
    _limits,
    _linkage_sensor_faults,
    _metadata,
    _premanoeuvre,
    _rng,
    _seed_int,
    _step_and_log,
    _trims,
    simulate,
)
from aerofdi.sim.scenario import Scenario, load_scenario
from aerofdi.sim.trim import trim

__all__ = ["STREAM_ROWS", "simulate_to_file"]

#: Flights with more rows than this stream to disk (2**19 rows: 87 min at 100 Hz, ~420 MB in memory).
STREAM_ROWS = 2**19
_RAW_COLUMNS = len(_LOGGED) + 1


# --------------------------------------------------------------------------------------------------
# chunked signal chains


class _Moments:
    """Count, mean and sum of squared deviations, merged chunk by chunk (Chan et al.)."""

    def __init__(self) -> None:
        self.count, self.mean, self.m2 = 0, 0.0, 0.0

    def add(self, x: np.ndarray) -> None:
        n = x.shape[0]
        if n == 0:
            return
        mean = float(np.mean(x))
        m2 = float(np.sum((x - mean) ** 2))
        total = self.count + n
        delta = mean - self.mean
        self.mean += delta * n / total
        self.m2 += m2 + delta * delta * self.count * n / total
        self.count = total

    @property
    def std(self) -> float:
        return math.sqrt(self.m2 / self.count) if self.count else 0.0


class _Stage:
    """One fault (or the sensor's white noise) in a chunked sequence."""

    def __init__(
        self,
        fault: Fault | None,
        *,
        snr: float | None = None,
        snr_kind: str = "std",
        generator: int | None = None,
    ) -> None:
        self.fault = fault  # None: the scenario's sensor noise (whole flight, level from snr)
        self.is_noise = fault is None or fault.kind == "noise"
        params = {} if fault is None else dict(fault.params)
        self.snr = snr if fault is None else params.get("snr")
        self.snr_kind = snr_kind if fault is None else params.get("snr_kind", "std")
        self.std: float | None = None if self.snr is not None else params.get("std")
        self.generator = generator  # slot of the sequence's generators (noise stages only)
        self.state: dict[str, Any] | None = None  # where its draws start
        self.rng: np.random.Generator | None = None
        self.last: tuple[float, float] | None = None

    @property
    def resolved(self) -> bool:
        return not self.is_noise or self.std is not None

    def resolve(self, moments: _Moments) -> None:
        clean_std = moments.std
        if clean_std == 0.0:
            raise NotExcitedError(
                "x: the clean signal is constant, so a noise level relative to it is undefined"
            )
        assert self.snr is not None
        self.std = clean_std / self.snr if self.snr_kind == "std" else clean_std / math.sqrt(self.snr)

    def reset(self) -> None:
        self.last = None
        if self.state is not None:
            self.rng = np.random.default_rng()
            self.rng.bit_generator.state = self.state

    def apply(self, t: np.ndarray, x: np.ndarray) -> np.ndarray:
        if self.is_noise:
            window = {} if self.fault is None else {"onset_s": self.fault.onset_s, "end_s": self.fault.end_s}
            return noise(t, x, rng=self.rng, std=self.std, **window)
        assert self.fault is not None
        if self.last is None:
            y = self.fault.apply(t, x)
        else:
            y = self.fault.apply(np.concatenate(([self.last[0]], t)), np.concatenate(([self.last[1]], x)))[1:]
        self.last = (float(t[-1]), float(y[-1]))
        return y


class _Sequence:
    """Faults applied one after the other, chunk by chunk, as :func:`aerofdi.apply_faults` would."""

    def __init__(self, stages: Sequence[_Stage]) -> None:
        self.stages = list(stages)
        self.moments: _Moments | None = None

    @property
    def pending(self) -> _Stage | None:
        return next((stage for stage in self.stages if not stage.resolved), None)

    def reset(self) -> None:
        self.moments = _Moments() if self.pending is not None else None
        for stage in self.stages:
            stage.reset()

    def apply(self, t: np.ndarray, x: np.ndarray) -> np.ndarray | None:
        """The output chunk; ``None`` while a stage's noise level is still being measured."""
        for stage in self.stages:
            if not stage.resolved:
                assert self.moments is not None
                self.moments.add(x)
                return None
            x = stage.apply(t, x)
        return x

    def finish_pass(self) -> None:
        stage = self.pending
        if stage is not None and self.moments is not None:
            stage.resolve(self.moments)


def _position(sequences: Sequence[_Sequence], seed: int, stream: int, sub: int, rows: int) -> None:
    """Give the noise stages that share one generator their start states (in the whole-flight order)."""
    generator = _rng(seed, stream, sub)
    for sequence in sequences:
        for stage in sequence.stages:
            if stage.is_noise and stage.generator == (stream, sub):
                stage.state = generator.bit_generator.state
                for start in range(0, rows, CHUNK_ROWS):
                    generator.standard_normal(min(CHUNK_ROWS, rows - start))


def _reading(
    faults: Sequence[Fault], noisy: bool, snr: float | None, snr_kind: str, signal: str, fault_stream: int
) -> _Sequence:
    """Chunked :func:`aerofdi.sim.flight._reading`: the sensor noise, then the faults."""
    index = _NOISE_ORDER.index(signal)
    stages = [_Stage(None, snr=snr, snr_kind=snr_kind, generator=(_STREAM_NOISE, index))] if noisy else []
    stages += [
        _Stage(fault, generator=(fault_stream, index) if fault.kind == "noise" else None) for fault in faults
    ]
    return _Sequence(stages)


class _Chain:
    """Chunked :func:`aerofdi.sim.chain.evaluate_chain` (same channels, order and generator use)."""

    def __init__(self, scenario: Scenario, trims: Mapping[str, float], limits: Mapping[str, Any]) -> None:
        self.limits = limits
        self.linkage: dict[str, _Sequence] = {}
        self.surface: dict[str, _Sequence] = {}
        self.sensor: dict[str, _Sequence] = {}
        shared = (_STREAM_LINK_FAULT, 0)
        for channel in CHANNELS:
            mine = [item for item in scenario.actuator_faults if item.surface == channel]

            def faults(component: str, mine: list[Any] = mine, channel: str = channel) -> list[Fault]:
                return [i.fault.resolved(trims[channel]) for i in mine if i.component == component]

            self.linkage[channel] = _Sequence([_Stage(f) for f in faults("linkage")])
            self.surface[channel] = _Sequence([_Stage(f) for f in faults("surface")])
            if channel != "engine":
                self.sensor[channel] = _Sequence(
                    [
                        _Stage(f, generator=shared if f.kind == "noise" else None)
                        for f in faults("linkage_sensor")
                    ]
                )

    @property
    def sequences(self) -> list[_Sequence]:
        return [*self.linkage.values(), *self.surface.values(), *self.sensor.values()]

    def reset(self) -> None:
        for sequence in self.sequences:
            sequence.reset()

    def evaluate(self, t: np.ndarray, commands: Mapping[str, np.ndarray]) -> dict[str, dict[str, Any]]:
        out = {}
        for channel, command in commands.items():
            lower, upper = self.limits[channel]
            linkage = np.clip(self.linkage[channel].apply(t, command), lower, upper)  # type: ignore[arg-type]
            effective = np.clip(self.surface[channel].apply(t, linkage), lower, upper)  # type: ignore[arg-type]
            measured = self.sensor[channel].apply(t, linkage) if channel in self.sensor else None
            out[channel] = {
                "command": command,
                "linkage": linkage,
                "effective": effective,
                "measured": measured,
            }
        return out


# --------------------------------------------------------------------------------------------------
# the streamed flight


class _StreamedFlight:
    def __init__(self, scenario: Scenario, aircraft: Aircraft, trim_result: Any, chunk_rows: int) -> None:
        _check_flight(scenario, aircraft)
        self.scenario, self.aircraft, self.chunk_rows = scenario, aircraft, chunk_rows
        run = scenario.run
        self.rows, self.dt, self.seed = run.samples, run.dt_s, run.seed
        self.t_end = (self.rows - 1) * self.dt
        self.realized = scenario.excitation.realize(_rng(self.seed, _STREAM_EXCITATION))
        self.trims = _trims(trim_result)
        self.limits = _limits(aircraft)
        self.chain = _Chain(scenario, self.trims, self.limits)
        _position(self.chain.sequences, self.seed, _STREAM_LINK_FAULT, 0, self.rows)
        self.premanoeuvre_deg, premanoeuvre = _premanoeuvre(scenario, self.trims)
        self.plan = FlightPlan(
            scenario=scenario,
            trim=trim_result,
            t=np.empty(0),
            chain={},
            excitation=self.realized,
            premanoeuvre_deg=self.premanoeuvre_deg,
            premanoeuvre=premanoeuvre,
            turbulence_seed=_seed_int(self.seed, _STREAM_TURBULENCE),
            jsbsim_seed=_seed_int(self.seed, _STREAM_JSBSIM),
        )
        self.sensor = aircraft.engine.sensor_signal
        self.throttle_varies = False
        self.readings: dict[str, _Sequence] = {}
        self.mass = (math.nan, math.nan)

    # -- chunks of the plan ------------------------------------------------------------------------
    def spans(self) -> Iterator[tuple[int, int]]:
        for start in range(0, self.rows, self.chunk_rows):
            yield start, min(self.rows, start + self.chunk_rows)

    def time(self, start: int, stop: int) -> np.ndarray:
        return np.arange(start, stop) * self.dt

    def commands(self, t: np.ndarray) -> dict[str, np.ndarray]:
        span = np.concatenate(([0.0], t, [self.t_end]))  # the excitation sees the flight's time span
        commands = _commands(self.scenario, span, self.realized, self.trims)
        return {channel: values[1:-1] for channel, values in commands.items()}

    def check_plan(self) -> None:
        """Command ranges (before any fault, as :func:`plan_flight`), then the chain's noise levels."""
        low = dict.fromkeys(SURFACES, math.inf)
        high = dict.fromkeys(SURFACES, -math.inf)
        for start, stop in self.spans():
            commands = self.commands(self.time(start, stop))
            for surface in SURFACES:
                low[surface] = min(low[surface], float(commands[surface].min()))
                high[surface] = max(high[surface], float(commands[surface].max()))
        _check_commands(self.aircraft, self.limits, {s: np.array([low[s], high[s]]) for s in SURFACES})
        first: float | None = None
        while True:
            self.chain.reset()
            pending = any(sequence.pending is not None for sequence in self.chain.sequences)
            for start, stop in self.spans():
                t = self.time(start, stop)
                throttle = self.chain.evaluate(t, self.commands(t))["engine"]["effective"]
                first = float(throttle[0]) if first is None else first
                self.throttle_varies = self.throttle_varies or bool(np.any(throttle != first))
            for sequence in self.chain.sequences:
                sequence.finish_pass()
            if not pending:
                return

    # -- JSBSim ----------------------------------------------------------------------------------
    def fly(self, raw: Any, progress: Callable[[int, int], None] | None) -> None:
        """The loop of :func:`aerofdi.sim.flight.fly`, chunk by chunk; raw rows go to the file ``raw``."""
        import struct

        aircraft, fdm, total = self.aircraft, self.aircraft.fdm, self.rows
        sensor = aircraft.engine.sensor_property
        nodes = [aircraft.node(name) for name in (*_LOGGED, sensor or "simulation/sim-time-sec")]
        get = type(nodes[0]).get_double_value
        throttle_setters = [aircraft.node(p).set_double_value for p in aircraft.engine.throttle_properties]
        row = struct.Struct(f"={len(nodes)}d")
        step = max(1, total // 200)
        throttle_values: list[Iterator[float]] = [iter(())]

        def run_with_throttle() -> object:
            value = next(throttle_values[0])
            for setter in throttle_setters:
                setter(value)
            return fdm.run()

        done = 0
        self.chain.reset()
        with _jsbsim.quiet():
            try:
                self.scenario.turbulence.configure(aircraft, self.plan.turbulence_seed)
                fdm["simulation/randomseed"] = float(self.plan.jsbsim_seed)
                (set_da, to_da), (set_de, to_de), (set_dr, to_dr) = drives = aircraft.surface_drives()
                setters = tuple(setter for setter, _ in drives)
                run = fdm.run
                for start, stop in self.spans():
                    t = self.time(start, stop)
                    chain = self.chain.evaluate(t, self.commands(t))
                    throttle = chain["engine"]["effective"]
                    commands = (
                        to_da(chain["aileron"]["effective"]).tolist(),
                        to_de(chain["elevator"]["effective"]).tolist(),
                        to_dr(chain["rudder"]["effective"]).tolist(),
                    )
                    buffer = bytearray((stop - start) * row.size)
                    first = start
                    if start == 0:
                        for setter in throttle_setters:
                            setter(float(throttle[0]))
                        pre = self.premanoeuvre_deg
                        for a, e, r in zip(
                            to_da(pre[:, 0]).tolist(),
                            to_de(pre[:, 1]).tolist(),
                            to_dr(pre[:, 2]).tolist(),
                            strict=True,
                        ):
                            set_da(a)
                            set_de(e)
                            set_dr(r)
                            run()
                        for setter, values in zip(setters, commands, strict=True):
                            setter(values[0])
                        aircraft.evaluate()
                        row.pack_into(buffer, 0, *map(get, nodes))
                        self.mass = (fdm["inertia/mass-slugs"], math.nan)
                        if self.throttle_varies:
                            run = run_with_throttle
                        first = 1
                    if self.throttle_varies:
                        throttle_values[0] = iter(throttle[first - start :].tolist())
                    for a in range(first, stop, step):
                        b = min(stop, a + step)
                        offsets = range((a - start) * row.size, (b - start) * row.size, row.size)
                        rows = [c[a - start : b - start] for c in commands]
                        _step_and_log(run, setters, rows, get, nodes, row.pack_into, buffer, offsets)
                        done = b
                        if progress is not None:
                            progress(done, total)
                    raw.write(buffer)
                self.mass = (self.mass[0], fdm["inertia/mass-slugs"])
            except SimulationError:
                raise
            except OSError:
                raise
            except Exception as exc:  # JSBSim raises its own exception types
                at = min(done, total - 1) * self.dt
                raise SimulationError(f"plan: JSBSim failed near t = {at:.2f} s ({exc})") from None
        if progress is not None and total == 1:
            progress(1, 1)
        raw.flush()

    # -- the record --------------------------------------------------------------------------------
    def clean_chunks(self, raw: Any) -> Iterator[tuple[int, int, np.ndarray, dict[str, np.ndarray]]]:
        """``(start, stop, t, clean signals)`` per chunk, converted from the raw log."""
        raw.seek(0)
        previous: tuple[float, float] | None = None  # (raw psi, unwrapped psi) of the last row
        for start, stop in self.spans():
            data = raw.read((stop - start) * _RAW_COLUMNS * 8)
            if len(data) != (stop - start) * _RAW_COLUMNS * 8:
                raise SimulationError(f"plan: the flight log ends early (row {start} of {self.rows})")
            block = np.frombuffer(data, dtype=float).reshape(stop - start, _RAW_COLUMNS)
            psi = block[:, 8]
            if previous is None:
                unwrapped = np.unwrap(psi)
            else:
                unwrapped = np.unwrap(np.concatenate(([previous[0]], psi)))[1:] + (previous[1] - previous[0])
            previous = (float(psi[-1]), float(unwrapped[-1]))
            t = self.time(start, stop)
            clean = _convert(
                block, t, self.mass[0], self.mass[1], self.sensor, span=(0.0, self.t_end), psi=unwrapped
            )
            yield start, stop, t, clean

    def prepare_readings(self, raw: Any) -> None:
        """Sensor sequences (faults resolved at the first clean values), their noise levels and draws."""
        scenario, noise_settings = self.scenario, self.scenario.noise
        _, _, _, clean = next(self.clean_chunks(raw))
        active = noise_settings.active
        for name in MEASURED:
            faults = [
                i.fault.resolved(float(clean[name][0])) for i in scenario.sensor_faults if i.signal == name
            ]
            noisy = active and name in noise_settings.signals
            self.readings[name] = _reading(
                faults, noisy, noise_settings.snr, noise_settings.kind, name, _STREAM_SENSOR_FAULT
            )
        if self.sensor:
            faults = _linkage_sensor_faults(scenario.actuator_faults, "engine", float(clean[self.sensor][0]))
            noisy = active and self.sensor in noise_settings.signals
            self.readings[self.sensor] = _reading(
                faults, noisy, noise_settings.snr, noise_settings.kind, self.sensor, _STREAM_SENSOR_FAULT
            )
        for surface, link in zip(SURFACES, LINKS, strict=True):
            if active and link in noise_settings.signals:
                faults = _linkage_sensor_faults(scenario.actuator_faults, surface, self.trims[surface])
                self.readings[link] = _reading(
                    faults, True, noise_settings.snr, noise_settings.kind, link, _STREAM_LINK_FAULT
                )
        for name, sequence in self.readings.items():
            for stream in (_STREAM_NOISE, _STREAM_SENSOR_FAULT, _STREAM_LINK_FAULT):
                _position([sequence], self.seed, stream, _NOISE_ORDER.index(name), self.rows)
        while any(sequence.pending is not None for sequence in self.readings.values()):
            for sequence in self.readings.values():
                sequence.reset()
            for _ in self.record_chunks(raw, partial=True):
                pass
            for sequence in self.readings.values():
                sequence.finish_pass()

    def record_chunks(self, raw: Any, *, partial: bool = False) -> Iterator[dict[str, np.ndarray]]:
        """The record chunk by chunk, columns in the order of :func:`aerofdi.sim.flight.make_record`."""
        self.chain.reset()
        if not partial:
            for sequence in self.readings.values():
                sequence.reset()
        sensor = self.sensor
        measured_names = MEASURED + ((sensor,) if sensor else ())
        for _, _, t, clean in self.clean_chunks(raw):
            chain = self.chain.evaluate(t, self.commands(t))
            data: dict[str, Any] = {"t": t}
            for name in measured_names:
                data[name] = self.readings[name].apply(t, clean[name])
            for surface, command in zip(SURFACES, COMMANDS[:3], strict=True):
                data[command] = chain[surface]["command"]
            data["thr_cmd"] = chain["engine"]["command"]
            for surface, link in zip(SURFACES, LINKS, strict=True):
                if link in self.readings:
                    data[link] = self.readings[link].apply(t, chain[surface]["linkage"])
                else:
                    data[link] = chain[surface]["measured"]
            for name in measured_names:
                data[f"{name}_true"] = clean[name]
            for surface, link in zip(SURFACES, LINKS, strict=True):
                data[f"{link}_true"] = chain[surface]["linkage"]
            data["thr_link_true"] = chain["engine"]["linkage"]
            for surface in SURFACES:
                data[f"{SURFACE_SIGNALS[surface]}_true"] = chain[surface]["effective"]
            data["thr_true"] = chain["engine"]["effective"]
            if not partial:
                yield data

    def columns(self) -> list[str]:
        sensor = self.sensor
        measured_names = [*MEASURED, *([sensor] if sensor else [])]
        return [
            "t",
            *measured_names,
            *COMMANDS[:3],
            "thr_cmd",
            *LINKS,
            *[f"{name}_true" for name in measured_names],
            *[f"{link}_true" for link in LINKS],
            "thr_link_true",
            *[f"{SURFACE_SIGNALS[s]}_true" for s in SURFACES],
            "thr_true",
        ]

    def metadata(self, columns: list[str]) -> dict[str, Any]:
        metadata = _metadata(self.plan, self.aircraft, columns)
        metadata["samples"] = self.rows
        return metadata


def simulate_to_file(
    scenario: Scenario | str | os.PathLike[str],
    path: str | os.PathLike[str],
    *,
    seed: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    stream: bool | None = None,
    chunk_rows: int = CHUNK_ROWS,
) -> Path:
    """Fly a scenario and write its record to ``path``; long flights stream, in bounded memory.

    Parameters
    ----------
    scenario : Scenario, str or path
        As :func:`aerofdi.sim.simulate`.
    path : path
        ``*.parquet`` / ``*.pq`` or ``*.csv`` (with its ``.csv.json`` side file); written atomically.
    seed : int, optional
        Overrides the scenario's seed.
    progress : callable, optional
        ``progress(done_rows, total_rows)``.
    stream : bool, optional
        Force (``True``) or forbid (``False``) the chunked flight; default: above :data:`STREAM_ROWS` rows.
    chunk_rows : int
        Rows per chunk (and Parquet row group) of a streamed flight.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    aerofdi.errors.ResourceLimitError
        The file (and the temporary log of a streamed flight) would not fit on the disk, or an in-memory
        flight (``stream=False``) in memory.
    aerofdi.errors.ScenarioError, UnknownAircraftError, TrimFailureError, ConfigurationError,
    SimulationError, FlightFileError
        As :func:`aerofdi.sim.simulate` and :func:`aerofdi.write_flight`.
    """
    from aerofdi._validate import as_int

    target = Path(path)
    kind = _kind(target)
    chunk_rows = as_int("chunk_rows", chunk_rows, minimum=2)
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if seed is not None:
        scenario = scenario.with_seed(seed)
    rows = scenario.run.samples
    streamed = rows > STREAM_ROWS if stream is None else bool(stream)
    folder = target.parent if str(target.parent) else Path(".")
    per_value = 8 if kind == "parquet" else 25  # upper bounds: uncompressed float64, CSV text
    check_disk(
        "duration_s",
        array_bytes(rows, (_RAW_COLUMNS if streamed else 0) * 8 + 60 * per_value, itemsize=1),
        folder,
        f"a {scenario.run.duration_s:g}-s flight at dt_s = {scenario.run.dt_s:g} s ({rows:.3g} rows)",
    )
    if not streamed:
        return write_flight(target, simulate(scenario, progress=progress))
    if scenario.gnss is not None:
        from aerofdi.errors import ConfigurationError

        raise ConfigurationError(
            f"gnss: a streamed flight ({rows:.3g} rows, more than {STREAM_ROWS}) cannot carry a GNSS "
            "receiver yet (its fixes are sampled from the whole flight); fly it with stream=False if it "
            "fits in memory, or without [gnss]"
        )
    if scenario.redundant_gyros:
        from aerofdi.errors import ConfigurationError

        raise ConfigurationError(
            f"redundant_gyros: a streamed flight ({rows:.3g} rows, more than {STREAM_ROWS}) cannot carry "
            "the second gyro triad yet; fly it with stream=False if it fits in memory, or without "
            "[redundant_gyros]"
        )
    if not folder.is_dir():
        from aerofdi.errors import FlightFileError

        raise FlightFileError(f"path: folder {str(folder)!r} does not exist (writing {str(target)!r})")
    aircraft = Aircraft(scenario.aircraft, dt=scenario.run.dt_s)
    aircraft.require_surfaces()
    flight = _StreamedFlight(scenario, aircraft, trim(aircraft, scenario.trim), chunk_rows)
    flight.check_plan()
    columns = flight.columns()
    with tempfile.TemporaryFile(dir=folder, prefix=f".{target.name}.", suffix=".log") as raw:
        flight.fly(raw, progress)
        flight.prepare_readings(raw)
        with FlightWriter(target, columns, flight.metadata(columns)) as writer:
            for chunk in flight.record_chunks(raw):
                writer.write(chunk)
    return target
