"""Flights of the detection benchmark: scenarios, the clean-flight cache and the sensor-noise model."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from aerofdi.data.conventions import GNSS, GNSS_TIME, MEASURED, REDUNDANT_GYROS, REDUNDANT_OF

__all__ = [
    "EXCITATIONS",
    "TURBULENCES",
    "FlightSpec",
    "NoiseModel",
    "fly",
    "load_clean",
    "monte_carlo_specs",
    "reference_spec",
    "training_specs",
]

#: Excitation families: paper 1's sinusoids (common phase shift and amplitude) or varied manoeuvres.
EXCITATIONS = ("paper", "varied")
#: Turbulence levels of the benchmark (JSBSim milspec).
TURBULENCES = ("none", "light", "moderate")
_TEMPLATE = "seed1-healthy-varied"
_REFERENCE = "seed1-healthy"


@dataclass(frozen=True)
class FlightSpec:
    """One flight: the scenario to fly and where its clean record is cached."""

    name: str
    seed: int
    scenario: Any
    description: dict[str, Any]

    @property
    def file_name(self) -> str:
        """The Parquet file :func:`aerofdi.sim.simulate_many` writes for it."""
        return f"{self.scenario.name}-seed{self.scenario.run.seed}.parquet"


def _rng(*keys: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(k) for k in keys]))


def receiver() -> Any:
    """The GNSS receiver every benchmark flight carries (:class:`aerofdi.sim.Gnss` defaults: 10 Hz, 50 ms
    late, 0.05 m/s horizontal and 0.1 m/s vertical velocity noise, 1.5 / 3 m Gauss-Markov position)."""
    from aerofdi.sim import Gnss

    return Gnss()


def _scenario(template: Any, name: str, seed: int, excitation: Any, turbulence: str, settings: Any) -> Any:
    from aerofdi.sim import Noise, Turbulence

    return replace(
        template,
        name=name if settings.aircraft == "c172p" else f"{settings.aircraft}-{name}",  # cache files apart
        aircraft=settings.aircraft,
        run=replace(template.run, seed=seed, duration_s=settings.duration_s, dt_s=settings.dt),
        excitation=excitation,
        noise=Noise(snr=None),  # the benchmark adds its own noise per run (NoiseModel)
        turbulence=Turbulence(level=turbulence),
        gnss=receiver(),  # every flight carries a receiver; the no-GNSS monitor ignores its columns
        sensor_faults=(),
        actuator_faults=(),
    )


def paper_excitation(rng: np.random.Generator) -> Any:
    """Paper 1's sinusoids (30 deg/s) shifted in time and scaled, the same for the three surfaces."""
    from aerofdi.sim import Excitation

    shift = float(rng.uniform(-180.0, 180.0))
    factor = float(rng.uniform(0.8, 1.2))
    return Excitation(kind="seed1", omega_deg_s=30.0, phase_deg=(shift,) * 3, amplitude_deg=factor)


def varied_excitation(rng: np.random.Generator) -> Any:
    """Another manoeuvre: a sinusoid at 20-40 deg/s, a multisine or a chirp, random phases and amplitudes."""
    from aerofdi.sim import Excitation

    amplitudes = tuple(float(a) for a in rng.uniform(0.6, 1.4, 3))
    phases = tuple(float(p) for p in rng.uniform(-180.0, 180.0, 3))
    choice = int(rng.integers(3))
    if choice == 0:
        return Excitation(
            kind="seed1",
            omega_deg_s=float(rng.uniform(20.0, 40.0)),
            phase_deg=phases,
            amplitude_deg=amplitudes,
        )
    if choice == 1:
        return Excitation(
            kind="multisine",
            f_min_hz=float(rng.uniform(0.03, 0.1)),
            f_max_hz=float(rng.uniform(0.8, 2.0)),
            n_frequencies=int(rng.integers(4, 10)),
            amplitude_deg=amplitudes,
        )
    return Excitation(
        kind="chirp",
        f_min_hz=float(rng.uniform(0.02, 0.1)),
        f_max_hz=float(rng.uniform(0.5, 1.5)),
        phase_deg=phases,
        amplitude_deg=amplitudes,
    )


