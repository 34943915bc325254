"""The diagnosis benchmark's scenario block, targets, markdown table and plot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["markdown", "plot", "scenario_block", "targets"]

_TARGET_RIGHT, _TARGET_TIME_S, _TARGET_WRONG, _TARGET_FALSE_100H, _AIM_TURBULENCE = 0.95, 2.0, 0.01, 1.0, 0.8


def scenario_block(
    settings: Any,
    cases: list[Any],
    flights: list[Any],
    trims: dict[str, Any],
    noise_std: dict[str, dict[str, float]],
    timings: dict[str, float],
) -> dict[str, Any]:
    """Everything needed to read and rerun the figures."""
    from aerofdi._version import package_version
    from aerofdi.benchmarks.diagnosis import SCHEDULE_FACTORS, SCHEDULE_SETTINGS, VARIANTS
    from aerofdi.diagnosis.robust import RobustSettings

    fault_flights = sum(1 for f in flights if f.role == "fault")
    healthy_flights = sum(1 for f in flights if f.role == "healthy")
    return {
        "benchmark": "aerofdi bench diagnosis",
        "aerofdi_version": package_version(),
        "aircraft": trims,
        "model": "aerofdi.sim.linearize at the trim point, outputs u v w p q r, inputs da de dr (deg), "
        f"zero-order hold at {settings.dt:g} s (paper2); aerofdi: an airspeed schedule of such models "
        f"with the throttle as a fourth input, at {', '.join(f'{f:g}' for f in SCHEDULE_FACTORS)} x the "
        "trim airspeed (aircraft.schedule_airspeeds_kt; the ones JSBSim cannot trim are skipped)",
        "settings": settings.to_dict(),
        "flights": {
            "fault": fault_flights,
            "healthy": healthy_flights,
            "fault_duration_s": settings.duration_s,
            "healthy_duration_s": settings.healthy_duration_s,
            "every_flight": "own seed: 1-deg random pre-manoeuvre, excitation draw, turbulence realization; "
            "faults in the loop (aerofdi.sim.chain)",
        },
        "excitation": {
            "paper": "paper 2's manoeuvre: sinusoidal aileron, sawtooth elevator and rudder, periods 10, 8, "
            "6 s; "
            "per flight phases U(-180, 180) deg and amplitude U(0.8, 1.2) deg",
            "varied": "per flight one of: sinusoids at U(20, 40) deg/s, a multisine (random band 0.03-0.1 to "
            "0.8-2 Hz), a chirp (0.02-0.1 to 0.5-1.5 Hz); per-surface amplitudes U(0.6, 1.4) deg",
        },
        "noise": {
            "snr50": "white Gaussian noise on every measured signal after the flight, std = clean std on "
            "the "
            f"aircraft's reference flight / {settings.snr:g}; commands and linkage sensors noise-free",
            "std": {a: {k: float(f"{v:.4g}") for k, v in s.items()} for a, s in noise_std.items()},
        },
        "turbulence": {"light": "JSBSim milspec, severity 3"},
        "faults": {
            "onset_s": f"uniform in {list(settings.onset_range_s)} per run (double faults: the second "
            "one stagger_s later)",
            "cases": len(cases),
            "magnitudes": "saturation: limit about trim (deg); rate_saturation: deg/s; scale: gain about "
            "trim; "
            "bias: deg; drift: deg/s; loss_of_effectiveness: remaining effectiveness of the total "
            "deflection; stuck: frozen where it is at onset",
        },
        "measures": {
            "onset": "when the fault first acts: its element departs by more than 0.01 deg from where the "
            "healthy chain puts it (linkage from command, surface from linkage, sensor from linkage); an "
            "intermittent fault (rate limit, saturation, scale about trim) acts once the manoeuvre "
            "reaches it",
            "right_fraction": "mean over runs of the fraction of post-onset time with the expected Table 3 "
            "case on the faulty surface(s)",
            "time_to_verdict_median_s": "median over runs of the time from onset to the first sample with "
            "the expected case (double faults: on both surfaces); runs never right count as infinitely late",
            "never_right": "fraction of runs never right",
            "scored_runs": "runs with some scored post-onset time; right_fraction, "
            "time_to_verdict_median_s and never_right are over these",
            "unscored": "fraction of runs whose aircraft left the envelope (below) before the fault's "
            "onset: nothing after the fault is scored, so they say nothing about its diagnosis",
            "dormant": "fraction of runs whose faults never act (the manoeuvre never reaches the rate "
            "limit or the saturation): a healthy flight, scored like one on healthy_surface_wrong only",
            "healthy_surface_wrong": "fraction of runs with a fault verdict on a healthy surface at any time",
            "early_verdict": "fraction of runs with a fault verdict on the faulty surface before its onset",
            "scored_fraction": "mean share of post-onset time scored: samples after the aircraft first "
            "leaves bank <= 60 deg, pitch <= 30 deg, altitude >= 100 ft (open loop, no pilot) are not scored",
            "false_verdicts": "healthy flights: starts of a fault verdict on any surface (every flight is "
            "counted once per noise setting)",
        },
        "methods": {
            "aerofdi": {
                "description": "aerofdi.diagnosis.robust (aerofdi diagnose's defaults) with the airspeed "
                "schedule and the throttle known (aerofdi diagnose --system A --system B ... "
                "--known-input thr)",
                "settings": RobustSettings(**SCHEDULE_SETTINGS).to_dict(),
            },
            "paper2": {
                "description": "paper 2 as published: eq. (21) with ERA L_r, r = 20, l = 2 at 100 Hz on the "
                "raw outputs; Table 3 tests on the 0.5-s RMS of each discrepancy, equal while <= 4 x its RMS "
                "over "
                "the first 10 s (floor 0.075 deg); verdict = the case once held 0.5 s",
            },
            **{
                name: {"description": f"aerofdi with {options}"}
                for name, options in VARIANTS.items()
                if name in settings.variants
            },
        },
        "runtime_s": {key: round(value, 1) for key, value in timings.items()},
    }


def targets(result: dict[str, Any]) -> dict[str, Any]:
    """The issue's targets against each method's figures."""
    out = {}
    for name, method in result["methods"].items():
        calm_noisy = [
            s
            for s in method["by_setting"]
            if s["noise"] == "snr50" and s["turbulence"] == "none" and s["right_fraction"] is not None
        ]
        light = [
            s for s in method["by_setting"] if s["turbulence"] == "light" and s["right_fraction"] is not None
        ]
        totals = method["totals"]
        rate = totals["false_verdicts_per_100_hours"]
        out[name] = {
            "snr50_calm_right_fraction_min": min((s["right_fraction"] for s in calm_noisy), default=None),
            "snr50_calm_time_median_max_s": max(
                (
                    np.inf if s["time_to_verdict_median_s"] is None else s["time_to_verdict_median_s"]
                    for s in calm_noisy
                ),
                default=None,
            ),
            "snr50_calm_met": bool(calm_noisy)
            and all(
                s["right_fraction"] >= _TARGET_RIGHT
                and s["time_to_verdict_median_s"] is not None
                and s["time_to_verdict_median_s"] <= _TARGET_TIME_S
                for s in calm_noisy
            ),
            "healthy_surface_wrong": totals["healthy_surface_wrong"],
            "healthy_surface_wrong_met": totals["healthy_surface_wrong"] is not None
            and totals["healthy_surface_wrong"] <= _TARGET_WRONG,
            "false_verdicts_per_100_hours": rate,
            "false_verdicts_met": rate is not None and rate <= _TARGET_FALSE_100H,
            "light_turbulence_right_fraction_min": min((s["right_fraction"] for s in light), default=None),
        }
        if out[name]["snr50_calm_time_median_max_s"] == np.inf:
            out[name]["snr50_calm_time_median_max_s"] = None
    return out


def _fmt(value: Any, digits: int = 2, percent: bool = False) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if percent:
        return f"{100 * value:.{digits}f} %"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def markdown(result: dict[str, Any]) -> str:
    """The benchmark as markdown: the targets, each setting, every case."""
    scenario = result["scenario"]
    methods = result["methods"]
    settings = scenario["settings"]
    aircraft = ", ".join(
        f"{name} ({trim['altitude_ft']:g} ft, {trim['airspeed_kt']:g} kt)"
        for name, trim in scenario["aircraft"].items()
    )
    lines = [
        "# Monte Carlo benchmark of the Table 3 diagnosis (issue 18)",
        "",
        f"Generated by `aerofdi bench diagnosis` (aerofdi {scenario['aerofdi_version']}); "
        f"{scenario['runtime_s'].get('total_s', 0):.0f} s on this machine "
        f"(flights {scenario['runtime_s'].get('flights_s', 0):.0f} s, diagnosis "
        f"{scenario['runtime_s'].get('diagnosis_s', 0):.0f} s).",
        "",
        f"{scenario['flights']['fault']} fault flights of {scenario['flights']['fault_duration_s']:g} s "
        f"({settings['runs']} per case and setting, {scenario['faults']['cases']} cases) and "
        f"{scenario['flights']['healthy']} healthy flights of "
        f"{scenario['flights']['healthy_duration_s']:g} s; "
        f"aircraft {aircraft}. "
        f"Onsets {scenario['faults']['onset_s']}. {scenario['model']}. Noise snr50: "
        f"{scenario['noise']['snr50']}.",
        "",
        "## Targets",
        "",
        "| method | snr50, calm: min right | max median time (s) | met | healthy surface wrong | met | "
        "false verdicts / 100 h | met | light turbulence: min right |",
        "|---|---:|---:|---|---:|---|---:|---|---:|",
    ]
    for name, target in result["targets"].items():
        lines.append(
            f"| {name} | {_fmt(target['snr50_calm_right_fraction_min'], 1, True)} | "
            f"{_fmt(target['snr50_calm_time_median_max_s'])} | {_fmt(target['snr50_calm_met'])} | "
            f"{_fmt(target['healthy_surface_wrong'], 2, True)} | "
            f"{_fmt(target['healthy_surface_wrong_met'])} | "
            f"{_fmt(target['false_verdicts_per_100_hours'], 1)} | {_fmt(target['false_verdicts_met'])} | "
            f"{_fmt(target['light_turbulence_right_fraction_min'], 1, True)} |"
        )
    lines += [
        "",
        "Targets: right case >= 95 % of post-fault time and median time to the right verdict <= 2 s in every "
        "setting with noise snr50 and no turbulence; wrong verdicts on healthy surfaces in <= 1 % of runs; "
        "<= 1 false verdict per 100 healthy flight hours; light turbulence: aim >= 80 % right.",
        "",
        "## By setting",
        "",
        "| method | aircraft | excitation | noise | turbulence | runs | right | median time (s) | "
        "never right | "
        "healthy surface wrong | early | scored | unscored runs | dormant runs | healthy h | "
        "false verdicts |",
        "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, method in methods.items():
        for s in method["by_setting"]:
            lines.append(
                f"| {name} | {s['aircraft']} | {s['excitation']} | {s['noise']} | {s['turbulence']} | "
                f"{s['runs']} | "
                f"{_fmt(s['right_fraction'], 1, True)} | {_fmt(s['time_to_verdict_median_s'])} | "
                f"{_fmt(s['never_right'], 1, True)} | {_fmt(s['healthy_surface_wrong'], 1, True)} | "
                f"{_fmt(s['early_verdict'], 1, True)} | {_fmt(s['scored_fraction'], 0, True)} | "
                f"{_fmt(s['unscored'], 1, True)} | {_fmt(s.get('dormant'), 1, True)} | "
                f"{s['healthy_flight_hours']:.2f} | "
                f"{s['false_verdicts']} |"
            )
        t = method["totals"]
        lines.append(
            f"| **{name}** | all | all | all | all | {t['runs']} | {_fmt(t['right_fraction'], 1, True)} | "
            f"{_fmt(t['time_to_verdict_median_s'])} | {_fmt(t['never_right'], 1, True)} | "
            f"{_fmt(t['healthy_surface_wrong'], 2, True)} | {_fmt(t['early_verdict'], 1, True)} | "
            f"{_fmt(t['scored_fraction'], 0, True)} | {_fmt(t['unscored'], 1, True)} | "
            f"{_fmt(t.get('dormant'), 1, True)} | "
            f"{t['healthy_flight_hours']:.2f} | {t['false_verdicts']} |"
        )
    lines += _component_table(methods)
    lines += ["", "## Cases (aerofdi | paper2: right fraction, median time s, healthy surface wrong)", ""]
    aerofdi = methods.get("aerofdi", {}).get("cases", [])
    paper = methods.get("paper2", {}).get("cases", [])
    lines += [
        "| aircraft | excitation | noise | turb. | surface | component | kind | magnitude | runs | "
        "aerofdi right | "
        "time | wrong | paper2 right | time | wrong |",
        "|---|---|---|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for a, p in zip(aerofdi, paper, strict=False):
        lines.append(
            f"| {a['aircraft']} | {a['excitation']} | {a['noise']} | {a['turbulence']} | {a['surface']} | "
            f"{a['component']} | {a['kind']} | {_fmt(a['magnitude'])} | {a['runs']} | "
            f"{_fmt(a['right_fraction'], 0, True)} | {_fmt(a['time_to_verdict_median_s'])} | "
            f"{_fmt(a['healthy_surface_wrong'], 0, True)} | {_fmt(p['right_fraction'], 0, True)} | "
            f"{_fmt(p['time_to_verdict_median_s'])} | {_fmt(p['healthy_surface_wrong'], 0, True)} |"
        )
    return "\n".join(lines) + "\n"


def _component_table(methods: dict[str, Any]) -> list[str]:
    """Right fraction per component and kind (all aircraft, manoeuvres and magnitudes), per air and noise."""
    settings = sorted({(c["noise"], c["turbulence"]) for m in methods.values() for c in m["cases"]})
    header = " | ".join(f"{name} {noise}/{turbulence}" for noise, turbulence in settings for name in methods)
    lines = [
        "",
        "## By component and kind (right fraction, all aircraft, manoeuvres and magnitudes)",
        "",
        f"| component | kind | {header} |",
        "|---|---|" + "---:|" * (len(settings) * len(methods)),
    ]
    keys = list(dict.fromkeys((c["component"], c["kind"]) for c in next(iter(methods.values()))["cases"]))
    for component, kind in keys:
        cells = []
        for noise, turbulence in settings:
            for method in methods.values():
                chosen = [
                    c
                    for c in method["cases"]
                    if (c["component"], c["kind"], c["noise"], c["turbulence"])
                    == (component, kind, noise, turbulence)
                    and c["right_fraction"] is not None
                ]
                runs = sum(c["scored_runs"] for c in chosen)
                value = sum(c["right_fraction"] * c["scored_runs"] for c in chosen) / runs if runs else None
                cells.append(_fmt(value, 0, True))
        lines.append(f"| {component} | {kind} | " + " | ".join(cells) + " |")
    return lines


def plot(result: dict[str, Any], path: Path) -> None:
    """Right fraction and median time per setting, aerofdi beside paper 2 (and any variants)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from aerofdi.data.atomic import atomic_save_figure

    methods = result["methods"]
    names = list(methods)
    first = methods[names[0]]["by_setting"]
    labels = [f"{s['aircraft']}\n{s['excitation']}\n{s['noise']}\n{s['turbulence']}" for s in first]
    x = np.arange(len(labels))
    width = 0.8 / max(1, len(names))
    fig, axes = plt.subplots(2, 1, figsize=(max(8, 0.7 * len(labels) + 3), 7), sharex=True)
    for index, name in enumerate(names):
        rows = methods[name]["by_setting"]
        right = [np.nan if s["right_fraction"] is None else 100 * s["right_fraction"] for s in rows]
        times = [
            np.nan if s["time_to_verdict_median_s"] is None else s["time_to_verdict_median_s"] for s in rows
        ]
        axes[0].bar(x + (index - (len(names) - 1) / 2) * width, right, width, label=name)
        axes[1].bar(x + (index - (len(names) - 1) / 2) * width, times, width, label=name)
    axes[0].axhline(95, color="k", lw=0.8, ls="--")
    axes[0].set_ylabel("right case, % of post-fault time")
    axes[0].set_ylim(0, 100)
    axes[1].axhline(2, color="k", lw=0.8, ls="--")
    axes[1].set_ylabel("median time to right verdict (s)\n(missing: never right in half the runs)")
    axes[1].set_xticks(x, labels, fontsize=7)
    axes[0].legend(fontsize=8, ncols=min(4, len(names)))
    axes[0].set_title("Table 3 diagnosis in noise and off trim (aerofdi bench diagnosis)", fontsize=10)
    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)
