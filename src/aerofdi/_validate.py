"""Input validation shared by every public entry point (private module).

Each helper raises an :mod:`aerofdi.errors` exception whose message starts with the argument's name,
so a user sees at once which argument is wrong and why.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from aerofdi.errors import ConfigurationError, InputValueError, NonFiniteError, ShapeError

__all__ = [
    "as_finite_float",
    "as_float_array",
    "as_int",
    "as_mapping",
    "as_markov",
    "as_positive_float",
    "as_signal_block",
    "as_state_space",
    "check_finite",
    "check_once",
]


def check_finite(name: str, array: np.ndarray) -> np.ndarray:
    """Raise :class:`NonFiniteError` if ``array`` holds NaN or infinity; return it unchanged."""
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))
        where = tuple(int(i) for i in bad[0])
        count = len(bad)
        raise NonFiniteError(
            f"{name}: contains {count} non-finite value(s) (NaN or inf), first at index {where}"
        )
    return array


def as_float_array(name: str, value: Any, ndim: int | None = None, *, finite: bool = True) -> np.ndarray:
    """Convert ``value`` to a float64 array, checking its dimension and (by default) finiteness.

    Complex values are refused unless every imaginary part is zero (NumPy would drop them with only a
    warning, which turns a complex system into silently wrong numbers).
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InputValueError(f"{name}: cannot be converted to a float array ({exc})") from None
    if np.iscomplexobj(raw):
        imaginary = np.abs(raw.imag)
        if np.any(imaginary != 0):
            largest = float(np.nanmax(imaginary)) if np.any(np.isfinite(imaginary)) else float("nan")
            raise InputValueError(
                f"{name}: holds complex values (imaginary parts up to {largest:g}); a real array is expected"
            )
        raw = raw.real
    try:
        array = np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputValueError(f"{name}: cannot be converted to a float array ({exc})") from None
    if ndim is not None and array.ndim != ndim:
        raise ShapeError(f"{name}: expected a {ndim}-D array, got shape {array.shape}")
    if finite:
        check_finite(name, array)
    return array


