"""Monte Carlo benchmark of paper 2's Table 3 diagnosis in noise and off trim (issue 18).

``aerofdi bench diagnosis [--quick] --out DIR`` runs :func:`run_diagnosis_benchmark` and writes
``DIR/diagnosis.json``, ``DIR/diagnosis.md`` and ``DIR/diagnosis.png``.

Design
------
* **Flights.** JSBSim, every fault in the loop (:mod:`aerofdi.sim.chain`): a stuck or weak surface changes
  the flight, which is what drives the aircraft off the trim point of the linear model. Each run is its
  own flight: its own seed (1-deg random pre-manoeuvre, excitation draw, turbulence realization) and fault
  onset (uniform in ``onset_range_s``). Aircraft ``c172p`` (8000 ft, 100.58 kt, paper 1's and 2's
  condition of the shipped scenarios) and ``737`` (8000 ft, 250 kt, the condition of issue 18), and the
  GTM when its database is set. Paper 2's method gets one linear model from
  :func:`aerofdi.sim.linearize` at the trim point, outputs ``u v w p q r`` (paper 2's ``u v p r`` plus
  ``w q``: see :mod:`aerofdi.studies.seed2`); aerofdi gets an airspeed schedule of such models
  (:data:`SCHEDULE_FACTORS` x the trim airspeed, :func:`aerofdi.sim.linearize_schedule`, with the
  throttle as an input taken as known: :mod:`aerofdi.diagnosis.schedule`).
* **Settings.** Excitation ``paper`` (paper 2's sinusoidal aileron and sawtooth elevator and rudder,
  periods 10, 8, 6 s, with per-flight phases and a common amplitude U(0.8, 1.2) deg) or ``varied``
  (the detection benchmark's sinusoid / multisine / chirp draws); turbulence ``none`` or ``light``
  (JSBSim milspec); noise ``none`` or ``snr50``: white noise added after the flight to every measured
  signal, of a fixed standard deviation per sensor and aircraft (the clean signal's standard deviation on
  the aircraft's reference flight over 50, as in the detection benchmark). The noise-free and the noisy
  runs share their flights. Linkage sensors and commands are noise-free.
* **Cases.** Surface (aileron, elevator, rudder) x component (linkage, surface, linkage sensor) x kind
  (stuck, saturation, rate limit, scale, bias, drift, loss of effectiveness, as each component allows) x
  magnitude, and double faults on two surfaces. The expected Table 3 case of a surface follows from the
  components of its faults (2 linkage sensor, 3 linkage, 4 surface, 5 several; 1 healthy).
* **Measures** per run and method, from the per-sample verdict over time, while the aircraft stays in
  its flight envelope (bank <= 60 deg, pitch <= 30 deg, above 100 ft: an open-loop aircraft with a failed
  surface and no pilot eventually rolls over or dives, and the record after its first exit is not
  scored; ``scored_fraction`` reports the share of post-onset time kept): the fraction of post-onset
  time with the expected case on every faulty surface; the time from onset to the first sample with the
  expected case (for a double fault: until both are right); whether any healthy surface had a fault
  verdict at any time (``healthy_surface_wrong``). "Onset" is when the fault first *acts*
  (:func:`acting_onsets`): an intermittent fault changes nothing until the manoeuvre reaches it. A run
  whose aircraft left the envelope before the fault's onset is ``unscored`` (nothing after the fault
  counts), one whose faults never act is ``dormant`` (the flight is a healthy one); both are left out of
  the right fraction, the time and the never-right share, and reported as shares of runs. Healthy flights
  (longer, no fault) count false verdicts: each start of a fault verdict on any surface.
* **Methods.** ``aerofdi`` is ``aerofdi diagnose`` with its default settings given that schedule
  (``--system`` once per member, ``--known-input thr``; :func:`aerofdi.diagnosis.robust.robust_diagnosis`);
  ``paper2`` is paper 2's method
  (``method="paper2"``: eq. 21 on the raw outputs at 100 Hz, Table 3 tests with spreads from the first
  10 s of the record, which the onsets leave healthy). Its verdict at a sample is the case of the tests
  once it has held for the test window (0.5 s; the persistence of its record verdict), else ok.
  Optional ``variants`` (:data:`VARIANTS`) run other settings of aerofdi's method beside them: the
  measurements that chose its defaults.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from aerofdi._validate import as_int, as_positive_float, check_once
from aerofdi.benchmarks._outputs import write_result_files
from aerofdi.data.conventions import MEASURED
from aerofdi.data.jsonable import jsonable
from aerofdi.errors import ConfigurationError, FlightFileError
from aerofdi.sim.montecarlo import one_thread_per_process

__all__ = [
    "AIRCRAFT_TRIMS",
    "DOUBLE_FAULTS",
    "MAGNITUDES",
    "VARIANTS",
    "DiagnosisBenchmarkSettings",
    "DiagnosisCase",
    "run_diagnosis_benchmark",
    "write_diagnosis_outputs",
]

Progress = Callable[[str], None]
SURFACES = ("aileron", "elevator", "rudder")
_INPUTS = {"aileron": "da", "elevator": "de", "rudder": "dr"}
_CASE_OF_COMPONENT = {"linkage_sensor": 2, "linkage": 3, "surface": 4}
EXCITATIONS = ("paper", "varied")
TURBULENCES = ("none", "light")
NOISES = ("none", "snr50")
_OUTPUTS = ("u", "v", "w", "p", "q", "r")
_TEMPLATE = "seed2-fig08-healthy"

#: aerofdi's airspeed schedule, as fractions of each aircraft's trim airspeed (the trims JSBSim cannot
#: reach, e.g. the c172p at 130 % of 100.58 kt, are listed in the result's ``scenario.aircraft`` and left
#: out). The flights' scored samples lie within 0.73-1.65 of the trim airspeed (0.5 and 99.5 percentiles, all
#: settings); the members are linearized with the throttle, taken as known (``known_inputs``).
SCHEDULE_FACTORS = (0.9, 1.0, 1.1, 1.2, 1.3)
#: Settings of aerofdi's method that come with the schedule (the throttle held by each trim differs).
SCHEDULE_SETTINGS: dict[str, Any] = {"known_inputs": ("thr",)}

#: Trim condition of each aircraft (altitude ft, true airspeed kt).
AIRCRAFT_TRIMS: dict[str, tuple[float, float]] = {
    "c172p": (8000.0, 100.58),
    "737": (8000.0, 250.0),
    "gtm": (625.48, 103.52),  # gtm-seed2-healthy: paper 2's altitude and pitch (2.52 deg), level
}

#: Magnitudes per (component, kind), first one = the quick run's. Units: deg (limit, bias: deg about
#: trim), deg/s (rate limit, drift), gain (scale about trim, remaining effectiveness); stuck has none.
MAGNITUDES: dict[tuple[str, str], tuple[float | None, ...]] = {
    ("linkage", "stuck"): (None,),
    ("linkage", "saturation"): (0.25, 0.5),
    ("linkage", "rate_saturation"): (0.2, 0.5),
    ("linkage", "scale"): (0.5, 1.5),
    ("linkage", "bias"): (1.0, 0.5),
    ("surface", "stuck"): (None,),
    ("surface", "loss_of_effectiveness"): (0.25, 0.5),
    ("linkage_sensor", "bias"): (1.0, 0.5),
    ("linkage_sensor", "drift"): (0.5, 0.2),
    ("linkage_sensor", "stuck"): (None,),
    ("linkage_sensor", "scale"): (0.5, 1.5),
}

#: Double faults: (surface, component, kind, magnitude) twice and the second fault's delay (s).
DOUBLE_FAULTS: tuple[tuple[tuple[tuple[str, str, str, float | None], ...], float], ...] = (
    ((("aileron", "linkage", "stuck", None), ("elevator", "linkage", "stuck", None)), 0.0),
    ((("aileron", "linkage", "saturation", 0.25), ("rudder", "surface", "stuck", None)), 0.0),
    ((("aileron", "linkage", "stuck", None), ("rudder", "linkage_sensor", "bias", 1.0)), 3.0),
    ((("elevator", "surface", "loss_of_effectiveness", 0.25), ("rudder", "linkage", "scale", 0.5)), 3.0),
)

#: Other settings of aerofdi's method that a run can measure beside the default (``variants``).
VARIANTS: dict[str, dict[str, Any]] = {
    "unfiltered": {"cutoff_hz": None},
    "cutoff-1hz": {"cutoff_hz": 1.0},
    "cutoff-5hz": {"cutoff_hz": 5.0},
    "lowrate-20hz": {"decimate": 5},
    "lowrate-10hz": {"decimate": 10},
    "tikhonov": {"cutoff_hz": None, "regularization": 0.05},
    "tikhonov-strong": {"cutoff_hz": None, "regularization": 0.3},
    "no-trajectory": {"trajectory": False},
    "no-gusts": {"gusts": False},
    "no-relative": {"relative_ratio": None},
    "relative-0.5": {"relative_ratio": 0.5},
    "no-adaptive": {"adaptive_s": None},
    "adaptive-1.5": {"adaptive_factor": 1.5},
    "no-secondary": {"secondary": False},
    "no-offtrim": {"offtrim": 0.0},
    "link-atol-as-atol": {"link_atol": None},
    "no-noise-spread": {"noise_spread": False},
    "persistence-0.5": {"persistence_s": 0.5, "surface_persistence_s": 0.5},
}


def _fault_params(kind: str, magnitude: float | None) -> dict[str, Any]:
    if kind in ("stuck",):
        return {}
    if kind == "saturation":
        return {"limit": magnitude, "reference": "trim"}
    if kind == "rate_saturation":
        return {"rate": magnitude}
    if kind == "scale":
        return {"factor": magnitude, "reference": "trim"}
    if kind == "bias":
        return {"value": magnitude}
    if kind == "drift":
        return {"slope": magnitude}
    if kind == "loss_of_effectiveness":
        return {"effectiveness": magnitude}
    raise ConfigurationError(f"kind: no benchmark parameters for {kind!r}")


@dataclass(frozen=True)
class DiagnosisCase:
    """One fault case: one or two (surface, component, kind, magnitude) and the second one's delay."""

    faults: tuple[tuple[str, str, str, float | None], ...]
    stagger_s: float = 0.0

    def actuator_faults(self, onset_s: float) -> tuple[Any, ...]:
        """The :class:`~aerofdi.sim.chain.ActuatorFault` list for a first onset at ``onset_s``."""
        from aerofdi.faults import Fault
        from aerofdi.sim.chain import ActuatorFault

        out = []
        for index, (surface, component, kind, magnitude) in enumerate(self.faults):
            onset = onset_s + (self.stagger_s if index else 0.0)
            fault = Fault(kind, onset_s=round(onset, 2), params=_fault_params(kind, magnitude))
            out.append(ActuatorFault(surface, component, fault))
        return tuple(out)

    def onsets(self, onset_s: float) -> dict[str, float]:
        """Surface -> onset of its (first) fault."""
        out: dict[str, float] = {}
        for index, (surface, *_rest) in enumerate(self.faults):
            out.setdefault(surface, round(onset_s + (self.stagger_s if index else 0.0), 2))
        return out

    def expected(self) -> dict[str, int]:
        """Surface -> the Table 3 case its faults imply (1 for the healthy ones)."""
        out = {}
        for surface in SURFACES:
            components = {c for s, c, _, _ in self.faults if s == surface}
            out[surface] = (
                1 if not components else 5 if len(components) > 1 else _CASE_OF_COMPONENT[components.pop()]
            )
        return out

    def key(self) -> dict[str, Any]:
        """The case's fields in ``diagnosis.json`` (``+``-joined for double faults)."""
        join = lambda index: "+".join(str(f[index]) for f in self.faults)  # noqa: E731
        magnitude: Any = self.faults[0][3] if len(self.faults) == 1 else join(3)
        return {
            "surface": join(0),
            "component": join(1),
            "kind": join(2),
            "magnitude": magnitude,
            "faults": len(self.faults),
            "stagger_s": self.stagger_s,
        }

    def label(self) -> str:
        key = self.key()
        return f"{key['surface']} {key['component']} {key['kind']} {key['magnitude']}"


