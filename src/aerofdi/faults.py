"""Fault models: pure functions of time and signal (NumPy only).

Every fault is a function ``f(t, x, *, onset_s, end_s=None, **parameters) -> y`` of a time vector ``t``
(seconds, increasing) and a signal ``x`` of the same length. The fault is *active* on the samples with
``onset_s <= t < end_s`` (``end_s=None``: until the end of the signal; the comparison tolerates 1e-9
relative rounding of the time grid); outside that window ``y`` equals ``x`` exactly. Nothing here knows
about JSBSim, files or pandas: the flight simulator (:mod:`aerofdi.sim`) places these functions in its
fault chain and applies the flight-sensor faults to the logged measurements.

Where the faults sit (DESIGN.md, "Simulation"; paper 2, Section II and Tables 1–2):

* **flight sensors** (paper 1, Section V: drift, and "magnitude saturation, rate saturation, deadzone, and
  jam"): :data:`SENSOR_KINDS`;
* **linkage** between command and surface (paper 2: saturation, rate saturation, deadzone, stuck; plus a
  scale error): :data:`LINKAGE_KINDS`;
* **control surface** downstream of the linkage (paper 2: stuck, or deformed/damaged with a loss of control
  effectiveness): :data:`SURFACE_KINDS`;
* **linkage sensor** (paper 2, Table 2: bias ``l + b``, drift ``l + k c``, stuck ``b``, scale factor
  ``l b``): :data:`LINKAGE_SENSOR_KINDS`.

Parameters that describe a level (``limit``, ``lower``, ``upper``, ``width``, ``factor``) act about a
``reference`` value (default 0: the physical zero of the signal). A caller that wants a fault about the
trim point passes the trim value as ``reference``.

Examples
--------
>>> import numpy as np
>>> from aerofdi import faults
>>> t = np.arange(6) * 1.0
>>> faults.drift(t, np.zeros(6), slope=0.5, onset_s=3.0)
array([0. , 0. , 0. , 0. , 0.5, 1. ])
>>> faults.stuck(t, t * 2, onset_s=2.0)
array([0., 2., 4., 4., 4., 4.])
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerofdi._validate import as_finite_float, as_float_array, check_finite
from aerofdi.errors import ConfigurationError, InputValueError, NotExcitedError, ShapeError

__all__ = [
    "FAULT_KINDS",
    "LINKAGE_KINDS",
    "LINKAGE_SENSOR_KINDS",
    "SENSOR_KINDS",
    "SNR_KINDS",
    "SURFACE_KINDS",
    "Fault",
    "active_mask",
    "apply_faults",
    "bias",
    "canonical_kind",
    "damage",
    "deadzone",
    "drift",
    "jam",
    "loss_of_effectiveness",
    "noise",
    "noise_std",
    "rate_saturation",
    "saturation",
    "scale",
    "separated",
    "stuck",
]

_RELATIVE_TIME_TOLERANCE = 1e-9

#: How an SNR is read: ``"std"`` (noise std = clean std / snr, DESIGN.md) or ``"power"`` (variance ratio).
SNR_KINDS = ("std", "power")


# --------------------------------------------------------------------------------------------------
# validation helpers


def _time_and_signal(t: Any, x: Any) -> tuple[np.ndarray, np.ndarray]:
    t = as_float_array("t", t, ndim=1)
    x = as_float_array("x", x, ndim=1)
    if t.shape != x.shape:
        raise ShapeError(f"x: expected {t.shape[0]} samples (the length of t), got {x.shape[0]}")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise InputValueError("t: must be strictly increasing")
    return t, x


def _number(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    number = as_finite_float(name, value)
    if positive and number <= 0:
        raise InputValueError(f"{name}: must be > 0, got {value!r}")
    if nonnegative and number < 0:
        raise InputValueError(f"{name}: must be >= 0, got {value!r}")
    return number


def active_mask(t: Any, onset_s: float, end_s: float | None = None) -> np.ndarray:
    """Boolean mask of the samples where a fault is active: ``onset_s <= t < end_s``.

    The bounds tolerate a relative rounding of 1e-9 of the time grid (``t = k * dt`` may land a hair
    below a round onset).

    Parameters
    ----------
    t : array_like (N,)
        Time, seconds.
    onset_s : float
        First faulty instant.
    end_s : float, optional
        First healthy instant after the fault (``None``: the fault lasts to the end).
    """
    t = as_float_array("t", t, ndim=1)
    onset_s = _number("onset_s", onset_s)
    tolerance = _RELATIVE_TIME_TOLERANCE * max(1.0, abs(onset_s))
    mask = t >= onset_s - tolerance
    if end_s is not None:
        end_s = _number("end_s", end_s)
        if end_s <= onset_s:
            raise InputValueError(f"end_s: must be later than onset_s={onset_s}, got {end_s}")
        mask &= t < end_s - _RELATIVE_TIME_TOLERANCE * max(1.0, abs(end_s))
    return mask


def _replace(x: np.ndarray, mask: np.ndarray, values: np.ndarray | float) -> np.ndarray:
    y = x.copy()
    y[mask] = values if np.ndim(values) == 0 else np.asarray(values)[mask]
    return y


# --------------------------------------------------------------------------------------------------
# additive and multiplicative faults


def bias(t: Any, x: Any, *, value: float, onset_s: float, end_s: float | None = None) -> np.ndarray:
    """Constant offset: ``y = x + value`` while active (paper 2, Table 2: ``l_msmt = l_act + b``).

    Parameters
    ----------
    t, x : array_like (N,)
        Time (s, increasing) and signal.
    value : float
        The bias ``b`` in the signal's units.
    onset_s, end_s : float
        Active window, see :func:`active_mask`.

    Returns
    -------
    numpy.ndarray (N,)
    """
    t, x = _time_and_signal(t, x)
    value = _number("value", value)
    mask = active_mask(t, onset_s, end_s)
    return _replace(x, mask, x + value)


def drift(t: Any, x: Any, *, slope: float, onset_s: float, end_s: float | None = None) -> np.ndarray:
    """Ramp drift: ``y = x + slope (t - onset_s)`` while active.

    This is paper 2's linkage-sensor drift ``l_msmt = l_act + k c`` (Table 2) with ``c = slope * dt``
    per sample, and paper 1's rate-gyro drift (Section V: 0.05 deg/s^2 from t = 300 s).

    Parameters
    ----------
    t, x : array_like (N,)
        Time (s) and signal.
    slope : float
        Drift rate, signal units per second.
    onset_s, end_s : float
        Active window; the ramp starts from zero at ``onset_s``.
    """
    t, x = _time_and_signal(t, x)
    slope = _number("slope", slope)
    onset_s = _number("onset_s", onset_s)
    mask = active_mask(t, onset_s, end_s)
    ramp = slope * np.maximum(t - onset_s, 0.0)
    return _replace(x, mask, x + ramp)


def scale(
    t: Any, x: Any, *, factor: float, onset_s: float, end_s: float | None = None, reference: float = 0.0
) -> np.ndarray:
    """Scale-factor (calibration) error: ``y = reference + factor (x - reference)`` while active.

    Paper 2, Table 2 (``l_msmt = l_act b``) with ``reference = 0``; paper 2, Figs. 15–17 (a linkage
    with a scale factor of 2).

    Parameters
    ----------
    t, x : array_like (N,)
    factor : float
        The gain error ``b``.
    onset_s, end_s : float
        Active window.
    reference : float
        The value that is not scaled (default 0; pass the trim value to scale deviations from trim).
    """
    t, x = _time_and_signal(t, x)
    factor = _number("factor", factor)
    reference = _number("reference", reference)
    mask = active_mask(t, onset_s, end_s)
    return _replace(x, mask, reference + factor * (x - reference))


# --------------------------------------------------------------------------------------------------
# frozen outputs


def stuck(
    t: Any, x: Any, *, onset_s: float, end_s: float | None = None, value: float | None = None
) -> np.ndarray:
    """Stuck (frozen) output: ``y = value`` while active.

    Paper 2, Table 2 (``l_msmt = b``) for a linkage sensor, Figs. 9–12 and 17 for a stuck linkage or
    surface.

    Parameters
    ----------
    t, x : array_like (N,)
    onset_s, end_s : float
        Active window.
    value : float, optional
        The frozen value; by default the signal's value at the first active sample (it freezes where it is).
    """
    t, x = _time_and_signal(t, x)
    mask = active_mask(t, onset_s, end_s)
    if not mask.any():
        return x.copy()
    frozen = x[np.argmax(mask)] if value is None else _number("value", value)
    return _replace(x, mask, frozen)


def jam(t: Any, x: Any, *, onset_s: float, end_s: float | None = None, value: float = 0.0) -> np.ndarray:
    """Jammed output forced to a given reading: ``y = value`` while active (default 0: a dead channel).

    Differs from :func:`stuck`, which by default freezes at the current reading: a jam drives the output
    to a stated value (e.g. a range limit, a hard-over) regardless of where it was (paper 1, Section V).
    """
    return stuck(t, x, onset_s=onset_s, end_s=end_s, value=_number("value", value))


def separated(
    t: Any, x: Any, *, onset_s: float, end_s: float | None = None, value: float = 0.0
) -> np.ndarray:
    """A surface separated from its linkage floats at ``value`` (default 0 deg, trailing) while active.

    Paper 2, Section II: the surface no longer follows the linkage, so the linkage sensor and the command
    agree while the reconstructed deflection does not (Table 3, case 4).
    """
    return stuck(t, x, onset_s=onset_s, end_s=end_s, value=_number("value", value))


# --------------------------------------------------------------------------------------------------
# nonlinear faults


def _bounds(
    limit: float | None, lower: float | None, upper: float | None, reference: float
) -> tuple[float, float]:
    if limit is not None:
        if lower is not None or upper is not None:
            raise InputValueError("limit: give either limit or lower/upper, not both")
        limit = _number("limit", limit, nonnegative=True)
        return reference - limit, reference + limit
    if lower is None and upper is None:
        raise InputValueError("limit: required (or lower and/or upper)")
    low = -math.inf if lower is None else reference + _number("lower", lower)
    high = math.inf if upper is None else reference + _number("upper", upper)
    if low > high:
        raise InputValueError(f"lower, upper: lower bound {low} is above upper bound {high}")
    return low, high


def saturation(
    t: Any,
    x: Any,
    *,
    onset_s: float,
    end_s: float | None = None,
    limit: float | None = None,
    lower: float | None = None,
    upper: float | None = None,
    reference: float = 0.0,
) -> np.ndarray:
    """Magnitude saturation: ``y = clip(x, reference + lower, reference + upper)`` while active.

    Paper 2, Section II (linkage saturation; Figs. 13, 14, 16, 17) and paper 1, Section V (sensor
    magnitude saturation).

    Parameters
    ----------
    t, x : array_like (N,)
    onset_s, end_s : float
        Active window.
    limit : float, optional
        Symmetric half range: ``lower = -limit``, ``upper = +limit``.
    lower, upper : float, optional
        Bounds relative to ``reference`` (either may be omitted for a one-sided saturation).
    reference : float
        Centre of the range (default 0; the trim value for a saturation about trim).
    """
    t, x = _time_and_signal(t, x)
    low, high = _bounds(limit, lower, upper, _number("reference", reference))
    mask = active_mask(t, onset_s, end_s)
    return _replace(x, mask, np.clip(x, low, high))


def deadzone(
    t: Any, x: Any, *, width: float, onset_s: float, end_s: float | None = None, reference: float = 0.0
) -> np.ndarray:
    """Dead band of half-width ``width`` about ``reference`` while active.

    ``y = reference`` for ``|x - reference| <= width``, else ``y = x - width sign(x - reference)``
    (continuous: no jump at the band edges). Paper 2, Section II (linkage deadzone), paper 1, Section V.
    """
    t, x = _time_and_signal(t, x)
    width = _number("width", width, nonnegative=True)
    reference = _number("reference", reference)
    mask = active_mask(t, onset_s, end_s)
    deviation = x - reference
    shrunk = reference + np.sign(deviation) * np.maximum(np.abs(deviation) - width, 0.0)
    return _replace(x, mask, shrunk)


def rate_saturation(t: Any, x: Any, *, rate: float, onset_s: float, end_s: float | None = None) -> np.ndarray:
    """Rate saturation (slew-rate limit) while active.

    From the first active sample on, ``y[k] = y[k-1] + clip(x[k] - y[k-1], -rate dt_k, +rate dt_k)``
    with ``y`` equal to ``x`` before the onset; after ``end_s`` the output follows ``x`` again. Paper 2,
    Section II (linkage rate saturation), paper 1, Section V (sensor rate saturation).

    Parameters
    ----------
    t, x : array_like (N,)
    rate : float
        Largest rate of change, signal units per second (> 0).
    onset_s, end_s : float
        Active window.
    """
    t, x = _time_and_signal(t, x)
    rate = _number("rate", rate, positive=True)
    mask = active_mask(t, onset_s, end_s)
    y = x.copy()
    active = np.flatnonzero(mask)
    if active.size == 0:
        return y
    start, last = max(int(active[0]), 1), int(active[-1])
    if start > last:
        return y
    steps = rate * np.diff(t)
    # Fast exit: the limit never binds inside the window.
    if np.all(np.abs(np.diff(x[start - 1 : last + 1])) <= steps[start - 1 : last]):
        return y
    _rate_limit_segments(x, steps, y, start, last)
    return y


def _first_true(condition: Callable[[int, int], np.ndarray], first: int, last: int) -> int:
    """Smallest index in ``[first, last]`` where ``condition(a, b)`` (a mask for ``a..b-1``) holds, searched
    in doubling windows; ``last + 1`` if none."""
    width = 256
    while first <= last:
        stop = min(last + 1, first + width)
        mask = condition(first, stop)
        if mask.any():
            return first + int(np.argmax(mask))
        first, width = stop, width * 2
    return last + 1


def _rate_limit_loop(x: np.ndarray, steps: np.ndarray, y: np.ndarray, start: int, last: int) -> None:
    values, limits, previous = x.tolist(), steps.tolist(), float(y[start - 1])
    for k in range(start, last + 1):
        change = values[k] - previous
        step = limits[k - 1]
        if change > step:
            change = step
        elif change < -step:
            change = -step
        previous += change
        y[k] = previous


def _rate_limit_segments(x: np.ndarray, steps: np.ndarray, y: np.ndarray, start: int, last: int) -> None:
    """``y[k] = y[k-1] + clip(x[k] - y[k-1], +/-steps[k-1])`` for ``k = start..last`` (``y[start-1]`` given).

    The output alternates between *tracking* (``y = x`` while ``|dx| <= step``) and *slewing* at the
    limit (``y`` a ramp of the cumulative steps until ``x`` is caught or reverses); each segment is found
    vectorized. Signals that switch too often (noise) fall back to the sample loop.
    """
    prefix = np.concatenate(([0.0], np.cumsum(steps)))  # prefix[i] = steps[0] + ... + steps[i-1]
    budget = max(64, (last - start) // 100)
    k = start
    tracking = True
    direction, base, origin = 0.0, 0.0, 0
    for _ in range(budget):
        if k > last:
            return
        if tracking:
            j = _first_true(lambda a, b: np.abs(x[a:b] - x[a - 1 : b - 1]) > steps[a - 1 : b - 1], k, last)
            if j > last:
                return
            tracking = False
            direction, base, origin = (1.0 if x[j] > x[j - 1] else -1.0), float(x[j - 1]), j
            k = j
            continue

        def leaves(
            a: int, b: int, base: float = base, direction: float = direction, origin: int = origin
        ) -> np.ndarray:
            previous = base + direction * (prefix[a - 1 : b - 1] - prefix[origin - 1])
            return direction * (x[a:b] - previous) <= steps[a - 1 : b - 1]

        m = _first_true(leaves, max(k + 1, origin + 1), last)
        y[origin:m] = base + direction * (prefix[origin:m] - prefix[origin - 1])
        if m > last:
            return
        error = x[m] - y[m - 1]
        if abs(error) <= steps[m - 1]:
            y[m] = x[m]
            tracking, k = True, m + 1
        else:  # the input reversed beyond the limit: slew the other way from m
            direction, base, origin = -direction, float(y[m - 1]), m
            k = m
    if k <= last:
        _rate_limit_loop(x, steps, y, k, last)


# --------------------------------------------------------------------------------------------------
# surface faults


def loss_of_effectiveness(
    t: Any, x: Any, *, effectiveness: float, onset_s: float, end_s: float | None = None
) -> np.ndarray:
    """Loss of control effectiveness: the effective deflection is ``effectiveness * x`` while active.

    Paper 2, Section II (a deformed or damaged surface produces less force per degree). Acting on the
    total deflection, it also removes part of the trim moment, as a real damaged surface does.

    Parameters
    ----------
    effectiveness : float
        Remaining effectiveness, in ``[0, 1]`` (1: healthy, 0: no effect).
    """
    effectiveness = _number("effectiveness", effectiveness)
    if not 0.0 <= effectiveness <= 1.0:
        raise InputValueError(f"effectiveness: must be in [0, 1], got {effectiveness}")
    return scale(t, x, factor=effectiveness, onset_s=onset_s, end_s=end_s)


def damage(
    t: Any,
    x: Any,
    *,
    effectiveness: float,
    onset_s: float,
    end_s: float | None = None,
    offset: float = 0.0,
) -> np.ndarray:
    """Surface damage: ``y = effectiveness * x + offset`` while active (lost effectiveness plus the
    constant offset of a deformed surface; paper 2, Section II)."""
    reduced = loss_of_effectiveness(t, x, effectiveness=effectiveness, onset_s=onset_s, end_s=end_s)
    return bias(t, reduced, value=offset, onset_s=onset_s, end_s=end_s)


# --------------------------------------------------------------------------------------------------
# noise


def noise_std(x: Any, snr: float, snr_kind: str = "std") -> float:
    """Noise standard deviation for a signal-to-noise ratio (DESIGN.md, "Conventions").

    ``snr_kind="std"``: ``std(x) / snr``; ``snr_kind="power"``: ``std(x) / sqrt(snr)`` (variance ratio).
    Paper 1, Section V uses SNR 50 on p, q, r and beta.

    Raises
    ------
    aerofdi.errors.NotExcitedError
        ``x`` is constant: an SNR relative to it is undefined.
    """
    x = as_float_array("x", x, ndim=1)
    snr = _number("snr", snr, positive=True)
    if snr_kind not in SNR_KINDS:
        raise ConfigurationError(f"snr_kind: expected one of {SNR_KINDS}, got {snr_kind!r}")
    clean_std = float(np.std(x))
    if clean_std == 0.0:
        raise NotExcitedError("x: the clean signal is constant, so a noise level relative to it is undefined")
    return clean_std / snr if snr_kind == "std" else clean_std / math.sqrt(snr)


def noise(
    t: Any,
    x: Any,
    *,
    rng: np.random.Generator | int,
    snr: float | None = None,
    std: float | None = None,
    snr_kind: str = "std",
    onset_s: float | None = None,
    end_s: float | None = None,
) -> np.ndarray:
    """Additive zero-mean white Gaussian noise.

    The level is either ``snr`` (relative to the standard deviation of the clean ``x`` over the whole
    signal, see :func:`noise_std`) or an absolute ``std``. Noise is drawn for every sample (so the same
    generator state gives the same bytes whatever the window) and added where active.

    Parameters
    ----------
    t, x : array_like (N,)
    rng : numpy.random.Generator or int
        Generator or seed; the same seed gives the same bytes.
    snr : float, optional
        Signal-to-noise ratio (> 0), read according to ``snr_kind``.
    std : float, optional
        Absolute noise standard deviation (>= 0) instead of ``snr``.
    snr_kind : {"std", "power"}
    onset_s, end_s : float, optional
        Active window (default: the whole signal).
    """
    t, x = _time_and_signal(t, x)
    if (snr is None) == (std is None):
        raise InputValueError("snr: give exactly one of snr and std")
    sigma = noise_std(x, snr, snr_kind) if snr is not None else _number("std", std, nonnegative=True)
    generator = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    draws = generator.standard_normal(x.shape[0]) * sigma
    if onset_s is None:
        return x + draws
    mask = active_mask(t, onset_s, end_s)
    return _replace(x, mask, x + draws)


# --------------------------------------------------------------------------------------------------
# registry and the Fault record


@dataclass(frozen=True)
class _Kind:
    function: Callable[..., np.ndarray]
    required: tuple[str, ...]
    optional: tuple[str, ...]


_KINDS: dict[str, _Kind] = {
    "bias": _Kind(bias, ("value",), ()),
    "drift": _Kind(drift, ("slope",), ()),
    "scale": _Kind(scale, ("factor",), ("reference",)),
    "stuck": _Kind(stuck, (), ("value",)),
    "jam": _Kind(jam, (), ("value",)),
    "separated": _Kind(separated, (), ("value",)),
    "saturation": _Kind(saturation, (), ("limit", "lower", "upper", "reference")),
    "deadzone": _Kind(deadzone, ("width",), ("reference",)),
    "rate_saturation": _Kind(rate_saturation, ("rate",), ()),
    "loss_of_effectiveness": _Kind(loss_of_effectiveness, ("effectiveness",), ()),
    "damage": _Kind(damage, ("effectiveness",), ("offset",)),
    "noise": _Kind(noise, (), ("snr", "std", "snr_kind")),
}
_ALIASES = {"rate_limit": "rate_saturation", "calibration": "scale", "scale_factor": "scale"}

#: Every fault kind known to :class:`Fault`.
FAULT_KINDS: tuple[str, ...] = tuple(sorted(_KINDS))
#: Faults on flight sensors (paper 1, Section V), applied to the logged measurements.
SENSOR_KINDS = (
    "bias",
    "drift",
    "stuck",
    "scale",
    "saturation",
    "rate_saturation",
    "deadzone",
    "jam",
    "noise",
)
#: Faults of the linkage between command and surface (paper 2, Section II).
LINKAGE_KINDS = ("stuck", "saturation", "rate_saturation", "deadzone", "scale", "bias")
#: Faults of the control surface (or, for the engine, of the engine itself) downstream of the linkage.
SURFACE_KINDS = ("stuck", "separated", "loss_of_effectiveness", "damage")
#: Linkage-sensor faults of paper 2, Table 2 (bias, drift, stuck, scale factor), plus noise.
LINKAGE_SENSOR_KINDS = ("bias", "drift", "stuck", "scale", "noise")


def canonical_kind(kind: Any, allowed: Sequence[str] | None = None) -> str:
    """The canonical name of a fault kind (resolving aliases); checks it is one of ``allowed``."""
    if not isinstance(kind, str):
        raise ConfigurationError(f"kind: expected a string, got {kind!r}")
    name = _ALIASES.get(kind, kind)
    choices = FAULT_KINDS if allowed is None else tuple(allowed)
    if name not in choices:
        problem = "not allowed here" if name in _KINDS else "an unknown fault kind"
        raise ConfigurationError(f"kind: {kind!r} is {problem} (expected one of: {', '.join(choices)})")
    return name


@dataclass(frozen=True)
class Fault:
    """One fault: a kind, its parameters and its active window.

    Parameters
    ----------
    kind : str
        One of :data:`FAULT_KINDS` (aliases: ``rate_limit``, ``calibration``, ``scale_factor``).
    onset_s : float
        First faulty instant, s.
    end_s : float, optional
        First healthy instant after the fault; ``None``: permanent.
    params : mapping
        The kind's parameters (e.g. ``{"slope": 0.05}`` for a drift). ``reference`` may be the string
        ``"trim"`` until a caller resolves it with :meth:`resolved`.

    Examples
    --------
    >>> import numpy as np
    >>> Fault("bias", onset_s=1.0, params={"value": 2.0}).apply(np.arange(3.0), np.zeros(3))
    array([0., 2., 2.])
    """

    kind: str
    onset_s: float = 0.0
    end_s: float | None = None
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        kind = canonical_kind(self.kind)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "onset_s", _number("onset_s", self.onset_s))
        if self.end_s is not None:
            end = _number("end_s", self.end_s)
            if end <= self.onset_s:
                raise ConfigurationError(f"end_s: must be later than onset_s={self.onset_s}, got {end}")
            object.__setattr__(self, "end_s", end)
        spec = _KINDS[kind]
        params = dict(self.params)
        unknown = sorted(set(params) - set(spec.required) - set(spec.optional))
        if unknown:
            allowed = ", ".join(spec.required + spec.optional) or "none"
            raise ConfigurationError(
                f"params: unknown parameter(s) {', '.join(unknown)} for a {kind} fault (allowed: {allowed})"
            )
        missing = [name for name in spec.required if name not in params]
        if missing:
            raise ConfigurationError(f"params: a {kind} fault needs {', '.join(missing)}")
        for name, value in params.items():
            if name == "snr_kind":
                if value not in SNR_KINDS:
                    raise ConfigurationError(f"snr_kind: expected one of {SNR_KINDS}, got {value!r}")
            elif name == "reference" and value == "trim":
                continue
            else:
                params[name] = _number(name, value)
        if kind == "noise" and ("snr" in params) == ("std" in params):
            raise ConfigurationError("params: a noise fault needs exactly one of snr and std")
        if kind == "saturation" and "limit" not in params and not {"lower", "upper"} & set(params):
            raise ConfigurationError("params: a saturation fault needs limit (or lower and/or upper)")
        if kind in ("loss_of_effectiveness", "damage") and not 0.0 <= params["effectiveness"] <= 1.0:
            raise ConfigurationError(f"effectiveness: must be in [0, 1], got {params['effectiveness']}")
        if kind == "rate_saturation" and params["rate"] <= 0:
            raise ConfigurationError(f"rate: must be > 0, got {params['rate']}")
        object.__setattr__(self, "params", params)

    @property
    def needs_reference(self) -> bool:
        """True while ``reference`` is the unresolved string ``"trim"``."""
        return self.params.get("reference") == "trim"

    def resolved(self, trim_value: float) -> Fault:
        """This fault with ``reference="trim"`` replaced by ``trim_value`` (unchanged otherwise)."""
        if not self.needs_reference:
            return self
        return Fault(self.kind, self.onset_s, self.end_s, {**self.params, "reference": float(trim_value)})

    def apply(self, t: Any, x: Any, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """Return the faulty signal ``y`` for time ``t`` and healthy signal ``x`` (both ``(N,)``).

        ``rng`` is required for ``noise`` faults only.
        """
        if self.needs_reference:
            raise ConfigurationError(
                f"reference: a {self.kind} fault with reference='trim' must be resolved first "
                "(Fault.resolved)"
            )
        function = _KINDS[self.kind].function
        window = {"onset_s": self.onset_s, "end_s": self.end_s}
        if self.kind == "noise":
            if rng is None:
                raise InputValueError("rng: a noise fault needs a generator or seed")
            return function(t, x, rng=rng, **window, **self.params)
        return function(t, x, **window, **self.params)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description (JSON-ready): ``kind``, ``onset_s``, ``end_s``, ``params``."""
        return {"kind": self.kind, "onset_s": self.onset_s, "end_s": self.end_s, "params": dict(self.params)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Fault:
        """Inverse of :meth:`to_dict`."""
        unknown = set(data) - {"kind", "onset_s", "end_s", "params"}
        if unknown:
            raise ConfigurationError(f"fault: unknown key(s) {', '.join(sorted(unknown))}")
        if "kind" not in data:
            raise ConfigurationError("fault: missing key 'kind'")
        return cls(data["kind"], data.get("onset_s", 0.0), data.get("end_s"), data.get("params", {}))


def apply_faults(
    t: Any, x: Any, faults: Iterable[Fault], *, rng: np.random.Generator | int | None = None
) -> np.ndarray:
    """Apply ``faults`` one after the other (the output of one is the input of the next).

    An empty sequence returns a copy of ``x``.
    """
    t = as_float_array("t", t, ndim=1)
    y = check_finite("x", as_float_array("x", x, ndim=1, finite=False)).copy()
    generator = (
        None if rng is None else (rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng))
    )
    for fault in faults:
        if not isinstance(fault, Fault):
            raise InputValueError(f"faults: expected Fault objects, got {type(fault).__name__}")
        y = fault.apply(t, y, rng=generator)
    return y
