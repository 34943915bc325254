"""Figures and report section of the paper 1, Section V study (private; see :mod:`aerofdi.studies.seed1`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from aerofdi.report import new_figure

if TYPE_CHECKING:
    from aerofdi.studies.seed1 import Seed1Result

__all__ = [
    "add_seed1_section",
    "figure_markov",
    "figure_prediction",
    "figure_threshold",
    "figure_windowed_norm",
]

#: Paper 1's symbols for the record's signal names.
SYMBOLS = {"p": "$\\omega_x$", "q": "$\\omega_y$", "r": "$\\omega_z$", "beta": "$\\delta\\beta$"}
UNITS = {"p": "deg/s", "q": "deg/s", "r": "deg/s", "beta": "deg"}
CASE_COLOURS = {"none": "#333333", "p": "#1f77b4", "q": "#d62728", "r": "#2ca02c", "beta": "#9467bd"}
_EXTRA_COLOURS = ("#8c564b", "#e377c2", "#17becf", "#bcbd22")


def _label(name: str) -> str:
    symbol = SYMBOLS.get(name)
    return f"{symbol} ({name})" if symbol else name


def _colour(name: str, index: int) -> str:
    return CASE_COLOURS.get(name, _EXTRA_COLOURS[index % len(_EXTRA_COLOURS)])


def figure_markov(result: Seed1Result) -> Any:
    """Fig. 1: the identified Markov parameters :math:`H_j`, ``j = -d .. r``, per pseudo-input."""
    s = result.settings
    model = result.model
    lags = model.lags
    fig, ax = new_figure(9.0, 4.2)
    markers = ("o", "s", "^", "D", "v")
    for c, name in enumerate(s.inputs):
        for o, out in enumerate(s.outputs):
            ax.plot(
                lags,
                model.coefficients[:, o, c],
                marker=markers[c % len(markers)],
                markersize=3.5,
                linewidth=1.1,
                color=_colour(name, c),
                label=f"from {_label(name)} to {_label(out)}",
            )
    ax.axhline(0.0, color="0.6", linewidth=0.7)
    ax.axvline(0.0, color="0.6", linewidth=0.7, linestyle=":")
    ax.set_xlim(lags[0] - 1, lags[-1] + 1)
    ax.set_xlabel(f"lag $j$ (samples of $T_s$ = {s.dt:g} s; $j < 0$: noncausal)")
    out_units = UNITS.get(s.outputs[0], "?")
    groups: dict[str, list[str]] = {}
    for name in s.inputs:
        groups.setdefault(UNITS.get(name, "?"), []).append(name)
    units = "; ".join(f"{', '.join(names)}: {out_units} per {unit}" for unit, names in groups.items())
    ax.set_ylabel(f"Markov parameter $\\hat H_j$\n[{units}]")
    ax.set_title(
        f"Identified transmissibility $T(q,\\hat\\theta)$ (eq. 20): r = {s.r}, d = {s.d}, "
        f"trained on samples {s.train[0]}-{s.train[1]}",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    return fig


def figure_prediction(result: Seed1Result) -> Any:
    """Fig. 2: the pseudo-output and its one-step prediction over ``prediction_window_s``."""
    s = result.settings
    data = result.prediction
    out = s.outputs[0]
    fig, ax = new_figure(9.0, 3.8)
    ax.plot(data["t"], data["measured"], color="#1f77b4", linewidth=1.4, label=f"measured {_label(out)}")
    ax.plot(
        data["t"],
        data["predicted"],
        color="#d62728",
        linewidth=1.2,
        linestyle="--",
        label="one-step prediction $\\hat\\omega_z$ (eq. 14)" if out == "r" else "one-step prediction",
    )
    ax.set_xlim(*s.prediction_window_s)
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel(f"{_label(out)} ({UNITS.get(out, '?')})")
    ax.set_title(
        f"Validation data, healthy sensors, SNR {s.snr:g} ({s.snr_kind}) on pseudo-inputs and pseudo-output",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)
    return fig


def _case_name(case: dict[str, Any]) -> str:
    return "none" if case["sensor"] is None else case["sensor"]


def _case_label(case: dict[str, Any], slope: float) -> str:
    if case["sensor"] is None:
        return "healthy"
    return f"drift {slope:g} deg/s$^2$ on {_label(case['sensor'])}"


def _drawing_order(cases: list[dict[str, Any]]) -> list[tuple[int, dict[str, Any]]]:
    """Drift cases first, the healthy case last (on top: before the onset every curve is the same)."""
    indexed = list(enumerate(cases))
    return [item for item in indexed if item[1]["sensor"] is not None] + [
        item for item in indexed if item[1]["sensor"] is None
    ]


def figure_windowed_norm(result: Seed1Result) -> Any:
    """Fig. 3: forward E(k) as published (top) and the causal E used for detection near the onset."""
    s = result.settings
    t = result.t
    fig, (top, bottom) = new_figure(9.0, 7.4, rows=2)
    threshold = result.threshold.value
    onset = s.onset_s
    for index, case in _drawing_order(result.cases):
        name = _case_name(case)
        width = 1.6 if case["sensor"] is None else 1.2
        top.plot(
            t,
            result.curves[name]["forward"],
            color=_colour(name, index),
            linewidth=width,
            label=_case_label(case, s.drift_slope),
        )
    for ax in (top, bottom):
        ax.axvline(onset, color="k", linewidth=1.0, linestyle="--", label="fault onset")
        ax.axhline(threshold, color="#ff7f0e", linewidth=1.3, linestyle="-.", label="threshold")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.25)
        ax.set_ylabel("$E(k)$ (deg/s), log scale")
    top.set_xlim(0.0, s.duration_s)
    top.set_title(
        f"(a) E(k) of eq. (23) as published: forward window over samples k .. k+w, w = {s.w}",
        fontsize=10,
    )
    top.set_xlabel("time $t_k$ (s)")
    top.legend(loc="upper left", fontsize=8.5, ncol=2)

    delays = [c["delay_s"] for c in result.cases if c["delay_s"] is not None]
    span = max(delays) if delays else 30.0
    left, right = onset - max(15.0, 0.4 * span), onset + max(30.0, 1.5 * span)
    monitor_t = t + s.d * s.dt
    for index, case in _drawing_order(result.cases):
        name = _case_name(case)
        curve = result.curves[name]["trailing"]
        colour = _colour(name, index)
        label = _case_label(case, s.drift_slope)
        if case["detected_s"] is not None:
            label += f": detected at +{case['delay_s']:.1f} s"
        elif case["sensor"] is not None:
            label += ": not detected"
        width = 1.6 if case["sensor"] is None else 1.2
        bottom.plot(monitor_t, curve, color=colour, linewidth=width, label=label)
        if case["detected_s"] is not None:
            k = int(np.argmin(np.abs(monitor_t - case["detected_s"])))
            bottom.plot(case["detected_s"], curve[k], "o", color=colour, markersize=7, markeredgecolor="k")
    bottom.set_xlim(left, right)
    visible = (monitor_t >= left) & (monitor_t <= right)
    values = np.concatenate([result.curves[_case_name(c)]["trailing"][visible] for c in result.cases])
    values = values[np.isfinite(values)]
    if values.size:
        bottom.set_ylim(0.7 * min(values.min(), threshold), 1.6 * max(values.max(), threshold))
    bottom.set_title(
        "(b) Detection: causal window over samples k-w .. k, plotted when the monitor knows it "
        f"($t_k + d\\,T_s$); threshold {threshold:.3g}",
        fontsize=10,
    )
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="upper left", fontsize=8.5)
    return fig


def figure_threshold(result: Seed1Result) -> Any:
    """Per-flight maxima of the causal E(k) on every healthy flight against the threshold."""
    threshold = result.threshold
    groups = [
        ("calibration flights", result.calibration["maxima"], "#1f77b4", "o"),
        ("held-out flights", result.calibration["heldout_maxima"], "#2ca02c", "s"),
        (
            "paper flight,\nvalidation samples",
            [result.false_alarms["paper_validation"]["max_E"]],
            "#4a4a4a",
            "D",
        ),
        (
            "shipped scenario as is\n(transfer check)",
            [f["max_E"] for f in result.transfer["flights"]],
            "#d62728",
            "^",
        ),
    ]
    fig, ax = new_figure(9.0, 3.8)
    rng = np.random.default_rng(0)  # horizontal jitter of the markers only
    labels = []
    for position, (label, values, colour, marker) in enumerate(groups):
        labels.append(label)
        if not values:
            continue
        x = position + rng.uniform(-0.15, 0.15, len(values))
        ax.plot(x, values, marker, color=colour, markersize=5, alpha=0.8, linestyle="none")
    ax.axhline(threshold.value, color="#ff7f0e", linestyle="-.", linewidth=1.4)
    ax.annotate(
        f"threshold {threshold.value:.3g} ({threshold.method}, "
        f"{result.settings.far_per_hour:g} per flight hour)",
        (len(groups) - 0.55, threshold.value),
        textcoords="offset points",
        xytext=(0, 4),
        ha="right",
        va="bottom",
        fontsize=8.5,
        color="#b35900",
    )
    ax.set_xticks(range(len(groups)), labels, fontsize=9)
    ax.set_xlim(-0.5, len(groups) - 0.5)
    ax.set_yscale("log")
    ax.set_ylabel("max of causal $E(k)$ per flight (deg/s)")
    ax.set_title(
        f"Healthy flights: largest windowed residual norm (w = {result.settings.w}) per flight", fontsize=10
    )
    ax.grid(True, which="both", axis="y", alpha=0.25)
    return fig


def _fmt(value: Any, digits: int = 4) -> Any:
    if value is None:
        return None
    if isinstance(value, float):
        return float(f"{value:.{digits}g}")
    return value


def add_seed1_section(result: Seed1Result, report: Any) -> None:
    """Append the study's section (text, Figs. 1-3, threshold figure, tables, settings) to ``report``."""
    s = result.settings
    th = result.threshold
    val = result.validation
    fa = result.false_alarms
    transfer = result.transfer
    inputs = ", ".join(s.inputs)
    outputs = ", ".join(s.outputs)
    report.section(
        f"Paper 1, Section V: rate-gyro drift detection with a transmissibility operator ({s.aircraft})",
        f"The {s.aircraft} (JSBSim) flies level at {s.altitude_ft:g} ft and {s.airspeed_kt:g} kt true "
        f"airspeed for {s.duration_s:g} s (T_s = {s.dt:g} s) with the paper's excitation da = sin(Omega t), "
        "de = sin(Omega t + 45 deg), dr = cos(Omega t) (1 deg, Omega = 30 deg/s). White noise at SNR "
        f"{s.snr:g} ({s.snr_kind}: noise std = clean std / SNR) is added to "
        f"{', '.join(s.inputs + s.outputs)}. "
        f"A noncausal FIR transmissibility ({inputs}) -> {outputs} with r = {s.r}, d = {s.d} is identified "
        f"by least squares (eq. 19) on samples {s.train[0]}-{s.train[1]} and validated on samples "
        f"{s.validate[0]}-{s.validate[1]}. A drift of {s.drift_slope:g} deg/s^2 from t = {s.onset_s:g} s is "
        f"then added to the logged {', '.join(s.drift_sensors)} in turn (a sensor fault applied after the "
        "flight, so one healthy flight serves all cases).",
    )
    report.figure(
        "seed1_fig1_markov",
        figure_markov(result),
        f"Fig. 1 (paper Fig. 1): identified Markov parameters H_j, j = -{s.d}..{s.r}, of the "
        f"transmissibility from each pseudo-input ({inputs}) to {outputs}.",
    )
    report.figure(
        "seed1_fig2_prediction",
        figure_prediction(result),
        f"Fig. 2 (paper Fig. 2): measured {outputs} and its one-step prediction on validation data for "
        f"t in [{s.prediction_window_s[0]:g}, {s.prediction_window_s[1]:g}] s, healthy sensors.",
    )
    ratio = val["ratio_to_noise_only"][0]
    report.paragraph(
        f"Validation residual std {val['residual_std'][0]:.4g} deg/s against {val['noise_only_std'][0]:.4g} "
        f"deg/s that the sensor noise alone produces through the identified model "
        f"(sqrt(sigma_r^2 + sum_j H_j diag(sigma_in^2) H_j^T), ratio {ratio:.3f}); the remainder is model "
        f"error: the model applied to the noise-free signals leaves {val['model_error_std'][0]:.3g} deg/s "
        f"(std), and sqrt(noise^2 + model^2) = "
        f"{np.hypot(val['noise_only_std'][0], val['model_error_std'][0]):.4g} deg/s."
    )
    report.table(
        ["quantity", "value (deg/s)"],
        [
            ["validation residual std", _fmt(val["residual_std"][0])],
            ["training residual std", _fmt(val["training_residual_std"][0])],
            ["noise-only residual std (analytic)", _fmt(val["noise_only_std"][0])],
            ["model error std (noise-free signals)", _fmt(val["model_error_std"][0])],
            ["ratio validation / noise-only", _fmt(ratio)],
            *[[f"noise std on {name}", _fmt(value)] for name, value in val["noise_std"].items()],
        ],
        caption="Validation of the identified transmissibility",
    )
    report.figure(
        "seed1_fig3_windowed_norm",
        figure_windowed_norm(result),
        f"Fig. 3 (paper Fig. 3): (a) E(k) of eq. (23) with w = {s.w} as published, a FORWARD window over "
        "samples k..k+w, which therefore rises up to w samples before the fault; (b) the causal (trailing) "
        "window over k-w..k that an online monitor sees, plotted at the time it becomes available "
        f"(t_k + d T_s: the residual needs {s.d} future pseudo-input samples). Detection times are read "
        f"from (b) against the threshold {th.value:.4g} (dash-dotted); the fault onset at {s.onset_s:g} s "
        "is dashed.",
    )
    rows = []
    for case in result.cases:
        rows.append(
            [
                "healthy" if case["sensor"] is None else f"drift on {case['sensor']}",
                case["onset_s"],
                case["detected_s"],
                case["delay_s"],
                case["false_alarms_before_onset"],
                _fmt(case["monitored_hours_before_onset"], 3),
            ]
        )
    report.table(
        [
            "case",
            "onset (s)",
            "detected (s)",
            "delay (s)",
            "false alarms before onset",
            "monitored flight hours (before onset)",
        ],
        rows,
        caption="Detection with the causal E(k) (alarm time = when the online monitor can raise it)",
    )
    drifts = [c for c in result.cases if c["sensor"] is not None]
    if drifts:
        slowest = max(drifts, key=lambda c: math.inf if c["delay_s"] is None else c["delay_s"])
        gains = ", ".join(f"{c['sensor']}: {abs(c['residual_gain']):.3g}" for c in drifts)
        report.paragraph(
            f"A slow drift on a sensor enters the residual through the model's DC gain (sum of H_j; 1 for "
            f"the pseudo-output): |gain| {gains}. The drift on {slowest['sensor']} is the slowest to detect "
            + (
                f"({slowest['delay_s']:.1f} s)"
                if slowest["delay_s"] is not None
                else "(not detected within the flight)"
            )
            + ". Training data holding one sinusoid do not identify the DC gain, so this sensitivity is "
            "a property of this identification, not of the aircraft."
        )
    report.paragraph(f"Threshold {th.value:.4g} deg/s: {result.threshold_how()}")
    times = np.asarray(result.calibration["max_time_s"])
    start = (s.monitor_from + s.w + s.d) * s.dt
    early = int(np.count_nonzero(times <= start + 30.0))
    report.paragraph(
        f"{early} of {times.size} calibration flights reach their largest E(k) within the first 30 s of "
        f"monitoring (t <= {start + 30.0:g} s; median time of the maxima {np.median(times):.0f} s): the "
        "start-up transient after the random pre-manoeuvre (the paper flight has none, and the model was "
        "identified on the steady sinusoidal response only) sets the threshold. The held-out flights and "
        "the paper flight's validation part "
        "count false alarms against it."
    )
    report.table(
        ["healthy data", "flights", "flight hours", "false alarms", "per flight hour"],
        [
            [
                "held-out flights (not used for the threshold)",
                fa["heldout"]["flights"],
                _fmt(fa["heldout"]["hours"], 3),
                fa["heldout"]["alarms"],
                _fmt(fa["heldout"]["per_hour"], 3),
            ],
            [
                f"paper flight, validation samples {s.validate[0]}-{s.validate[1]}",
                1,
                _fmt(fa["paper_validation"]["hours"], 3),
                fa["paper_validation"]["alarms"],
                _fmt(fa["paper_validation"]["per_hour"], 3),
            ],
            [
                "calibration flights (in-sample)",
                fa["calibration"]["flights"],
                _fmt(fa["calibration"]["hours"], 3),
                fa["calibration"]["alarms"],
                _fmt(fa["calibration"]["per_hour"], 3),
            ],
        ],
        caption="False alarms with the calibrated threshold",
    )
    excitation = result.excitation
    if excitation:
        report.paragraph(
            f"Excitation check of the training span ({', '.join(excitation['names'])}, "
            f"aerofdi.check_excitation): 90 % of the pseudo-input power lies in {excitation['lines_90']} "
            f"frequency bin(s) of {excitation['resolution_hz']:.3g} Hz ({excitation['frequency_groups']} "
            f"peak(s)), {excitation['independent_directions']} independent excitation direction(s)"
            + (
                f", normal equations' condition number {excitation['condition_number']:.3g}. "
                if excitation.get("condition_number") is not None
                else ". "
            )
            + (
                " ".join(text[:1].upper() + text[1:].rstrip(".") + "." for text in excitation["warnings"])
                or "No warning."
            )
            + " Models that hold on other manoeuvres: aerofdi fit --inputs auto on a broadband flight "
            "(docs/transmissibility-models.md).",
            note=bool(excitation["warnings"]),
        )
    if transfer["flights"]:
        report.paragraph(
            f"Transfer check: on {len(transfer['flights'])} flights of the shipped {transfer['scenario']} "
            "scenario as it is (each surface's phase jittered by up to "
            f"+/-{transfer['phase_jitter_deg']:g} deg and its amplitude by up to "
            f"+/-{100 * transfer['amplitude_jitter']:g} % independently, "
            f"turbulence {transfer['turbulence']}) "
            "the paper's model leaves a residual std of "
            f"{transfer['median_residual_std']:.3g} deg/s (median) instead of "
            f"{val['residual_std'][0]:.3g} deg/s, and {transfer['flights_with_alarm']} of "
            f"{len(transfer['flights'])} flights ({transfer['hours']:.3g} flight hours) alarm. A model "
            "identified from one sinusoid with fixed ratios between the surfaces knows the transmissibility "
            "along that one input direction at one frequency only, and gusts enter at other locations "
            "(paper 1, Section VI assumes the excitation location does not change); hence the threshold "
            "above is calibrated on flights that keep the excitation's shape.",
            note=True,
        )
        report.table(
            ["seed", "residual std (deg/s)", "max E", "max E / threshold", "alarms", "flight hours"],
            [
                [
                    f["seed"],
                    _fmt(f["residual_std"]),
                    _fmt(f["max_E"]),
                    _fmt(f["max_E_over_threshold"]),
                    f["alarms"],
                    _fmt(f["hours"], 3),
                ]
                for f in transfer["flights"]
            ],
            caption="Transfer check: the paper model on flights it was not identified for",
        )
    report.figure(
        "seed1_fig4_threshold",
        figure_threshold(result),
        "Largest causal E(k) of every healthy flight: calibration flights (threshold fitted on these), "
        "held-out flights, the paper flight's validation part and the shipped-scenario flights of the "
        "transfer check.",
    )
    report.subsection("Settings")
    report.settings(result.summary()["settings"])