def benchmark_cases(
    full_magnitudes: bool = True, kinds: Sequence[tuple[str, str]] | None = None, doubles: int | None = None
) -> list[DiagnosisCase]:
    """Single faults (surface x component-kind x magnitude) and the double faults."""
    chosen = list(MAGNITUDES) if kinds is None else [tuple(k) for k in kinds]
    cases = []
    for surface in SURFACES:
        for component, kind in chosen:
            magnitudes = MAGNITUDES[(component, kind)]
            for magnitude in magnitudes if full_magnitudes else magnitudes[:1]:
                cases.append(DiagnosisCase(((surface, component, kind, magnitude),)))
    pairs = DOUBLE_FAULTS if doubles is None else DOUBLE_FAULTS[:doubles]
    cases.extend(DiagnosisCase(faults, stagger) for faults, stagger in pairs)
    return cases


_QUICK_KINDS = tuple(MAGNITUDES)
_DEMO_CASES = (
    DiagnosisCase((("aileron", "linkage", "stuck", None),)),
    DiagnosisCase((("elevator", "linkage_sensor", "bias", 1.0),)),
    DiagnosisCase((("rudder", "surface", "stuck", None),)),
    DiagnosisCase((("aileron", "linkage", "saturation", 0.25),)),
    DiagnosisCase((("elevator", "surface", "loss_of_effectiveness", 0.25),)),
)


