"""Discrete linear time-invariant system structure (paper 2, Sections III–V and VI).

Markov parameters, block Toeplitz and observability matrices, the ERA, invariant zeros, relative degree
and the minimal reconstruction delay of Fu, Kirtikar, Zattoni, Palanthandalam-Madapusi & Bernstein,
"Approximate input reconstruction for diagnosing aircraft control surfaces" (paper 2 in the seeds).

All functions work on NumPy arrays. Wherever ``(A, B, C, D)`` is taken, a python-control ``StateSpace``
may be passed as ``A`` instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from aerofdi._validate import as_positive_float, as_state_space
from aerofdi.errors import InputValueError

__all__ = [
    "zoh_discretize",
]


def zoh_discretize(
    A: Any, B: Any = None, C: Any = None, D: Any = None, dt: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discretize a continuous-time system with a zero-order hold on the input.

    ``x' = A x + B u`` with ``u`` constant over each step of length ``dt`` gives
    ``x_{k+1} = Ad x_k + Bd u_k`` with ``[[Ad, Bd], [0, I]] = expm([[A, B], [0, 0]] dt)``; ``C`` and ``D``
    are unchanged. This produces the discrete model (1)–(2) of paper 2 from a linearized aircraft.

    Parameters
    ----------
    A : array_like (n, n) or control.StateSpace
        State matrix, or a continuous-time ``StateSpace`` (then omit ``B``, ``C``, ``D``).
    B : array_like (n, m)
    C : array_like (p, n)
    D : array_like (p, m), optional
        Zero when omitted.
    dt : float
        Sample period, > 0 (keyword, required).

    Returns
    -------
    Ad, Bd, C, D : numpy.ndarray
        The discrete-time matrices.

    Raises
    ------
    aerofdi.errors.ShapeError, aerofdi.errors.NonFiniteError, aerofdi.errors.InputValueError
        Inconsistent shapes, NaN/inf entries, or a ``dt`` that is not a finite positive number.

    Examples
    --------
    >>> import numpy as np
    >>> Ad, Bd, C, D = zoh_discretize([[0.0]], [[1.0]], [[1.0]], dt=0.5)
    >>> float(Ad[0, 0]), float(Bd[0, 0])
    (1.0, 0.5)
    """
    if dt is None:
        raise InputValueError("dt: the sample period is required (a finite number > 0)")
    dt = as_positive_float("dt", dt)
    A, B, C, D = as_state_space(A, B, C, D)
    n, m = B.shape
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = A
    augmented[:n, n:] = B
    transition = scipy.linalg.expm(augmented * dt)
    return transition[:n, :n].copy(), transition[:n, n:].copy(), C.copy(), D.copy()
