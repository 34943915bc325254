"""aerofdi's Table 3 diagnosis of a record: noise-robust reconstruction, noise-aware tests, off-trim logic.

Paper 2 (Section II) states Table 3 with equalities and leaves the tests to the user ("in practice, all of
these signals are noisy, and thus error criteria are needed"); its conclusion leaves "the effect of model
errors and sensor noise on the fault-detection accuracy" to future work. On a record this module adds
(issue 18; measured in ``aerofdi bench diagnosis``, ``bench/results/diagnosis.md``):

1. **Trajectory correction** (:mod:`aerofdi.diagnosis.trajectory`): the gravity and kinematic terms of the
   flight equations, known exactly, are evaluated along the measured states; their departure from the
   model's linearization is removed from the outputs as a known input, so the estimate stays valid off
   the trim point.
2. **A common low-pass filter** on the outputs, the commands and the linkage sensors. The l-delay inverse
   of eq. (21) amplifies sensor noise the more the higher the frequency (it differentiates); the surfaces'
   motion and every fault of Table 2 live well below the filter's cutoff. Because eq. (21) is linear and
   time invariant, the reconstruction from filtered outputs is the filtered input, so the three signals of
   Table 3 stay comparable sample by sample with no lag between them. Optionally the reconstruction runs
   at a lower rate (``decimate``; the filter is then the anti-aliasing filter and the model is
   re-discretized exactly for the held input) or with a Tikhonov prior (``regularization``).
3. **Equality tests scaled by the record's own noise**: the white-noise level of every output and linkage
   sensor is estimated from the record (robust second differences) and propagated through the filter and
   the reconstruction's FIR gains, giving each discrepancy's noise standard deviation; the spread of a
   pair is that, combined with a model-error floor ``atol``. No healthy span and no noise-free calibration
   is needed; a healthy span may still be given (the spread is then at least its RMS).
4. **Decisions** (:mod:`aerofdi.diagnosis.decision`): persistence, latching and secondary discrepancies.

Paper 2's own method stays available as ``diagnose_record(..., method="paper2")``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import pandas as pd
import scipy.signal

from aerofdi._validate import as_int, as_positive_float
from aerofdi.data.columns import column, record_dt, record_signals, span_mask
from aerofdi.diagnosis.decision import decide
from aerofdi.diagnosis.reconstruction import InputReconstructor
from aerofdi.diagnosis.schedule import (
    VELOCITY_OUTPUTS,
    blend_weights,
    model_schedule,
    schedule_epsilon,
    trim_airspeed,
)
from aerofdi.diagnosis.table3 import (
    ENGINE_COMPONENTS,
    SURFACE_COMPONENTS,
    TableThreeResult,
    case_verdicts,
    discrepancy_levels,
    healthy_spread,
    table3_cases,
)
from aerofdi.diagnosis.trajectory import missing_for_correction, trajectory_correction
from aerofdi.errors import (
    ConfigurationError,
    InsufficientDataError,
    TimeBaseError,
    UnitCircleZeroWarning,
    UnknownSignalError,
)
from aerofdi.linear.lti import markov_parameters

#: Air-relative model states that wind changes directly (their rates get an unknown input, ``gusts``).
GUST_STATES = ("vt", "alpha", "beta")

__all__ = [
    "GUST_STATES",
    "RobustDiagnoser",
    "RobustSettings",
    "noise_level",
    "offtrim_error",
    "resample_model",
    "robust_diagnosis",
]


@dataclass(frozen=True)
class RobustSettings:
    """Settings of aerofdi's diagnosis (the defaults were chosen in ``aerofdi bench diagnosis``).

    Parameters
    ----------
    r, l : int
        Window and delay of eq. (21) at the reconstruction rate.
    cutoff_hz : float or None
        Cutoff of the common causal Butterworth low-pass (``None``: no filter).
    filter_order : int
        Order of that filter.
    decimate : int
        Reconstruct at the record's rate divided by this (1: the record's rate).
    regularization : float
        Tikhonov weight of :class:`~aerofdi.diagnosis.reconstruction.InputReconstructor` (0: eq. 21).
    trajectory : bool
        Remove the gravity and kinematic remainders along the measured trajectory when the record and the
        model allow it (otherwise the report says why not).
    window_s : float
        Trailing window of the discrepancies' RMS.
    threshold : float
        A pair is equal while its windowed RMS is at most ``threshold`` spreads.
    atol : float
        Model-error floor of the spreads of the two pairs with the estimate, in the inputs' units (deg).
    link_atol : float or None
        Floor of the spread of the command-linkage-sensor pair (deg). No model enters that comparison,
        so its floor is the sensor's resolution and the actuator's healthy following error, not a model
        error; ``None``: ``atol`` (every pair alike, the behaviour before this setting).
    noise_spread : bool
        Spreads from the record's own noise level (``False``: ``atol`` only, or a healthy span).
    persistence_s : float
        Time a fault case must hold to be declared.
    surface_persistence_s : float
        The same for case 4 ("surface faulty"), which rests on the estimate alone.
    secondary : bool
        Attribute a surface's later case 4 to another surface's flight-changing fault.
    grace_s : float
        A case 4 starting within this time of another surface's fault evidence is the surface's own.
    gusts : bool
        Reconstruct, beside the surfaces, one unknown input on each air-relative state of the model
        (``vt alpha beta``): the wind's share of their rates. Turbulence then goes there instead of into
        the surfaces' estimates.
    relative_ratio : float or None
        Once command and linkage sensor differ, the estimate sides with the one whose discrepancy to it is
        at most this fraction of the other's (cases 2 and 3; ``None``: the three equality tests alone
        decide). 0.75, i.e. a third closer: measured against 0.5 (twice as close) on two benchmark seeds,
        light-turbulence right +1.2 to +6.4 points, calm air -0.3 to +0.8, no wrong verdict on a healthy
        surface added (``docs/diagnosis.md``).
    adaptive_s : float or None
        The spreads of the two pairs with the estimate are at least ``adaptive_factor`` times the median of
        their windowed RMS over this trailing span (ending before the current window): the record's own
        level of disturbance (turbulence, manoeuvres beyond the model) sets the tests' scale. ``None``:
        the noise level and ``atol`` only.
    adaptive_factor : float
    adaptive_step_s : float
        The trailing median is updated this often.
    adaptive_min_s : float
        History needed before the first test (earlier samples are undetermined, case 0).
    known_inputs : tuple of str
        Model inputs taken as known from their recorded commands ``<input>_cmd`` instead of reconstructed
        and diagnosed: their response is removed from the outputs before eq. (21), like the trajectory
        correction's (e.g. ``("thr",)`` with a model linearized with the throttle: a trim at another
        airspeed holds another throttle, and the thrust difference would otherwise be read as an elevator
        deflection). Inputs the model lacks are ignored.
    offtrim : float
        Weight of the off-trim model-error term of the two pairs with the estimate (0: off). The linear
        model holds the aerodynamic moments' dynamic pressure at its trim value; a surface's moment is
        ``qbar C_delta (delta - delta_0)``, so at airspeed ``V`` the estimate of a deflection is wrong by the
        fraction ``epsilon = |V^2 / V_0^2 - 1|`` of it (density held). The term is the windowed RMS of
        ``offtrim * epsilon(t) * (c(t) - u_0)``, with ``V`` from the outputs ``u v w`` and ``c`` the
        surface's command; it is added in quadrature to each spread (see :func:`offtrim_error`).
    """

    r: int = 20
    l: int = 2
    cutoff_hz: float | None = 2.0
    filter_order: int = 2
    decimate: int = 1
    regularization: float = 0.0
    trajectory: bool = True
    window_s: float = 0.5
    threshold: float = 4.0
    atol: float = 0.075
    link_atol: float | None = 0.02
    noise_spread: bool = True
    persistence_s: float = 0.25
    surface_persistence_s: float = 0.5
    secondary: bool = True
    grace_s: float = 1.0
    gusts: bool = True
    relative_ratio: float | None = 0.75
    adaptive_s: float | None = 30.0
    adaptive_factor: float = 2.0
    adaptive_step_s: float = 0.5
    adaptive_min_s: float = 3.0
    offtrim: float = 1.0
    known_inputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        known = self.known_inputs
        if isinstance(known, str) or not all(isinstance(name, str) for name in known):
            raise ConfigurationError(f"known_inputs: expected a tuple of input names, got {known!r}")
        object.__setattr__(self, "known_inputs", tuple(known))
        for name in ("r", "filter_order", "decimate"):
            object.__setattr__(self, name, as_int(name, getattr(self, name), minimum=1))
        object.__setattr__(self, "l", as_int("l", self.l, minimum=0))
        if self.l > self.r:
            raise ConfigurationError(f"l: the delay must not exceed the window r={self.r}, got l={self.l}")
        if self.cutoff_hz is not None:
            object.__setattr__(self, "cutoff_hz", as_positive_float("cutoff_hz", self.cutoff_hz))
        if self.adaptive_s is not None:
            object.__setattr__(self, "adaptive_s", as_positive_float("adaptive_s", self.adaptive_s))
        if self.relative_ratio is not None:
            object.__setattr__(
                self, "relative_ratio", as_positive_float("relative_ratio", self.relative_ratio)
            )
            if self.relative_ratio >= 1.0:
                raise ConfigurationError(f"relative_ratio: must be below 1, got {self.relative_ratio}")
        for name in ("adaptive_factor", "adaptive_step_s", "adaptive_min_s"):
            object.__setattr__(self, name, as_positive_float(name, getattr(self, name)))
        for name in ("window_s", "threshold", "atol", "persistence_s", "surface_persistence_s"):
            object.__setattr__(self, name, as_positive_float(name, getattr(self, name)))
        if self.link_atol is not None:
            object.__setattr__(self, "link_atol", as_positive_float("link_atol", self.link_atol))
        for name in ("regularization", "grace_s", "offtrim"):
            object.__setattr__(self, name, as_positive_float(name, getattr(self, name), allow_zero=True))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready settings."""
        return asdict(self)


