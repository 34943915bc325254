"""A trained isolation monitor in a file: fit it on your own flights, keep it, run it on a new flight.

:class:`IsolationMonitor` packages the chain of :mod:`aerofdi.monitoring.bank` and
:mod:`aerofdi.monitoring.sequential`
that the detection benchmark (``aerofdi bench detection``) measures, as one object fitted on flight
records (``aerofdi.read_flight``: columns ``t p q r phi theta psi vt_kt alpha beta ax ay az``, and with
:data:`aerofdi.monitoring.bank.GNSS_BANK` the GNSS receiver's ``gnss_vn gnss_ve gnss_vd gnss_t``):

1. **bank** (:class:`aerofdi.ResidualBank`, default :data:`aerofdi.monitoring.bank.DEFAULT_BANK`): the exact
   kinematic and force-equation residuals (and the GNSS-velocity ones), with local gravity and the
   Coriolis coefficients fitted by least squares on calm-air flights (``calm_records``, default the
   training flights);
2. **detector** (:class:`aerofdi.SequentialDetector`): per residual, running-mean removal, a leaky
   integrator where it whitens best, Yule-Walker AR prewhitening fitted on the training flights'
   residuals, step and ramp matched filters with unknown onset (Basseville & Nikiforov, 1993,
   eq. 2.4.40), each scaled to a unit null variance on the training flights;
3. **thresholds**: per residual, the Gumbel law of per-flight maxima of healthy *calibration* flights
   (:func:`aerofdi.monitoring.thresholds.calibrate_threshold`) at ``far_per_hour`` divided by the number of
   residuals
   (union bound: the bank's false-alarm rate is at most ``far_per_hour``);
4. **decision** (``isolation="hypotheses"``, :mod:`aerofdi.monitoring.hypotheses`): the first residual
   above its threshold is the alarm; the residuals above ``level`` x threshold within ``hold_s`` form the
   fired set; then every sensor that all fired residuals read is a fault hypothesis (a bias, a drift and
   a scale/stuck part from the onset the alarming residual's own GLR estimates), whose exact signatures
   on every residual it reaches explain part of the whitened residuals; the sensor whose likelihood
   ratio beats every other by ``decision_ratio`` (10) is named, else ``"undetermined"``. A candidate
   whose own reading stops carrying its noise after the onset (stuck, clipped, dead-zoned or rate
   limited: :mod:`aerofdi.monitoring.frozen`, ``frozen_alpha``) is named whatever the hypotheses say;
   ``isolation="patterns"`` keeps the first monitor's decision instead (:func:`aerofdi.learn_patterns`:
   reference faults — a bias of ``reference_bias`` noise stds and a drift of ``reference_drift`` noise
   stds per second — injected at ``pattern_onsets_s`` of every training flight; the fired sets are
   counted, and the sensor whose patterns explain the fired set 5 times better than any other is named).

The noise std of each sensor (the unit of the probes and reference faults) is estimated from the training
flights
by the median absolute second difference, :math:`\\hat\\sigma = 1.4826\\,\\mathrm{MAD}(\\Delta^2 x) /
\\sqrt 6` (white noise of std :math:`\\sigma` has :math:`\\mathrm{var}\\,\\Delta^2 n = 6 \\sigma^2`; the
aircraft's motion adds little to a second difference at 100 Hz), unless ``reference_scales`` gives it.

**Trust of the false-alarm rate.** A Gumbel threshold extrapolates from ``n`` per-flight maxima to an
exceedance probability ``p`` per flight far below ``1/n``. With maximum-likelihood estimates the
threshold's standard error is :math:`\\sigma_G \\sqrt{(1.1087 + 0.5140 y + 0.6079 y^2)/n}`,
:math:`y = -\\ln(-\\ln(1-p))` (the asymptotic variance of the Gumbel quantile; Kite, *Frequency and Risk
Analyses in Hydrology*, 1977, Ch. 8), and since the Gumbel tail falls as :math:`e^{-x/\\sigma_G}` the
false-alarm rate is uncertain by the factor :func:`gumbel_rate_factor` :math:`= \\exp\\sqrt{\\ldots/n}`.
:meth:`IsolationMonitor.calibrate` warns (:class:`aerofdi.errors.CalibrationWarning`) when it exceeds
:data:`TRUSTED_RATE_FACTOR` (3): at the default 0.01 false alarms per hour over six residuals that takes
about 40 calibration flights of 500 s.

The monitor file (:meth:`IsolationMonitor.save`) is JSON: ``format`` ``"aerofdi.isolation_monitor"``,
``format_version`` 2 (1: a monitor that named the sensor by its learned patterns; still read),
``aerofdi_version``, ``sensors``, ``residuals``, ``dt``, ``settings``,
``far_per_hour``, ``bank`` (:meth:`aerofdi.ResidualBank.to_dict`: specs, force-equation constants,
learned patterns), ``detector`` (:meth:`aerofdi.SequentialDetector.to_dict`: every whitener's
coefficients), ``thresholds`` (:meth:`aerofdi.monitoring.thresholds.Threshold.to_dict`), ``reference_scales``,
``training`` and ``calibration`` (what the fit used). Every float round-trips exactly, so a loaded monitor
computes the same statistics bit for bit.

Examples
--------
>>> import aerofdi as af
>>> monitor = af.IsolationMonitor()
>>> monitor.bank.names
['p', 'q', 'r', 'u_dot', 'v_dot', 'w_dot']
>>> from aerofdi.monitoring.isolation_report import describe_decision
>>> describe_decision("q", ("q",)), describe_decision("undetermined", ("phi", "p"))
('q gyro', 'undetermined between phi and p')
"""

from __future__ import annotations

import copy
import math
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from aerofdi._validate import as_int, as_positive_float
from aerofdi.data.columns import column_names, time_base
from aerofdi.data.model_file import read_model_file, write_model_file
from aerofdi.errors import (
    CalibrationWarning,
    ConfigurationError,
    InputValueError,
    InsufficientDataError,
    NotExcitedError,
    ShapeError,
    TimeBaseError,
    UnknownSignalError,
)
from aerofdi.faults import Fault
from aerofdi.monitoring.bank import DEFAULT_BANK, ResidualBank, ResidualSpec
from aerofdi.monitoring.frozen import FrozenRun, frozen_run
from aerofdi.monitoring.hypotheses import decide, estimate_onsets, explain, significant_glr
from aerofdi.monitoring.isolation_report import FaultOutcome, IsolationReport
from aerofdi.monitoring.patterns import BankState, fault_window, isolate, learn_patterns, monitor_state
from aerofdi.monitoring.sequential import SequentialDetector, calibrate_thresholds
from aerofdi.monitoring.thresholds import Threshold