def reference_spec(settings: Any) -> FlightSpec:
    """Paper 1's flight (the shipped ``seed1-healthy``): paper 1's training data and the noise reference."""
    from aerofdi.sim import load_scenario

    template = load_scenario(_REFERENCE)
    scenario = _scenario(template, "bench-reference", settings.seed, template.excitation, "none", settings)
    return FlightSpec("reference", settings.seed, scenario, {"role": "reference", "scenario": _REFERENCE})


def training_specs(settings: Any, count: int) -> list[FlightSpec]:
    """Broadband training flights of aerofdi's bank: multisine and chirp, at every turbulence level."""
    from aerofdi.sim import Excitation, load_scenario

    template = load_scenario(_TEMPLATE)
    specs = []
    for index in range(count):
        seed = 1 + settings.seed * 1_000_000 + index
        rng = _rng(settings.seed, 1, index)
        kind = "multisine" if index % 2 == 0 else "chirp"
        levels = getattr(settings, "turbulences", TURBULENCES)
        turbulence = levels[(index // 2) % len(levels)]
        phases = tuple(float(p) for p in rng.uniform(-180.0, 180.0, 3))
        if kind == "multisine":
            excitation = Excitation(kind="multisine", amplitude_deg=1.0)
        else:
            excitation = Excitation(
                kind="chirp", amplitude_deg=1.0, f_min_hz=0.02, f_max_hz=1.5, phase_deg=phases
            )
        name = f"bench-train-{index}"
        scenario = _scenario(template, name, seed, excitation, turbulence, settings)
        specs.append(
            FlightSpec(
                name, seed, scenario, {"role": "training", "excitation": kind, "turbulence": turbulence}
            )
        )
    return specs


def monte_carlo_specs(
    settings: Any, excitation: str, turbulence: str, role: str, count: int
) -> list[FlightSpec]:
    """Healthy flights of one setting; ``role``: ``"calibration"`` or ``"heldout"`` (false alarms, faults).

    Every flight has its own seed, so its own pre-manoeuvre (initial state), excitation draw and
    turbulence realization (DESIGN.md, "Monte Carlo and false alarms").
    """
    from aerofdi.sim import load_scenario

    template = load_scenario(_TEMPLATE)
    setting = EXCITATIONS.index(excitation) * len(TURBULENCES) + TURBULENCES.index(turbulence)
    role_index = ("calibration", "heldout").index(role)
    draw = paper_excitation if excitation == "paper" else varied_excitation
    specs = []
    for index in range(count):
        seed = 1 + settings.seed * 1_000_000 + (setting + 1) * 100_000 + role_index * 50_000 + index
        rng = _rng(settings.seed, 2, setting, role_index, index)
        scenario = _scenario(
            template, f"bench-{excitation}-{turbulence}-{role}-{index}", seed, draw(rng), turbulence, settings
        )
        specs.append(
            FlightSpec(
                scenario.name,
                seed,
                scenario,
                {"role": role, "excitation": excitation, "turbulence": turbulence},
            )
        )
    return specs


def fly(
    specs: Sequence[FlightSpec],
    folder: Path,
    processes: int | None,
    progress: Callable[[int, int], None] | None = None,
    *,
    client: Any = None,
) -> None:
    """Fly every spec whose record is not yet in ``folder`` (JSBSim, parallel processes or the Dask
    ``client``'s cluster, Parquet).

    A cached record without the GNSS receiver's columns (flown before the benchmark carried one) is flown
    again.
    """
    from aerofdi.sim import simulate_many

    missing = [spec for spec in specs if not _cached(folder / spec.file_name)]
    total = len(missing)
    chunk = max(2, 8 * (processes or 1))
    for start in range(0, total, chunk):
        batch = [spec.scenario for spec in missing[start : start + chunk]]
        if client is None:
            simulate_many(batch, processes=processes, output_dir=folder)
        else:
            simulate_many(batch, output_dir=folder, client=client)
        if progress is not None:
            progress(min(start + chunk, total), total)


def _cached(path: Path) -> bool:
    if not path.exists():
        return False
    import pyarrow.parquet as pq

    try:
        return GNSS_TIME in pq.read_schema(path).names
    except (OSError, ValueError):
        return False


def load_clean(folder: Path, spec: FlightSpec) -> dict[str, np.ndarray]:
    """The clean (``*_true``) measured signals and ``t`` of a cached flight (GNSS readings and fix times
    too: NaN in the rows without a delivered fix)."""
    import pandas as pd

    columns = ["t", *(f"{name}_true" for name in (*MEASURED, *GNSS)), GNSS_TIME]
    frame = pd.read_parquet(folder / spec.file_name, columns=columns)
    out = {"t": frame["t"].to_numpy(float), GNSS_TIME: frame[GNSS_TIME].to_numpy(float)}
    for name in (*MEASURED, *GNSS):
        out[name] = frame[f"{name}_true"].to_numpy(float)
    return out


@dataclass(frozen=True)
class NoiseModel:
    """White Gaussian sensor noise of a fixed standard deviation per sensor.

    ``std[s]`` = standard deviation of the clean signal ``s`` on paper 1's flight divided by ``snr``
    (SNR 50, std kind, on that flight), the same on every flight: a sensor's noise does not grow with
    the manoeuvre. The heading gets the roll angle's level (one attitude source): its spread over a
    flight measures how far the aircraft turned, not what the sensor resolves (a 360-deg turn would give
    it 2 deg of noise). With ``redundant_gyros`` every flight also carries a second rate-gyro triad
    (``p_2 q_2 r_2``): the same clean body rates, the primary's noise level, independent draws.
    """

    std: dict[str, float]
    snr: float
    signals: tuple[str, ...] = MEASURED
    gnss: Any = None
    redundant_gyros: bool = False

    @classmethod
    def from_reference(
        cls,
        clean: dict[str, np.ndarray],
        snr: float,
        signals: Sequence[str] = MEASURED,
        gnss: Any = None,
        redundant_gyros: bool = False,
    ) -> NoiseModel:
        std = {name: float(np.std(clean[name])) / snr for name in MEASURED}
        std["psi"] = std["phi"]
        for name in MEASURED:
            if name not in signals:
                std[name] = 0.0
        if redundant_gyros:
            std.update({name: std[primary] for name, primary in REDUNDANT_OF.items()})
        return cls(std, float(snr), tuple(signals), gnss, bool(redundant_gyros))

    def measure(self, clean: dict[str, np.ndarray], seed: Sequence[int]) -> dict[str, np.ndarray]:
        """Noisy measurements of every sensor (one generator per flight and run, fixed sensor order);
        the GNSS readings with the receiver's own errors (:class:`aerofdi.sim.Gnss`) and the redundant
        gyros, each from a generator of their own."""
        rng = _rng(*seed)
        out = {"t": clean["t"]}
        size = clean["t"].shape[0]
        draws = rng.standard_normal((len(MEASURED), size))
        for row, name in enumerate(MEASURED):
            out[name] = clean[name] + self.std[name] * draws[row]
        if self.gnss is not None and GNSS_TIME in clean:
            out.update(self.gnss.readings(clean, _rng(*seed, 1)))
        if self.redundant_gyros:
            draws = _rng(*seed, 2).standard_normal((len(REDUNDANT_GYROS), size))
            for row, name in enumerate(REDUNDANT_GYROS):
                out[name] = clean[REDUNDANT_OF[name]] + self.std[name] * draws[row]
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "white Gaussian, fixed std per sensor",
            "snr": self.snr,
            "snr_kind": "std",
            "relative_to": f"the clean signals of paper 1's flight ({_REFERENCE}); psi gets phi's std",
            "signals": list(self.signals),
            "std": {name: float(f"{value:.4g}") for name, value in self.std.items()},
            "gnss": None if self.gnss is None else self.gnss.to_dict(),
            "redundant_gyros": list(REDUNDANT_GYROS) if self.redundant_gyros else [],
        }


def hours(count: int, duration_s: float) -> float:
    """Flight hours of ``count`` flights."""
    return count * duration_s / 3600.0 if math.isfinite(duration_s) else 0.0