def noise_level(x: Any) -> np.ndarray:
    """White-noise standard deviation of each column, from its second differences.

    For a signal sampled fast compared with its bandwidth the second difference is dominated by the white
    measurement noise, whose second difference has variance ``6 sigma^2``; the median absolute deviation
    (times 1.4826) makes the estimate robust to the jumps of steps, sawtooth drops and fault onsets.

    Parameters
    ----------
    x : array_like (N,) or (N, k)
        Finite samples, ``N >= 3``.

    Returns
    -------
    numpy.ndarray (k,)
    """
    values = np.asarray(x, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[0] < 3:
        raise InsufficientDataError(f"x: expected at least 3 samples per column, got shape {values.shape}")
    second = np.diff(values, n=2, axis=0)
    deviation = np.median(np.abs(second - np.median(second, axis=0)), axis=0)
    return 1.4826 * deviation / np.sqrt(6.0)


def offtrim_error(
    velocity: Any, velocity_trim: Any, deflection: Any, window: int, weight: float = 1.0
) -> np.ndarray:
    """Model error of a surface's reconstruction off the linear model's trim airspeed.

    Paper 2's model is linear about a trim point: its aerodynamic moments hold the dynamic pressure at
    ``qbar_0``. The moment of a surface is ``qbar S c C_delta (delta - delta_0)`` (Stevens, Lewis and Johnson,
    *Aircraft Control and Simulation*, 3rd ed., eq. 2.3-9), so at airspeed ``V`` (density held: the
    records' altitude changes by a few hundred feet at most, about 1 % of density per 300 ft) the model
    reads a deflection off by the fraction ``epsilon = V^2 / V_0^2 - 1`` of it: the product of two
    deviations from trim that the linearization drops. The error of the estimate is taken as the
    trailing RMS of ``weight * epsilon(t) * deflection(t)``; ``weight = 1`` is that first-order term and
    no calibration. For an airspeed schedule of models (several trims) ``epsilon`` is that of the blended
    estimate, :func:`aerofdi.diagnosis.schedule.schedule_epsilon`.

    Parameters
    ----------
    velocity : array_like (N, 3)
        Body-axis velocities ``u v w`` (any one speed unit).
    velocity_trim : array_like (3,) or (K, 3)
        Their trim values (same unit), one row per member of a schedule.
    deflection : array_like (N,)
        The surface's deflection from its trim value (deg; the command's).
    window : int
        Trailing window of the RMS, in samples.
    weight : float
        Multiplier of the term (0 gives zeros).

    Returns
    -------
    numpy.ndarray (N,)
        NaN until ``window`` samples are available.
    """
    from aerofdi.diagnosis.table3 import _trailing_rms

    velocity = np.asarray(velocity, dtype=float)
    trim = np.atleast_2d(np.asarray(velocity_trim, dtype=float))
    deflection = np.asarray(deflection, dtype=float)
    if velocity.ndim != 2 or velocity.shape[1] != 3:
        raise InsufficientDataError(f"velocity: expected shape (N, 3), got {velocity.shape}")
    if trim.ndim != 2 or trim.shape[1] != 3:
        raise ConfigurationError(f"velocity_trim: expected 3 values per trim, got shape {trim.shape}")
    if deflection.shape != (velocity.shape[0],):
        raise InsufficientDataError(
            f"deflection: expected {velocity.shape[0]} samples like velocity, got shape {deflection.shape}"
        )
    speed_trim = np.sqrt(np.sum(trim**2, axis=1))
    if not np.all(np.isfinite(speed_trim)) or np.any(speed_trim <= 0.0):
        raise ConfigurationError(f"velocity_trim: the trim airspeed must be positive, got {trim}")
    order = np.argsort(speed_trim)
    if np.any(np.diff(speed_trim[order]) <= 0.0):
        raise ConfigurationError(f"velocity_trim: a schedule needs distinct trim airspeeds, got {trim}")
    window = as_int("window", window, minimum=1)
    weight = as_positive_float("weight", weight, allow_zero=True)
    epsilon = schedule_epsilon(np.sqrt(np.sum(velocity**2, axis=1)), speed_trim[order])
    return _trailing_rms((weight * epsilon * deflection)[:, None], window)[:, 0]


def resample_model(model: Any, factor: int) -> Any:
    """The discrete model at ``factor`` times its sample period, for an input held over ``factor`` steps.

    ``A_q = A^q``, ``B_q = sum_{i<q} A^i B`` (exact for the zero-order hold the model was discretized
    with), ``C, D`` unchanged.
    """
    factor = as_int("factor", factor, minimum=1)
    if factor == 1:
        return model
    A = np.asarray(model.A)
    return replace(
        model,
        A=np.linalg.matrix_power(A, factor),
        B=_held_sum(model, factor) @ np.asarray(model.B),
        dt=float(model.dt) * factor,
    )


def _held_sum(model: Any, factor: int) -> np.ndarray:
    """``sum_{i<q} A^i``: a per-step known input held over ``q`` steps, at the lower rate."""
    A = np.asarray(model.A)
    power, total = np.eye(A.shape[0]), np.zeros_like(A)
    for _ in range(factor):
        total = total + power
        power = power @ A
    return total


def _filter(values: np.ndarray, settings: RobustSettings, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Causal low-pass of each column, started in steady state on the first sample; and its impulse
    response (for the noise propagation)."""
    if settings.cutoff_hz is None:
        return values, np.ones(1)
    nyquist = 0.5 / dt
    if settings.cutoff_hz >= nyquist:
        raise ConfigurationError(
            f"cutoff_hz: {settings.cutoff_hz:g} Hz is not below the record's Nyquist frequency {nyquist:g} Hz"
        )
    b, a = scipy.signal.butter(settings.filter_order, settings.cutoff_hz, fs=1.0 / dt)
    initial = scipy.signal.lfilter_zi(b, a)
    out = np.empty_like(values)
    for index in range(values.shape[1]):
        out[:, index], _ = scipy.signal.lfilter(b, a, values[:, index], zi=initial * values[0, index])
    length = max(8, round(8.0 / (settings.cutoff_hz * dt)))
    impulse = scipy.signal.lfilter(b, a, np.r_[1.0, np.zeros(length - 1)])
    return out, impulse


def _apply_taps(signal: np.ndarray, taps: np.ndarray, first: int) -> np.ndarray:
    """``out[k + first] = sum_i taps[i] @ signal[k + i]`` (NaN where not available)."""
    filtered = scipy.signal.fftconvolve(signal[:, None, :], taps[::-1], mode="valid", axes=0).sum(axis=2)
    out = np.full((signal.shape[0], taps.shape[1]), np.nan)
    out[first : first + filtered.shape[0]] = filtered
    return out


def _propagated_std(taps: np.ndarray, impulse: np.ndarray, factor: int, sigma: np.ndarray) -> np.ndarray:
    """Noise std of each estimate: white noise ``sigma`` per output through filter, decimation and taps."""
    count, m, p = taps.shape
    upsampled = np.zeros(((count - 1) * factor + 1, m, p))
    upsampled[::factor] = taps
    variance = np.zeros(m)
    for i in range(m):
        for j in range(p):
            if sigma[j] > 0:
                response = np.convolve(upsampled[:, i, j], impulse)
                variance[i] += sigma[j] ** 2 * float(np.sum(response**2))
    return np.sqrt(variance)


def _relative_cases(
    cases: np.ndarray, levels: np.ndarray, normalized: np.ndarray, threshold: float, ratio: float
) -> np.ndarray:
    """Table 3 once the command and the linkage sensor differ: is the estimate with one of them?

    With ``c != l`` established by the model-free test, exactly one of ``c = e`` (case 2) and ``e = l``
    (case 3) can hold, or neither (case 5). The estimate is taken to side with the command when its
    discrepancy to it is at most ``ratio`` times that to the sensor (and vice versa); case 5 needs both
    equality tests to fail with neither discrepancy that much smaller. Where the estimate is too noisy
    for absolute tests (turbulence), this relative decision still separates cases 2 and 3.
    """
    out = cases.copy()
    with np.errstate(invalid="ignore", divide="ignore"):
        differ = normalized[:, 1] > threshold
        known = np.all(np.isfinite(levels), axis=1)
        against = levels[:, 0] / levels[:, 2]  # |c - e| / |e - l|
        both_unequal = (normalized[:, 0] > threshold) & (normalized[:, 2] > threshold)
    rows = differ & known
    out[rows] = 0
    out[rows & both_unequal] = 5
    out[rows & (against <= ratio)] = 2
    out[rows & (against >= 1.0 / ratio)] = 3
    return out


def _trailing_median(levels: np.ndarray, settings: RobustSettings, dt: float, window: int) -> np.ndarray:
    """Median of each column's finite levels over the trailing ``adaptive_s`` before the current window.

    Evaluated every ``adaptive_step_s`` and held; NaN until ``adaptive_min_s`` of history exist.
    """
    count = levels.shape[0]
    span = max(1, round(settings.adaptive_s / dt))
    step = max(1, round(settings.adaptive_step_s / dt))
    least = max(1, round(settings.adaptive_min_s / dt))
    out = np.full(levels.shape, np.nan)
    for start in range(0, count, step):
        end = start - window + 1  # history ends before the window of sample ``start``
        history = levels[max(0, end - span) : max(0, end)]
        finite = np.isfinite(history[:, 0])
        if np.count_nonzero(finite) < least:
            continue
        out[start : start + step] = np.median(history[finite], axis=0)
    return out


def _trim_outputs(model: Any, outputs: list[str], y: np.ndarray, dt: float) -> np.ndarray:
    """Trim outputs of a model (the record's first second where the model has none)."""
    y0 = _trim(model, outputs, "y0")
    return y[: max(1, round(1.0 / dt))].mean(axis=0) if y0 is None else y0


def _trim(model: Any, names: list[str], key: str) -> np.ndarray | None:
    trim = getattr(model, "trim", None) or {}
    values = trim.get(key) if isinstance(trim, Mapping) else None
    if not isinstance(values, Mapping) or not all(name in values for name in names):
        return None
    return np.array([float(values[name]) for name in names])


@dataclass(frozen=True)
class _Member:
    """One model of a schedule, its reconstruction built (taps of eq. 21 and of the known input)."""

    model: Any
    reconstructor: InputReconstructor
    position: int
    taps: np.ndarray
    known_taps: np.ndarray
    gust_states: tuple[str, ...]
    input_taps: np.ndarray


def _member(model: Any, settings: RobustSettings) -> _Member:
    """The reconstruction of one model: gust inputs, lower rate, eq. (21) and its known-input taps."""
    factor, r, l = settings.decimate, settings.r, settings.l
    known = [i for i, name in enumerate(model.input_names) if name in settings.known_inputs]
    kept = [i for i in range(len(model.input_names)) if i not in known]
    if not kept:
        raise ConfigurationError(f"known_inputs: {settings.known_inputs} leave no model input to diagnose")
    B, D = np.asarray(model.B), np.asarray(model.D)
    full = model
    model = replace(
        model,
        B=B[:, kept],
        D=D[:, kept],
        input_names=tuple(model.input_names[i] for i in kept),
        input_units=tuple(model.input_units[i] for i in kept) if model.input_units else (),
    )
    m = len(kept)
    augmented = model
    gust_states: tuple[str, ...] = ()
    if settings.gusts:
        states = list(model.state_names)
        gust_states = tuple(name for name in GUST_STATES if name in states)
        if gust_states:
            gust = np.zeros((len(states), len(gust_states)))
            for index, name in enumerate(gust_states):
                gust[states.index(name), index] = float(model.dt)
            augmented = replace(
                model,
                B=np.hstack([np.asarray(model.B), gust]),
                D=np.hstack([np.asarray(model.D), np.zeros((len(model.output_names), gust.shape[1]))]),
                input_names=(*model.input_names, *(f"gust_{n}" for n in gust_states)),
                input_units=(),
            )
    low = resample_model(augmented, factor)
    H = markov_parameters(low.A, low.B, low.C, low.D, 2 * r + 2)
    with warnings.catch_warnings():
        if gust_states:
            # The gust inputs add invariant zeros at z = 1 (a steady wind trend against an attitude
            # offset under gravity). Their zero directions lie in the gust channels: on the 737's model
            # at 8000 ft / 250 kt a wind trend of 1 ft/s per s in them comes with less than 0.05 deg
            # on any surface (tests/test_diagnosis_robust.py), so the surface estimates do not inherit
            # the persistent error the warning is about.
            warnings.simplefilter("ignore", UnitCircleZeroWarning)
        reconstructor = InputReconstructor.from_markov(H, r=r, l=l, regularization=settings.regularization)
    position = reconstructor.position("auto")
    held = _held_sum(model, factor)
    C, A = np.asarray(low.C), np.asarray(low.A)
    H_known = np.zeros((r + 1, C.shape[0], held.shape[1]))
    propagated = held
    for i in range(1, r + 1):
        H_known[i] = C @ propagated
        propagated = A @ propagated
    if known:
        names = tuple(full.input_names[i] for i in known)
        known_low = resample_model(
            replace(full, B=B[:, known], D=D[:, known], input_names=names, input_units=()), factor
        )
        H_inputs = markov_parameters(known_low.A, known_low.B, known_low.C, known_low.D, r + 1)
        input_taps = reconstructor.known_input_taps(H_inputs, position)[:, :m]
    else:
        input_taps = np.zeros((r + 1, m, 0))
    return _Member(
        model=full,
        reconstructor=reconstructor,
        position=position,
        taps=reconstructor._taps(position)[:, :m],
        known_taps=reconstructor.known_input_taps(H_known, position)[:, :m],
        gust_states=gust_states,
        input_taps=input_taps,
    )


class RobustDiagnoser:
    """aerofdi's diagnosis for one linear model or an airspeed schedule of them, built once.

    Parameters
    ----------
    model : LinearModel or sequence of LinearModel
        Discrete (at the records' dt), inputs among ``da de dr thr``, with trim values. Several models are
        trims of one aircraft at different airspeeds (:func:`aerofdi.diagnosis.schedule.model_schedule`):
        each reconstructs the surfaces and the estimates are blended by the measured airspeed.
    settings : RobustSettings, optional

    Examples
    --------
    ``RobustDiagnoser(model).diagnose(record)`` equals ``robust_diagnosis(record, model)``; reuse the
    diagnoser for many records of the same aircraft and trim points.
    """

    def __init__(self, model: Any, settings: RobustSettings | None = None) -> None:
        from aerofdi.diagnosis.record_diagnosis import INPUT_SURFACES

        settings = settings or RobustSettings()
        if not isinstance(settings, RobustSettings):
            raise ConfigurationError(f"settings: expected RobustSettings, got {type(settings).__name__}")
        models = model_schedule(model)
        for member in models:
            if getattr(member, "dt", None) is None:
                raise ConfigurationError(
                    "model: a discrete-time model is required (discretize it at the record's dt)"
                )
            for name in member.input_names:
                if name not in INPUT_SURFACES:
                    raise UnknownSignalError(
                        f"model: input {name!r} is not a control channel ({', '.join(INPUT_SURFACES)})"
                    )
        self.settings = settings
        self.members = tuple(_member(member, settings) for member in models)
        #: The schedule's middle member: names, the engine's static gain, the report's reconstruction facts.
        self.model = models[len(models) // 2]
        self.gust_states = self.members[0].gust_states
        self.trim_speeds = np.array([trim_airspeed(member) for member in models]) if len(models) > 1 else None
        #: The diagnosed inputs and those taken as known (``settings.known_inputs``), in model order.
        self.inputs = tuple(n for n in self.model.input_names if n not in settings.known_inputs)
        self.known_inputs = tuple(n for n in self.model.input_names if n in settings.known_inputs)
        self._dt = float(self.model.dt)
        _, self._impulse = _filter(np.zeros((2, 1)), settings, self._dt)

    def diagnose(self, record: Any, *, healthy: tuple[float, float] | None = None) -> Any:
        """Table 3 verdicts over time for every channel of ``record`` (see :func:`robust_diagnosis`)."""
        from aerofdi.diagnosis.record_diagnosis import (
            INPUT_SURFACES,
            DiagnosisReport,
            _engine_sensor_in_command_units,
        )

        model, settings = self.model, self.settings
        dt = record_dt(record)
        if abs(dt - self._dt) > 1e-9 * dt:
            raise TimeBaseError(f"model: its dt = {model.dt:g} s differs from the record's {dt:g} s")
        t = column(record, "t")
        outputs, inputs = list(model.output_names), list(self.inputs)
        y = record_signals(record, outputs, "model outputs")
        sigma_y = noise_level(y) if settings.noise_spread else np.zeros(len(outputs))
        notes: list[str] = []
        deviations, knowns, trims_u, trims_y = [], [], [], []
        for member in self.members:
            y0 = _trim_outputs(member.model, outputs, y, dt)
            trims_y.append(y0)
            u0 = _trim(member.model, inputs, "u0")
            trims_u.append(np.zeros(len(inputs)) if u0 is None else u0)
            deviation, known = y - y0, None
            if settings.trajectory:
                missing = missing_for_correction(record, member.model)
                if missing:
                    note = f"trajectory correction off: no {', '.join(missing)}"
                    if note not in notes:
                        notes.append(note)
                else:
                    correction = trajectory_correction(record, member.model)
                    deviation = deviation - correction.output
                    known = correction.known_input
            deviations.append(deviation)
            knowns.append(known)

        known_commands = (
            record_signals(record, [f"{name}_cmd" for name in self.known_inputs], "known input commands")
            if self.known_inputs
            else None
        )
        healthy_mask = span_mask(t, healthy, "healthy") if healthy is not None else None
        commands, sensors, components = [], [], []
        for name in inputs:
            channel = INPUT_SURFACES[name]
            command = record_signals(record, [f"{name}_cmd"], f"{channel} command")[:, 0]
            commands.append(command)
            if channel == "engine":
                mask = healthy_mask if healthy_mask is not None else np.ones(len(t), dtype=bool)
                mapped = _engine_sensor_in_command_units(record, model, command, mask)
                sensors.append(None if mapped is None else mapped[0])
                components.append(ENGINE_COMPONENTS)
            else:
                sensors.append(record_signals(record, [f"{name}_link"], f"{channel} linkage sensor")[:, 0])
                components.append(SURFACE_COMPONENTS)
        sensor_block = np.column_stack(
            [s if s is not None else c for s, c in zip(sensors, commands, strict=True)]
        )
        command_block = np.column_stack(commands)
        sigma_l = noise_level(sensor_block) if settings.noise_spread else np.zeros(len(inputs))

        # common low-pass, then (optionally) the lower reconstruction rate
        factor, r, l = settings.decimate, settings.r, settings.l
        filtered_c, _ = _filter(command_block, settings, dt)
        filtered_l, _ = _filter(sensor_block, settings, dt)
        c_low, l_low = filtered_c[::factor], filtered_l[::factor]
        if c_low.shape[0] < 2 * r + 2:
            raise InsufficientDataError(
                f"record: {y.shape[0]} samples are too few for r={r} at decimation {factor}"
            )
        speed = velocity = columns = None
        if all(name in outputs for name in VELOCITY_OUTPUTS):
            columns = [outputs.index(name) for name in VELOCITY_OUTPUTS]
            # the measured u v w and airspeed, low-passed like the rest (before the trajectory correction)
            velocity = _filter(y[:, columns], settings, dt)[0][::factor]
            speed = np.sqrt(np.sum(velocity**2, axis=1))
        if self.trim_speeds is None:
            weights = np.ones((c_low.shape[0], 1))
        else:
            weights = blend_weights(speed, self.trim_speeds)
        estimate = np.zeros((c_low.shape[0], len(inputs)))
        sigma_e = np.zeros(len(inputs))
        for k, member in enumerate(self.members):
            j = member.position
            member_estimate = _apply_taps(_filter(deviations[k], settings, dt)[0][::factor], member.taps, j)
            if knowns[k] is not None:
                filtered_w, _ = _filter(knowns[k], settings, dt)
                member_estimate = member_estimate - _apply_taps(filtered_w[::factor], member.known_taps, j)
            if self.known_inputs:
                trim_known = _trim(member.model, list(self.known_inputs), "u0")
                trim_known = np.zeros(len(self.known_inputs)) if trim_known is None else trim_known
                moved = _filter(known_commands - trim_known, settings, dt)[0][::factor]
                member_estimate = member_estimate - _apply_taps(moved, member.input_taps, j)
            estimate = estimate + weights[:, k, None] * (member_estimate + trims_u[k][None, :])
            sigma_e = np.maximum(sigma_e, _propagated_std(member.taps, self._impulse, factor, sigma_y))
        u0_low = weights @ np.vstack(trims_u)  # the blend's trim deflections, per low-rate sample
        sigma_lf = sigma_l * float(np.sqrt(np.sum(self._impulse**2)))
        dt_low = dt * factor
        window = max(1, round(settings.window_s / dt_low))
        short = max(1, round(settings.persistence_s / dt_low))
        persistence = {
            2: short,
            3: short,
            4: max(1, round(settings.surface_persistence_s / dt_low)),
            5: short,
        }
        low_healthy = healthy_mask[::factor] if healthy_mask is not None else None
        offtrim = None
        if settings.offtrim > 0.0:
            if velocity is not None:
                offtrim = (velocity, np.vstack([y0[columns] for y0 in trims_y]))
            else:
                notes.append("off-trim model-error term off: no outputs " + " ".join(VELOCITY_OUTPUTS))
        levels_of: dict[str, np.ndarray] = {}
        spreads: dict[str, np.ndarray] = {}
        scales: dict[str, np.ndarray] = {}
        baselines: dict[str, np.ndarray] = {}
        channels = []
        for index, name in enumerate(inputs):
            channel = INPUT_SURFACES[name]
            if sensors[index] is None:
                notes.append(f"{channel}: no sensor column, not diagnosed")
                continue
            channels.append((index, channel))
            c_i, e_i, l_i = c_low[:, index], estimate[:, index], l_low[:, index]
            noise = np.array([sigma_e[index], sigma_lf[index], np.hypot(sigma_e[index], sigma_lf[index])])
            link_atol = settings.atol if settings.link_atol is None else settings.link_atol
            floor = np.array([settings.atol, link_atol, settings.atol])
            spread = np.sqrt(noise**2 + floor**2)
            if low_healthy is not None:
                usable = low_healthy & np.isfinite(e_i)
                if np.count_nonzero(usable) >= 2:
                    spread = np.maximum(spread, healthy_spread(c_i[usable], e_i[usable], l_i[usable]))
            levels = discrepancy_levels(c_i, e_i, l_i, window)
            scale = np.broadcast_to(spread, levels.shape).copy()
            if offtrim is not None:
                model_error = offtrim_error(
                    offtrim[0], offtrim[1], c_i - u0_low[:, index], window, settings.offtrim
                )
                with np.errstate(invalid="ignore"):
                    scale[:, [0, 2]] = np.hypot(scale[:, [0, 2]], np.nan_to_num(model_error)[:, None])
            if settings.adaptive_s is not None:
                baselines[channel] = _trailing_median(levels[:, [0, 2]], settings, dt_low, window)
                levels = levels.copy()
                levels[~np.isfinite(baselines[channel][:, 0])] = np.nan  # no history yet: undetermined
            levels_of[channel], scales[channel], spreads[channel] = levels, scale, spread
        grace = round(settings.grace_s / dt_low)

        def tests(frozen: dict[str, int]) -> dict[str, np.ndarray]:
            out = {}
            for _, channel in channels:
                scale = scales[channel].copy()
                if channel in baselines:
                    baseline = baselines[channel].copy()
                    start = frozen.get(channel)
                    if start is not None:  # a fault's own discrepancy must not become the baseline
                        baseline[start:] = baseline[start]
                    with np.errstate(invalid="ignore"):
                        scale[:, [0, 2]] = np.fmax(scale[:, [0, 2]], settings.adaptive_factor * baseline)
                with np.errstate(invalid="ignore"):
                    normalized = levels_of[channel] / scale
                out[channel] = table3_cases(normalized, 1.0, settings.threshold, atol=1e-12)
                if settings.relative_ratio is not None:
                    out[channel] = _relative_cases(
                        out[channel],
                        levels_of[channel],
                        normalized,
                        settings.threshold,
                        settings.relative_ratio,
                    )
            return out

        raw = tests({})
        decisions = decide(raw, persistence, grace=grace, secondary=settings.secondary)
        if baselines:
            frozen = {c: d.evidence_start for c, d in decisions.items() if d.evidence_start is not None}
            if frozen:
                raw = tests(frozen)
                decisions = decide(raw, persistence, grace=grace, secondary=settings.secondary)

        low_count = c_low.shape[0]
        hold = np.minimum(np.arange(len(t)) // factor, low_count - 1)  # full-rate sample -> low-rate one
        results = {}
        for index, channel in channels:
            decision = decisions[channel]
            cases = decision.cases[hold]
            case = int(decision.cases[-1]) if decision.cases.size else 1
            first = None if decision.first_declared is None else int(decision.first_declared * factor)
            results[channel] = TableThreeResult(
                cases=cases,
                levels=levels_of[channel][hold],
                spread=spreads[channel],
                threshold=float(settings.threshold),
                case=case,
                verdicts=case_verdicts(case, components[index]),
                first_fault_index=first,
                raw_cases=raw[channel][hold],
                explained_by=decision.explained_by,
                secondary=decision.secondary[hold],
            )
        table = pd.DataFrame({"t": t})
        for index, name in enumerate(inputs):
            table[f"{name}_hat"] = estimate[hold, index]
        table.attrs["aerofdi"] = {
            "reconstruction": {
                "method": "aerofdi",
                "r": r,
                "l": l,
                "position": self.members[0].position,
                "delay_samples": max(m.reconstructor.delay(m.position) for m in self.members) * factor,
                "order": self.members[0].reconstructor.n,
                "schedule_airspeeds": None if self.trim_speeds is None else self.trim_speeds.tolist(),
                "outputs": outputs,
                "settings": settings.to_dict(),
                "noise_std": {name: float(s) for name, s in zip(outputs, sigma_y, strict=True)},
                "estimate_noise_std": {name: float(s) for name, s in zip(inputs, sigma_e, strict=True)},
                "trajectory_correction": known is not None,
                "notes": notes,
            }
        }
        return DiagnosisReport(t=t, results=results, estimates=table, window=window * factor)


def robust_diagnosis(
    record: pd.DataFrame,
    model: Any,
    settings: RobustSettings | None = None,
    *,
    healthy: tuple[float, float] | None = None,
) -> Any:
    """aerofdi's Table 3 diagnosis of every control channel of a record (module notes).

    Parameters
    ----------
    record : DataFrame
        Uniform ``t``, the model's outputs, ``<input>_cmd`` and ``<input>_link`` (RPM/N1 for the engine);
        for the trajectory correction also ``vt_kt alpha beta theta phi p q r``.
    model : LinearModel or sequence of LinearModel
        Discrete at the record's dt, inputs among ``da de dr thr``, with trim values; several: an airspeed
        schedule (:mod:`aerofdi.diagnosis.schedule`).
    settings : RobustSettings, optional
    healthy : (start, end) seconds, optional
        A span known to be healthy: each spread is then at least the discrepancy's RMS there.

    Returns
    -------
    DiagnosisReport
        ``results[channel].cases`` are the declared cases over time (``raw_cases`` the tests'); the
        ``<input>_hat`` estimates are low-passed like the commands they are compared with.
    """
    return RobustDiagnoser(model, settings).diagnose(record, healthy=healthy)