@dataclass(frozen=True)
class DiagnosisBenchmarkSettings:
    """Sizes and choices of the benchmark (the defaults are the committed full run).

    Parameters
    ----------
    aircraft : tuple of str
        JSBSim aircraft (trim from :data:`AIRCRAFT_TRIMS`).
    excitations, turbulences : tuple of str
        Subsets of ``("paper", "varied")`` and ``("none", "light")``.
    noises : tuple of str
        Subset of ``("none", "snr50")``.
    runs : int
        Flights per case and setting.
    full_magnitudes : bool
        Every magnitude of :data:`MAGNITUDES` (``False``: the first).
    kinds : tuple of (component, kind), optional
        Restrict the single faults (default every entry of :data:`MAGNITUDES`).
    doubles : int, optional
        How many of :data:`DOUBLE_FAULTS` (default all).
    cases : tuple of DiagnosisCase, optional
        Exactly these cases (overrides ``kinds``, ``doubles``, ``full_magnitudes``).
    healthy_flights : int
        Healthy flights per (aircraft, excitation, turbulence).
    healthy_duration_s, duration_s : float
        Length of the healthy and of the fault flights.
    onset_range_s : (float, float)
        Uniform range of the (first) fault onset.
    snr : float
        The noisy setting's SNR.
    variants : tuple of str
        Extra settings of aerofdi's method (:data:`VARIANTS`) measured beside it.
    seed : int
    processes : int, optional
    cache_dir : str, optional
        Keep the flights here (reused when present).
    """

    aircraft: tuple[str, ...] = ("c172p", "737")
    excitations: tuple[str, ...] = EXCITATIONS
    turbulences: tuple[str, ...] = TURBULENCES
    noises: tuple[str, ...] = NOISES
    runs: int = 2
    full_magnitudes: bool = True
    kinds: tuple[tuple[str, str], ...] | None = None
    doubles: int | None = None
    cases: tuple[DiagnosisCase, ...] | None = None
    healthy_flights: int = 3
    healthy_duration_s: float = 300.0
    duration_s: float = 60.0
    onset_range_s: tuple[float, float] = (15.0, 20.0)
    snr: float = 50.0
    variants: tuple[str, ...] = ()
    seed: int = 18
    processes: int | None = None
    cache_dir: str | None = None
    dt: float = field(default=0.01, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "runs", as_int("runs", self.runs, minimum=1))
        object.__setattr__(
            self, "healthy_flights", as_int("healthy_flights", self.healthy_flights, minimum=0)
        )
        for name, allowed in (
            ("aircraft", tuple(AIRCRAFT_TRIMS)),
            ("excitations", EXCITATIONS),
            ("turbulences", TURBULENCES),
            ("noises", NOISES),
            ("variants", tuple(VARIANTS)),
        ):
            values = tuple(getattr(self, name))
            unknown = [v for v in values if v not in allowed]
            if unknown or (not values and name != "variants"):
                raise ConfigurationError(f"{name}: expected some of {', '.join(allowed)}, got {list(values)}")
            check_once(name, values)
            object.__setattr__(self, name, values)
        for name in ("healthy_duration_s", "duration_s", "snr"):
            object.__setattr__(self, name, as_positive_float(name, getattr(self, name)))
        first, last = (float(v) for v in self.onset_range_s)
        if not 12.0 <= first <= last or last + 10.0 + self._stagger() > self.duration_s:
            raise ConfigurationError(
                f"onset_range_s: {self.onset_range_s} must start after 12 s (paper 2's healthy span is the "
                f"first 10 s) and leave 10 s of the {self.duration_s:g}-s flight after the last onset"
            )
        object.__setattr__(self, "onset_range_s", (first, last))
        if self.kinds is not None:
            unknown = [k for k in self.kinds if tuple(k) not in MAGNITUDES]
            if unknown:
                raise ConfigurationError(f"kinds: unknown (component, kind) {unknown}")
            object.__setattr__(self, "kinds", tuple(tuple(k) for k in self.kinds))
        if self.processes is not None:
            object.__setattr__(self, "processes", as_int("processes", self.processes, minimum=1))

    @classmethod
    def quick(cls, **changes: Any) -> DiagnosisBenchmarkSettings:
        """The same code small: one run per case, the first magnitudes, calm air, two double faults."""
        values: dict[str, Any] = {
            "runs": 1,
            "full_magnitudes": False,
            "kinds": _QUICK_KINDS,
            "doubles": 2,
            "turbulences": ("none",),
            "healthy_flights": 1,
            "healthy_duration_s": 120.0,
        }
        values.update(changes)
        return cls(**values)

    @classmethod
    def demo(cls, **changes: Any) -> DiagnosisBenchmarkSettings:
        """The demo report's glimpse: c172p, paper 2's manoeuvre, calm air, five cases, one healthy flight."""
        values: dict[str, Any] = {
            "aircraft": ("c172p",),
            "excitations": ("paper",),
            "turbulences": ("none",),
            "runs": 1,
            "cases": _DEMO_CASES,
            "healthy_flights": 1,
            "healthy_duration_s": 90.0,
        }
        values.update(changes)
        return cls(**values)

    def _stagger(self) -> float:
        return max((case.stagger_s for case in self.case_list()), default=0.0)

    def case_list(self) -> list[DiagnosisCase]:
        if self.cases is not None:
            return list(self.cases)
        return benchmark_cases(self.full_magnitudes, self.kinds, self.doubles)

    def to_dict(self) -> dict[str, Any]:
        values = asdict(self)
        values["cases"] = None if self.cases is None else [c.label() for c in self.cases]
        return jsonable(values)


