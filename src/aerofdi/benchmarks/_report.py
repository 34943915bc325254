"""The detection benchmark's scenario block, markdown table and plot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["calibration_entry", "markdown", "plot", "scenario_block"]

_TARGET_SENSORS = ("p", "q", "r")
_SCOPES = {
    "turbulence": "every setting of the same turbulence level (whatever the manoeuvre)",
    "pooled": "every setting together (one set of thresholds for every condition)",
    "per_setting": "each setting",
}


def calibration_entry(
    key: tuple[str, str], thresholds: dict[str, Any], variants: list[Any]
) -> dict[str, Any]:
    """Thresholds of one setting (JSON-ready): paper 1's and every aerofdi monitor's per residual."""
    paper1 = thresholds["paper1"]
    entry: dict[str, Any] = {
        "excitation": key[0],
        "turbulence": key[1],
        "paper1": {
            "threshold": paper1.value,
            "gumbel_loc": paper1.parameters.get("loc"),
            "gumbel_scale": paper1.parameters.get("scale"),
            "calibration_max": paper1.parameters.get("observed_max"),
            "flights": paper1.segments,
        },
    }
    for method in variants:
        entry[method.name] = {
            name: {"threshold": th.value, "calibration_max": th.parameters.get("observed_max")}
            for name, th in zip(method.monitor.bank.names, thresholds[method.name], strict=True)
        }
    return entry


def patterns_entry(
    keys: list[tuple[str, str]], patterns: dict[int, Any], aerofdi: Any
) -> list[dict[str, Any]]:
    """Learned fault patterns per setting: sensor -> [[fired residuals], count] (JSON-ready)."""
    names = aerofdi.monitor.bank.names
    out = []
    for index, (excitation, turbulence) in enumerate(keys):
        table = {
            sensor: sorted(
                ([[names[i] for i in sorted(fired)], count] for fired, count in counts.items()),
                key=lambda item: -item[1],
            )
            for sensor, counts in patterns[index].items()
        }
        out.append({"excitation": excitation, "turbulence": turbulence, "patterns": table})
    return out


def _method_entry(method: Any, settings: Any) -> dict[str, Any]:
    """How one aerofdi monitor works (JSON-ready)."""
    monitor = method.monitor
    detector = monitor.detector
    names = monitor.bank.names
    if monitor.isolation == "hypotheses":
        isolation = (
            f"alarm = first residual above its threshold; fired set = residuals above {monitor.level:g} x "
            f"threshold within {monitor.hold_s:g} s; then every sensor that all fired residuals read is "
            "a fault hypothesis (a spike, a bias, a drift and a scale/stuck part from the onset the "
            "alarming residual's own step/ramp/impulse GLR locates); each hypothesis' exact signatures on "
            "every residual it reaches (injected, recomputed, whitened) explain part of the whitened "
            "residuals (GLR); the best is named when its likelihood ratio to the runner-up is at least "
            f"{monitor.decision_ratio:g}, else undetermined"
        )
    else:
        isolation = (
            "the sensor whose learned fault patterns explain the fired set 5 times better than any other"
        )
    return {
        "bank": monitor.bank.describe(),
        "isolable_groups": {k: list(v) for k, v in monitor.bank.isolable_groups().items()},
        "statistic": "per residual: 30-s running mean removed, a leaky integrator where it whitens best "
        "(differences of noisy readings), AR prewhitening (Yule-Walker on the training flights' residuals), "
        f"step and ramp matched filters over windows {list(monitor.windows)} samples (a GNSS residual at "
        "its own rate, its statistic held from each fix's delivery row), max |z|",
        "detector": None if detector is None else detector.describe(),
        "threshold": f"per residual, Gumbel law of per-flight maxima at {settings.far_per_hour:g}/"
        f"{len(names)} false alarms per flight hour (union bound: the bank's rate is at most the target), "
        "from the calibration flights of " + _SCOPES[settings.aerofdi_thresholds],
        "isolation": isolation,
        "alarm_time": f"t_k + {monitor.latency} dt",
    }


def scenario_block(
    settings: Any,
    noise: Any,
    scales: dict[str, Any],
    paper1: Any,
    variants: list[Any],
    calibration: list[dict[str, Any]],
    timings: dict[str, float],
) -> dict[str, Any]:
    """The ``scenario`` part of ``detection.json``: everything needed to read and rerun the figures."""
    from aerofdi._version import package_version

    levels = ", ".join(sorted({entry["turbulence"] for entry in calibration}, key=_TURBULENCE_ORDER.index))
    return {
        "benchmark": "aerofdi bench detection",
        "aerofdi_version": package_version(),
        "aircraft": settings.aircraft,
        "trim": {"altitude_ft": 8000.0, "airspeed_kt": 100.58, "heading_deg": 45.0},
        "duration_s": settings.duration_s,
        "dt": settings.dt,
        "settings": settings.to_dict(),
        "noise": noise.to_dict(),
        "excitation": {
            "paper": "paper 1's sinusoids (da = A sin wt, de = A sin(wt + 45 deg), dr = A cos wt, "
            "w = 30 deg/s), "
            "a common phase shift U(-180, 180) deg and amplitude A = U(0.8, 1.2) deg per flight",
            "varied": "per flight one of: sinusoids at U(20, 40) deg/s with per-surface phases and "
            "amplitudes "
            "U(0.6, 1.4) deg; a multisine in a random band (0.03-0.1 to 0.8-2 Hz, 4-9 lines per surface); "
            "a chirp in a random band (0.02-0.1 to 0.5-1.5 Hz)",
            "every_flight": "own seed: excitation draw, 1-deg random pre-manoeuvre (initial state), "
            f"turbulence realization (JSBSim milspec: {levels}; light = severity 3, 15 kt at 20 ft; "
            "moderate = severity 4, 30 kt at 20 ft), a GNSS receiver (aerofdi.sim.Gnss defaults)",
        },
        "flights": {
            "paper1_training": "paper 1's flight (seed1-healthy), samples 2500-20000",
            "aerofdi_training": f"{settings.training_flights} broadband flights (multisine 0.05-2 Hz / chirp "
            f"0.02-1.5 Hz, at every turbulence level: {levels})",
            "calibration_per_setting": settings.calibration_flights,
            "heldout_per_setting": settings.heldout_flights,
            "fault_bases": f"the first {settings.runs} held-out flights of each setting "
            "(own noise and onset per run)",
        },
        "faults": {
            "applied": "after the flight, to the noisy reading of one sensor (aerofdi.faults)",
            "onset_s": f"uniform in {list(settings.onset_range_s)} per run",
            "detection_horizon_s": settings.horizon_s,
            "magnitudes": "bias 3 and 10 noise stds; drift 0.05 and 0.02 (deg/s^2 for p q r, deg/s for "
            "angles); "
            "stuck at the onset reading; scale 1.2 and 0.8 about zero; saturation at 1.0 and 0.5 x the "
            "sensor's clean std about its trim value; rate saturation 2.0 and 0.5 x std per s; deadzone "
            "0.2 and 0.5 x std about trim; jam at 0",
            "sensor_scales": {
                name: {"clean_std": s.amplitude, "trim": s.center, "noise_std": s.noise}
                for name, s in scales.items()
            },
        },
        "methods": {
            "paper1": {
                "residual": "r - T(p, q, beta), noncausal FIR r = d = 50 (paper 1 eq. 22), least squares",
                "statistic": "trailing E(k) of eq. (23), w = 1000, from sample 2500",
                "threshold": f"Gumbel law of per-flight maxima, {settings.far_per_hour:g} false alarms per "
                "flight hour, per setting",
                "alarm_time": "t_k + d dt",
                "isolation": "none (isolated_correct and isolated_wrong are null)",
            },
            **{method.name: _method_entry(method, settings) for method in variants},
        },
        "calibration": calibration,
        "healthy_flight_hours": "full 500-s flights (monitoring from 25 s; aerofdi's statistic from 40 s)",
        "isolated_correct": "fraction of all runs naming the faulty sensor (undetected runs count as not "
        "isolated)",
        "isolated_wrong": "fraction of all runs naming another sensor (undetermined is not wrong)",
        "runtime_s": {key: round(value, 1) for key, value in timings.items()},
    }


_TURBULENCE_ORDER = ["none", "light", "moderate", "severe"]


def _fmt(value: Any, digits: int = 2) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _aerofdi_names(methods: dict[str, Any]) -> list[str]:
    return [name for name in methods if name != "paper1"]


def markdown(result: dict[str, Any]) -> str:
    """The benchmark as markdown: false alarms, the issues' targets, wrong names, every case."""
    scenario = result["scenario"]
    methods = result["methods"]
    variants = _aerofdi_names(methods)
    pooled = {
        "turbulence": "per turbulence level, all manoeuvres together",
        "pooled": "all settings together",
        "per_setting": "per setting",
    }[scenario["settings"]["aerofdi_thresholds"]]
    signals = scenario["noise"].get("signals", [])
    noisy = "every sensor" if len(signals) >= 16 else ", ".join(signals) + " only"
    receiver = scenario["noise"].get("gnss")
    gnss = ""
    if receiver is not None:
        carried = (
            f"a GNSS receiver ({receiver['rate_hz']:g} Hz, {receiver['latency_s']:g} s latency, "
            f"{receiver['velocity_std_mps']:g} m/s horizontal and {receiver['vertical_velocity_std_mps']:g} "
            "m/s vertical velocity noise)"
        )
        if scenario["noise"].get("redundant_gyros"):
            gnss = (
                f" Every flight carries {carried} and a second rate-gyro triad (`p_2 q_2 r_2`: the primary's "
                "noise level, independent draws). `aerofdi` uses both, `aerofdi-no-gnss` the second triad "
                "without the receiver, `aerofdi-single-gyros` the receiver without the second triad (its "
                "tables leave out the faults of the triad it does not read)."
            )
        else:
            gnss = f" Every flight carries {carried}; `aerofdi` uses it, `aerofdi-no-gnss` does not."
    lines = [
        "# Monte Carlo detection benchmark (issues 7 and 16)",
        "",
        f"Generated by `aerofdi bench detection` (aerofdi {scenario['aerofdi_version']}); "
        f"{scenario['runtime_s'].get('total_s', 0):.0f} s on this machine "
        f"(flights {scenario['runtime_s'].get('flights_s', 0):.0f} s, Monte Carlo "
        f"{scenario['runtime_s'].get('monte_carlo_s', 0):.0f} s).",
        "",
        f"JSBSim {scenario['aircraft']} at paper 1's condition, {scenario['duration_s']:g}-s flights at "
        f"{1 / scenario['dt']:g} Hz. Noise: {scenario['noise']['kind']}, SNR {scenario['noise']['snr']:g} "
        f"(std kind) relative to {scenario['noise']['relative_to']}, on {noisy}.{gnss} Thresholds from "
        f"{scenario['flights']['calibration_per_setting']} calibration flights per setting (paper1: per "
        f"setting; aerofdi: {pooled}); false alarms on "
        f"{scenario['flights']['heldout_per_setting']} other flights per setting; fault runs on "
        f"{scenario['flights']['fault_bases']}. Detection within "
        f"{scenario['faults']['detection_horizon_s']:g} s "
        "of the onset; isolated = fraction of all runs in which the named sensor is the faulty one, wrong = "
        "fraction of all runs naming another sensor (undetermined is neither).",
        "",
        "## False alarms",
        "",
        "| method | excitation | turbulence | flight hours | false alarms |",
        "|---|---|---|---:|---:|",
    ]
    for name, method in methods.items():
        for entry in method["by_setting"]:
            lines.append(
                f"| {name} | {entry['excitation']} | {entry['turbulence']} | "
                f"{entry['healthy_flight_hours']:.2f} | {entry['false_alarms']} |"
            )
        lines.append(
            f"| **{name}** | all | all | {method['healthy_flight_hours']:.2f} | {method['false_alarms']} "
            f"({_fmt(method['false_alarms_per_hour'], 3)}/h) |"
        )
    index = {
        (m, c["fault"], c["sensor"], c["magnitude"], c["excitation"], c["turbulence"]): c
        for m, method in methods.items()
        for c in method["cases"]
    }
    settings = [(s["excitation"], s["turbulence"]) for s in methods[variants[0]]["by_setting"]]
    lines += [
        "",
        "## Drift 0.05 deg/s^2 on the rate gyros (the issues' targets)",
        "",
        "Median / p95 delay (s), detected, isolated and wrong fractions per gyro p / q / r.",
        "",
        "| excitation | turbulence | method | median (s) | p95 (s) | detected | isolated | wrong |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def triple(cases: list[Any], key: str, digits: int = 2) -> str:
        return " / ".join(_fmt(None if c is None else c[key], digits) for c in cases)

    for excitation, turbulence in settings:
        for name in ("paper1", *variants):
            cases = [index.get((name, "drift", s, 0.05, excitation, turbulence)) for s in _TARGET_SENSORS]
            if all(c is None for c in cases):
                continue
            lines.append(
                f"| {excitation} | {turbulence} | {name} | {triple(cases, 'delay_median_s')} | "
                f"{triple(cases, 'delay_p95_s')} | {triple(cases, 'detected')} | "
                f"{triple(cases, 'isolated_correct')} | {triple(cases, 'isolated_wrong')} |"
            )
    lines += [
        "",
        "## Wrong names per setting (every fault case)",
        "",
        "| method | excitation | turbulence | runs | detected | named correctly | undetermined "
        "| named wrongly |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for name in variants:
        for excitation, turbulence in settings:
            cases = [
                c
                for c in methods[name]["cases"]
                if c["excitation"] == excitation and c["turbulence"] == turbulence
            ]
            runs = sum(c["runs"] for c in cases)
            detected = sum(round((c["detected"] or 0) * c["runs"]) for c in cases)
            correct = sum(round((c["isolated_correct"] or 0) * c["runs"]) for c in cases)
            wrong = sum(round((c["isolated_wrong"] or 0) * c["runs"]) for c in cases)
            share = f"{wrong} ({100 * wrong / runs:.2f} %)" if runs else "–"
            lines.append(
                f"| {name} | {excitation} | {turbulence} | {runs} | {detected} | {correct} | "
                f"{detected - correct - wrong} | {share} |"
            )
    header = " | ".join(f"{name} | {name} iso / wrong" for name in variants)
    lines += [
        "",
        "## Every case",
        "",
        "Cells: detected fraction, median delay (s); aerofdi also the isolated and wrong fractions.",
        "",
        f"| fault | sensor | magnitude | excitation | turbulence | runs | paper1 | {header} |",
        "|---|---|---:|---|---|---:|---:|" + "---:|---:|" * len(variants),
    ]
    for case in methods[variants[0]]["cases"]:
        key = (case["fault"], case["sensor"], case["magnitude"], case["excitation"], case["turbulence"])
        p = index.get(("paper1", *key))
        paper_cell = "–" if p is None else f"{_fmt(p['detected'])}, {_fmt(p['delay_median_s'], 1)}"
        cells = []
        for name in variants:
            c = index.get((name, *key))
            if c is None:
                cells += ["–", "–"]
                continue
            cells += [
                f"{_fmt(c['detected'])}, {_fmt(c['delay_median_s'], 1)}",
                f"{_fmt(c['isolated_correct'])} / {_fmt(c['isolated_wrong'])}",
            ]
        lines.append(
            f"| {case['fault']} | {case['sensor']} | {_fmt(case['magnitude'], 3)} | {case['excitation']} | "
            f"{case['turbulence']} | {case['runs']} | {paper_cell} | {' | '.join(cells)} |"
        )
    decisions = scenario.get("other_decisions", {})
    for name in variants:
        lines += [
            "",
            f"## What {name} named when it was not the faulty sensor",
            "",
            "Detected runs only, summed over kinds, magnitudes and settings.",
            "",
            "| faulty sensor | detected runs | named correctly | named otherwise |",
            "|---|---:|---:|---|",
        ]
        for sensor in dict.fromkeys(c["sensor"] for c in methods[name]["cases"]):
            cases = [c for c in methods[name]["cases"] if c["sensor"] == sensor]
            detected = sum(round((c["detected"] or 0) * c["runs"]) for c in cases)
            correct = sum(round((c["isolated_correct"] or 0) * c["runs"]) for c in cases)
            named: dict[str, int] = {}
            for entry in decisions.get(name, []):
                if entry["sensor"] == sensor:
                    for other, count in entry["named"].items():
                        named[other] = named.get(other, 0) + count
            other = ", ".join(f"{n} {count}" for n, count in sorted(named.items(), key=lambda x: -x[1]))
            lines.append(f"| {sensor} | {detected} | {correct} | {other or '–'} |")
    lines += ["", "## Thresholds", ""]
    for entry in scenario["calibration"]:
        parts = [
            f"paper1 E(k) > {entry['paper1']['threshold']:.3g} (largest calibration maximum "
            f"{entry['paper1']['calibration_max']:.3g})"
        ]
        for name in variants:
            if name in entry:
                values = ", ".join(f"{k} {v['threshold']:.2f}" for k, v in entry[name].items())
                parts.append(f"{name} (whitened units) {values}")
        lines.append(f"- {entry['excitation']} / {entry['turbulence']}: " + "; ".join(parts))
    lines.append("")
    return "\n".join(lines)


def plot(result: dict[str, Any], path: Path) -> None:
    """Two panels: drift delays on p, q, r per setting and method; detected fraction per fault kind."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from aerofdi.data.atomic import atomic_save_figure

    methods = result["methods"]
    names = ["paper1", *_aerofdi_names(methods)]
    settings = [(s["excitation"], s["turbulence"]) for s in methods[names[-1]]["by_setting"]]
    figure, (left, right) = plt.subplots(1, 2, figsize=(14, 4.8))
    width = 0.8 / (len(names) * len(_TARGET_SENSORS))
    palette = ["#b0b0b0", "#1f77b4", "#ff7f0e", "#2ca02c"]
    colors = {name: palette[i % len(palette)] for i, name in enumerate(names)}
    hatches = {"p": "", "q": "//", "r": ".."}
    for m_index, name in enumerate(names):
        cases = {
            (c["sensor"], c["excitation"], c["turbulence"]): c
            for c in methods[name]["cases"]
            if c["fault"] == "drift" and c["magnitude"] == 0.05
        }
        for s_index, sensor in enumerate(_TARGET_SENSORS):
            x = (
                np.arange(len(settings))
                + (m_index * len(_TARGET_SENSORS) + s_index) * width
                - 0.4
                + width / 2
            )
            median = []
            upper = []
            for key in settings:
                case = cases.get((sensor, *key))
                value = None if case is None else case["delay_median_s"]
                p95 = None if case is None else case["delay_p95_s"]
                median.append(np.nan if value is None else value)
                upper.append(0.0 if value is None or p95 is None else p95 - value)
            for xi, value in zip(x, median, strict=True):
                if np.isnan(value):
                    left.text(xi, 0.6, "not detected", rotation=90, ha="center", va="bottom", fontsize=5)
            left.bar(
                x,
                median,
                width,
                yerr=[np.zeros(len(x)), upper],
                color=colors[name],
                hatch=hatches[sensor],
                edgecolor="black",
                linewidth=0.5,
                capsize=2,
                label=f"{name} {sensor}",
            )
    left.set_xticks(np.arange(len(settings)), [f"{e}\n{t}" for e, t in settings])
    left.set_ylabel("delay (s): median, bar to p95")
    left.set_yscale("log")
    left.set_ylim(0.5, 60.0)
    left.set_title("drift 0.05 deg/s$^2$ on p, q, r")
    left.legend(fontsize=6, ncol=3)
    kinds = sorted({c["fault"] for c in methods[names[-1]]["cases"]})
    # the sensors every method was run on (a configuration without the second gyro triad has no p_2)
    common = set.intersection(*({c["sensor"] for c in methods[name]["cases"]} for name in names))
    bar = 0.8 / len(names)
    for m_index, name in enumerate(names):
        rates = []
        for kind in kinds:
            values = [
                c["detected"]
                for c in methods[name]["cases"]
                if c["fault"] == kind and c["detected"] is not None and c["sensor"] in common
            ]
            rates.append(float(np.mean(values)) if values else np.nan)
        right.bar(
            np.arange(len(kinds)) + (m_index - (len(names) - 1) / 2) * bar,
            rates,
            bar,
            color=colors[name],
            label=name,
            edgecolor="black",
            linewidth=0.5,
        )
    right.set_xticks(np.arange(len(kinds)), kinds, rotation=30, ha="right")
    right.set_ylim(0, 1.05)
    right.set_ylabel("detected fraction")
    right.set_title("every fault kind (mean over the common sensors, magnitudes, settings)", fontsize=10)
    right.legend(fontsize=8)
    figure.tight_layout()
    atomic_save_figure(figure, path)
    plt.close(figure)
