"""The ``aerofdi`` command line (typer)."""

from __future__ import annotations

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
    r: int = typer.Option(50, help="Window length minus one (r + 1 output samples)."),
    l: int = typer.Option(2, help="Reconstruction delay."),
    seed: int = typer.Option(0, help="Seed of the standard normal input."),
) -> None:
    """Paper 2 Examples 1-4: the invariant zero and the l-delay reconstruction error along one window."""
    from rich.console import Console
    from rich.table import Table

    from aerofdi.studies.paper2_examples import run_paper2_examples

    results = run_paper2_examples(r=r, l=l, seed=seed)
    table = Table(
        title=f"Paper 2, Examples 1-4: {l}-delay input reconstruction, window r = {r} "
        f"(input N(0,1), seed {seed})"
    )
    for column in (
        "example",
        "zero",
        "error k=0",
        f"error k={(r - l + 1) // 2}",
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
    Console().print(table)


def _fail(exc: Exception) -> typer.Exit:
    """Print an aerofdi error as one clean line on stderr and return the exit to raise."""
    from rich.console import Console

    Console(stderr=True).print(f"[bold red]error:[/] {type(exc).__name__}: {exc}", highlight=False)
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


@app.command("simulate")
def simulate_command(
    scenario: str = typer.Argument(
        ..., help="A shipped scenario name (see 'aerofdi scenarios') or a TOML file."
    ),
    output: str = typer.Option(..., "-o", "--output", help="Flight record to write: *.parquet or *.csv."),
    seed: int | None = typer.Option(None, "--seed", help="Override the seed of the scenario (its run.seed)."),
) -> None:
    """Fly a scenario in JSBSim (trim, excitation, fault chain, sensor faults) and write its record."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from aerofdi.errors import AerofdiError
    from aerofdi.io import write_flight
    from aerofdi.sim.flight import simulate
    from aerofdi.sim.scenario import load_scenario

    console = Console()
    try:
        loaded = load_scenario(scenario)
        with Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.percentage:>3.0f}%"),
            TimeElapsedColumn(),
            console=console,
            transient=True,
        ) as progress:
            task = progress.add_task(f"flying {loaded.name}", total=1.0)
            record = simulate(
                loaded, seed=seed, progress=lambda done, total: progress.update(task, completed=done / total)
            )
        path = write_flight(output, record)
    except (AerofdiError, OSError) as exc:
        raise _fail(exc) from None
    metadata = record.attrs["aerofdi"]
    console.print(
        f"wrote [bold]{path}[/]: {len(record)} rows x {len(record.columns)} columns, "
        f"{metadata['aircraft']} trimmed at alpha {metadata['trim']['alpha_deg']:.3f} deg, "
        f"seed {metadata['seed']}, {len(metadata['faults'])} fault(s)",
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


if __name__ == "__main__":  # pragma: no cover
    app()
