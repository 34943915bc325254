"""Flight scenarios: TOML files (Python's ``tomllib``) and their dataclasses.

A scenario says which aircraft flies where, for how long, with which excitation, noise, turbulence and
faults. Shipped scenarios live in ``aerofdi/scenarios/*.toml`` (:func:`list_scenarios`); any other file can
be passed by path. Schema (every key optional except where noted; unknown keys are errors)::

    name = "seed1-drift-p"            # default: the file name
    description = "one line"
    aircraft = "c172p"
    [trim]        altitude_ft, airspeed_kt (true), gamma_deg, heading_deg, gear_up
    [run]         duration_s, dt_s, seed, initial_perturbation_deg, initial_perturbation_s
    [excitation]  kind = seed1 | seed2 | multisine | chirp | doublet | none | user, plus the
                  parameters of aerofdi.sim.Excitation (amplitude_deg, omega_deg_s, frequency_hz, periods_s,
                  phase_deg, f_min_hz, f_max_hz, n_frequencies, start_s, width_s, gap_s, surfaces,
                  amplitude_jitter, phase_jitter_deg, sawtooth_width); kind = "user" takes
                  file = "deflections.csv" (columns t, da, de, dr in deg, relative to the TOML file)
    [noise]       snr, kind = std | power, signals = [...]
    [turbulence]  level = none | light | moderate | severe, model = milspec | tustin
    [gnss]        a GNSS receiver (opt-in: without this table the record has no GNSS columns):
                  rate_hz, latency_s, velocity_std_mps, vertical_velocity_std_mps, position_std_m,
                  vertical_position_std_m, position_correlation_s (aerofdi.sim.Gnss; an empty table
                  gives the defaults)
    [redundant_gyros]   a second rate-gyro triad (opt-in, an empty table): columns p_2 q_2 r_2, the
                  same body rates as p q r, with noise when their primary gets noise (same level,
                  independent draws) and their own faults
    [[sensor_fault]]    signal, kind, onset_s, end_s, and the kind's parameters
    [[actuator_fault]]  surface = aileron | elevator | rudder | engine,
                        component = linkage | surface | linkage_sensor, kind, onset_s, end_s, parameters

Fault parameters are in the faulted signal's record units (see :mod:`aerofdi.data.conventions`):
``value, slope, factor, limit, lower, upper, rate, width, reference, effectiveness, offset, snr, std,
snr_kind``. ``reference = "trim"`` means the trim deflection (throttle) for an actuator fault, and the
signal's value at t = 0 for a sensor fault (the trim value unless a pre-manoeuvre is flown).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from aerofdi.data.conventions import GNSS, LINKS, MEASURED, REDUNDANT_GYROS
from aerofdi.errors import AerofdiError, ScenarioError
from aerofdi.faults import SENSOR_KINDS, SNR_KINDS, Fault, canonical_kind
from aerofdi.sim.chain import CHANNELS, ActuatorFault, allowed_kinds
from aerofdi.sim.excitation import Excitation
from aerofdi.sim.gnss import Gnss
from aerofdi.sim.trim import TrimCondition
from aerofdi.sim.turbulence import Turbulence

__all__ = [
    "Noise",
    "RunSettings",
    "Scenario",
    "SensorFault",
    "list_scenarios",
    "load_scenario",
    "scenario_names",
]

_ENGINE_SENSORS = ("rpm", "n1")
_NOISE_SIGNALS = MEASURED + LINKS + _ENGINE_SENSORS
_FAULT_KEYS = {"kind", "onset_s", "end_s"}


@dataclass(frozen=True)
class SensorFault:
    """A fault on a flight sensor (applied to the logged measurement after the flight).

    Parameters
    ----------
    signal : str
        A measured signal (:data:`aerofdi.data.conventions.MEASURED`), a GNSS reading
        (:data:`aerofdi.data.conventions.GNSS`; the scenario then needs a ``[gnss]`` receiver) or a
        redundant gyro (:data:`aerofdi.data.conventions.REDUNDANT_GYROS`; the scenario then needs
        ``[redundant_gyros]``).
    fault : Fault
        Its kind must be one of :data:`aerofdi.faults.SENSOR_KINDS`.
    """

    signal: str
    fault: Fault

    def __post_init__(self) -> None:
        if self.signal not in MEASURED + GNSS + REDUNDANT_GYROS:
            hint = ""
            if self.signal in LINKS or self.signal in _ENGINE_SENSORS:
                hint = (
                    " (a linkage or engine sensor: use an actuator_fault with component = 'linkage_sensor')"
                )
            raise ScenarioError(
                f"signal: unknown flight sensor {self.signal!r}{hint} "
                f"(expected one of: {', '.join(MEASURED + GNSS + REDUNDANT_GYROS)})"
            )
        if self.fault.kind not in SENSOR_KINDS:
            raise ScenarioError(
                f"kind: a sensor fault cannot be {self.fault.kind!r} "
                f"(expected one of: {', '.join(SENSOR_KINDS)})"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description."""
        return {"signal": self.signal, "component": "sensor", **self.fault.to_dict()}


