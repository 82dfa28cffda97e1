"""The ``ddmr`` command line. Each verb lives in its own module under ``ddmr.commands`` and adds
itself to the typer app through that module's ``register(app)``."""

from __future__ import annotations

import typer

from ddmr.commands import compare, controllers, export, reproduce, run, sweep

app = typer.Typer(
    add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
    help="Motion control of differential-drive mobile robots: simulate, compare, reproduce.")

for _module in (run, controllers, reproduce, compare, sweep, export):
    _module.register(app)


def main() -> None:
    """Console-script entry point."""
    app()
