"""Which sensor failed, by fault hypotheses: a likelihood ratio per sensor over every residual.

A fired set of residuals says which residuals crossed their thresholds; it does not say by how much
the others moved, nor whether a sensor's fault of the size the fired residuals show would have moved
the others too. Two faults whose fired sets coincide at the moment of the decision are then confused:
a slow roll-attitude drift fires the roll-rate residual first, exactly like a roll-gyro bias, and the
force equations (or the GNSS velocity) see the attitude error only seconds later. The likelihood ratio
of each sensor's fault *hypothesis* over every residual uses that evidence as it accumulates
(Willsky & Jones, "A generalized likelihood ratio approach to the detection and estimation of jumps in
linear systems", IEEE TAC 21, 1976; Basseville & Nikiforov, *Detection of Abrupt Changes*, 1993,
Section 7.2.4, the GLR for the isolation of one change among several):

* **hypothesis** ``j``: sensor ``j`` reads ``x_j + f(t)`` from an onset :math:`t_0` on, with
  :math:`f = s\\,\\delta(t - t_0) + a\\,1 + b\\,(t - t_0) + c\\,(\\bar x_j(t) - \\bar x_j(t_0))` — a spike, a
  bias, a drift and a scale/stuck part on the reading's motion :math:`\\bar x_j` (its centred 0.5-s mean
  over the readings up to the decision:
  ``c = -1`` is a reading stuck at :math:`x_j(t_0)`, ``c = 0.2`` a gain of 1.2 about it; a jam at 0 is a
  bias and ``c = -1``), magnitudes unknown. Every sensor has the same family, so a gyro hypothesis can
  explain in its rate residual whatever the attitude hypothesis does there (an attitude step is a spike
  in the rate residual) and only the other residuals decide between them;
* **signatures**: the effect of each of the three shapes on every residual is computed exactly, by
  injecting a small fault of that shape on sensor ``j`` into the record and recomputing the residuals
  whose support holds ``j`` (the bank's own equations, linearized about the observed record), then
  passing the change through the detector's running mean, integrator and whitener with zero initial
  state: :math:`X_j` (one column per shape, every residual and sample from :math:`t_0` to the decision);
* **likelihood ratio**: with the whitened residuals :math:`\\varepsilon` (unit variance, independent
  samples and, approximately, residuals), the log-likelihood ratio of hypothesis ``j`` against no fault,
  maximized over the magnitudes, is half the energy of :math:`\\varepsilon` its signatures explain,
  :math:`G_j = \\varepsilon^T X_j (X_j^T X_j)^{-1} X_j^T \\varepsilon`, maximized over a few onsets;
* **decision**: the sensor with the largest :math:`G_j` is named when it beats every other by
  :math:`(G_1 - G_2)/2 \\ge \\ln \\rho` (a likelihood ratio of at least :math:`\\rho`); otherwise the
  decision is "undetermined" between the sensors within that margin.

A gyro bias and the same Euler-angle drift move the kinematic residual alike; what separates them is
whether the residuals that see the attitude through gravity (the force equations in calm air, the GNSS
velocity in any air) moved as the attitude hypothesis requires. When they cannot have moved yet, both
hypotheses explain the data alike and the decision says so, instead of naming the first residual's gyro.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerofdi._validate import as_positive_float
from aerofdi.errors import ConfigurationError
from aerofdi.identification.kinematics import derived_columns
from aerofdi.monitoring.bank import DIFFERENCE_METHOD, UNDETERMINED, ResidualBank, sources_of

__all__ = ["HYPOTHESIS_SHAPES", "Explanation", "decide", "estimate_onsets", "explain", "significant_glr"]

#: The parts of a hypothesized sensor fault: a bias, a drift and the reading's own change since the onset.
HYPOTHESIS_SHAPES = ("impulse", "step", "ramp", "signal")
#: Probe sizes: a step of one noise std, a ramp of one noise std per second, a 1 % scale.
_SIGNAL_PROBE = 0.01
#: The "signal" probe follows the reading averaged over this long (its motion, not its noise).
_SMOOTH_S = 0.5


@dataclass(frozen=True)
class Explanation:
    """How well a fault on one sensor explains the residuals (:func:`explain`).

    Attributes
    ----------
    sensor : str
    glr : float
        :math:`G_j`: whitened energy explained (twice the log-likelihood ratio against no fault).
    onset : int
        Row of the onset that explained most (in the rows of the window given).
    magnitudes : dict
        Per shape, the fitted magnitude in the sensor's units (bias; drift per second; scale factor).
    """

    sensor: str
    glr: float
    onset: int
    magnitudes: dict[str, float] = field(default_factory=dict)


def _centred_motion(x: np.ndarray, half: int, stop: int) -> np.ndarray:
    """Zero-phase mean of the finite readings ``x[k - m .. k + m]``, ``m = min(half, readings to stop)``.

    Only readings up to row ``stop`` are used: the window narrows symmetrically near either end (the
    raw reading at ``stop`` itself), and rows after ``stop`` hold the value at ``stop``. NaN rows stay
    NaN.
    """
    out = np.full(x.shape[0], np.nan)
    rows = np.flatnonzero(np.isfinite(x[: stop + 1]))
    if rows.size == 0:
        return out
    values = x[rows]
    sums = np.concatenate(([0.0], np.cumsum(values)))
    k = np.arange(values.size)
    m = np.minimum(np.minimum(half, values.size - 1 - k), k)
    out[rows] = (sums[k + m + 1] - sums[k - m]) / (2 * m + 1)
    later = np.flatnonzero(np.isfinite(x[stop + 1 :])) + stop + 1
    out[later] = out[rows[-1]]
    return out


def _probe(shape: str, t: np.ndarray, x: np.ndarray, start: int, size: float, stop: int) -> np.ndarray:
    """The probe added to reading ``x`` from row ``start`` on (NaN rows, e.g. between GNSS fixes, stay).

    The ``"signal"`` probe follows the reading's *motion*: the raw reading's noise is part of every
    residual it enters, and a probe carrying it would "explain" that noise (a stuck or scaled reading
    changes the motion it reports; its noise only disappears or scales). The motion is a centred mean
    over ~0.5 s of readings up to the decision row ``stop`` (:func:`_centred_motion`). A trailing mean
    would lag the motion by a quarter second: at 1 Hz that is a quarter period, so an air angle's own
    scale probe came out in quadrature with its scale fault, while its accelerometer's (which follows the
    angle through lift) happened to line up with it and was named instead.
    """
    out = np.zeros_like(x)
    if shape == "impulse":
        finite = np.flatnonzero(np.isfinite(x[start:]))
        if finite.size:
            out[start + finite[0]] = size
    elif shape == "step":
        out[start:] = size
    elif shape == "ramp":
        out[start:] = size * (t[start:] - t[start])
    else:
        finite = np.flatnonzero(np.isfinite(x))
        if finite.size > 1:
            spacing = max(1, int(np.median(np.diff(finite))))
            step = float(np.median(np.diff(t))) * spacing
            motion = _centred_motion(x, max(0, round(_SMOOTH_S / step / 2)), stop)
            ahead = np.flatnonzero(np.isfinite(motion[start:]))
            if ahead.size:
                out[start:] = _SIGNAL_PROBE * (motion[start:] - motion[start + ahead[0]])
        out[~np.isfinite(x)] = 0.0
    return out


def _with_probe(
    bank: ResidualBank,
    window: Mapping[str, np.ndarray],
    signals: Mapping[str, np.ndarray],
    sensor: str,
    values: np.ndarray,
    dt: float,
) -> dict[str, np.ndarray]:
    """The bank's signals with ``sensor`` replaced, derived pseudo-sensors of it recomputed."""
    out = dict(signals)
    out[sensor] = values
    derived = [name for name in signals if name != sensor and sensor in sources_of(name) and name != "t"]
    derived = [name for name in derived if name not in window]
    if derived:
        columns = dict(window)
        columns[sensor] = values
        out.update(derived_columns(columns, derived, dt, method=DIFFERENCE_METHOD))
    return out