@dataclass(frozen=True)
class Noise:
    """White sensor noise at a signal-to-noise ratio (DESIGN.md: SNR s means std = clean std / s).

    Parameters
    ----------
    snr : float or None
        ``None``: no noise. Paper 1, Section V: 50.
    kind : str
        ``std`` (default) or ``power`` (variance ratio).
    signals : sequence of str
        Which columns get noise (measured signals, ``*_link``, ``rpm``/``n1``).
    """

    snr: float | None = None
    kind: str = "std"
    signals: tuple[str, ...] = ("p", "q", "r", "beta")

    def __post_init__(self) -> None:
        if self.snr is not None:
            if isinstance(self.snr, bool) or not isinstance(self.snr, int | float) or not self.snr > 0:
                raise ScenarioError(f"snr: must be a number > 0 (or omitted for no noise), got {self.snr!r}")
            if not math.isfinite(self.snr):
                raise ScenarioError(f"snr: must be finite, got {self.snr!r}")
            object.__setattr__(self, "snr", float(self.snr))
        if self.kind not in SNR_KINDS:
            raise ScenarioError(
                f"kind: unknown SNR kind {self.kind!r} (expected one of: {', '.join(SNR_KINDS)})"
            )
        signals = (self.signals,) if isinstance(self.signals, str) else tuple(self.signals)
        for signal in signals:
            if signal not in _NOISE_SIGNALS:
                raise ScenarioError(
                    f"signals: unknown signal {signal!r} (expected some of: {', '.join(_NOISE_SIGNALS)})"
                )
        if len(set(signals)) != len(signals):
            raise ScenarioError(f"signals: listed twice: {signals}")
        object.__setattr__(self, "signals", signals)

    @property
    def active(self) -> bool:
        """Whether any noise is added."""
        return self.snr is not None and len(self.signals) > 0

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description (``snr_kind`` says how the SNR is read)."""
        return {"snr": self.snr, "snr_kind": self.kind, "signals": list(self.signals)}


@dataclass(frozen=True)
class RunSettings:
    """Duration, step, seed and the optional random pre-manoeuvre.

    Parameters
    ----------
    duration_s : float
        Flight length; the record has ``round(duration_s / dt_s) + 1`` samples from t = 0.
    dt_s : float
        JSBSim step and record sample period (0.01 s).
    seed : int
        Seeds everything random in the flight (excitation jitter, pre-manoeuvre, turbulence, noise).
    initial_perturbation_deg : float
        Amplitude of a random smooth surface pulse flown for ``initial_perturbation_s`` before the record
        starts (0: start exactly at trim). It makes Monte Carlo flights start from different states.
    initial_perturbation_s : float
        Length of that pre-manoeuvre.
    """

    duration_s: float = 500.0
    dt_s: float = 0.01
    seed: int = 0
    initial_perturbation_deg: float = 0.0
    initial_perturbation_s: float = 4.0

    def __post_init__(self) -> None:
        for name in ("duration_s", "dt_s", "initial_perturbation_s"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or value <= 0
            ):
                raise ScenarioError(f"{name}: must be a finite number > 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        value = self.initial_perturbation_deg
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
            or value < 0
        ):
            raise ScenarioError(f"initial_perturbation_deg: must be a finite number >= 0, got {value!r}")
        object.__setattr__(self, "initial_perturbation_deg", float(value))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ScenarioError(f"seed: must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        if self.dt_s > self.duration_s:
            raise ScenarioError(f"dt_s: larger than duration_s={self.duration_s}, got {self.dt_s}")

    @property
    def samples(self) -> int:
        """Number of record rows."""
        return round(self.duration_s / self.dt_s) + 1

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description."""
        return {
            "duration_s": self.duration_s,
            "dt_s": self.dt_s,
            "seed": self.seed,
            "initial_perturbation_deg": self.initial_perturbation_deg,
            "initial_perturbation_s": self.initial_perturbation_s,
        }


