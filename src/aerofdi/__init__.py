"""aerofdi: aircraft sensor and actuator health monitoring.

Two published methods, implemented exactly and made fast:

* sensor-to-sensor **transmissibility** operators identified as noncausal FIR models, whose one-step
  residual reveals a failing sensor without knowledge of the excitation (Aljanaideh & Bernstein, JGCD 2015);
* **approximate l-delay input reconstruction** from Markov parameters and an ERA observability estimate,
  diagnosing linkage sensor, linkage and control surface (Fu, Kirtikar, Zattoni, Palanthandalam-Madapusi &
  Bernstein, AIAA).

The math core works on NumPy arrays: time-major ``(N, channels)`` signal blocks and Markov
parameters ``(count, p, m)``.
"""

from __future__ import annotations

import importlib
from typing import Any

from aerofdi import errors as errors
from aerofdi.era import era as era  # bound now: importing the submodule aerofdi.era would shadow a lazy name

# Every public name and the module it lives in. They load on first use (PEP 562), so ``import aerofdi`` and
# ``import aerofdi.sim`` stay light: a spawned worker of ``simulate_many`` or the CLI does not pay for SciPy
# statistics and the isolation bank it never touches.
_EXPORTS: dict[str, tuple[str, ...]] = {
    "aerofdi.lti": (
        "EraResult",
        "block_toeplitz",
        "invariant_zeros",
        "is_iso_observable",
        "is_left_invertible",
        "markov_parameters",
        "minimal_delay",
        "minimal_realization",
        "observability_matrix",
        "psi",
        "relative_degree",
        "zoh_discretize",
    ),
    "aerofdi.reconstruction": ("InputReconstructor",),
    "aerofdi.transmissibility": ("Transmissibility",),
    "aerofdi.residuals": ("MonitorStep", "OnlineMonitor", "windowed_norm"),
    "aerofdi.laurent": ("laurent_coefficients",),
    "aerofdi.faults": ("Fault", "apply_faults"),
    # issue 6: model selection, excitation check, multirate and kinematic pseudo-sensors
    "aerofdi.multirate": ("Decimation",),
    "aerofdi.excitation_check": ("ExcitationReport", "check_excitation"),
    "aerofdi.record_model": ("RecordModel",),
    "aerofdi.selection": ("SegmentValidation", "SelectionResult", "default_candidates", "select_model"),
    "aerofdi.kinematics": ("body_rates_from_euler", "euler_angle_rates"),
    # issue 7: isolation bank, sequential tests, errors-in-variables fits, trained monitor in a file
    "aerofdi.isolation": (
        "BankState",
        "IsolationResult",
        "ResidualBank",
        "ResidualSpec",
        "fault_statistic",
        "isolate",
        "learn_patterns",
        "monitor_state",
    ),
    "aerofdi.sequential": (
        "ARWhitener",
        "MatchedFilterBank",
        "SequentialDetector",
        "calibrate_thresholds",
        "cusum",
        "cusum_arl",
        "glr",
        "remove_running_mean",
    ),
    "aerofdi.eiv": ("fit_bias_compensated", "fit_instrumental"),
    "aerofdi.isolation_monitor": ("IsolationMonitor", "IsolationReport"),
    # the JSBSim test bed and flight files
    "aerofdi.io": ("read_flight", "write_flight", "read_linear_model", "write_linear_model"),
    "aerofdi.sim": (
        "Aircraft",
        "LinearModel",
        "Scenario",
        "linearize",
        "list_scenarios",
        "load_scenario",
        "simulate",
        "simulate_many",
    ),
}
_SUBMODULES = ("faults", "io", "sim")
_LAZY: dict[str, tuple[str, str | None]] = {
    name: (module, name) for module, names in _EXPORTS.items() for name in names
}
_LAZY.update({name: (f"aerofdi.{name}", None) for name in _SUBMODULES})

__all__ = sorted(["__version__", "era", "errors", *_LAZY])


def __getattr__(name: str) -> Any:  # PEP 562: lazy attributes
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value: Any = version("aerofdi")
        except PackageNotFoundError:  # running from a source tree that is not installed
            value = "0.0.0+unknown"
    elif name in _LAZY:
        module_name, attribute = _LAZY[name]
        module = importlib.import_module(module_name)
        value = module if attribute is None else getattr(module, attribute)
    else:
        raise AttributeError(f"module 'aerofdi' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