def explain(
    bank: ResidualBank,
    detector: Any,
    window: Mapping[str, np.ndarray],
    whitened: np.ndarray,
    *,
    decision: int,
    onsets: Sequence[int],
    candidates: Sequence[str],
    scales: Mapping[str, float],
    phases: Mapping[int, int] | None = None,
) -> list[Explanation]:
    """The GLR of a fault on each candidate sensor (module notes), best first.

    Parameters
    ----------
    bank, detector
        The fitted bank and its :class:`aerofdi.SequentialDetector`.
    window : mapping
        The record's columns (``t``, the bank's sensors, ``gnss_t`` if it reads GNSS) on a window of
        rows, as observed (with the fault, if any); every onset must leave ``bank`` its look-back
        (``max r + latency + 2`` rows) after the window's start.
    whitened : ndarray, shape (rows of window, residuals)
        The observed whitened residuals on those rows (:meth:`aerofdi.SequentialDetector.whiten` of
        the whole record; NaN where undefined and between a multi-rate residual's samples).
    decision : int
        Row of the decision: samples up to it count.
    onsets : sequence of int
        Onset rows tried (each hypothesis takes the one that explains most).
    candidates : sequence of str
        Sensors to test.
    scales : mapping
        Per sensor, a noise std: the probes' size (the results do not depend on it to first order).
    phases : mapping, optional
        Grid phases of the multi-rate residuals in the window's rows (default: their first finite row).
    """
    t = np.asarray(window["t"], dtype=float)
    dt = float(bank.dt)  # type: ignore[arg-type]
    strides = detector.strides
    signals = bank.signals(window)
    base: dict[int, np.ndarray] = {}
    base_cache: dict = {}
    lead = max(spec.r for spec in bank.specs) + bank.latency + 2
    grids: dict[int, int] = {}
    for c, stride in enumerate(strides):
        if stride > 1:
            grids[c] = (phases or {}).get(c, detector.phase_of(whitened[:, c], c))
    results = []
    for sensor in candidates:
        reached = sorted(bank.signature_of(sensor))
        for c in reached:
            if c not in base:
                base[c] = bank.residual(c, signals, cache=base_cache)
        scale = as_positive_float(f"scales[{sensor}]", scales[sensor])
        reading = np.asarray(window[sensor], dtype=float)
        best: Explanation | None = None
        for onset in onsets:
            start = int(onset)
            if start < lead or start >= decision:
                continue
            begin = start - bank.latency - 2
            changes: dict[int, list[np.ndarray]] = {c: [] for c in reached}
            for shape in HYPOTHESIS_SHAPES:
                # the ramp: one noise std per second
                probe = _probe(shape, t, reading, start, scale, decision)
                probed = _with_probe(bank, window, signals, sensor, reading + probe, dt)
                cache: dict = {}
                for c in reached:
                    delta = bank.residual(c, probed, cache=cache)[begin:] - base[c][begin:]
                    changes[c].append(np.where(np.isfinite(delta), delta, 0.0))
            observed: list[np.ndarray] = []
            parts: list[np.ndarray] = []
            for c in reached:
                stride = strides[c]
                phase = (grids.get(c, 0) - begin) % stride
                z = detector.whiten_response(np.column_stack(changes[c]), c, phase)  # the shapes at once
                at = begin + phase + stride * np.arange(z.shape[0])
                keep = (at >= start) & (at <= decision)
                observed.append(whitened[at[keep], c])
                parts.append(z[keep])
            y = np.concatenate(observed) if observed else np.zeros(0)
            x = np.vstack(parts) if parts else np.zeros((0, len(HYPOTHESIS_SHAPES)))
            finite = np.isfinite(y) & np.all(np.isfinite(x), axis=1)
            y, x = y[finite], x[finite]
            if y.size == 0:
                continue
            useful = np.linalg.norm(x, axis=0) > 1e-9 * max(1.0, float(np.linalg.norm(x)))
            if not useful.any():
                continue
            coefficients, *_ = np.linalg.lstsq(x[:, useful], y, rcond=None)
            glr = float(np.dot(y, x[:, useful] @ coefficients))
            if best is None or glr > best.glr:
                sizes = np.zeros(len(HYPOTHESIS_SHAPES))
                sizes[useful] = coefficients
                units = {"impulse": scale, "step": scale, "ramp": scale, "signal": _SIGNAL_PROBE}
                names = {"impulse": "spike", "step": "bias", "ramp": "drift_per_s", "signal": "scale"}
                magnitudes = {
                    names[shape]: float(size * units[shape])
                    for shape, size in zip(HYPOTHESIS_SHAPES, sizes, strict=True)
                }
                best = Explanation(sensor, glr, start, magnitudes)
        if best is not None:
            results.append(best)
    return sorted(results, key=lambda item: -item.glr)