@dataclass(frozen=True)
class Scenario:
    """A complete flight description (see the module notes for the TOML schema)."""

    name: str = "custom"
    description: str = ""
    aircraft: str = "c172p"
    trim: TrimCondition = field(default_factory=TrimCondition)
    run: RunSettings = field(default_factory=RunSettings)
    excitation: Excitation = field(default_factory=Excitation)
    noise: Noise = field(default_factory=Noise)
    turbulence: Turbulence = field(default_factory=Turbulence)
    gnss: Gnss | None = None
    redundant_gyros: bool = False
    sensor_faults: tuple[SensorFault, ...] = ()
    actuator_faults: tuple[ActuatorFault, ...] = ()
    source: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensor_faults", tuple(self.sensor_faults))
        object.__setattr__(self, "actuator_faults", tuple(self.actuator_faults))
        duration = self.run.duration_s
        if self.gnss is not None:
            if not isinstance(self.gnss, Gnss):
                raise ScenarioError(f"gnss: expected an aerofdi.sim.Gnss, got {type(self.gnss).__name__}")
            try:
                self.gnss.check(self.run.dt_s)
            except AerofdiError as exc:
                raise ScenarioError(f"[gnss].{exc}") from None
        for index, item in enumerate(self.sensor_faults):
            if item.signal in GNSS and self.gnss is None:
                raise ScenarioError(
                    f"[[sensor_fault]][{index}].signal: {item.signal!r} is a GNSS reading, but the scenario "
                    "has no [gnss] receiver"
                )
            if item.signal in REDUNDANT_GYROS and not self.redundant_gyros:
                raise ScenarioError(
                    f"[[sensor_fault]][{index}].signal: {item.signal!r} is a redundant gyro, but the "
                    "scenario has no [redundant_gyros] table"
                )
        for index, item in enumerate(self.sensor_faults + self.actuator_faults):
            section = "[[sensor_fault]]" if index < len(self.sensor_faults) else "[[actuator_fault]]"
            number = index if index < len(self.sensor_faults) else index - len(self.sensor_faults)
            onset = item.fault.onset_s
            if not 0.0 <= onset <= duration:
                raise ScenarioError(
                    f"{section}[{number}].onset_s: {onset:g} s is outside the flight [0, {duration:g}] s"
                )

    @property
    def faults(self) -> list[dict[str, Any]]:
        """Every injected fault as plain data (sensor faults first)."""
        return [item.to_dict() for item in self.sensor_faults] + [
            item.to_dict() for item in self.actuator_faults
        ]

    def with_seed(self, seed: int) -> Scenario:
        """This scenario with another seed."""
        return replace(self, run=replace(self.run, seed=seed))

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description (JSON-ready; it goes into the record metadata)."""
        return {
            "name": self.name,
            "description": self.description,
            "aircraft": self.aircraft,
            "trim": self.trim.to_dict(),
            "run": self.run.to_dict(),
            "excitation": self.excitation.to_dict(),
            "noise": self.noise.to_dict(),
            "turbulence": self.turbulence.to_dict(),
            "gnss": None if self.gnss is None else self.gnss.to_dict(),
            "redundant_gyros": self.redundant_gyros,
            "faults": self.faults,
            "source": self.source,
        }

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, name: str = "custom", base_dir: Path | None = None
    ) -> Scenario:
        """Build a scenario from TOML-shaped data (see the module notes); errors name the key."""
        return _parse(data, name=name, base_dir=base_dir, source=None)


# --------------------------------------------------------------------------------------------------
# parsing


_TOP_KEYS = {
    "name",
    "description",
    "aircraft",
    "trim",
    "run",
    "excitation",
    "noise",
    "turbulence",
    "gnss",
    "redundant_gyros",
    "sensor_fault",
    "actuator_fault",
}
_TRIM_KEYS = {"altitude_ft", "airspeed_kt", "gamma_deg", "heading_deg", "gear_up"}
_RUN_KEYS = {"duration_s", "dt_s", "seed", "initial_perturbation_deg", "initial_perturbation_s"}
_EXCITATION_KEYS = set(Excitation.fields()) | {"file"}
_NOISE_KEYS = {"snr", "kind", "signals"}
_TURBULENCE_KEYS = {"level", "model"}
_GNSS_KEYS = set(Gnss.fields())


def _table(data: Mapping[str, Any], key: str, allowed: set[str], where: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{where}{key}: expected a table, got {value!r}")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise ScenarioError(
            f"{where}[{key}]: unknown key(s) {', '.join(map(repr, unknown))} "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    return dict(value)


def _wrap(where: str, build: Any) -> Any:
    try:
        return build()
    except ScenarioError as exc:
        raise ScenarioError(f"{where}{exc}") from None
    except (AerofdiError, TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}{exc}") from None


def _user_excitation(settings: dict[str, Any], base_dir: Path | None, where: str) -> dict[str, Any]:
    file = settings.pop("file", None)
    if settings.get("kind") != "user":
        if file is not None:
            raise ScenarioError(f"{where}[excitation].file: only for kind = 'user'")
        return settings
    if file is None:
        raise ScenarioError(
            f"{where}[excitation].file: kind = 'user' needs a CSV file with columns t, da, de, dr"
        )
    if not isinstance(file, str) or not file:
        raise ScenarioError(f"{where}[excitation].file: expected a file name, got {file!r}")
    path = Path(file)
    if base_dir is not None:  # a scenario file reads only files in its own folder (untrusted input)
        path = base_dir / path
        folder = base_dir.resolve()
        if not path.resolve().is_relative_to(folder):
            raise ScenarioError(
                f"{where}[excitation].file: {file!r} is outside the scenario's folder {str(folder)!r}; "
                "a scenario file may only name files beside it or below it"
            )
    try:
        import pandas as pd

        table = pd.read_csv(path)
        settings["user_t"] = table["t"].to_numpy(float)
        settings["user_values"] = table[["da", "de", "dr"]].to_numpy(float)
    except (OSError, KeyError, ValueError) as exc:
        raise ScenarioError(f"{where}[excitation].file: cannot read {str(path)!r} ({exc})") from None
    return settings


def _faults(data: Mapping[str, Any], key: str, target: str, where: str) -> list[Any]:
    items = data.get(key, [])
    if isinstance(items, Mapping):
        items = [items]
    if not isinstance(items, list):
        raise ScenarioError(f"{where}{key}: expected [[{key}]] tables, got {items!r}")
    built: list[Any] = []
    for index, item in enumerate(items):
        label = f"{where}[[{key}]][{index}]"
        if not isinstance(item, Mapping):
            raise ScenarioError(f"{label}: expected a table, got {item!r}")
        item = dict(item)
        targets = ("signal",) if target == "sensor" else ("surface", "component")
        for required in (*targets, "kind"):
            if required not in item:
                raise ScenarioError(f"{label}: missing key {required!r}")
        if "onset_s" not in item:
            raise ScenarioError(f"{label}: missing key 'onset_s'")
        header = {name: item.pop(name) for name in (*targets, "kind", "onset_s", "end_s") if name in item}

        def build(header: dict[str, Any] = header, params: dict[str, Any] = item) -> Any:
            if target == "sensor":
                canonical_kind(header["kind"], SENSOR_KINDS)
            else:
                if header["surface"] not in CHANNELS:
                    raise ScenarioError(
                        f"surface: unknown channel {header['surface']!r} "
                        f"(expected one of: {', '.join(CHANNELS)})"
                    )
                canonical_kind(header["kind"], allowed_kinds(header["component"]))
            fault = Fault(header["kind"], header["onset_s"], header.get("end_s"), params)
            if target == "sensor":
                return SensorFault(header["signal"], fault)
            return ActuatorFault(header["surface"], header["component"], fault)

        built.append(_wrap(f"{label}.", build))
    return built


def _parse(data: Mapping[str, Any], *, name: str, base_dir: Path | None, source: str | None) -> Scenario:
    where = f"scenario {name!r}: "
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ScenarioError(
            f"{where}unknown key(s) {', '.join(map(repr, unknown))} (allowed: {', '.join(sorted(_TOP_KEYS))})"
        )
    scenario_name = data.get("name", name)
    if not isinstance(scenario_name, str) or not scenario_name:
        raise ScenarioError(f"{where}name: expected a non-empty string, got {scenario_name!r}")
    if any(c in scenario_name for c in "/\\\0") or scenario_name in (".", ".."):
        raise ScenarioError(  # it names the Monte Carlo files: it must not lead out of their folder
            f"{where}name: {scenario_name!r} is not a plain name (no '/', '\\', '..': it names output files)"
        )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{where}description: expected a string, got {description!r}")
    aircraft = data.get("aircraft", "c172p")
    if not isinstance(aircraft, str):
        raise ScenarioError(f"{where}aircraft: expected an aircraft name, got {aircraft!r}")
    trim_settings = _table(data, "trim", _TRIM_KEYS, where)
    run_settings = _table(data, "run", _RUN_KEYS, where)
    excitation_settings = _user_excitation(
        _table(data, "excitation", _EXCITATION_KEYS, where), base_dir, where
    )
    noise_settings = _table(data, "noise", _NOISE_KEYS, where)
    turbulence_settings = _table(data, "turbulence", _TURBULENCE_KEYS, where)
    for key in ("periods_s", "amplitude_deg", "phase_deg", "surfaces"):
        if isinstance(excitation_settings.get(key), list):
            excitation_settings[key] = tuple(excitation_settings[key])
    trim = _wrap(f"{where}[trim].", lambda: TrimCondition(**trim_settings))
    run = _wrap(f"{where}[run].", lambda: RunSettings(**run_settings))
    excitation = _wrap(f"{where}[excitation].", lambda: Excitation(**excitation_settings))
    noise = _wrap(f"{where}[noise].", lambda: Noise(**noise_settings))
    turbulence = _wrap(f"{where}[turbulence].", lambda: Turbulence(**turbulence_settings))
    gnss = None
    if "gnss" in data:
        gnss_settings = _table(data, "gnss", _GNSS_KEYS, where)
        gnss = _wrap(f"{where}[gnss].", lambda: Gnss(**gnss_settings))
    redundant_gyros = "redundant_gyros" in data
    if redundant_gyros:
        _table(data, "redundant_gyros", set(), where)  # an empty table: unknown keys are errors
    sensor_faults = _faults(data, "sensor_fault", "sensor", where)
    actuator_faults = _faults(data, "actuator_fault", "actuator", where)
    return _wrap(
        where,
        lambda: Scenario(
            name=scenario_name,
            description=description,
            aircraft=aircraft,
            trim=trim,
            run=run,
            excitation=excitation,
            noise=noise,
            turbulence=turbulence,
            gnss=gnss,
            redundant_gyros=redundant_gyros,
            sensor_faults=tuple(sensor_faults),
            actuator_faults=tuple(actuator_faults),
            source=source,
        ),
    )


# --------------------------------------------------------------------------------------------------
# shipped scenarios


def _shipped() -> dict[str, Any]:
    folder = resources.files("aerofdi").joinpath("scenarios")
    return {entry.name[: -len(".toml")]: entry for entry in folder.iterdir() if entry.name.endswith(".toml")}


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in the package."""
    return sorted(_shipped())