# --------------------------------------------------------------------------------------------------
# flights


@dataclass(frozen=True)
class _Flight:
    name: str
    aircraft: str
    excitation: str
    turbulence: str
    role: str  # "reference", "fault", "healthy"
    case: int | None
    run: int
    onset_s: float | None
    scenario: Any

    @property
    def file_name(self) -> str:
        return f"{self.scenario.name}-seed{self.scenario.run.seed}.parquet"


def _rng(*keys: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(k) for k in keys]))


def _paper_excitation(rng: np.random.Generator) -> Any:
    """Paper 2's manoeuvre with per-flight phases and a common amplitude factor."""
    from aerofdi.sim import Excitation

    phases = tuple(float(p) for p in rng.uniform(-180.0, 180.0, 3))
    return Excitation(
        kind="seed2", periods_s=(10.0, 8.0, 6.0), phase_deg=phases, amplitude_deg=float(rng.uniform(0.8, 1.2))
    )


def _excitation(kind: str, rng: np.random.Generator) -> Any:
    if kind == "paper":
        return _paper_excitation(rng)
    from aerofdi.benchmarks._flights import varied_excitation

    return varied_excitation(rng)


def _scenario(
    settings: DiagnosisBenchmarkSettings,
    name: str,
    aircraft: str,
    seed: int,
    excitation: Any,
    turbulence: str,
    duration: float,
    faults: tuple[Any, ...],
) -> Any:
    from aerofdi.sim import Noise, RunSettings, TrimCondition, Turbulence, load_scenario

    template = load_scenario(_TEMPLATE)
    altitude, airspeed = AIRCRAFT_TRIMS[aircraft]
    return replace(
        template,
        name=name,
        description=f"aerofdi bench diagnosis: {name}",
        aircraft=aircraft,
        trim=TrimCondition(altitude_ft=altitude, airspeed_kt=airspeed),
        run=RunSettings(duration_s=duration, dt_s=settings.dt, seed=seed, initial_perturbation_deg=1.0),
        excitation=excitation,
        noise=Noise(snr=None),
        turbulence=Turbulence(level=turbulence),
        sensor_faults=(),
        actuator_faults=faults,
    )