def as_int(name: str, value: Any, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``value`` as an ``int`` in ``[minimum, maximum]``; reject floats with a fraction and bools."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if isinstance(value, numbers.Real) and float(value).is_integer():
            value = int(value)
        else:
            raise InputValueError(f"{name}: expected an integer, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise InputValueError(f"{name}: must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise InputValueError(f"{name}: must be <= {maximum}, got {value}")
    return value


def as_finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float (booleans, non-numbers, NaN and infinities are refused)."""
    if isinstance(value, bool):
        raise InputValueError(f"{name}: expected a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise InputValueError(f"{name}: must be finite, got {value!r}")
    return number


def as_positive_float(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (or >= 0 with ``allow_zero``)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputValueError(f"{name}: expected a number, got {value!r}") from None
    if not np.isfinite(number) or number < 0 or (number == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputValueError(f"{name}: must be a finite number {bound}, got {value!r}")
    return number


def as_signal_block(
    name: str,
    value: Any,
    *,
    channels: int | None = None,
    min_rows: int = 1,
    finite: bool = True,
) -> np.ndarray:
    """Return a time-major ``(N, channels)`` float64 block; a 1-D array becomes one channel.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : array_like
        ``(N,)`` or ``(N, channels)``; sample ``k`` is row ``k``.
    channels : int, optional
        Required number of columns.
    min_rows : int
        Minimum number of samples.
    finite : bool
        Reject NaN/inf (default).
    """
    array = as_float_array(name, value, finite=False)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2:
        raise ShapeError(f"{name}: expected shape (N, channels) (time-major), got shape {array.shape}")
    if channels is not None and array.shape[1] != channels:
        raise ShapeError(f"{name}: expected {channels} column(s), got shape {array.shape}")
    if array.shape[0] < min_rows:
        raise ShapeError(f"{name}: needs at least {min_rows} samples (rows), got {array.shape[0]}")
    if finite:
        check_finite(name, array)
    return np.ascontiguousarray(array)


def as_markov(name: str, value: Any, *, min_count: int = 1) -> np.ndarray:
    """Return Markov parameters as a finite ``(count, p, m)`` float64 array (``H[0] = D``)."""
    array = as_float_array(name, value, finite=False)
    if array.ndim != 3:
        raise ShapeError(
            f"{name}: expected Markov parameters of shape (count, p, m), got shape {array.shape}"
        )
    if array.shape[0] < min_count:
        raise ShapeError(f"{name}: needs at least {min_count} Markov parameters, got {array.shape[0]}")
    if array.shape[1] == 0 or array.shape[2] == 0:
        raise ShapeError(f"{name}: p and m must be positive, got shape {array.shape}")
    check_finite(name, array)
    return array


def _is_state_space(obj: Any) -> bool:
    return all(hasattr(obj, attr) for attr in ("A", "B", "C", "D")) and not isinstance(obj, np.ndarray)


def as_state_space(
    A: Any, B: Any = None, C: Any = None, D: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return checked ``(A, B, C, D)`` float arrays from matrices or a python-control ``StateSpace``.

    ``A`` may be a ``control.StateSpace`` (or anything with ``A, B, C, D`` attributes), in which case
    ``B``, ``C``, ``D`` must be omitted. ``D=None`` means a zero feedthrough.
    """
    if _is_state_space(A):
        if B is not None or C is not None or D is not None:
            raise InputValueError("B, C, D: must be omitted when A is a StateSpace object")
        A, B, C, D = A.A, A.B, A.C, A.D
    if B is None or C is None:
        raise InputValueError("B, C: required when A is a matrix (or pass a control.StateSpace as A)")
    A = as_float_array("A", A, ndim=2)
    if A.shape[0] != A.shape[1]:
        raise ShapeError(f"A: must be square, got shape {A.shape}")
    n = A.shape[0]
    B = as_float_array("B", B)
    if B.ndim == 1:
        B = B[:, None]
    if B.ndim != 2 or B.shape[0] != n:
        raise ShapeError(f"B: expected {n} rows (the number of states, from A), got shape {B.shape}")
    C = as_float_array("C", C)
    if C.ndim == 1:
        C = C[None, :]
    if C.ndim != 2 or C.shape[1] != n:
        raise ShapeError(f"C: expected {n} columns (the number of states, from A), got shape {C.shape}")
    p, m = C.shape[0], B.shape[1]
    if m == 0 or p == 0:
        raise ShapeError(f"B, C: need at least one input and one output, got m={m}, p={p}")
    if D is None:
        D = np.zeros((p, m))
    D = as_float_array("D", D)
    if D.ndim == 0 and p == m == 1:
        D = D.reshape(1, 1)
    if D.shape != (p, m):
        raise ShapeError(f"D: expected shape ({p}, {m}) (outputs from C, inputs from B), got shape {D.shape}")
    return A, B, C, D


def as_mapping(name: str, value: Any, keys: Sequence[str] = ()) -> Mapping[str, Any]:
    """A description read by a ``from_dict``: a mapping that holds ``keys`` (else ConfigurationError)."""
    if not isinstance(value, Mapping):
        raise ConfigurationError(f"{name}: expected an object, got {type(value).__name__}")
    missing = [key for key in keys if key not in value]
    if missing:
        raise ConfigurationError(f"{name}: missing {', '.join(missing)}")
    return value


def as_signal_names(name: str, value: Any) -> list[str]:
    """``"p,q,beta"`` or ``["p", "q", "beta"]`` -> ``["p", "q", "beta"]``; empty or repeated names fail."""
    if isinstance(value, str):
        parts = value.split(",")
    elif isinstance(value, Sequence):
        parts = [str(item) for item in value]
    else:
        raise InputValueError(f"{name}: expected signal names, got {type(value).__name__}")
    names = [part.strip() for part in parts if part.strip()]
    if not names:
        raise InputValueError(f"{name}: give at least one signal name")
    repeated = sorted({item for item in names if names.count(item) > 1})
    if repeated:
        raise InputValueError(f"{name}: repeated signal name(s) {', '.join(repeated)}")
    return names


def check_once(name: str, values: Sequence[Any]) -> None:
    """A choice listed twice (a setting flown or a method run twice would count its runs twice) fails."""
    twice = sorted({str(v) for v in values if list(values).count(v) > 1})
    if twice:
        raise ConfigurationError(f"{name}: {', '.join(twice)} given more than once")
