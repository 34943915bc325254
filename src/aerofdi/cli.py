"""The ``aerofdi`` command line (typer)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

app = typer.Typer(
    name="aerofdi",
    help="Aircraft sensor and actuator health monitoring (transmissibility, input reconstruction, JSBSim).",
    no_args_is_help=True,
    add_completion=False,
)


@app.callback()
def main() -> None:
    """aerofdi: aircraft sensor and actuator health monitoring."""


@app.command()
def demo(
    out: Path = typer.Option(
        Path("aerofdi-demo"), "--out", help="Folder for report.html, PNGs, summary.json."
    ),
    quick: bool = typer.Option(False, "--quick", help="Reduced run of the same code (<= 60 s)."),
) -> None:
    """Both papers end to end: paper 1's gyro-drift study and paper 2's control-surface diagnosis.

    Writes OUT/report.html (self-contained), the figures as PNG and OUT/summary.json.
    """
    from aerofdi.errors import AerofdiError
    from aerofdi.studies.demo import run_demo

    console = _console()
    try:
        with _progress(console) as progress:
            task = progress.add_task("starting", total=1.0)

            def update(message: str, fraction: float) -> None:
                progress.update(task, description=message, completed=fraction)

            outcome = run_demo(out, quick=quick, progress=update)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    _print_demo(console, outcome)


@app.command("examples")
def examples_command(
    r: int = typer.Option(50, help="Window length minus one (r + 1 output samples)."),
    l: int = typer.Option(2, help="Reconstruction delay."),
    seed: int = typer.Option(0, help="Seed of the standard normal input."),
) -> None:
    """Paper 2 Examples 1-4: the invariant zero and the l-delay reconstruction error along one window."""
    from rich.table import Table

    from aerofdi.studies.paper2_examples import run_paper2_examples

    results = run_paper2_examples(r=r, l=l, seed=seed)
    table = Table(
        title=f"Paper 2, Examples 1-4: {l}-delay input reconstruction, window r = {r} "
        f"(input N(0,1), seed {seed})"
    )
    middle = (r - l + 1) // 2
    for column in (
        "example",
        "zero",
        "error k=0",
        f"error k={middle}",
        f"error k={r - l}",
        "ratio",
        "behaviour",
    ):
        table.add_column(column, justify="right" if column.startswith(("zero", "error", "ratio")) else "left")
    for result in results:
        table.add_row(
            result.name,
            f"{result.zero:g}",
            f"{result.error_start:.3e}",
            f"{result.error_middle:.3e}",
            f"{result.error_end:.3e}",
            f"{result.ratio:.4f}",
            result.behaviour,
        )
    _console().print(table)


def _print_demo(console: Any, outcome: Any) -> None:
    from rich.table import Table

    summary = outcome.summary
    table = Table(
        title="Paper 1: rate-gyro drift detection (trailing E(k), w = "
        f"{summary['transmissibility']['settings']['w']})"
    )
    for column in ("fault", "sensor", "onset s", "detected s", "delay s", "false alarms before onset"):
        table.add_column(column)
    for case in summary["transmissibility"]["cases"]:
        table.add_row(
            str(case["fault"]),
            str(case.get("sensor") or "-"),
            _number(case.get("onset_s")),
            _number(case.get("detected_s")),
            _number(case.get("delay_s")),
            str(case.get("false_alarms_before_onset", "-")),
        )
    console.print(table)
    reconstruction = summary["reconstruction"]
    table = Table(title="Paper 2: cases whose Table 3 verdicts match the injected faults")
    table.add_column("variant (plant / Markov parameters / processing)")
    table.add_column("correct")
    for variant in reconstruction["all_correct"]:
        runs = [
            case
            for case in reconstruction["cases"]
            if "/".join((case["plant"], case["markov"], case["processing"])) == variant
        ]
        right = sum(1 for case in runs if case["correct"])
        colour = "green" if right == len(runs) else "yellow" if right else "red"
        table.add_row(variant, f"[{colour}]{right}/{len(runs)}[/]")
    console.print(table)
    console.print(
        f"wrote [bold]{outcome.report}[/] ({len(outcome.figures)} figures) and "
        f"[bold]{outcome.summary_path}[/] in {outcome.seconds:.1f} s",
        highlight=False,
    )


def _number(value: Any) -> str:
    return "-" if value is None else f"{value:.3g}"


def _console(stderr: bool = False) -> Any:
    from rich.console import Console

    return Console(stderr=stderr, soft_wrap=True)


def _progress(console: Any, *, count: bool = False) -> Any:
    """A transient progress bar showing percent done, or items done of the total (``count``)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    done = MofNCompleteColumn() if count else TextColumn("{task.percentage:>3.0f}%")
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        done,
        TimeElapsedColumn(),
        console=console,
        transient=True,
    )