def _onset(settings: DiagnosisBenchmarkSettings, *keys: int) -> float:
    first, last = settings.onset_range_s
    return round(float(_rng(settings.seed, 5, *keys).uniform(first, last)), 2)


def _flights(settings: DiagnosisBenchmarkSettings, cases: list[DiagnosisCase]) -> list[_Flight]:
    out = []
    for aircraft in settings.aircraft:
        # a flight's seeds do not depend on which other aircraft the run holds (a subset reuses the cache)
        a_index = list(AIRCRAFT_TRIMS).index(aircraft)
        code = f"{aircraft}"
        seed = 1 + settings.seed * 1_000_000 + a_index * 200_000
        reference = _scenario(
            settings,
            f"diag-{code}-reference-{settings.duration_s:g}s",
            aircraft,
            seed,
            _paper_excitation(_rng(settings.seed, a_index)),
            "none",
            settings.duration_s,
            (),
        )
        out.append(_Flight(reference.name, aircraft, "paper", "none", "reference", None, 0, None, reference))
        for excitation in settings.excitations:
            for turbulence in settings.turbulences:
                setting = (EXCITATIONS.index(excitation), TURBULENCES.index(turbulence))
                for run in range(settings.healthy_flights):
                    s = seed + 1 + setting[0] * 50_000 + setting[1] * 25_000 + run
                    draw = _excitation(excitation, _rng(settings.seed, a_index, *setting, 0, run))
                    length = f"{settings.healthy_duration_s:g}s"
                    name = f"diag-{code}-{excitation}-{turbulence}-healthy-{length}-{run}"
                    scenario = _scenario(
                        settings, name, aircraft, s, draw, turbulence, settings.healthy_duration_s, ()
                    )
                    out.append(
                        _Flight(name, aircraft, excitation, turbulence, "healthy", None, run, None, scenario)
                    )
                for c_index, case in enumerate(cases):
                    for run in range(settings.runs):
                        s = seed + 1000 + setting[0] * 50_000 + setting[1] * 25_000 + c_index * 100 + run
                        draw = _excitation(
                            excitation, _rng(settings.seed, a_index, *setting, 1, c_index, run)
                        )
                        onset = _onset(settings, a_index, *setting, c_index, run)
                        slug = case.label().replace(" ", "-")
                        name = f"diag-{code}-{excitation}-{turbulence}-{slug}-{settings.duration_s:g}s-{run}"
                        scenario = _scenario(
                            settings,
                            name,
                            aircraft,
                            s,
                            draw,
                            turbulence,
                            settings.duration_s,
                            case.actuator_faults(onset),
                        )
                        out.append(
                            _Flight(
                                name, aircraft, excitation, turbulence, "fault", c_index, run, onset, scenario
                            )
                        )
    return out


def _fly(flights: list[_Flight], folder: Path, processes: int, say: Progress) -> None:
    from aerofdi.sim import simulate_many

    missing = [f for f in flights if not (folder / f.file_name).exists()]
    chunk = max(4, 16 * processes)
    for start in range(0, len(missing), chunk):
        batch = [f.scenario for f in missing[start : start + chunk]]
        simulate_many(batch, processes=processes, output_dir=folder)
        say(f"  flown {min(start + chunk, len(missing))}/{len(missing)}")


# --------------------------------------------------------------------------------------------------
# scoring


ACTS_DEG = 0.01
"""A fault *acts* once the element it sits on departs from where the healthy chain would put it by more
than this (deg): the linkage from its command, the surface from its linkage, the linkage sensor from the
linkage. The healthy chain has exactly 0 there; 0.01 deg is a fifth of the smallest spread floor."""

# the pair of noise-free record columns whose difference is a component's fault (faulty minus healthy)
_DEPARTURE = {
    "linkage": ("{s}_link_true", "{s}_cmd"),
    "surface": ("{s}_true", "{s}_link_true"),
    "linkage_sensor": ("{s}_link", "{s}_link_true"),
}


