"""``aerofdi reconstruct`` and ``aerofdi diagnose``: paper 2's reconstruction and Table 3 on flight files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from aerofdi.cli._common import (
    fail,
    make_console,
    number,
    printed_warnings,
    read_flight_file,
    read_system_file,
)

# Options shared by 'reconstruct' and 'diagnose' (paper 2's reconstruction settings).
_SYSTEM_OPTION = typer.Option(..., "--system", help="Discrete linear model from 'aerofdi linearize' (*.npz).")
_WINDOW_OPTION = typer.Option(20, "--r", help="Window length minus one (paper 2: 20).")
_DELAY_OPTION = typer.Option(2, "--l", help="Reconstruction delay l (paper 2: 2).")


def reconstruct_command(
    flight: Path = typer.Argument(..., help="Flight record with the model's output columns."),
    system: Path = _SYSTEM_OPTION,
    r: int = _WINDOW_OPTION,
    l: int = _DELAY_OPTION,
    position: str = typer.Option(
        "auto", "--position", help="Window position kept: auto, latest, earliest, mean or an integer."
    ),
    output: Path = typer.Option(..., "-o", "--output", help="Reconstructed inputs to write (Parquet/CSV)."),
) -> None:
    """Reconstruct control-surface deflections from flight sensors (paper 2, eq. 21, ERA L_r)."""
    from aerofdi.data.io import write_flight
    from aerofdi.diagnosis.record_diagnosis import reconstruct_record
    from aerofdi.errors import AerofdiError

    console = make_console()
    try:
        model = read_system_file(system)
        record = read_flight_file(flight)
        kept: str | int = int(position) if position.lstrip("-").isdigit() else position
        with printed_warnings(make_console(stderr=True)):  # each aerofdi warning once, as a plain line
            table = reconstruct_record(record, model, r=r, l=l, position=kept)
        write_flight(output, table)
    except (AerofdiError, OSError) as exc:
        raise fail(exc) from None
    info = table.attrs["aerofdi"]["reconstruction"]
    console.print(
        f"wrote [bold]{output}[/]: {', '.join(c for c in table.columns if c != 't')} from "
        f"{', '.join(info['outputs'])} (ERA order {info['order']}, delay {info['delay_samples']} samples)",
        highlight=False,
    )


def diagnose_command(
    flight: Path = typer.Argument(..., help="Flight record with *_cmd, *_link and the model's outputs."),
    system: list[Path] = typer.Option(
        ...,
        "--system",
        help="Discrete linear model from 'aerofdi linearize' (*.npz). aerofdi: give it several times for an "
        "airspeed schedule (trims of one aircraft at several airspeeds, e.g. from 'aerofdi linearize "
        "--airspeeds'), blended by the measured airspeed (docs/diagnosis.md).",
    ),
    r: int = _WINDOW_OPTION,
    l: int = _DELAY_OPTION,
    method: str = typer.Option(
        "aerofdi",
        "--method",
        help="aerofdi (default: common low-pass, gust inputs, trajectory correction, tests scaled by the "
        "record's own noise and disturbance, latched verdicts, secondary discrepancies; docs/diagnosis.md) "
        "or paper2 (paper 2's method as published).",
    ),
    healthy: str | None = typer.Option(
        None,
        "--healthy",
        help="Span T0:T1 (s) assumed healthy: paper2's spreads of the equality tests (default 0:10), "
        "aerofdi's lower bound of them (default none); 'none' for no span.",
    ),
    window_s: float = typer.Option(0.5, "--window", help="Discrepancy window (s)."),
    threshold: float = typer.Option(4.0, "--threshold", help="Equality threshold (multiples of the spread)."),
    atol: float = typer.Option(
        0.075, "--atol", help="Floor of the spreads (deg; aerofdi: of the two tests with the estimate)."
    ),
    link_atol: float | None = typer.Option(
        None,
        "--link-atol",
        help="aerofdi: floor of the command-linkage-sensor test's spread (deg; default the method's, "
        "see docs/diagnosis.md). Raise it to the actuator's healthy following error when the linkage "
        "lags its command, or give a --healthy span.",
    ),
    known_input: list[str] = typer.Option(
        [],
        "--known-input",
        help="aerofdi: a model input taken as known from its recorded command (e.g. thr with a model "
        "linearized with --throttle: the schedule's trims hold different throttles); not diagnosed.",
    ),
    output: Path | None = typer.Option(
        None, "-o", "--output", help="Write the case of each sample (aerofdi: the declared case)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the verdicts as JSON."),
) -> None:
    """Paper 2 Table 3 over time, per surface: linkage sensor, linkage or surface faulty?

    The default method (aerofdi) holds in sensor noise and off trim (issue 18; measured by 'aerofdi bench
    diagnosis'); --method paper2 is paper 2's method as published.
    """
    from aerofdi.cli._parse import parse_span
    from aerofdi.data.io import write_flight
    from aerofdi.diagnosis.record_diagnosis import METHODS, diagnose_record
    from aerofdi.diagnosis.robust import RobustSettings
    from aerofdi.diagnosis.table3 import CASE_CONDITIONS
    from aerofdi.errors import AerofdiError, ConfigurationError

    try:
        if method not in METHODS:
            raise ConfigurationError(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
        if link_atol is not None and method != "aerofdi":
            raise ConfigurationError("--link-atol: only the aerofdi method has this floor")
        if method != "aerofdi" and (len(system) > 1 or known_input):
            raise ConfigurationError(
                "--system, --known-input: paper2 takes one model and reconstructs every input"
            )
        models = [read_system_file(path) for path in system]
        model: Any = models[0] if len(models) == 1 else models
        unknown = [name for name in known_input if name not in models[0].input_names]
        if unknown:
            raise ConfigurationError(
                f"--known-input: {', '.join(unknown)} not among the model's inputs "
                f"{', '.join(models[0].input_names)}"
            )
        record = read_flight_file(flight)
        if healthy is None:
            span: Any = "default"
        else:
            span = None if healthy == "none" else parse_span(healthy, "healthy")
        with printed_warnings(make_console(stderr=True)):  # each aerofdi warning once, as a plain line
            if method == "aerofdi":
                chosen: dict[str, Any] = {"known_inputs": tuple(known_input)}
                if link_atol is not None:
                    chosen["link_atol"] = link_atol
                settings = RobustSettings(
                    r=r, l=l, window_s=window_s, threshold=threshold, atol=atol, **chosen
                )
                report = diagnose_record(record, model, method="aerofdi", healthy=span, settings=settings)
            else:
                report = diagnose_record(
                    record,
                    model,
                    method="paper2",
                    r=r,
                    l=l,
                    window_s=window_s,
                    healthy=span,
                    threshold=threshold,
                    atol=atol,
                )
        if output is not None:
            write_flight(output, report.cases_table())
    except (AerofdiError, OSError) as exc:
        raise fail(exc) from None
    summary = report.summary()
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    from rich.table import Table

    table = Table(title=f"Table 3 diagnosis of {flight}")
    for column in ("channel", "case", "condition", "components", "first fault s"):
        table.add_column(column)
    skip = ("case", "first_fault_s", "explained_by")
    for channel, verdict in summary.items():
        components = ", ".join(f"{k} {v}" for k, v in verdict.items() if k not in skip)
        if verdict.get("explained_by"):
            components += f" (discrepancy secondary to the {verdict['explained_by']} fault)"
        table.add_row(
            channel,
            str(verdict["case"]),
            CASE_CONDITIONS[verdict["case"]],
            components,
            number(verdict["first_fault_s"]),
        )
    make_console().print(table)