def _read_toml(text: str, label: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {label!r}: malformed TOML ({exc})") from None


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name (``"seed1-drift-p"``) or any scenario file by path.

    Raises
    ------
    aerofdi.errors.ScenarioError
        Unknown name, unreadable or malformed file, unknown keys or bad values (the message names the key).
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path
    shipped = _shipped()
    text_name = str(name_or_path)
    if not isinstance(name_or_path, Path) and text_name in shipped:
        entry = shipped[text_name]
        data = _read_toml(entry.read_text(encoding="utf-8"), text_name)
        return _parse(data, name=text_name, base_dir=None, source=f"aerofdi:scenarios/{text_name}.toml")
    path = Path(name_or_path)
    if not path.is_file():
        raise ScenarioError(
            f"name_or_path: {text_name!r} is neither a shipped scenario nor a file "
            f"(shipped: {', '.join(sorted(shipped))})"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"name_or_path: cannot read {text_name!r} ({exc})") from None
    data = _read_toml(text, text_name)
    return _parse(data, name=path.stem, base_dir=path.parent, source=str(path))


def list_scenarios() -> list[tuple[str, str]]:
    """``(name, description)`` of every shipped scenario, sorted by name."""
    listing = []
    for name in scenario_names():
        listing.append((name, load_scenario(name).description))
    return listing