def acting_onsets(
    record: dict[str, np.ndarray], case: DiagnosisCase, onset_s: float
) -> tuple[dict[str, float], list[str]]:
    """Per faulty surface, the first time its fault acts (:data:`ACTS_DEG`), and the *dormant* surfaces
    whose fault never acts in the flight.

    An intermittent fault (a rate limit the manoeuvre never reaches, a saturation beyond its deflections,
    a scale about trim at trim) changes nothing until it acts: before then the flight is the healthy one
    and no method can see it, so the right fraction and the time to the right verdict count from when it
    acts. A dormant surface is scored as a healthy one (a fault verdict on it is a wrong verdict).
    """
    t = record["t"]
    nominal = case.onsets(onset_s)
    acting: dict[str, float] = {}
    dormant = []
    for surface, start in nominal.items():
        prefix = _INPUTS[surface]
        departure = np.zeros(t.size)
        for s, component, _kind, _magnitude in case.faults:
            if s == surface:
                faulty, healthy = (name.format(s=prefix) for name in _DEPARTURE[component])
                departure = np.maximum(departure, np.abs(record[faulty] - record[healthy]))
        acts = np.flatnonzero((t >= start - 1e-9) & (departure > ACTS_DEG))
        if acts.size:
            acting[surface] = max(start, float(t[acts[0]]))
        else:
            dormant.append(surface)
    return acting, dormant


def _score_fault(
    record: dict[str, np.ndarray],
    verdicts: dict[str, np.ndarray],
    case: DiagnosisCase,
    onset: float,
    scored: np.ndarray,
) -> dict[str, Any]:
    from aerofdi.diagnosis.scoring import score_run

    acting, _dormant = acting_onsets(record, case, onset)
    score = score_run(record["t"], verdicts, case.expected(), acting, scored)
    score["dormant"] = not acting
    return score


# --------------------------------------------------------------------------------------------------
# worker side

_CONTEXT: dict[str, Any] = {}


def _init_worker(context: dict[str, Any]) -> None:
    one_thread_per_process()
    _CONTEXT.clear()
    _CONTEXT.update(context)
    _CONTEXT["diagnosers"] = {}


def _diagnoser(aircraft: str, name: str) -> Any:
    from aerofdi.diagnosis.reconstruction import InputReconstructor
    from aerofdi.diagnosis.robust import RobustDiagnoser, RobustSettings
    from aerofdi.linear.lti import markov_parameters

    cache = _CONTEXT["diagnosers"]
    if (aircraft, name) not in cache:
        model = _CONTEXT["models"][aircraft]
        if name == "paper2":
            H = markov_parameters(model.A, model.B, model.C, model.D, 42)
            cache[aircraft, name] = InputReconstructor.from_markov(H, r=20, l=2)
        else:
            options = {**SCHEDULE_SETTINGS, **({} if name == "aerofdi" else VARIANTS[name])}
            schedule = _CONTEXT["schedules"][aircraft]
            cache[aircraft, name] = RobustDiagnoser(schedule, RobustSettings(**options))
    return cache[aircraft, name]


def _load(folder: Path, flight: _Flight) -> dict[str, np.ndarray]:
    import pandas as pd

    frame = pd.read_parquet(folder / flight.file_name)
    return {str(c): frame[c].to_numpy(dtype=float) for c in frame.columns}


def _noisy(record: dict[str, np.ndarray], noise: str, flight: _Flight) -> dict[str, np.ndarray]:
    if noise == "none":
        return record
    std = _CONTEXT["noise_std"][flight.aircraft]
    rng = _rng(_CONTEXT["settings"].seed, 7, flight.scenario.run.seed)
    out = dict(record)
    draws = rng.standard_normal((len(MEASURED), record["t"].size))
    for row, name in enumerate(MEASURED):
        out[name] = record[f"{name}_true"] + std[name] * draws[row]
    return out


def _diagnose(record: dict[str, np.ndarray], aircraft: str, method: str) -> dict[str, np.ndarray]:
    from aerofdi.diagnosis.record_diagnosis import diagnose_record

    model = _CONTEXT["models"][aircraft]
    if method == "paper2":
        report = diagnose_record(
            record, model, method="paper2", atol=0.075, reconstructor=_diagnoser(aircraft, "paper2")
        )
    else:
        report = _diagnoser(aircraft, method).diagnose(record)
    from aerofdi.diagnosis.scoring import verdict_timelines

    return verdict_timelines(report)


def _task(flights: list[_Flight]) -> list[dict[str, Any]]:
    from aerofdi.diagnosis.scoring import false_verdict_starts, within_envelope

    context = _CONTEXT
    settings: DiagnosisBenchmarkSettings = context["settings"]
    cases: list[DiagnosisCase] = context["cases"]
    out = []
    for flight in flights:
        record = _load(context["folder"], flight)
        scored = within_envelope(record)
        for noise in settings.noises:
            measured = _noisy(record, noise, flight)
            for method in context["methods"]:
                verdicts = _diagnose(measured, flight.aircraft, method)
                entry = {"flight": flight.name, "noise": noise, "method": method}
                if flight.role == "healthy":
                    starts = sum(false_verdict_starts(v[scored]) for v in verdicts.values())
                    entry["false_verdicts"] = int(starts)
                    entry["hours"] = float(np.count_nonzero(scored)) * settings.dt / 3600.0
                else:
                    entry.update(_score_fault(record, verdicts, cases[flight.case], flight.onset_s, scored))
                out.append(entry)
    return out


