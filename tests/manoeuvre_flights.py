"""JSBSim c172p flights over several manoeuvres (sinusoids, chirp, multisine, doublets; flown once per
session).

All flights are 300 s at paper 1's condition with SNR-50 (std) noise on every flight sensor (the shipped
``c172p-multisine`` noise block), each with its own seed, so no two share a clean trajectory (DESIGN.md,
"Monte Carlo and false alarms").
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pandas as pd

from aerofdi.sim import Excitation, Turbulence, load_scenario, simulate_many

DURATION_S = 300.0
SETTLE_S = 25.0


def _scenario(name: str, excitation: Excitation | None, seed: int, template: str = "c172p-multisine"):
    base = load_scenario(template)
    return replace(
        base,
        name=name,
        excitation=base.excitation if excitation is None else excitation,
        run=replace(base.run, duration_s=DURATION_S, seed=seed),
    )


def scenarios() -> dict:
    """Name -> Scenario of every shared flight."""
    varied = Excitation(kind="seed1", omega_deg_s=30.0, phase_jitter_deg=180.0, amplitude_jitter=0.2)
    items = {
        "train-multisine": _scenario("train-multisine", None, 0),
        "test-paper-sine-30": _scenario("test-paper-sine-30", Excitation(kind="seed1", omega_deg_s=30.0), 11),
        "test-sine-24": _scenario("test-sine-24", Excitation(kind="seed1", omega_deg_s=24.0), 12),
        "test-chirp": _scenario("test-chirp", None, 13, template="c172p-chirp"),
        "calibration-multisine-1": _scenario("calibration-multisine-1", None, 21),
        "calibration-multisine-2": _scenario("calibration-multisine-2", None, 22),
        "calibration-varied-sine-1": _scenario("calibration-varied-sine-1", varied, 23),
        "calibration-varied-sine-2": _scenario("calibration-varied-sine-2", varied, 24),
    }
    turbulent = _scenario("validation-multisine-light-turbulence", None, 31)
    items[turbulent.name] = replace(turbulent, turbulence=Turbulence(level="light"))
    return items


@functools.cache
def flights() -> dict[str, pd.DataFrame]:
    """Every shared flight, flown once (two processes)."""
    items = scenarios()
    records = simulate_many(list(items.values()), processes=2)
    return dict(zip(items, records, strict=True))


#: The isolation monitor tests' two broadband training excitations.
BROADBAND_TRAINING = (
    Excitation(kind="multisine", amplitude_deg=1.0),
    Excitation(kind="chirp", amplitude_deg=1.0, f_min_hz=0.02, f_max_hz=1.5),
)


def random_sinusoid(rng: np.random.Generator) -> Excitation:
    """Paper 1's kind of sinusoids at a random 20-40 deg/s, with random phases and amplitudes per surface."""
    return Excitation(
        kind="seed1",
        omega_deg_s=float(rng.uniform(20.0, 40.0)),
        phase_deg=tuple(float(p) for p in rng.uniform(-180.0, 180.0, 3)),
        amplitude_deg=tuple(float(a) for a in rng.uniform(0.6, 1.4, 3)),
    )