__all__ = [
    "DEFAULT_WINDOWS_S",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "TRUSTED_RATE_FACTOR",
    "IsolationMonitor",
    "gumbel_rate_factor",
]

FORMAT_NAME = "aerofdi.isolation_monitor"
FORMAT_VERSION = 2
#: Matched-filter window lengths (s): the assumed times since a fault's onset.
DEFAULT_WINDOWS_S = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)
#: Largest one-standard-error factor on the false-alarm rate accepted without a CalibrationWarning.
TRUSTED_RATE_FACTOR = 3.0
#: Fewest calibration flights (the Gumbel fit needs five maxima).
MIN_CALIBRATION_FLIGHTS = 5
#: Monitored seconds a calibration flight must hold after the monitor's warm-up.
MIN_MONITORED_S = 30.0
_METHODS = ("gumbel", "quantile", "margin")
#: Look-ahead steps of :meth:`IsolationMonitor.evaluate_fault` (s; then the whole horizon).
_FAULT_LOOKAHEAD_S = (8.0, 30.0)
#: How the faulty sensor is named: fault hypotheses' likelihood ratios or learned fired-set patterns.
_ISOLATIONS = ("hypotheses", "patterns")
_PATTERN_ONSETS = 3
Progress = Callable[[str, float], None]


def gumbel_rate_factor(segments: int, probability: float) -> float:
    """One-standard-error factor on the false-alarm rate of a Gumbel threshold (module notes).

    :math:`\\exp\\sqrt{(1.1087 + 0.5140 y + 0.6079 y^2) / n}` with :math:`y = -\\ln(-\\ln(1 - p))`: the
    asymptotic standard error of the maximum-likelihood Gumbel quantile at exceedance probability ``p``
    from ``n`` maxima, in units of the Gumbel scale, turned into a factor on the exceedance probability
    (whose tail falls as :math:`e^{-x/\\sigma_G}`).

    Parameters
    ----------
    segments : int
        ``n``, the segment maxima the threshold was fitted on (``Threshold.segments``).
    probability : float
        ``p``, the exceedance probability per segment (``Threshold.parameters["segment_probability"]``).
    """
    n = as_int("segments", segments, minimum=1)
    p = as_positive_float("probability", probability)
    if p >= 1.0:
        raise InputValueError(f"probability: must be below 1, got {probability}")
    y = -math.log(-math.log1p(-p))
    return math.exp(math.sqrt((1.1087 + 0.5140 * y + 0.6079 * y * y) / n))


def _noise_scale(values: np.ndarray) -> float:
    """Robust white-noise std from the second difference: 1.4826 MAD(diff2) / sqrt(6)."""
    finite = values[np.isfinite(values)]
    if finite.size < 10:
        return 0.0
    second = np.diff(finite, 2)
    deviation = np.median(np.abs(second - np.median(second)))
    return float(1.4826 * deviation / math.sqrt(6.0))


def _column(record: Any, name: str) -> np.ndarray:
    """A sensor's column as floats (heading unwrapped: its noise, not its 360-deg wraps)."""
    values = np.asarray(record[name], dtype=float)
    return np.unwrap(values, period=360.0) if name == "psi" else values


def _median_noise(records: Sequence[Any], name: str) -> float:
    """A sensor's white-noise std: the median over the records of :func:`_noise_scale` (0: none seen)."""
    return float(np.median([_noise_scale(_column(record, name)) for record in records]))


#: Training and calibration flights whose sensor noise differs by more than this factor are reported.
NOISE_MISMATCH_FACTOR = 3.0


def _warn_noise_mismatch(sensors: Sequence[str], training: Sequence[Any], calibration: Sequence[Any]) -> None:
    """Warn when a sensor's white-noise level differs between the training and the calibration flights.

    The whiteners are fitted on the training flights; on calibration flights with other noise they do not
    whiten, the healthy statistics grow and so do the thresholds, and the monitor goes blind to the faults
    those residuals see — silently, unless said here (e.g. training flights with noise on every sensor and
    calibration flights with noise on p, q, r, beta only: force-equation thresholds 100-1000 times too high).
    """
    differing = []
    for name in sensors:
        levels = [_median_noise(records, name) for records in (training, calibration)]
        low, high = sorted(levels)
        if high > 0 and (low <= 0 or high / low > NOISE_MISMATCH_FACTOR):
            differing.append(f"{name} {levels[0]:.3g} / {levels[1]:.3g}")
    if differing:
        warnings.warn(
            "calibration_records: the sensors' white noise differs from the training flights' by more than "
            f"{NOISE_MISMATCH_FACTOR:g}x (training / calibration std: {'; '.join(differing)}): the "
            "whiteners do not fit the calibration flights, their thresholds come out high and the monitor "
            "is blind to what those residuals see. Train and calibrate on flights of the same sensors.",
            CalibrationWarning,
            stacklevel=3,
        )