def _run_parallel(
    function: Callable[[Any], Any],
    jobs: list[Any],
    context: dict[str, Any],
    processes: int,
    say: Progress | None = None,
) -> list[Any]:
    """``[function(job) for job in jobs]`` on ``processes`` workers, in job order, saying how far it got."""
    say = say or (lambda message: None)
    started = time.perf_counter()

    step = max(1, len(jobs) // 16)

    def done(count: int) -> None:
        if count % step == 0 or count == len(jobs):
            say(f"  diagnosed {count}/{len(jobs)} chunks ({time.perf_counter() - started:.0f} s)")

    if processes <= 1 or len(jobs) <= 1:
        _init_worker(context)
        out = []
        for job in jobs:
            out.append(function(job))
            done(len(out))
        return out
    with ProcessPoolExecutor(
        max_workers=min(processes, len(jobs)),
        mp_context=get_context("spawn"),
        initializer=_init_worker,
        initargs=(context,),
    ) as pool:
        futures = [pool.submit(function, job) for job in jobs]
        for count, _ in enumerate(as_completed(futures), start=1):
            done(count)
        return [future.result() for future in futures]


# --------------------------------------------------------------------------------------------------
# the benchmark


def _median(values: list[float | None]) -> float | None:
    """Median with never-right runs counted as infinitely late (None if they are half or more)."""
    if not values:
        return None
    ordered = sorted(np.inf if v is None else v for v in values)
    median = float(np.median(ordered))
    return None if not np.isfinite(median) else median


def _aggregate(entries: list[dict[str, Any]]) -> dict[str, Any]:
    """Measures over runs; right, time and never-right over the scored runs only (``unscored``: the
    share of runs whose aircraft left the envelope before the fault, which say nothing about it)."""
    runs = len(entries)
    dormant = [e for e in entries if e.get("dormant")]
    scored = [e for e in entries if not e.get("unscored") and not e.get("dormant")]
    times = [e["time_s"] for e in scored]
    return {
        "runs": runs,
        "scored_runs": len(scored),
        "unscored": sum(1 for e in entries if e.get("unscored")) / runs if runs else None,
        "dormant": len(dormant) / runs if runs else None,
        "right_fraction": float(np.mean([e["right_fraction"] for e in scored])) if scored else None,
        "time_to_verdict_median_s": _median(times),
        "never_right": sum(1 for x in times if x is None) / len(scored) if scored else None,
        "healthy_surface_wrong": sum(1 for e in entries if e["healthy_surface_wrong"]) / runs
        if runs
        else None,
        "early_verdict": sum(1 for e in entries if e["early"]) / runs if runs else None,
        "scored_fraction": float(np.mean([e["scored_fraction"] for e in with_fraction]))
        if (with_fraction := [e for e in entries if e["scored_fraction"] is not None])  # not dormant
        else None,
    }


def run_diagnosis_benchmark(
    settings: DiagnosisBenchmarkSettings | None = None, *, progress: Progress | None = None
) -> dict[str, Any]:
    """Run the benchmark (module notes) and return the ``diagnosis.json`` content."""
    from aerofdi.sim import linearize, linearize_schedule
    from aerofdi.sim.trim import TrimCondition

    settings = DiagnosisBenchmarkSettings() if settings is None else settings
    if not isinstance(settings, DiagnosisBenchmarkSettings):
        raise ConfigurationError(
            f"settings: expected DiagnosisBenchmarkSettings, got {type(settings).__name__}"
        )
    say = progress or (lambda message: None)
    started = time.perf_counter()
    processes = settings.processes or os.cpu_count() or 1
    cases = settings.case_list()
    flights = _flights(settings, cases)
    temporary = None
    if settings.cache_dir is None:
        temporary = tempfile.TemporaryDirectory(prefix="aerofdi-bench-diagnosis-")
        folder = Path(temporary.name)
    else:
        folder = Path(settings.cache_dir)
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FlightFileError(f"cache_dir: cannot create {str(folder)!r} ({exc})") from exc
    timings: dict[str, float] = {}
    methods = ("aerofdi", "paper2", *settings.variants)
    try:
        mark = time.perf_counter()
        say(f"flying {len(flights)} JSBSim flights ({processes} processes)")
        _fly(flights, folder, processes, say)
        timings["flights_s"] = time.perf_counter() - mark

        mark = time.perf_counter()
        say(f"linearizing {', '.join(settings.aircraft)} (outputs {', '.join(_OUTPUTS)})")
        models, schedules, noise_std, trims = {}, {}, {}, {}
        for aircraft in settings.aircraft:
            altitude, airspeed = AIRCRAFT_TRIMS[aircraft]
            condition = TrimCondition(altitude_ft=altitude, airspeed_kt=airspeed)
            models[aircraft] = linearize(aircraft, condition, list(_OUTPUTS), dt=settings.dt)
            schedules[aircraft], skipped = linearize_schedule(
                aircraft,
                condition,
                list(_OUTPUTS),
                [factor * airspeed for factor in SCHEDULE_FACTORS],
                include_throttle=True,
                dt=settings.dt,
            )
            for speed, _ in skipped:
                say(f"{aircraft}: no trim at {speed:.1f} kt, left out of the schedule")
            trims[aircraft] = {
                "altitude_ft": altitude,
                "airspeed_kt": airspeed,
                "schedule_airspeeds_kt": [float(m.trim["vt_kt"]) for m in schedules[aircraft]],
                "schedule_skipped_kt": [speed for speed, _ in skipped],
            }
            reference = next(f for f in flights if f.aircraft == aircraft and f.role == "reference")
            clean = _load(folder, reference)
            noise_std[aircraft] = {
                name: float(np.std(clean[f"{name}_true"])) / settings.snr for name in MEASURED
            }
            noise_std[aircraft]["psi"] = noise_std[aircraft]["phi"]
        timings["linearize_s"] = time.perf_counter() - mark

        mark = time.perf_counter()
        work = [f for f in flights if f.role != "reference"]
        work.sort(key=lambda f: -f.scenario.run.duration_s)  # long healthy flights first: balanced chunks
        stripes = max(1, min(len(work), 32 * processes))  # small chunks: progress and balance
        jobs = [work[i::stripes] for i in range(stripes)]
        jobs = [job for job in jobs if job]
        say(
            f"diagnosing {len(work)} flights x {len(settings.noises)} noise settings x {len(methods)} methods"
        )
        context = {
            "folder": folder,
            "settings": settings,
            "cases": cases,
            "models": models,
            "schedules": schedules,
            "noise_std": noise_std,
            "methods": methods,
        }
        results = [e for chunk in _run_parallel(_task, jobs, context, processes, say) for e in chunk]
        timings["diagnosis_s"] = time.perf_counter() - mark
    finally:
        if temporary is not None:
            temporary.cleanup()

    by_name = {f.name: f for f in flights}
    out_methods: dict[str, Any] = {}
    for method in methods:
        mine = [e for e in results if e["method"] == method]
        case_entries, setting_entries, healthy_entries = [], [], []
        for aircraft in settings.aircraft:
            for excitation in settings.excitations:
                for noise in settings.noises:
                    for turbulence in settings.turbulences:
                        here = [
                            e
                            for e in mine
                            if e["noise"] == noise
                            and (f := by_name[e["flight"]]).aircraft == aircraft
                            and f.excitation == excitation
                            and f.turbulence == turbulence
                        ]
                        setting = {
                            "aircraft": aircraft,
                            "excitation": excitation,
                            "noise": noise,
                            "turbulence": turbulence,
                        }
                        faulty = [e for e in here if by_name[e["flight"]].role == "fault"]
                        for index, case in enumerate(cases):
                            runs = [e for e in faulty if by_name[e["flight"]].case == index]
                            case_entries.append({**case.key(), **setting, **_aggregate(runs)})
                        healthy = [e for e in here if by_name[e["flight"]].role == "healthy"]
                        hours = sum(e["hours"] for e in healthy)
                        false = sum(e["false_verdicts"] for e in healthy)
                        healthy_entries.append(
                            {
                                **setting,
                                "flights": len(healthy),
                                "flight_hours": round(hours, 4),
                                "false_verdicts": false,
                            }
                        )
                        setting_entries.append(
                            {
                                **setting,
                                **_aggregate(faulty),
                                "healthy_flight_hours": round(hours, 4),
                                "false_verdicts": false,
                            }
                        )
        total_hours = sum(h["flight_hours"] for h in healthy_entries)
        total_false = sum(h["false_verdicts"] for h in healthy_entries)
        all_runs = [e for e in mine if by_name[e["flight"]].role == "fault"]
        out_methods[method] = {
            "cases": case_entries,
            "by_setting": setting_entries,
            "healthy": healthy_entries,
            "totals": {
                **_aggregate(all_runs),
                "healthy_flight_hours": round(total_hours, 4),
                "false_verdicts": total_false,
                "false_verdicts_per_100_hours": 100 * total_false / total_hours if total_hours else None,
            },
        }
    timings["total_s"] = time.perf_counter() - started
    from aerofdi.benchmarks._diagnosis_report import scenario_block, targets

    scenario = scenario_block(settings, cases, flights, trims, noise_std, timings)
    result = {"scenario": scenario, "methods": out_methods}
    result["targets"] = targets(result)
    return result


def write_diagnosis_outputs(result: dict[str, Any], out: str | os.PathLike[str]) -> dict[str, Path]:
    """Write ``diagnosis.json``, ``diagnosis.md`` and ``diagnosis.png`` into ``out`` (created if needed)."""
    from aerofdi.benchmarks import _diagnosis_report

    return write_result_files(result, out, "diagnosis", _diagnosis_report.markdown, _diagnosis_report.plot)
