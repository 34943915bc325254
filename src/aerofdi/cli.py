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


if __name__ == "__main__":  # pragma: no cover
    app()