class IsolationMonitor:
    """Bank, detector, thresholds and learned fault patterns, fitted on flight records (module notes).

    Parameters
    ----------
    specs : sequence of ResidualSpec
        The residuals (default :data:`aerofdi.monitoring.bank.DEFAULT_BANK`).
    order : int
        AR order of the prewhitening filters, samples (150 at 100 Hz: 1.5 s of noise memory).
    windows_s : sequence of float
        Matched-filter window lengths (s).
    mean_window_s : float
        Running-mean window removed before whitening (s).
    skip_s : float
        Start-up seconds of every record that neither train nor are monitored.
    hold_s, level : float
        Decision hold time and join level (:func:`aerofdi.isolate`). The decision comes ``hold_s`` after
        the first alarm (the alarm itself does not wait): 4 s (2 s before), measured on the full detection
        benchmark and held-out flights (``docs/isolation.md``): the attitude's gravity and GNSS evidence
        that tells an attitude fault from its rate gyro's builds up over those seconds, and in turbulence
        gyro drifts are named in every run instead of 93-98 %, wrong names 1.0-1.2 -> 0.4-0.8 %. A monitor
        file keeps the hold it was fitted with.
    threshold_method : {"gumbel", "quantile", "margin"}
        :func:`aerofdi.monitoring.thresholds.calibrate_threshold` method.
    reference_bias, reference_drift : float
        Reference faults for the patterns: a bias of this many noise stds, a drift of this many noise
        stds per second.
    pattern_horizon_s : float
        A reference fault counts if detected within this time of its onset.
    isolation : {"hypotheses", "patterns"}
        How the faulty sensor is named (module notes).
    decision_ratio : float
        Likelihood ratio the named hypothesis must reach against every other (``isolation="hypotheses"``).
        10 (odds of 10:1; 100 before): measured on the full detection benchmark, gyro drifts in light
        turbulence are named in 95-100 % of the runs instead of 88-97 % and still never after another
        sensor; over every fault kind 4 runs more are named right for each one more named wrong
        (``docs/isolation.md``). A monitor file keeps the ratio it was fitted with.
    hypothesis_onsets : int
        Onsets the hypotheses try (the alarming residual's most likely ones).
    hypothesis_significance : float or None
        The named hypothesis must explain more than a fault-free record would for one of the candidates
        with this probability (:func:`aerofdi.monitoring.hypotheses.significant_glr`: 1e-3 over 8
        candidates needs :math:`G \\ge 22.9`); below it the decision is undetermined. ``None``: any
        energy. It changes no decision of the full detection benchmark; with 30 calibration and 12
        held-out flights per setting, marginal detections of air-angle scale faults were named wrongly
        at an explained energy of 6-17, while no right name had less than 40 (``docs/isolation.md``).
    frozen_alpha : float or None
        A candidate sensor whose reading stops carrying its noise between the earliest onset considered
        and the decision (a run of vanishing second differences: stuck, saturated, dead-zoned or
        rate-limited; :mod:`aerofdi.monitoring.frozen`) that a healthy reading at its own earlier rate of
        repeats produces with probability below this is named, whatever the hypotheses say (with
        several such sensors the hypotheses decide among them). ``None``: the hypotheses alone.

    Attributes
    ----------
    bank : ResidualBank
    detector : SequentialDetector or None
    thresholds : list of Threshold or None
    far_per_hour : float or None
        The false-alarm rate the thresholds were set for.
    reference_scales : dict or None
        Sensor -> the noise std used as the reference faults' unit.
    training, calibration : dict
        What the fit used (flights, hours, segments, the rate's uncertainty factor).
    """

    def __init__(
        self,
        specs: Sequence[ResidualSpec] = DEFAULT_BANK,
        *,
        order: int = 150,
        windows_s: Sequence[float] = DEFAULT_WINDOWS_S,
        mean_window_s: float = 30.0,
        skip_s: float = 25.0,
        hold_s: float = 4.0,
        level: float = 1.0,
        threshold_method: str = "gumbel",
        reference_bias: float = 10.0,
        reference_drift: float = 2.0,
        pattern_horizon_s: float = 30.0,
        isolation: str = "hypotheses",
        decision_ratio: float = 10.0,
        hypothesis_onsets: int = 1,
        hypothesis_significance: float | None = 1e-3,
        frozen_alpha: float | None = 1e-6,
    ) -> None:
        self.bank = ResidualBank(specs)
        self.order = as_int("order", order, minimum=0)
        windows = tuple(as_positive_float("windows_s", w) for w in windows_s)
        if not windows:
            raise ConfigurationError("windows_s: needs at least one window length")
        self.windows_s = windows
        self.mean_window_s = as_positive_float("mean_window_s", mean_window_s)
        self.skip_s = as_positive_float("skip_s", skip_s, allow_zero=True)
        self.hold_s = as_positive_float("hold_s", hold_s, allow_zero=True)
        self.level = as_positive_float("level", level)
        if self.level > 1.0:
            raise ConfigurationError(f"level: must be in (0, 1], got {level}")
        if threshold_method not in _METHODS:
            raise ConfigurationError(
                f"threshold_method: expected one of {', '.join(_METHODS)}, got {threshold_method!r}"
            )
        self.threshold_method = threshold_method
        self.reference_bias = as_positive_float("reference_bias", reference_bias)
        self.reference_drift = as_positive_float("reference_drift", reference_drift)
        self.pattern_horizon_s = as_positive_float("pattern_horizon_s", pattern_horizon_s)
        if isolation not in _ISOLATIONS:
            raise ConfigurationError(
                f"isolation: expected one of {', '.join(_ISOLATIONS)}, got {isolation!r}"
            )
        self.isolation = isolation
        self.hypothesis_onsets = as_int("hypothesis_onsets", hypothesis_onsets, minimum=1)
        if frozen_alpha is not None:
            frozen_alpha = as_positive_float("frozen_alpha", frozen_alpha)
            if frozen_alpha >= 1.0:
                raise ConfigurationError(f"frozen_alpha: a probability below 1, got {frozen_alpha}")
        self.frozen_alpha = frozen_alpha
        if hypothesis_significance is not None:
            significant_glr(hypothesis_significance, 1)  # checks it
        self.hypothesis_significance = hypothesis_significance
        #: The candidates' frozen-reading runs at the last decision by hypotheses (sensor -> FrozenRun).
        self.last_frozen: dict[str, FrozenRun] = {}
        self.decision_ratio = as_positive_float("decision_ratio", decision_ratio)
        if self.decision_ratio < 1.0:
            raise ConfigurationError(
                f"decision_ratio: a likelihood ratio of at least 1, got {decision_ratio}"
            )
        self.detector: SequentialDetector | None = None
        self.thresholds: list[Threshold] | None = None
        self.far_per_hour: float | None = None
        self.reference_scales: dict[str, float] | None = None
        self.training: dict[str, Any] = {}
        self.calibration: dict[str, Any] = {}

    # -- structure -----------------------------------------------------------------------------------
    @property
    def dt(self) -> float | None:
        """Sample step of the records (s), known once the bank is fitted."""
        return self.bank.dt

    @property
    def names(self) -> list[str]:
        """Residual names."""
        return self.bank.names

    @property
    def sensors(self) -> list[str]:
        """The record columns (measured sensors) the monitor reads."""
        return self.bank.sensors

    @property
    def latency(self) -> int:
        """Samples after ``k`` needed before every residual at ``k`` exists."""
        return self.bank.latency

    @property
    def windows(self) -> tuple[int, ...]:
        """Matched-filter windows in samples."""
        return tuple(self._samples(w) for w in self.windows_s)

    @property
    def warmup_s(self) -> float:
        """Seconds from a record's start until every matched filter sees a full running-mean window."""
        return self.skip_s + self.mean_window_s + max(self.windows_s)

    @property
    def is_fitted(self) -> bool:
        """Whether bank, detector and thresholds are all set."""
        return self.dt is not None and self.detector is not None and self.thresholds is not None

    def settings(self) -> dict[str, Any]:
        """The constructor's settings (JSON-ready)."""
        return {
            "order": self.order,
            "windows_s": list(self.windows_s),
            "mean_window_s": self.mean_window_s,
            "skip_s": self.skip_s,
            "hold_s": self.hold_s,
            "level": self.level,
            "threshold_method": self.threshold_method,
            "reference_bias": self.reference_bias,
            "reference_drift": self.reference_drift,
            "pattern_horizon_s": self.pattern_horizon_s,
            "isolation": self.isolation,
            "decision_ratio": self.decision_ratio,
            "hypothesis_onsets": self.hypothesis_onsets,
            "hypothesis_significance": self.hypothesis_significance,
            "frozen_alpha": self.frozen_alpha,
        }

    def __repr__(self) -> str:
        state = "fitted" if self.is_fitted else "not fitted"
        return f"IsolationMonitor(residuals {', '.join(self.names)}; {state})"

    def _samples(self, seconds: float) -> int:
        if self.dt is None:
            raise ConfigurationError("monitor: not fitted (call fit() or fit_bank() first)")
        return round(seconds / self.dt)

    def _require(self, *, detector: bool = True, thresholds: bool = False) -> None:
        if self.dt is None or (detector and self.detector is None):
            raise ConfigurationError("monitor: not fitted (call fit() first)")
        if thresholds and self.thresholds is None:
            raise ConfigurationError("monitor: no thresholds (call fit() or calibrate() first)")

    # -- records -------------------------------------------------------------------------------------
    def _record(self, item: Any, what: str, dt: float | None) -> tuple[Any, np.ndarray, float]:
        """A record (read from a path if given one) with every column the bank reads, and its time base."""
        if isinstance(item, str | os.PathLike):
            from aerofdi.data.io import read_flight

            item = read_flight(item)
        available = column_names(item, what)
        needed = ("t", *self.sensors, *(("gnss_t",) if self.bank.has_gnss else ()))
        missing = [name for name in needed if name not in available]
        if missing:
            raise UnknownSignalError(
                f"{what}: no column {', '.join(missing)} (the isolation bank reads "
                f"{', '.join(self.sensors)}; the record has {', '.join(available)})"
            )
        t, step = time_base(item, what)
        if dt is not None and abs(step - dt) > 1e-9 * dt:
            raise TimeBaseError(f"{what}: its sample step {step:g} s differs from the monitor's {dt:g} s")
        return item, t, step

    def _records(
        self,
        records: Any,
        what: str,
        *,
        dt: float | None,
        minimum: int = 1,
        min_duration_s: float = 0.0,
        why: str = "",
    ) -> tuple[list[Any], float]:
        if isinstance(records, str | os.PathLike | Mapping) or hasattr(records, "columns"):
            raise InputValueError(f"{what}: expected a sequence of flight records, got a single record")
        try:
            items = list(records)
        except TypeError:
            raise InputValueError(
                f"{what}: expected a sequence of flight records, got {type(records).__name__}"
            ) from None
        if len(items) < minimum:
            raise InsufficientDataError(
                f"{what}: {len(items)} flight(s) given, at least {minimum} needed{why}"
            )
        out = []
        for index, item in enumerate(items):
            record, t, step = self._record(item, f"{what}[{index}]", dt)
            dt = step if dt is None else dt
            duration = t.size * step
            if duration < min_duration_s:
                raise InsufficientDataError(
                    f"{what}[{index}]: {duration:g} s long; needs at least {min_duration_s:g} s "
                    f"(warm-up {self.warmup_s:g} s: skip_s, the running mean and the longest matched "
                    "filter)"
                )
            out.append(record)
        return out, float(dt)  # type: ignore[arg-type]

    # -- the fit, step by step -----------------------------------------------------------------------
    def fit_bank(self, records: Sequence[Any], *, what: str = "calm_records") -> IsolationMonitor:
        """Fit the bank (force-equation constants; FIR residuals if any) on calm-air healthy records."""
        bank = ResidualBank(
            self.bank.specs, detrend=self.bank.detrend, regularization=self.bank.regularization
        )
        bank.min_share, bank.min_ratio = self.bank.min_share, self.bank.min_ratio
        items, _ = self._records(records, what, dt=None)
        self.bank = bank.fit(items, skip_s=self.skip_s)
        self.detector = None
        self.thresholds = None
        return self

    def fit_detector(self, records: Sequence[Any], *, what: str = "training_records") -> IsolationMonitor:
        """Fit every residual's whitener on healthy records and build the matched filters."""
        self._require(detector=False)
        items, _ = self._records(records, what, dt=self.dt)
        skip = self._samples(self.skip_s)
        residuals = []
        for record in items:
            e = self.bank.residuals(record)
            e[:skip] = np.nan
            residuals.append(e)
        strides = self.bank.strides
        dt = float(self.dt)  # type: ignore[arg-type]
        integrators = [
            spec.integrator_s
            if spec.integrator_s is None or isinstance(spec.integrator_s, str)
            else math.exp(-dt * stride / spec.integrator_s)
            for spec, stride in zip(self.bank.specs, strides, strict=True)
        ]
        self.detector = SequentialDetector.fit(
            residuals,
            order=self.order,
            windows=self.windows,
            mean_window=self._samples(self.mean_window_s),
            names=self.names,
            strides=strides,
            integrators=integrators,
        )
        self.thresholds = None
        return self

    def state(self, record: Any, *, what: str = "record") -> BankState:
        """Residuals, matched-filter outputs and statistics of a record (:func:`aerofdi.monitor_state`)."""
        self._require()
        item, _, _ = self._record(record, what, self.dt)
        return monitor_state(
            self.bank,
            self.detector,
            item,
            start=self._samples(self.skip_s),
            whiten=self.isolation == "hypotheses",
        )

    def calibrate(
        self,
        statistics: Sequence[Any],
        *,
        far_per_hour: float = 0.01,
        dt: float | None = None,
        segment_s: float | None = None,
        method: str | None = None,
        what: str = "calibration_records",
    ) -> list[Threshold]:
        """Per-residual thresholds from healthy statistics (:func:`aerofdi.calibrate_thresholds`).

        Each residual gets ``far_per_hour / residuals`` (union bound). Warns with
        :class:`aerofdi.errors.CalibrationWarning` when the Gumbel extrapolation leaves the false-alarm
        rate uncertain by more than :data:`TRUSTED_RATE_FACTOR` (module notes).

        Parameters
        ----------
        statistics : sequence of array_like (N_i, residuals)
            Statistics of healthy flights that trained neither the bank nor the whiteners (e.g.
            ``state(record).statistic``), or their block maxima with ``dt`` the block length.
        far_per_hour : float
            Target false alarms per flight hour of the whole monitor.
        dt : float, optional
            Step of ``statistics`` (default the records').
        segment_s : float, optional
            Segment of the maxima (default the shortest flight: one maximum per flight).
        method : str, optional
            Default ``threshold_method``.
        what : str
            The argument named in the warning.
        """
        self._require()
        blocks = list(statistics)
        for index, block in enumerate(blocks):
            shape = np.shape(block)
            if len(shape) != 2 or shape[1] != len(self.names):
                raise ShapeError(
                    f"statistics[{index}]: expected shape (N, {len(self.names)}) (one column per "
                    f"residual), got {shape}"
                )
        far = as_positive_float("far_per_hour", far_per_hour)
        chosen = self.threshold_method if method is None else method
        thresholds = calibrate_thresholds(
            blocks, self.dt if dt is None else dt, far, method=chosen, segment_s=segment_s
        )
        factors = [
            gumbel_rate_factor(th.segments, th.parameters["segment_probability"])
            for th in thresholds
            if th.method == "gumbel"
        ]
        factor = max(factors) if factors else None
        first = thresholds[0]
        self.calibration = {
            "flights": len(blocks),
            "segments": first.segments,
            "segment_s": first.segment_s,
            "healthy_hours": first.healthy_hours,
            "method": chosen,
            "rate_uncertainty_factor": factor,
        }
        if factor is not None and factor > TRUSTED_RATE_FACTOR:
            probability = first.parameters["segment_probability"]
            y = -math.log(-math.log1p(-probability))
            needed = math.ceil((1.1087 + 0.5140 * y + 0.6079 * y * y) / math.log(TRUSTED_RATE_FACTOR) ** 2)
            warnings.warn(
                f"{what}: {first.segments} segment maxima of {first.segment_s:g} s per residual set the "
                f"thresholds for {far:g} false alarms per flight hour ({far / len(self.names):.3g} per "
                f"residual, a probability of {probability:.2g} per segment); the Gumbel extrapolation "
                f"leaves that rate uncertain by a factor of {factor:.3g} (one standard error). About "
                f"{needed} healthy flights of {first.segment_s:g} s would bring it to "
                f"{TRUSTED_RATE_FACTOR:g}.",
                CalibrationWarning,
                stacklevel=2,
            )
        self.thresholds = thresholds
        self.far_per_hour = far
        return thresholds

    def _limits(self) -> list[float]:
        self._require(thresholds=True)
        return [th.value for th in self.thresholds]  # type: ignore[union-attr]

    def estimate_scales(self, records: Sequence[Any]) -> dict[str, float]:
        """Per sensor, the noise std from the records (module notes): the median over the records.

        A sensor without measurable noise gets 1 % of its std. Raises NotExcitedError for a constant
        column (no scale for its reference faults; give ``reference_scales``).
        """
        scales = {}
        for name in self.sensors:
            estimate = _median_noise(records, name)
            if not estimate > 0:
                estimate = 0.01 * float(np.nanstd(np.concatenate([_column(r, name) for r in records])))
            if not estimate > 0:
                raise NotExcitedError(
                    f"records: column {name} is constant; its reference faults need a size "
                    "(give reference_scales)"
                )
            scales[name] = estimate
        return scales

    def learn(
        self,
        states: Sequence[BankState],
        *,
        onsets_s: Sequence[float],
        scales: Mapping[str, float] | None = None,
        what: str = "states",
    ) -> dict[str, dict[frozenset[int], int]]:
        """Learn the fault patterns (:func:`aerofdi.learn_patterns`) from reference faults.

        Parameters
        ----------
        states : sequence of BankState
            Healthy training records (:meth:`state`), not the flights the monitor is judged on.
        onsets_s : sequence of float
            Onsets of the reference faults, seconds from the start of each record.
        scales : mapping, optional
            Sensor -> noise std, the unit of the reference faults (default :attr:`reference_scales`,
            else :meth:`estimate_scales` of the states' records).
        what : str
            The records' name in warnings and errors (``fit`` says ``training_records``).
        """
        self._require(thresholds=True)
        if not states:
            raise InsufficientDataError("states: no training records given")
        if scales is None:
            scales = self.reference_scales or self.estimate_scales([s.record for s in states])
        missing = [name for name in self.sensors if name not in scales]
        if missing:
            raise UnknownSignalError(f"scales: no scale for {', '.join(missing)}")
        units = {name: as_positive_float(f"scales[{name}]", scales[name]) for name in self.sensors}
        shortest = min(state.record["t"].size for state in states) * self.dt  # type: ignore[operator]
        last = shortest - self.pattern_horizon_s - self.hold_s - 1.0
        onsets = []
        for onset_s in onsets_s:
            value = float(onset_s)
            if not self.warmup_s <= value <= last:
                raise ConfigurationError(
                    f"onsets_s: {value:g} s is outside {self.warmup_s:g}..{last:g} s (after the warm-up, "
                    f"leaving pattern_horizon_s + hold_s before the end of the shortest record)"
                )
            onsets.append(self._samples(value))
        references = {
            name: [
                lambda onset, size=self.reference_bias * unit: Fault(
                    "bias", onset_s=onset, params={"value": size}
                ),
                lambda onset, slope=self.reference_drift * unit: Fault(
                    "drift", onset_s=onset, params={"slope": slope}
                ),
            ]
            for name, unit in units.items()
        }
        patterns = learn_patterns(
            self.bank,
            self.detector,
            self._limits(),
            states,
            references,
            dt=self.dt,  # type: ignore[arg-type]
            onsets=onsets,
            horizon_s=self.pattern_horizon_s,
            hold_s=self.hold_s,
            level=self.level,
            what=what,
        )
        self.reference_scales = units
        return patterns

    def default_onsets_s(self, duration_s: float) -> list[float]:
        """Three reference-fault onsets evenly spread from the warm-up to the end of a record."""
        last = float(duration_s) - self.pattern_horizon_s - self.hold_s - 1.0
        if last < self.warmup_s:
            raise InsufficientDataError(
                f"training_records: the shortest flight ({duration_s:g} s) is too short to learn fault "
                f"patterns; needs at least {self.min_training_s:g} s"
            )
        return [float(v) for v in np.linspace(self.warmup_s, last, _PATTERN_ONSETS)]

    @property
    def min_training_s(self) -> float:
        """Shortest training flight: the warm-up, the pattern horizon, the hold time and 1 s."""
        return self.warmup_s + self.pattern_horizon_s + self.hold_s + 1.0

    # -- the whole fit -------------------------------------------------------------------------------
    def fit(
        self,
        training_records: Sequence[Any],
        calibration_records: Sequence[Any],
        *,
        far_per_hour: float = 0.01,
        calm_records: Sequence[Any] | None = None,
        reference_scales: Mapping[str, float] | None = None,
        pattern_onsets_s: Sequence[float] | None = None,
        progress: Progress | None = None,
    ) -> IsolationMonitor:
        """Fit bank, detector, thresholds and patterns on healthy flights (module notes).

        Parameters
        ----------
        training_records : sequence of records or paths
            Healthy flights for the whiteners and the fault patterns (broadband manoeuvres are best).
        calibration_records : sequence of records or paths
            At least 5 *other* healthy flights for the thresholds (about 40 of 500 s for a trusted rate
            of 0.01 per hour; fewer warn). Their manoeuvres should span what the monitor will see.
        far_per_hour : float
            Target false alarms per flight hour of the whole monitor.
        calm_records : sequence, optional
            Calm-air flights for the force-equation constants (default the training flights: give calm
            ones, gusts bias the fit).
        reference_scales : mapping, optional
            Sensor -> noise std (default estimated from the training flights).
        pattern_onsets_s : sequence of float, optional
            Reference-fault onsets, s from each training record's start (default three from the warm-up
            to the end of the shortest one).
        progress : callable, optional
            ``progress(message, fraction)`` per stage.

        Raises
        ------
        UnknownSignalError
            A record lacks a column the bank reads (the message names it).
        InsufficientDataError
            Fewer than 5 calibration flights, or a flight too short for the warm-up.
        TimeBaseError
            Records with different sample steps.
        """
        say = progress or (lambda message, fraction: None)
        far = as_positive_float("far_per_hour", far_per_hour)
        self.reference_scales = None
        training, dt = self._records(
            training_records, "training_records", dt=None, min_duration_s=self.min_training_s
        )
        calibration, _ = self._records(
            calibration_records,
            "calibration_records",
            dt=dt,
            minimum=MIN_CALIBRATION_FLIGHTS,
            min_duration_s=self.warmup_s + MIN_MONITORED_S,
            why=" (the Gumbel fit of per-flight maxima; give other healthy flights than the training ones)",
        )
        segment_s = min(len(time_base(record, "calibration_records")[0]) for record in calibration) * dt
        if far / len(self.names) * segment_s / 3600.0 >= 1.0:
            raise InputValueError(
                f"far_per_hour: {far:g} alarms/h over {len(self.names)} residuals means at least one alarm "
                f"per {segment_s:g}-s calibration flight"
            )
        calm = training if calm_records is None else self._records(calm_records, "calm_records", dt=dt)[0]
        shortest = min(len(time_base(record, "training_records")[0]) for record in training) * dt
        onsets = self.default_onsets_s(shortest) if pattern_onsets_s is None else list(pattern_onsets_s)

        say("fitting the force-equation constants", 0.0)
        self.fit_bank(calm)
        say("fitting the whiteners", 0.05)
        self.fit_detector(training)
        statistics = []
        for index, record in enumerate(calibration):
            say(f"calibration flight {index + 1}/{len(calibration)}", 0.1 + 0.4 * index / len(calibration))
            statistics.append(self.state(record, what=f"calibration_records[{index}]").statistic)
            monitored = int(np.isfinite(statistics[-1]).sum(axis=0).min())
            if monitored < 0.5 * segment_s / dt:  # segment_maxima keeps a segment at least half monitored
                raise InsufficientDataError(
                    f"calibration_records[{index}]: {len(statistics[-1]) * dt:g} s long, of which only "
                    f"{monitored * dt:g} s are monitored on its least-monitored residual (warm-up, "
                    f"integrator settling); a per-flight maximum needs at least {0.5 * segment_s:g} s: "
                    "give longer calibration flights"
                )
        self.calibrate(statistics, far_per_hour=far)
        _warn_noise_mismatch(self.sensors, training, calibration)
        scales = self.estimate_scales(training) if reference_scales is None else dict(reference_scales)
        if self.isolation == "patterns":
            states = []
            for index, record in enumerate(training):
                say(f"training flight {index + 1}/{len(training)}", 0.5 + 0.2 * index / len(training))
                states.append(self.state(record, what=f"training_records[{index}]"))
            say("learning the fault patterns", 0.7)
            self.learn(states, onsets_s=onsets, scales=scales, what="training_records")
        else:
            missing = [name for name in self.sensors if name not in scales]
            if missing:
                raise UnknownSignalError(f"reference_scales: no scale for {', '.join(missing)}")
            self.reference_scales = {
                name: as_positive_float(f"reference_scales[{name}]", scales[name]) for name in self.sensors
            }
        self.training = {
            "flights": len(training),
            "calm_flights": len(calm),
            "healthy_hours": sum(len(time_base(r, "training_records")[0]) for r in training) * dt / 3600.0,
            "pattern_onsets_s": [float(o) for o in onsets] if self.isolation == "patterns" else [],
        }
        say("done", 1.0)
        return self

    # -- running it ----------------------------------------------------------------------------------
    def evaluate(self, record: Any) -> IsolationReport:
        """Run the monitor on one flight: statistics, first alarm, fired residuals and the decision.

        Parameters
        ----------
        record : pandas.DataFrame, mapping or path
            A flight with the columns of :attr:`sensors` and the monitor's sample step.

        Raises
        ------
        UnknownSignalError, TimeBaseError
            A missing column, another sample step.
        InsufficientDataError
            The record is too short to be monitored at all.
        """
        state = self.state(record)
        limits = self._limits()
        dt = float(self.dt)  # type: ignore[arg-type]
        t = state.record["t"]
        statistic = state.statistic
        defined = np.isfinite(statistic).any(axis=1)
        if not defined.any():
            raise InsufficientDataError(
                f"record: {t.size * dt:g} s long; nothing is monitored before the warm-up "
                f"(about {self.skip_s + self.mean_window_s / 2:g} s)"
            )
        result = isolate(
            statistic,
            limits,
            self.bank,
            dt=dt,
            hold_s=self.hold_s,
            level=self.level,
            decide=self.isolation == "patterns",
        )
        decision, candidates = result.sensor, result.candidates
        frozen_from_s = None
        if self.isolation == "hypotheses" and result.alarm_index is not None:
            decision, candidates = self._by_hypotheses(
                state.record,
                state.whitened,  # type: ignore[arg-type]
                statistic,
                lambda c, row: state.correlations[c][row],
                0,
                result,
                state.phases,
            )
            run = self.last_frozen.get(str(decision))
            if run is not None and run.evident:
                frozen_from_s = float(t[run.start])
        lead = self.latency * dt
        firsts: list[float | None] = []
        maxima: list[float | None] = []
        with np.errstate(invalid="ignore"):
            for c, limit in enumerate(limits):
                above = np.flatnonzero(statistic[:, c] > limit)
                firsts.append(float(t[above[0]] + lead) if above.size else None)
                column = statistic[:, c]
                finite = column[np.isfinite(column)]
                maxima.append(float(finite.max()) if finite.size else None)
        alarm = result.alarm_index
        return IsolationReport(
            t=t,
            statistics=statistic,
            names=tuple(self.names),
            thresholds=tuple(float(v) for v in limits),
            maxima=tuple(maxima),
            residual_first_alarm_s=tuple(firsts),
            first_alarm_s=None if alarm is None else float(t[alarm] + lead),
            fired=result.fired,
            decision=decision,
            candidates=candidates,
            decision_s=None if result.decision_index is None else float(t[result.decision_index] + lead),
            latency_s=lead,
            monitored_s=float(np.count_nonzero(defined) * dt),
            frozen_from_s=frozen_from_s,
        )

    def evaluate_fault(self, state: BankState, sensor: str, fault: Any, *, horizon_s: float) -> FaultOutcome:
        """A fault on ``sensor`` of a healthy flight: its detection delay and the decision.

        Only the residuals the fault reaches are recomputed, from its onset on
        (:func:`aerofdi.fault_statistic`); the alarm must come at or after the onset (earlier alarms are
        the healthy flight's own) and within ``horizon_s``.

        Parameters
        ----------
        state : BankState
            The healthy flight (:meth:`state`).
        sensor : str
            The faulty sensor.
        fault : aerofdi.Fault or object with ``onset_s`` and ``apply(t, x)``
            Applied to the sensor's reading from ``fault.onset_s`` (the record's time) on.
        horizon_s : float
            Detection horizon after the onset.
        """
        self._require(thresholds=True)
        if sensor not in self.sensors:
            raise UnknownSignalError(f"sensor: {sensor!r} is read by no residual of the bank")
        dt = float(self.dt)  # type: ignore[arg-type]
        t = state.record["t"]
        latency = self.latency
        onset_s = float(fault.onset_s)
        onset = int(np.searchsorted(t, onset_s - 1e-9))
        horizon = self._samples(as_positive_float("horizon_s", horizon_s))
        hold = self._samples(self.hold_s)
        # most faults alarm within seconds: look a short way ahead first, and further only without an
        # alarm there (the statistics are causal, so the first alarm and its decision are the same)
        for ahead in sorted({min(horizon, self._samples(s)) for s in _FAULT_LOOKAHEAD_S} | {horizon}):
            end = onset + ahead - latency + hold + 1
            found = fault_window(self.bank, self.detector, state, sensor, fault.apply, onset, end)
            first, statistic = found.first, found.statistic
            result = isolate(
                statistic,
                self._limits(),
                self.bank,
                dt=dt,
                hold_s=self.hold_s,
                level=self.level,
                start=onset - latency - first,
                decide=self.isolation == "patterns",
            )
            if result.alarm_index is not None and first + result.alarm_index + hold < end - 1:
                break
            if ahead == horizon:
                break
        if result.alarm_index is None:
            return FaultOutcome(None, None)
        delay = float(t[first + result.alarm_index] + latency * dt - onset_s)
        if delay > horizon * dt + 1e-9:
            return FaultOutcome(None, None)
        decision, candidates = result.sensor, result.candidates
        if self.isolation == "hypotheses":
            if found.whitened is None:
                raise ConfigurationError("state: computed without whitened residuals (use monitor.state())")

            # the hypotheses look back up to the longest matched filter before the alarm: the rows before
            # the fault window are the healthy record's (the fault starts after them)
            back = self._samples(max(self.windows_s)) + max(spec.r for spec in self.bank.specs) + 4
            lo = max(0, found.lo - back)
            window = {
                name: np.concatenate((values[lo : found.lo], found.window[name]))
                for name, values in state.record.items()
            }
            whitened = np.vstack((state.whitened[lo : found.lo], found.whitened))  # type: ignore[index]

            def correlation(c: int, row: int) -> np.ndarray:
                if c in found.correlations and row >= first - lo:
                    return found.correlations[c][row - (first - lo)]
                return state.correlations[c][lo + row]

            shifted = {
                c: (phase - lo) % self.detector.strides[c]  # type: ignore[union-attr]
                for c, phase in state.phases.items()
            }
            decision, candidates = self._by_hypotheses(
                window, whitened, statistic, correlation, first - lo, result, shifted
            )
        return FaultOutcome(delay, decision, result.fired, candidates)

    def _by_hypotheses(
        self,
        window: Mapping[str, np.ndarray],
        whitened: np.ndarray,
        statistic: np.ndarray,
        correlation: Callable[[int, int], np.ndarray],
        offset: int,
        result: Any,
        phases: Mapping[int, int],
    ) -> tuple[str, tuple[str, ...]]:
        """The decision by fault hypotheses (:mod:`aerofdi.monitoring.hypotheses`) after an alarm.

        ``window`` (record columns) and ``whitened`` share rows; ``statistic`` row ``i`` and the
        isolation ``result``'s indices are window row ``offset + i``; ``correlation(c, row)`` gives the
        matched-filter outputs of residual ``c`` at a window row. The onsets tried are those of the best
        matched filter of the alarming residual at the alarm and at the decision; the candidates are the
        sensors whose residuals include a fired one.
        """
        detector = self.detector
        assert detector is not None
        assert self.reference_scales is not None
        limits = np.array(self._limits())
        alarm = offset + int(result.alarm_index)
        decision = offset + int(result.decision_index)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratios = statistic[result.alarm_index] / limits
        channel = int(np.nanargmax(ratios))
        lead = max(spec.r for spec in self.bank.specs) + self.latency + 4
        earliest = max(lead, alarm - self._samples(max(self.windows_s)))
        onsets = estimate_onsets(
            detector,
            whitened,
            channel,
            decision=decision,
            earliest=earliest,
            phase=phases.get(channel, 0),
            count=self.hypothesis_onsets,
        )
        fired = {self.bank.names.index(name) for name in result.fired}
        # a fault can fire only residuals that read its sensor: the hypotheses are the sensors every fired
        # residual reads (or, if none does, those some fired residual reads)
        candidates = [s for s in self.sensors if fired <= self.bank.signature_of(s)] or [
            s for s in self.sensors if self.bank.signature_of(s) & fired
        ]
        lo = max(0, min(onsets) - lead)
        hi = min(len(window["t"]), decision + self.latency + 3)
        sub = {name: np.asarray(values)[lo:hi] for name, values in window.items()}
        strides = detector.strides
        explanations = explain(
            self.bank,
            detector,
            sub,
            whitened[lo:hi],
            decision=decision - lo,
            onsets=sorted({o - lo for o in onsets}),
            candidates=candidates,
            scales=self.reference_scales,
            phases={c: (phase - lo) % strides[c] for c, phase in phases.items()},
        )
        self.last_explanations = explanations
        self.last_frozen = {}
        if self.frozen_alpha is not None:
            stop = min(len(window["t"]), decision + 1)
            for sensor in candidates:
                if sensor in window and earliest < stop:
                    self.last_frozen[sensor] = frozen_run(
                        np.asarray(window[sensor], dtype=float), earliest, stop, alpha=self.frozen_alpha
                    )
        frozen = [sensor for sensor, run in self.last_frozen.items() if run.evident]
        if len(frozen) == 1:
            return frozen[0], (frozen[0],)
        if frozen:
            explanations = [item for item in explanations if item.sensor in frozen]
        least = 0.0
        if self.hypothesis_significance is not None:
            least = significant_glr(self.hypothesis_significance, len(explanations))
        return decide(explanations, self.decision_ratio, least)

    # -- the file ------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The monitor file's content (module notes)."""
        from aerofdi._version import package_version

        self._require(thresholds=True)
        return {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "aerofdi_version": package_version(),
            "sensors": list(self.sensors),
            "residuals": list(self.names),
            "dt": self.dt,
            "settings": self.settings(),
            "far_per_hour": self.far_per_hour,
            "bank": self.bank.to_dict(),
            "detector": self.detector.to_dict(),  # type: ignore[union-attr]
            "thresholds": [th.to_dict() for th in self.thresholds],  # type: ignore[union-attr]
            "reference_scales": None if self.reference_scales is None else dict(self.reference_scales),
            "training": copy.deepcopy(self.training),
            "calibration": copy.deepcopy(self.calibration),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> IsolationMonitor:
        """Inverse of :meth:`to_dict` (checked for consistency).

        Raises
        ------
        InputValueError
            Not a monitor description or an inconsistent one (the message names the field).
        """
        if not isinstance(data, Mapping):
            raise InputValueError(f"data: expected a monitor description, got {type(data).__name__}")
        if data.get("format") != FORMAT_NAME:
            raise InputValueError(f"data: not an aerofdi isolation monitor (format {data.get('format')!r})")
        version = data.get("format_version")
        if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= FORMAT_VERSION:
            raise InputValueError(f"format_version: {version!r}; this aerofdi reads 1..{FORMAT_VERSION}")
        missing = [
            key
            for key in ("sensors", "residuals", "dt", "settings", "bank", "detector", "thresholds")
            if key not in data
        ]
        if missing:
            raise InputValueError(f"data: missing {', '.join(missing)}")
        settings = data["settings"]
        if not isinstance(settings, Mapping):
            raise InputValueError("settings: expected an object")
        bank = ResidualBank.from_dict(data["bank"])
        try:
            # a format-1 file named the sensor by its learned patterns (the only isolation then)
            monitor = cls(bank.specs, **({"isolation": "patterns"} if version == 1 else {}), **settings)
        except TypeError as exc:
            raise InputValueError(f"settings: {exc}") from None
        monitor.bank = bank
        if bank.dt is None or data["dt"] != bank.dt:
            raise InputValueError(f"dt: {data['dt']!r} disagrees with the bank's {bank.dt!r}")
        if list(data["sensors"]) != bank.sensors or list(data["residuals"]) != bank.names:
            raise InputValueError("sensors: the file's sensors or residuals are not those of its bank")
        detector = SequentialDetector.from_dict(data["detector"])
        if list(detector.names) != bank.names:
            raise InputValueError(f"detector: channels {list(detector.names)}, residuals {bank.names}")
        mean_window = monitor._samples(monitor.mean_window_s)
        expected = [
            tuple(sorted({max(1, round(w / stride)) for w in monitor.windows})) for stride in detector.strides
        ]
        if detector.mean_window != mean_window or any(
            b.windows != w for b, w in zip(detector.banks, expected, strict=True)
        ):
            raise InputValueError("detector: windows disagree with the settings")
        if tuple(detector.strides) != bank.strides:
            raise InputValueError(
                f"detector: strides {list(detector.strides)}, the bank's {list(bank.strides)}"
            )
        thresholds = data["thresholds"]
        if not isinstance(thresholds, list) or len(thresholds) != len(bank.names):
            raise InputValueError(f"thresholds: expected {len(bank.names)} (one per residual)")
        monitor.detector = detector
        monitor.thresholds = [Threshold.from_dict(th) for th in thresholds]
        far = data.get("far_per_hour")
        monitor.far_per_hour = None if far is None else as_positive_float("far_per_hour", far)
        scales = data.get("reference_scales")
        if scales is not None:
            if not isinstance(scales, Mapping) or set(scales) != set(bank.sensors):
                raise InputValueError("reference_scales: expected one value per sensor")
            scales = {
                name: as_positive_float(f"reference_scales[{name}]", scales[name]) for name in bank.sensors
            }
        monitor.reference_scales = scales
        for key in ("training", "calibration"):
            value = data.get(key, {})
            if not isinstance(value, Mapping):
                raise InputValueError(f"{key}: expected an object")
            setattr(monitor, key, copy.deepcopy(dict(value)))
        return monitor

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the monitor file (JSON, atomically; every float round-trips exactly).

        Raises
        ------
        ModelFileError
            The file cannot be written.
        """
        write_model_file(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> IsolationMonitor:
        """Read a monitor file written by :meth:`save`.

        Raises
        ------
        ModelFileError
            Unreadable, not JSON, not an aerofdi isolation monitor, a newer format version, or
            inconsistent content (the message names the file and the problem).
        """
        return read_model_file(
            path,
            format_name=FORMAT_NAME,
            format_version=FORMAT_VERSION,
            kind="isolation monitor",
            build=cls.from_dict,
        )
