"""``aerofdi isolate-fit`` and ``aerofdi isolate``: the which-sensor monitor trained on flight files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from aerofdi.cli._common import (
    fail,
    flight_paths,
    is_long_flight,
    make_console,
    number,
    progress_bar,
    read_flight_file,
)


def isolate_fit_command(
    training: list[str] = typer.Argument(
        ...,
        help="Healthy training flights (*.parquet or *.csv with t p q r phi theta psi vt_kt alpha beta ax "
        "ay az, and a GNSS receiver's gnss_vn gnss_ve gnss_vd gnss_t if they carry one): whiteners and "
        "noise levels; quoted globs allowed. Broadband manoeuvres are best.",
    ),
    calibrate: list[str] = typer.Option(
        [],
        "--calibrate",
        help="Other healthy flights for the thresholds (at least 5; about 40 of 500 s for a trusted 0.01/h). "
        "Repeat the option per flight or give a quoted glob: --calibrate 'cal-*.parquet'.",
    ),
    far: float = typer.Option(0.01, "--far", help="False alarms per flight hour of the whole monitor."),
    calm: list[str] = typer.Option(
        [],
        "--calm",
        help="Calm-air flights for the force-equation constants (default: the training flights; "
        "repeatable, quoted globs allowed).",
    ),
    output: Path = typer.Option(..., "-o", "--output", help="Monitor file to write (JSON)."),
    gnss: bool | None = typer.Option(
        None,
        "--gnss/--no-gnss",
        help="Add the GNSS-velocity residuals (default: when every training and calibration flight has "
        "the receiver's columns).",
    ),
    redundant_gyros: bool | None = typer.Option(
        None,
        "--redundant-gyros/--single-gyros",
        help="Compare each rate gyro with its redundant twin (p_2 q_2 r_2; default: when every training "
        "and calibration flight has those columns).",
    ),
) -> None:
    """Train the isolation monitor (which sensor failed) on healthy flights and save it.

    Fits the bank of kinematic and force-equation residuals (GNSS-velocity ones with a receiver, gyro
    pairs with a second rate-gyro triad),
    their whiteners and matched filters, and one Gumbel threshold per residual from the calibration
    flights (the rate split over the residuals); the faulty sensor is named by fault hypotheses
    (docs/isolation.md).
    """
    import warnings

    from rich.markup import escape

    from aerofdi.errors import AerofdiError, AerofdiWarning, ConfigurationError
    from aerofdi.monitoring.isolation_monitor import IsolationMonitor

    console = make_console(stderr=True)
    try:
        train = flight_paths(training, "training flights")
        calibration_paths = flight_paths(calibrate, "calibrate")
        calm_paths = flight_paths(calm, "calm")
        training_set = {path.resolve() for path in train}
        for path in calibration_paths:
            if path.resolve() in training_set:
                raise ConfigurationError(
                    f"calibrate: {str(path)!r} is also a training flight; thresholds need flights the "
                    "monitor was not trained on"
                )
        with progress_bar(console) as progress, warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", AerofdiWarning)
            everything = [*train, *calibration_paths, *calm_paths]
            task = progress.add_task("reading flights", total=max(1, len(everything)))
            records: dict[Path, Any] = {}
            for path in everything:
                if path not in records:
                    records[path] = read_flight_file(path)
                progress.advance(task)

            def update(message: str, fraction: float) -> None:
                progress.update(task, description=message, completed=fraction, total=1.0)

            from aerofdi.data.conventions import REDUNDANT_GYROS
            from aerofdi.monitoring.bank import DEFAULT_BANK, DUAL_GYRO_RESIDUALS, GNSS_BANK

            fitted = [records[path] for path in (*train, *calibration_paths)]
            use_gnss = gnss
            if use_gnss is None:
                use_gnss = all(
                    {"gnss_vn", "gnss_ve", "gnss_vd", "gnss_t"} <= set(record.columns) for record in fitted
                )
            use_twins = redundant_gyros
            if use_twins is None:
                use_twins = all(set(REDUNDANT_GYROS) <= set(record.columns) for record in fitted)
            specs = (*(GNSS_BANK if use_gnss else DEFAULT_BANK), *(DUAL_GYRO_RESIDUALS if use_twins else ()))
            monitor = IsolationMonitor(specs).fit(
                [records[path] for path in train],
                [records[path] for path in calibration_paths],
                far_per_hour=far,
                calm_records=[records[path] for path in calm_paths] or None,
                progress=update,
            )
        monitor.save(output)
    except (AerofdiError, OSError) as exc:
        raise fail(exc) from None
    for warning in caught:
        if issubclass(warning.category, AerofdiWarning):
            console.print(f"[yellow]warning:[/] {escape(str(warning.message))}", highlight=False)
    calibration = monitor.calibration
    factor = calibration.get("rate_uncertainty_factor")
    limits = zip(monitor.names, monitor.thresholds or [], strict=True)
    make_console().print(
        f"wrote [bold]{output}[/]: residuals {', '.join(monitor.names)}; thresholds "
        + ", ".join(f"{name} {th.value:.3g}" for name, th in limits)
        + f" for {far:g} false alarms per flight hour from {calibration['flights']} calibration flights"
        + ("" if factor is None else f" (rate uncertain by a factor {factor:.3g})")
        + f"; noise levels from {monitor.training['flights']} training flights",
        highlight=False,
    )


def isolate_command(
    flight: Path = typer.Argument(..., help="Flight record to check (*.parquet or *.csv)."),
    monitor_path: Path = typer.Option(..., "--monitor", help="Monitor file from 'aerofdi isolate-fit'."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
) -> None:
    """Which sensor failed: per-residual statistics, the first alarm and the isolation decision."""
    from aerofdi.errors import AerofdiError
    from aerofdi.monitoring.isolation_monitor import IsolationMonitor

    try:
        monitor = IsolationMonitor.load(monitor_path)
        with make_console(stderr=True).status(f"checking {flight}"):
            if is_long_flight(flight):  # read in windows, the same report in bounded memory
                from aerofdi.monitoring.chunked import isolate_file

                report = isolate_file(monitor, flight)
            else:
                report = monitor.evaluate(read_flight_file(flight))
    except (AerofdiError, OSError) as exc:
        raise fail(exc) from None
    if as_json:
        typer.echo(json.dumps(report.to_dict(), indent=2, allow_nan=False))
        return
    from rich.table import Table

    table = Table(title=f"Isolation monitor on {flight}")
    for column in ("residual", "threshold", "max statistic", "first alarm s"):
        table.add_column(column, justify="left" if column == "residual" else "right")
    for name, threshold, maximum, first in zip(
        report.names, report.thresholds, report.maxima, report.residual_first_alarm_s, strict=True
    ):
        alarm = maximum is not None and maximum > threshold
        table.add_row(
            f"[bold red]{name}[/]" if alarm else name,
            f"{threshold:.3g}",
            number(maximum),
            "-" if first is None else f"{first:.2f}",
        )
    console = make_console()
    console.print(table)
    if report.first_alarm_s is None:
        console.print(f"decision: no alarm ({report.monitored_s:.1f} s monitored)", highlight=False)
    else:
        frozen = (
            ""
            if report.frozen_from_s is None
            else f"; its reading has no noise from {report.frozen_from_s:.2f} s: stuck or clipped"
        )
        console.print(
            f"decision: [bold]{report.text}[/] (first alarm at {report.first_alarm_s:.2f} s; fired: "
            f"{', '.join(report.fired)}{frozen})",
            highlight=False,
        )
