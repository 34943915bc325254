"""A reading that no longer carries its noise: evidence of a stuck, clipped or rate-limited sensor.

The fault hypotheses (:mod:`aerofdi.monitoring.hypotheses`) explain the residuals with a bias, a drift and a
scale or stuck part on a sensor's reading. Faults outside that family can be explained better by another
sensor: a saturated or dead-zoned angle of attack departs from the *true* angle, which its own reading no
longer shows, while the normal accelerometer still follows it (lift is proportional to the angle of
attack), so the accelerometer's scale hypothesis reproduces the fault and the vane's does not
(``docs/isolation.md``, section 5).

Such faults leave a mark in the reading itself. A sensor's output passes through its noise: a healthy
reading with white noise of standard deviation :math:`\\sigma` has second differences of standard deviation
:math:`\\sqrt 6\\,\\sigma`, and two of them in a row that vanish to rounding error are essentially
impossible. A stuck reading repeats its value exactly, a saturated one sits at its limit, one in a dead
zone at its zero, and a rate-limited one climbs by the same increment every sample: in all four the second
difference vanishes, sample after sample (Basseville & Nikiforov, *Detection of Abrupt Changes*, 1993,
Section 1.1: a change in the noise of a signal, here to none). Quantized or held readings (a slow sensor
logged faster than it samples) repeat values too; the test therefore measures how often the reading's
second difference vanishes *before* the span searched (before the earliest fault onset considered), on
the same record, and asks the run to be improbable at that rate:

* ``p0``: the share of vanishing second differences before the span, with one pseudo-count each way,
  ``(k + 1) / (n + 2)`` (a reading never seen to repeat is not assumed never to);
* a run of ``L`` consecutive vanishing second differences is evidence when ``L ln(1/p0) >= ln(1/alpha)``
  (``alpha``: the chance that a healthy reading at that rate produces it) and ``L >= 3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerofdi._validate import as_int, as_positive_float
from aerofdi.errors import ConfigurationError, InsufficientDataError

__all__ = ["FrozenRun", "frozen_run"]

#: Second differences below this fraction of the reading's typical one count as vanished (rounding error).
RELATIVE_TOLERANCE = 1e-9
#: Shortest run that counts, whatever the rate before it.
MIN_RUN = 3


@dataclass(frozen=True)
class FrozenRun:
    """The longest run of vanishing second differences of a reading in a span (:func:`frozen_run`).

    Attributes
    ----------
    start, length : int
        First row of the run (of the reading: the run's first repeated sample) and its length in samples
        (0: none).
    rate : float
        ``p0``, the share of vanishing second differences before ``start`` (pseudo-counted).
    log_evidence : float
        ``length * ln(1 / rate)``.
    evident : bool
        The run is improbable for the reading's healthy rate (module notes).
    """

    start: int
    length: int
    rate: float
    log_evidence: float
    evident: bool


def frozen_run(values: np.ndarray, start: int, stop: int, *, alpha: float = 1e-6) -> FrozenRun:
    """The longest run of vanishing second differences of ``values`` within rows ``start .. stop - 1``.

    Parameters
    ----------
    values : numpy.ndarray (N,)
        One sensor's reading (NaN rows break runs and are not counted).
    start, stop : int
        The span searched (e.g. from the earliest fault onset considered to the decision). The rows before
        ``start`` are the reference for the reading's healthy rate of repeats.
    alpha : float
        Chance, under the healthy rate, of a run as long as the one accepted as evidence.

    Returns
    -------
    FrozenRun

    Raises
    ------
    aerofdi.errors.InsufficientDataError
        ``values`` is not one-dimensional or the span is empty or outside it.
    """
    x = np.asarray(values, dtype=float)
    if x.ndim != 1:
        raise InsufficientDataError(f"values: expected one column, got shape {x.shape}")
    start, stop = as_int("start", start, minimum=0), as_int("stop", stop, minimum=0)
    if not start < stop <= x.size:
        raise InsufficientDataError(
            f"start, stop: expected 0 <= start < stop <= {x.size}, got {start}, {stop}"
        )
    alpha = as_positive_float("alpha", alpha)
    if alpha >= 1.0:
        raise ConfigurationError(f"alpha: a probability below 1, got {alpha}")
    second = np.full(x.size, np.nan)
    second[2:] = np.abs(np.diff(x, n=2))  # row k: x[k] - 2 x[k-1] + x[k-2]
    finite = np.isfinite(second)
    typical = float(np.median(second[finite])) if finite.any() else 0.0
    vanished = finite & (second <= RELATIVE_TOLERANCE * typical)
    best_start, best_length, run = start, 0, 0
    for row in range(max(start, 2), stop):
        run = run + 1 if vanished[row] else 0
        if run > best_length:
            best_length, best_start = run, row - run + 1
    if best_length == 0:
        return FrozenRun(start, 0, 1.0, 0.0, False)
    count = int(np.count_nonzero(finite[:start]))
    rate = (int(np.count_nonzero(vanished[:start])) + 1) / (count + 2)
    log_evidence = best_length * math.log(1.0 / rate)
    evident = best_length >= MIN_RUN and log_evidence >= math.log(1.0 / alpha)
    # the run's first repeated sample is one row before its first vanishing second difference
    return FrozenRun(best_start - 1, best_length, rate, log_evidence, evident)
