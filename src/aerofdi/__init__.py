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

from importlib.metadata import PackageNotFoundError, version

from aerofdi import errors, faults
from aerofdi.eiv import fit_bias_compensated, fit_instrumental
from aerofdi.excitation_check import ExcitationReport, check_excitation
from aerofdi.faults import Fault, apply_faults
from aerofdi.isolation import (
    BankState,
    IsolationResult,
    ResidualBank,
    ResidualSpec,
    fault_statistic,
    isolate,
    learn_patterns,
    monitor_state,
)
from aerofdi.isolation_monitor import IsolationMonitor, IsolationReport
from aerofdi.kinematics import body_rates_from_euler, euler_angle_rates
from aerofdi.laurent import laurent_coefficients
from aerofdi.lti import (
    EraResult,
    block_toeplitz,
    era,
    invariant_zeros,
    is_iso_observable,
    is_left_invertible,
    markov_parameters,
    minimal_delay,
    minimal_realization,
    observability_matrix,
    psi,
    relative_degree,
    zoh_discretize,
)
from aerofdi.multirate import Decimation
from aerofdi.reconstruction import InputReconstructor
from aerofdi.record_model import RecordModel
from aerofdi.residuals import MonitorStep, OnlineMonitor, windowed_norm
from aerofdi.selection import SegmentValidation, SelectionResult, default_candidates, select_model
from aerofdi.sequential import (
    ARWhitener,
    MatchedFilterBank,
    SequentialDetector,
    calibrate_thresholds,
    cusum,
    cusum_arl,
    glr,
    remove_running_mean,
)
from aerofdi.transmissibility import Transmissibility

try:
    __version__ = version("aerofdi")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__", "errors"]
__all__ += [  # aerofdi.lti, aerofdi.reconstruction
    "EraResult",
    "InputReconstructor",
    "block_toeplitz",
    "era",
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
]
__all__ += [  # aerofdi.transmissibility, aerofdi.residuals, aerofdi.laurent
    "MonitorStep",
    "OnlineMonitor",
    "Transmissibility",
    "laurent_coefficients",
    "windowed_norm",
]
__all__ += ["Fault", "apply_faults", "faults"]  # aerofdi.faults (NumPy only)
__all__ += [  # issue 6: model selection, excitation check, multirate and kinematic pseudo-sensors
    "Decimation",
    "ExcitationReport",
    "RecordModel",
    "SegmentValidation",
    "SelectionResult",
    "body_rates_from_euler",
    "check_excitation",
    "default_candidates",
    "euler_angle_rates",
    "select_model",
]

__all__ += [  # issue 7: isolation bank, sequential tests, errors-in-variables fits
    "ARWhitener",
    "BankState",
    "IsolationResult",
    "MatchedFilterBank",
    "ResidualBank",
    "ResidualSpec",
    "SequentialDetector",
    "calibrate_thresholds",
    "cusum",
    "cusum_arl",
    "fault_statistic",
    "fit_bias_compensated",
    "fit_instrumental",
    "glr",
    "isolate",
    "learn_patterns",
    "monitor_state",
    "remove_running_mean",
]

__all__ += ["IsolationMonitor", "IsolationReport"]  # trained isolation monitor in a file

# aerofdi.sim (JSBSim) and aerofdi.io (pandas) load on first use, so ``import aerofdi`` stays light.
_LAZY = {
    "sim": ("aerofdi.sim", None),
    "io": ("aerofdi.io", None),
    "read_flight": ("aerofdi.io", "read_flight"),
    "write_flight": ("aerofdi.io", "write_flight"),
    "read_linear_model": ("aerofdi.io", "read_linear_model"),
    "write_linear_model": ("aerofdi.io", "write_linear_model"),
    "Aircraft": ("aerofdi.sim", "Aircraft"),
    "LinearModel": ("aerofdi.sim", "LinearModel"),
    "Scenario": ("aerofdi.sim", "Scenario"),
    "linearize": ("aerofdi.sim", "linearize"),
    "list_scenarios": ("aerofdi.sim", "list_scenarios"),
    "load_scenario": ("aerofdi.sim", "load_scenario"),
    "simulate": ("aerofdi.sim", "simulate"),
    "simulate_many": ("aerofdi.sim", "simulate_many"),
}
__all__ += sorted(_LAZY)  # aerofdi.sim, aerofdi.io (lazy)


def __getattr__(name: str):  # PEP 562: lazy attributes
    if name in _LAZY:
        import importlib

        module_name, attribute = _LAZY[name]
        module = importlib.import_module(module_name)
        value = module if attribute is None else getattr(module, attribute)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'aerofdi' has no attribute {name!r}")
