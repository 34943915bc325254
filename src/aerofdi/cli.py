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


if __name__ == "__main__":  # pragma: no cover
    app()
