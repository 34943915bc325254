"""``aerofdi scenarios``, ``simulate`` and ``linearize``: the JSBSim test bed from the command line."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from itertools import pairwise
from pathlib import Path
from typing import Any

import typer

from aerofdi.cli._common import (
    GTM_DATABASE_HELP,
    fail,
    make_console,
    progress_bar,
    use_gtm_database,
)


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


class SeedRanges(Sequence[int]):
    """Seeds as a few ranges: ``0:1000000000`` costs nothing until its flights are flown (lazy)."""

    def __init__(self, ranges: list[range]) -> None:
        self.ranges = ranges
        self.count = sum(len(part) for part in ranges)

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[int]:
        for part in self.ranges:
            yield from part

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            raise TypeError("SeedRanges: slices are not supported")
        index = index + self.count if index < 0 else index
        for part in self.ranges:
            if index < len(part):
                return part[index]
            index -= len(part)
        raise IndexError("seed index out of range")


def _seed_list(text: str) -> SeedRanges:
    """``"0:20"`` (end excluded), ``"3,7,9"`` or a mix such as ``"0:10,42"`` -> the seeds, each once."""
    from aerofdi.errors import InputValueError

    ranges: list[range] = []
    for part in (item.strip() for item in text.split(",")):
        try:
            if ":" in part:
                first, stop = (int(bound) for bound in part.split(":"))
                if stop <= first:
                    raise ValueError
                ranges.append(range(first, stop))
            else:
                ranges.append(range(int(part), int(part) + 1))
        except ValueError:
            raise InputValueError(
                f"--seeds: {part!r} is not a seed or a range START:STOP with STOP > START "
                "(e.g. 0:20 or 1,5,9)"
            ) from None
    if any(part.start < 0 for part in ranges):
        raise InputValueError("--seeds: seeds must be >= 0")
    ordered = sorted(ranges, key=lambda part: part.start)
    if any(later.start < earlier.stop for earlier, later in pairwise(ordered)):
        raise InputValueError(f"--seeds: {text!r} names a seed twice (two flights would write one file)")
    return SeedRanges(ranges)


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
    gtm_database: Path | None = typer.Option(None, "--gtm-database", help=GTM_DATABASE_HELP),
) -> None:
    """Fly a scenario in JSBSim (trim, excitation, fault chain, sensor faults) and write its record, or
    fly it once per seed in parallel processes (--seeds with --output-dir)."""
    from aerofdi.errors import AerofdiError, InputValueError
    from aerofdi.sim.flight import MP_CONTEXTS
    from aerofdi.sim.scenario import load_scenario

    console = make_console()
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
        use_gtm_database(gtm_database)
        loaded = load_scenario(scenario)
        if output is not None:
            _simulate_one(console, loaded, seed, output)
        else:
            flights = _seed_list(seeds) if seeds is not None else [loaded.run.seed if seed is None else seed]
            _simulate_set(console, loaded, flights, Path(str(output_dir)), processes, mp_context)
    except (AerofdiError, OSError) as exc:
        raise fail(exc) from None


def _simulate_one(console: Any, scenario: Any, seed: int | None, output: str) -> None:
    from aerofdi.data.stream import flight_info
    from aerofdi.sim.stream import simulate_to_file

    with progress_bar(console) as progress:
        task = progress.add_task(f"flying {scenario.name}", total=1.0)
        path = simulate_to_file(  # long flights stream to the file in bounded memory
            scenario,
            output,
            seed=seed,
            progress=lambda done, total: progress.update(task, completed=done / total),
        )
    info = flight_info(path)
    metadata = info.metadata or {}
    console.print(
        f"wrote [bold]{path}[/]: {info.rows} rows x {len(info.columns)} columns, "
        f"{metadata['aircraft']} trimmed at alpha {metadata['trim']['alpha_deg']:.3f} deg, "
        f"seed {metadata['seed']}, {len(metadata['faults'])} fault(s)",
        highlight=False,
    )


def _simulate_set(
    console: Any,
    scenario: Any,
    seeds: Sequence[int],
    folder: Path,
    processes: int | None,
    mp_context: str,
) -> None:
    """Fly a seed set lazily (:func:`aerofdi.sim.montecarlo.simulate_iter`): the bar starts at once and
    memory does not grow with the number of seeds."""
    import time

    from aerofdi.errors import FlightFileError
    from aerofdi.sim.montecarlo import simulate_iter

    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FlightFileError(f"--output-dir: cannot create the folder {str(folder)!r} ({exc})") from None
    start = time.perf_counter()
    total = len(seeds)
    with progress_bar(console, count=True) as progress:
        task = progress.add_task(f"flying {scenario.name} x {total}", total=total)
        flights = simulate_iter(
            scenario, seeds=seeds, processes=processes, output_dir=folder, mp_context=mp_context
        )
        for done, _ in enumerate(flights, start=1):
            progress.update(task, completed=done)
    elapsed = time.perf_counter() - start
    first = f"{scenario.name}-seed{seeds[0]}.parquet"
    last = f"{scenario.name}-seed{seeds[-1]}.parquet"
    shown = first if total == 1 else f"{first} ... {last}"
    console.print(
        f"wrote {total} record(s) to [bold]{folder}[/] ({shown}) in {elapsed:.1f} s, "
        f"{scenario.run.duration_s * total / 3600:.2f} flight hours",
        highlight=False,
    )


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
    airspeeds: str | None = typer.Option(
        None,
        "--airspeeds",
        help="Comma-separated true airspeeds (kt): an airspeed schedule for 'aerofdi diagnose', one model "
        "per airspeed at the scenario's altitude, written as OUTPUT's stem + '-<airspeed>kt.npz'.",
    ),
    gtm_database: Path | None = typer.Option(None, "--gtm-database", help=GTM_DATABASE_HELP),
) -> None:
    """Linearize the scenario's aircraft at its trim point (JSBSim FGLinearization; da, de, dr in deg)."""
    from rich.console import Console

    from aerofdi.cli._parse import parse_floats
    from aerofdi.data.io import write_linear_model
    from aerofdi.errors import AerofdiError
    from aerofdi.sim.linearize import linearize, linearize_schedule
    from aerofdi.sim.scenario import load_scenario

    console = Console()
    try:
        use_gtm_database(gtm_database)
        loaded = load_scenario(scenario)
        names = [name.strip() for name in outputs.split(",") if name.strip()]
        step = None if continuous else (loaded.run.dt_s if dt is None else dt)
        if airspeeds is None:
            with console.status(f"linearizing {loaded.aircraft} at {loaded.trim.describe()}"):
                model = linearize(loaded.aircraft, loaded.trim, names, include_throttle=throttle, dt=step)
            written = [(write_linear_model(output, model), model)]
        else:
            speeds = parse_floats(airspeeds, "--airspeeds")
            with console.status(f"linearizing {loaded.aircraft} at {len(speeds)} airspeeds"):
                models, skipped = linearize_schedule(
                    loaded.aircraft, loaded.trim, names, speeds, include_throttle=throttle, dt=step
                )
            for speed, reason in skipped:
                console.print(f"[yellow]no trim at {speed:g} kt, no model written[/]: {reason}")
            stem = Path(output)
            written = [
                (write_linear_model(stem.with_name(f"{stem.stem}-{m.trim['vt_kt']:g}kt{stem.suffix}"), m), m)
                for m in models
            ]
    except (AerofdiError, OSError) as exc:
        raise fail(exc) from None
    for path, model in written:
        kind = "continuous" if model.dt is None else f"discrete, dt = {model.dt:g} s"
        console.print(
            f"wrote [bold]{path}[/]: {kind}, {len(model.state_names)} states "
            f"({', '.join(model.state_names)}), inputs {', '.join(model.input_names)} (deg), "
            f"outputs {', '.join(model.output_names)}",
            highlight=False,
        )