def _fail(exc: Exception) -> typer.Exit:
    """Print an aerofdi error as one clean line on stderr and return the exit to raise."""
    _console(stderr=True).print(f"[bold red]error:[/] {type(exc).__name__}: {exc}", highlight=False)
    return typer.Exit(code=1)


@app.command("scenarios")
def scenarios_command() -> None:
    """List the flight scenarios shipped with aerofdi (name, aircraft, duration, description)."""
    from rich.console import Console
    from rich.table import Table

    from aerofdi.sim.scenario import load_scenario, scenario_names

    table = Table(title="aerofdi scenarios (run one with: aerofdi simulate NAME -o flight.parquet)")
    table.add_column("name", style="bold", no_wrap=True)
    table.add_column("description")
    for name in scenario_names():
        scenario = load_scenario(name)
        table.add_row(name, f"{scenario.description} [{scenario.aircraft}, {scenario.run.duration_s:g} s]")
    Console().print(table)


def _seed_list(text: str) -> list[int]:
    """``"0:20"`` (end excluded), ``"3,7,9"`` or a mix such as ``"0:10,42"`` -> the seeds, each once."""
    from aerofdi.errors import InputValueError

    seeds: list[int] = []
    for part in (item.strip() for item in text.split(",")):
        try:
            if ":" in part:
                first, stop = (int(bound) for bound in part.split(":"))
                if stop <= first:
                    raise ValueError
                seeds.extend(range(first, stop))
            else:
                seeds.append(int(part))
        except ValueError:
            raise InputValueError(
                f"--seeds: {part!r} is not a seed or a range START:STOP with STOP > START "
                "(e.g. 0:20 or 1,5,9)"
            ) from None
    if any(seed < 0 for seed in seeds):
        raise InputValueError("--seeds: seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise InputValueError(f"--seeds: {text!r} names a seed twice (two flights would write one file)")
    return seeds


@app.command("simulate")
def simulate_command(
    scenario: str = typer.Argument(
        ..., help="A shipped scenario name (see 'aerofdi scenarios') or a TOML file."
    ),
    output: str | None = typer.Option(
        None, "-o", "--output", help="Flight record to write: *.parquet or *.csv (one flight)."
    ),
    seed: int | None = typer.Option(None, "--seed", help="Override the seed of the scenario (its run.seed)."),
    seeds: str | None = typer.Option(
        None,
        "--seeds",
        help="Monte Carlo: fly the scenario once per seed, e.g. 0:100 (end excluded) or 1,5,9; needs "
        "--output-dir.",
    ),
    output_dir: str | None = typer.Option(
        None,
        "--output-dir",
        help="Folder for the Monte Carlo records, one <scenario>-seed<N>.parquet per flight (created if "
        "missing).",
    ),
    processes: int | None = typer.Option(
        None, "--processes", help="Worker processes for --seeds (default: one per core)."
    ),
    mp_context: str = typer.Option(
        "spawn",
        "--mp-context",
        help="How workers start: spawn (safe everywhere), forkserver or fork (fastest).",
    ),
) -> None:
    """Fly a scenario in JSBSim (trim, excitation, fault chain, sensor faults) and write its record, or
    fly it once per seed in parallel processes (--seeds with --output-dir)."""
    from aerofdi.errors import AerofdiError, InputValueError
    from aerofdi.sim.flight import MP_CONTEXTS
    from aerofdi.sim.scenario import load_scenario

    console = _console()
    try:
        if seeds is None and output_dir is None:
            if output is None:
                raise InputValueError("--output: give -o FILE (one flight), or --seeds with --output-dir")
        elif output is not None:
            raise InputValueError("--output: one flight goes to -o FILE, a Monte Carlo set to --output-dir")
        elif output_dir is None:
            raise InputValueError("--seeds: the records need a folder: give --output-dir DIR")
        elif seeds is not None and seed is not None:
            raise InputValueError("--seed: use --seeds alone for a Monte Carlo set")
        if mp_context not in MP_CONTEXTS:
            choices = ", ".join(MP_CONTEXTS)
            raise InputValueError(f"--mp-context: expected one of {choices}, got {mp_context!r}")
        loaded = load_scenario(scenario)
        if output is not None:
            _simulate_one(console, loaded, seed, output)
        else:
            flights = _seed_list(seeds) if seeds is not None else [loaded.run.seed if seed is None else seed]
            _simulate_set(console, loaded, flights, Path(str(output_dir)), processes, mp_context)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None


def _simulate_one(console: Any, scenario: Any, seed: int | None, output: str) -> None:
    from aerofdi.io import write_flight
    from aerofdi.sim.flight import simulate

    with _progress(console) as progress:
        task = progress.add_task(f"flying {scenario.name}", total=1.0)
        record = simulate(
            scenario, seed=seed, progress=lambda done, total: progress.update(task, completed=done / total)
        )
    path = write_flight(output, record)
    metadata = record.attrs["aerofdi"]
    console.print(
        f"wrote [bold]{path}[/]: {len(record)} rows x {len(record.columns)} columns, "
        f"{metadata['aircraft']} trimmed at alpha {metadata['trim']['alpha_deg']:.3f} deg, "
        f"seed {metadata['seed']}, {len(metadata['faults'])} fault(s)",
        highlight=False,
    )


def _simulate_set(
    console: Any,
    scenario: Any,
    seeds: list[int],
    folder: Path,
    processes: int | None,
    mp_context: str,
) -> None:
    import time

    from aerofdi.sim.flight import simulate_many

    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with _progress(console, count=True) as progress:
        task = progress.add_task(f"flying {scenario.name} x {len(seeds)}", total=len(seeds))
        paths = simulate_many(
            scenario,
            seeds=seeds,
            processes=processes,
            output_dir=folder,
            mp_context=mp_context,
            progress=lambda done, total: progress.update(task, completed=done),
        )
    elapsed = time.perf_counter() - start
    shown = paths[0].name if len(paths) == 1 else f"{paths[0].name} ... {paths[-1].name}"
    console.print(
        f"wrote {len(paths)} record(s) to [bold]{folder}[/] ({shown}) in {elapsed:.1f} s, "
        f"{scenario.run.duration_s * len(paths) / 3600:.2f} flight hours",
        highlight=False,
    )


@app.command("linearize")
def linearize_command(
    scenario: str = typer.Argument(
        ..., help="A shipped scenario name or a TOML file: its aircraft and [trim] condition are used."
    ),
    output: str = typer.Option(..., "-o", "--output", help="Linear model to write (*.npz)."),
    outputs: str = typer.Option(
        "u,v,p,r", "--outputs", help="Comma-separated outputs (states or u,v,w,vt_kt)."
    ),
    dt: float | None = typer.Option(
        None, "--dt", help="Discretize (zero-order hold) at this step in s; default the scenario's dt_s."
    ),
    continuous: bool = typer.Option(False, "--continuous", help="Write the continuous-time model instead."),
    throttle: bool = typer.Option(False, "--throttle", help="Add the throttle as a fourth input."),
) -> None:
    """Linearize the scenario's aircraft at its trim point (JSBSim FGLinearization; da, de, dr in deg)."""
    from rich.console import Console

    from aerofdi.errors import AerofdiError
    from aerofdi.io import write_linear_model
    from aerofdi.sim.linearize import linearize
    from aerofdi.sim.scenario import load_scenario

    console = Console()
    try:
        loaded = load_scenario(scenario)
        names = [name.strip() for name in outputs.split(",") if name.strip()]
        step = None if continuous else (loaded.run.dt_s if dt is None else dt)
        with console.status(f"linearizing {loaded.aircraft} at {loaded.trim.describe()}"):
            model = linearize(loaded.aircraft, loaded.trim, names, include_throttle=throttle, dt=step)
        path = write_linear_model(output, model)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    kind = "continuous" if model.dt is None else f"discrete, dt = {model.dt:g} s"
    console.print(
        f"wrote [bold]{path}[/]: {kind}, {len(model.state_names)} states ({', '.join(model.state_names)}), "
        f"inputs {', '.join(model.input_names)} (deg), outputs {', '.join(model.output_names)}",
        highlight=False,
    )


def _read_flight(path: Path) -> Any:
    from aerofdi.io import read_flight

    return read_flight(path)


def _select_inputs(
    console: Any,
    record: Any,
    outputs: list[str],
    lags: str | None,
    train: tuple[float, float] | None,
    regularization: str | None,
) -> Any:
    """``--inputs auto``: :func:`aerofdi.select_model` at the record rate on record columns (what
    ``aerofdi monitor`` reads), detrend as ``fit_record``; prints the choice, validation and warnings."""
    import warnings

    from aerofdi.records import parse_lags
    from aerofdi.selection import select_model

    fixed_lags = None
    if lags is not None:
        d, r = parse_lags(lags)
        fixed_lags = (-d, r)
    with (
        console.status("choosing pseudo-inputs, lags and regularization by validation"),
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore")  # the same problems are in the result, printed below
        selection = select_model(
            record,
            outputs,
            train=train,
            lags=fixed_lags,
            factors=(1,),
            regularization="auto" if regularization is None else regularization,
            detrend=None,
            warn=False,
        )
    console.print(selection.summary(), highlight=False, markup=False)
    return selection


@app.command("fit")
def fit_command(
    flight: Path = typer.Argument(
        ..., help="Healthy flight record (*.parquet or *.csv with the DESIGN.md columns)."
    ),
    inputs: str = typer.Option(
        ...,
        "--inputs",
        help="Pseudo-inputs, comma-separated (e.g. p,q,beta), or 'auto': chosen with the lags and the "
        "regularization by validation on held-back segments (aerofdi.select_model; full rate, record "
        "columns).",
    ),
    outputs: str = typer.Option(..., "--outputs", help="Pseudo-outputs, comma-separated (e.g. r)."),
    lags: str | None = typer.Option(
        None,
        "--lags",
        help="Lags -D:R of the noncausal FIR model (paper 1 eq. 12); default -50:50, chosen with "
        "--inputs auto.",
    ),
    train: str | None = typer.Option(None, "--train", help="Training span T0:T1 in s (default: first half)."),
    validate: str | None = typer.Option(
        None, "--validate", help="Healthy validation span T0:T1 in s (default: the rest)."
    ),
    window: int = typer.Option(1000, "--window", help="Window w of the monitoring statistic (samples)."),
    regularization: str | None = typer.Option(None, "--regularization", help="none, ridge or tc."),
    calibrate: list[Path] = typer.Option(
        [], "--calibrate", help="Further healthy flights for the threshold statistics (repeatable)."
    ),
    segment: float = typer.Option(
        60.0, "--segment", help="Segment length (s) of the healthy maxima behind thresholds."
    ),
    output: Path = typer.Option(..., "-o", "--output", help="Model file to write (JSON)."),
) -> None:
    """Identify a transmissibility operator from healthy data (paper 1, eqs. 12-19) and save it."""
    from aerofdi.errors import AerofdiError
    from aerofdi.records import fit_record, parse_lags, parse_names, parse_span

    console = _console()
    selection = None
    try:
        record = _read_flight(flight)
        names_out = parse_names(outputs, "outputs")
        train_span = parse_span(train, "train")
        reg = None if regularization in (None, "none") else regularization
        if inputs.strip().lower() == "auto":  # issue 6: choose by validation, then fit as below
            selection = _select_inputs(console, record, names_out, lags, train_span, regularization)
            names_in, reg = selection.choice["inputs"], selection.choice["regularization"]
            d, r = selection.choice["d"], selection.choice["r"]
            train_span = train_span or tuple(selection.choice["train_span_s"])
        else:
            d, r = parse_lags(lags or "-50:50")
            names_in = parse_names(inputs, "inputs")
        extra = [_read_flight(path) for path in calibrate]
        with console.status(f"fitting ({', '.join(names_in)}) -> {', '.join(names_out)}, lags -{d}..{r}"):
            model = fit_record(
                record,
                names_in,
                names_out,
                r=r,
                d=d,
                train=train_span,
                validate=parse_span(validate, "validate"),
                w=window,
                regularization=reg,
                calibration=extra,
                segment_s=segment,
            )
        if selection is not None:
            model.metadata = {"selection": selection.to_dict()}  # the choice and its validation figures
        model.save(output)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    validation = model.statistics.get("validation", {})
    basis = model.statistics["monitoring"]
    console.print(
        f"wrote [bold]{output}[/]: {len(model.lags)} lags x {len(names_in)} inputs -> "
        f"{', '.join(names_out)}, cost V = {model.cost:.4g}, condition {model.condition_number:.3g}; "
        "validation residual std "
        f"{', '.join(f'{v:.4g}' for v in validation.get('std', []))}; threshold basis "
        f"{sum(len(v) for v in basis['maxima'].values())} segment maxima over {basis['healthy_hours']:.3g} h",
        highlight=False,
    )
    if not extra:
        console.print(
            "[yellow]note:[/] thresholds will rest on this one flight's validation span; a threshold "
            "calibrated on one trajectory false-alarms on the next (add --calibrate FLIGHT ...)."
        )


@app.command("monitor")
def monitor_command(
    flight: Path = typer.Argument(..., help="Flight record to monitor."),
    model_path: Path = typer.Option(..., "--model", help="Model file from 'aerofdi fit'."),
    window: int | None = typer.Option(None, "--window", help="Window w (samples; default: the model's)."),
    far: float = typer.Option(0.01, "--far", help="False alarms per flight hour the threshold is set for."),
    threshold: float | None = typer.Option(None, "--threshold", help="Fixed threshold instead of --far."),
    persistence: int = typer.Option(1, "--persistence", help="Samples above threshold to raise an alarm."),
    output: Path | None = typer.Option(
        None, "-o", "--output", help="Write residuals and alarms (Parquet/CSV)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
) -> None:
    """Residual (paper 1 eq. 21), trailing windowed norm (eq. 23) and alarms of a flight."""
    from aerofdi.errors import AerofdiError
    from aerofdi.io import write_flight
    from aerofdi.record_model import RecordModel
    from aerofdi.records import monitor_record

    try:
        model = RecordModel.load(model_path)
        record = _read_flight(flight)
        result = monitor_record(
            record, model, w=window, far_per_hour=far, threshold=threshold, persistence=persistence
        )
        if output is not None:
            table = result.to_table(model.outputs)
            table.attrs["aerofdi"] = {
                "monitor": {
                    "model": str(model_path),
                    "w": result.w,
                    "thresholds": {k: v.to_dict() for k, v in result.thresholds.items()},
                }
            }
            write_flight(output, table)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    values = [th.value for th in result.thresholds.values()]
    payload = {
        "first_alarm_s": result.first_alarm_s,
        "alarms": result.alarms,
        "threshold": values[0] if len(values) == 1 else values,
        "thresholds": {name: th.to_dict() for name, th in result.thresholds.items()},
        "w": result.w,
    }
    if as_json:
        typer.echo(json.dumps(payload, indent=2))
        return
    console = _console()
    first = "none" if result.first_alarm_s is None else f"{result.first_alarm_s:.2f} s"
    console.print(
        f"{flight}: {len(result.alarms)} alarm episode(s), first alarm {first}; threshold "
        + ", ".join(f"{name} {th.value:.4g} ({th.method})" for name, th in result.thresholds.items()),
        highlight=False,
    )
    for alarm in result.alarms[:20]:
        console.print(f"  alarm on {alarm['signal']} at {alarm['t_s']:.2f} s", highlight=False)


def _flight_paths(values: list[str], option: str) -> list[Path]:
    """Paths of an option's values; a quoted glob ('cal-*.parquet') is expanded here, sorted."""
    import glob

    from aerofdi.errors import FlightFileError

    paths: list[Path] = []
    for value in values:
        if glob.has_magic(value):
            matches = sorted(glob.glob(value))
            if not matches:
                raise FlightFileError(f"{option}: no file matches {value!r}")
            paths += [Path(match) for match in matches]
        else:
            paths.append(Path(value))
    return paths


@app.command("isolate-fit")
def isolate_fit_command(
    train: list[Path] = typer.Argument(
        ...,
        help="Healthy training flights (*.parquet or *.csv with t p q r phi theta psi vt_kt alpha beta ax "
        "ay az): whiteners and learned fault patterns. Broadband manoeuvres are best.",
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
) -> None:
    """Train the isolation monitor (which sensor failed) on healthy flights and save it.

    Fits the bank of kinematic and force-equation residuals, their whiteners and matched filters, one
    Gumbel threshold per residual from the calibration flights (the rate split over the residuals) and
    the fault patterns of reference faults injected on the training flights (docs/isolation.md).
    """
    import warnings

    from aerofdi.errors import AerofdiError, AerofdiWarning, ConfigurationError
    from aerofdi.isolation_monitor import IsolationMonitor

    console = _console(stderr=True)
    try:
        calibration_paths = _flight_paths(calibrate, "calibrate")
        calm_paths = _flight_paths(calm, "calm")
        training_set = {path.resolve() for path in train}
        for path in calibration_paths:
            if path.resolve() in training_set:
                raise ConfigurationError(
                    f"calibrate: {str(path)!r} is also a training flight; thresholds need flights the "
                    "monitor was not trained on"
                )
        with _progress(console) as progress, warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", AerofdiWarning)
            everything = [*train, *calibration_paths, *calm_paths]
            task = progress.add_task("reading flights", total=max(1, len(everything)))
            records: dict[Path, Any] = {}
            for path in everything:
                if path not in records:
                    records[path] = _read_flight(path)
                progress.advance(task)

            def update(message: str, fraction: float) -> None:
                progress.update(task, description=message, completed=fraction, total=1.0)

            monitor = IsolationMonitor().fit(
                [records[path] for path in train],
                [records[path] for path in calibration_paths],
                far_per_hour=far,
                calm_records=[records[path] for path in calm_paths] or None,
                progress=update,
            )
        monitor.save(output)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    for warning in caught:
        if issubclass(warning.category, AerofdiWarning):
            console.print(f"[yellow]warning:[/] {warning.message}", highlight=False)
    calibration = monitor.calibration
    factor = calibration.get("rate_uncertainty_factor")
    limits = zip(monitor.names, monitor.thresholds or [], strict=True)
    _console().print(
        f"wrote [bold]{output}[/]: residuals {', '.join(monitor.names)}; thresholds "
        + ", ".join(f"{name} {th.value:.3g}" for name, th in limits)
        + f" for {far:g} false alarms per flight hour from {calibration['flights']} calibration flights"
        + ("" if factor is None else f" (rate uncertain by a factor {factor:.3g})")
        + f"; fault patterns from {monitor.training['flights']} training flights",
        highlight=False,
    )


@app.command("isolate")
def isolate_command(
    flight: Path = typer.Argument(..., help="Flight record to check (*.parquet or *.csv)."),
    monitor_path: Path = typer.Option(..., "--monitor", help="Monitor file from 'aerofdi isolate-fit'."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
) -> None:
    """Which sensor failed: per-residual statistics, the first alarm and the isolation decision."""
    from aerofdi.errors import AerofdiError
    from aerofdi.isolation_monitor import IsolationMonitor

    try:
        monitor = IsolationMonitor.load(monitor_path)
        with _console(stderr=True).status(f"checking {flight}"):
            report = monitor.evaluate(_read_flight(flight))
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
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
            _number(maximum),
            "-" if first is None else f"{first:.2f}",
        )
    console = _console()
    console.print(table)
    if report.first_alarm_s is None:
        console.print(f"decision: no alarm ({report.monitored_s:.1f} s monitored)", highlight=False)
    else:
        console.print(
            f"decision: [bold]{report.text}[/] (first alarm at {report.first_alarm_s:.2f} s; fired: "
            f"{', '.join(report.fired)})",
            highlight=False,
        )


def _read_model(path: Path) -> Any:
    from aerofdi.io import read_linear_model

    return read_linear_model(path)


# Options shared by 'reconstruct' and 'diagnose' (paper 2's reconstruction settings).
_SYSTEM_OPTION = typer.Option(..., "--system", help="Discrete linear model from 'aerofdi linearize' (*.npz).")
_WINDOW_OPTION = typer.Option(20, "--r", help="Window length minus one (paper 2: 20).")
_DELAY_OPTION = typer.Option(2, "--l", help="Reconstruction delay l (paper 2: 2).")


@app.command("reconstruct")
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
    from aerofdi.errors import AerofdiError
    from aerofdi.io import write_flight
    from aerofdi.records import reconstruct_record

    console = _console()
    try:
        model = _read_model(system)
        record = _read_flight(flight)
        kept: str | int = int(position) if position.lstrip("-").isdigit() else position
        table = reconstruct_record(record, model, r=r, l=l, position=kept)
        write_flight(output, table)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    info = table.attrs["aerofdi"]["reconstruction"]
    console.print(
        f"wrote [bold]{output}[/]: {', '.join(c for c in table.columns if c != 't')} from "
        f"{', '.join(info['outputs'])} (ERA order {info['order']}, delay {info['delay_samples']} samples)",
        highlight=False,
    )


@app.command("diagnose")
def diagnose_command(
    flight: Path = typer.Argument(..., help="Flight record with *_cmd, *_link and the model's outputs."),
    system: Path = _SYSTEM_OPTION,
    r: int = _WINDOW_OPTION,
    l: int = _DELAY_OPTION,
    healthy: str | None = typer.Option(
        "0:10",
        "--healthy",
        help="Span T0:T1 (s) assumed healthy, for the "
        "spreads of the equality tests; 'none' for the floor only.",
    ),
    window_s: float = typer.Option(0.5, "--window", help="Discrepancy window (s)."),
    threshold: float = typer.Option(4.0, "--threshold", help="Equality threshold (multiples of the spread)."),
    atol: float = typer.Option(0.075, "--atol", help="Floor of the spreads (deg)."),
    output: Path | None = typer.Option(None, "-o", "--output", help="Write the case of each sample."),
    as_json: bool = typer.Option(False, "--json", help="Print the verdicts as JSON."),
) -> None:
    """Paper 2 Table 3 over time, per surface: linkage sensor, linkage or surface faulty?"""
    from aerofdi.diagnosis import CASE_CONDITIONS
    from aerofdi.errors import AerofdiError
    from aerofdi.io import write_flight
    from aerofdi.records import diagnose_record, parse_span

    try:
        model = _read_model(system)
        record = _read_flight(flight)
        span = None if healthy in (None, "none") else parse_span(healthy, "healthy")
        report = diagnose_record(
            record, model, r=r, l=l, window_s=window_s, healthy=span, threshold=threshold, atol=atol
        )
        if output is not None:
            write_flight(output, report.cases_table())
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    summary = report.summary()
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    from rich.table import Table

    table = Table(title=f"Table 3 diagnosis of {flight}")
    for column in ("channel", "case", "condition", "components", "first fault s"):
        table.add_column(column)
    for channel, verdict in summary.items():
        components = ", ".join(f"{k} {v}" for k, v in verdict.items() if k not in ("case", "first_fault_s"))
        table.add_row(
            channel,
            str(verdict["case"]),
            CASE_CONDITIONS[verdict["case"]],
            components,
            _number(verdict["first_fault_s"]),
        )
    _console().print(table)


bench_app = typer.Typer(
    help="Benchmarks of aerofdi's methods (Monte Carlo on JSBSim flights).", no_args_is_help=True
)
app.add_typer(bench_app, name="bench")


@bench_app.command("detection")
def bench_detection_command(
    out: Path = typer.Option(..., "--out", help="Folder for detection.json, detection.md, detection.png."),
    quick: bool = typer.Option(False, "--quick", help="The same code small (<= 90 s)."),
    processes: int | None = typer.Option(
        None, "--processes", min=1, help="Worker processes (default: all cores)."
    ),
    cache: Path | None = typer.Option(
        None, "--cache", help="Keep the clean flights here (reused when present); default a temporary folder."
    ),
    paper_noise: bool = typer.Option(
        False, "--paper-noise", help="Noise on p, q, r, beta only (paper 1); default every sensor."
    ),
) -> None:
    """Monte Carlo detection benchmark (issue 7): false alarms per flight hour, delays, isolation.

    Paper 1's monitor and aerofdi's structured bank with sequential tests over fault kinds x sensors x
    magnitudes x excitation (paper, varied) x turbulence (none, light); writes OUT/detection.json (schema in
    docs/isolation.md), OUT/detection.md and OUT/detection.png.
    """
    from aerofdi.benchmarks import DetectionBenchmarkSettings, run_detection_benchmark, write_outputs
    from aerofdi.errors import AerofdiError

    console = _console(stderr=True)
    try:
        changes: dict[str, Any] = {"processes": processes, "cache_dir": None if cache is None else str(cache)}
        if paper_noise:
            changes["noise_signals"] = ("p", "q", "r", "beta")
        if quick:
            settings = DetectionBenchmarkSettings.quick(**changes)
        else:
            settings = DetectionBenchmarkSettings(**changes)

        def say(message: str) -> None:
            console.print(message, highlight=False)

        result = run_detection_benchmark(settings, progress=say)
        paths = write_outputs(result, out)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    for method, block in result["methods"].items():
        console.print(
            f"{method}: {block['false_alarms']} false alarm(s) in {block['healthy_flight_hours']:.1f} "
            f"healthy flight hours; {len(block['cases'])} cases",
            highlight=False,
        )
    typer.echo(str(paths["json"]))


if __name__ == "__main__":  # pragma: no cover
    app()