def estimate_onsets(
    detector: Any,
    whitened: np.ndarray,
    channel: int,
    *,
    decision: int,
    earliest: int,
    phase: int = 0,
    step: int = 10,
    count: int = 2,
    separation: int = 30,
) -> list[int]:
    """The most likely onsets of a change in one residual: its own step + ramp GLR over onset rows.

    A fault adds to the residual a step and a ramp from the onset on, seen through the detector's
    running mean, integrator and whitener (zero state: :meth:`aerofdi.SequentialDetector.whiten_response`);
    for every onset on a grid of ``step`` rows from ``earliest`` to the decision, the whitened residual
    is projected on the two whitened shapes (Basseville & Nikiforov, 1993, eq. 2.4.40, the GLR's onset
    estimate). Returns the ``count`` best onsets at least ``separation`` rows apart, best first.
    """
    stride = detector.strides[channel]
    length = decision - earliest + 1
    if length < 2:
        return [max(earliest, decision - 1)]
    phase = (phase - earliest) % stride
    rows = earliest + phase + stride * np.arange((length - phase + stride - 1) // stride)
    observed = whitened[rows, channel]
    finite = np.isfinite(observed)
    y = np.where(finite, observed, 0.0)
    samples = y.shape[0]
    pulse = np.zeros(samples * stride)
    pulse[0] = 1.0
    shapes = [
        detector.whiten_response(pulse, channel, phase=0)[:samples],  # an attitude step in a rate residual
        detector.whiten_response(np.ones(samples * stride), channel, phase=0)[:samples],
        detector.whiten_response(np.arange(samples * stride, dtype=float), channel, phase=0)[:samples],
    ]
    # onset at grid sample i: a shape's sample j meets the observation i + j (j < samples - i); every
    # inner product is a correlation, every Gram entry a cumulative sum over the remaining length
    inner = np.array([np.correlate(y, z, mode="full")[samples - 1 :] for z in shapes])  # (3, samples)
    gram = np.array([[np.cumsum(a * b) for b in shapes] for a in shapes])  # (3, 3, samples)
    remaining = samples - np.arange(samples)
    grid = np.arange(0, max(1, samples - 2), max(1, step // stride))
    grid = grid[remaining[grid] >= 3]
    matrices = np.moveaxis(gram[:, :, remaining[grid] - 1], -1, 0)  # (grid, 3, 3)
    vectors = inner[:, grid].T  # (grid, 3)
    # one batched solve (a relative ridge of 1e-9 keeps the short, nearly singular windows solvable)
    ridge = 1e-9 * np.trace(matrices, axis1=1, axis2=2)[:, None, None] * np.eye(3)
    solutions = np.linalg.solve(matrices + ridge + 1e-300 * np.eye(3), vectors[:, :, None])[:, :, 0]
    energy = np.einsum("gi,gi->g", vectors, solutions)
    valid = np.isfinite(energy)
    scores = [(float(energy[i]), int(rows[grid[i]])) for i in np.flatnonzero(valid)]
    scores.sort(reverse=True)
    chosen: list[int] = []
    for _, start in scores:
        if all(abs(start - other) >= separation for other in chosen):
            chosen.append(start)
        if len(chosen) == count:
            break
    return chosen or [max(earliest, decision - 1)]


def significant_glr(significance: float, hypotheses: int) -> float:
    """The explained energy a fault-free record exceeds with probability ``significance`` for one of
    ``hypotheses`` sensors: the chi-square quantile with one degree of freedom per shape of
    :data:`HYPOTHESIS_SHAPES`, at ``1 - significance / hypotheses`` (Bonferroni).

    Under no fault the whitened residuals are unit white noise and :math:`G_j` (the energy of their
    projection on the hypothesis's four signatures) is :math:`\\chi^2_4`.
    """
    from scipy.stats import chi2

    significance = as_positive_float("significance", significance)
    if significance >= 1.0:
        raise ConfigurationError(f"significance: a probability below 1, got {significance}")
    count = max(1, int(hypotheses))
    return float(chi2.ppf(1.0 - significance / count, df=len(HYPOTHESIS_SHAPES)))


def decide(
    explanations: Sequence[Explanation], ratio: float, min_glr: float = 0.0
) -> tuple[str, tuple[str, ...]]:
    """The named sensor (or :data:`UNDETERMINED`) and the sensors within a likelihood ratio ``ratio``.

    The best hypothesis is named when :math:`(G_1 - G_2)/2 \\ge \\ln\\rho` and it explains at least
    ``min_glr`` (:func:`significant_glr`: more than noise would); otherwise the decision is undetermined.
    """
    rho = as_positive_float("ratio", ratio)
    if rho < 1.0:
        raise ConfigurationError(f"ratio: a likelihood ratio of at least 1, got {ratio}")
    min_glr = as_positive_float("min_glr", min_glr, allow_zero=True)
    if not explanations:
        return UNDETERMINED, ()
    margin = 2.0 * math.log(rho)
    top = explanations[0].glr
    close = tuple(item.sensor for item in explanations if top - item.glr < margin)
    if len(close) == 1 and top >= min_glr:
        return close[0], close
    return UNDETERMINED, close
