"""`ddmr codegen`: the C99 library of a controller, for a microcontroller (docs/codegen.md).

Exit status: 0 written, 2 a user's mistake (unknown controller or scenario, unsupported
precision or scenario feature, an unwritable ``--out``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ddmr.errors import exit_on_user_error

__all__ = ["codegen_command", "register"]


@exit_on_user_error
def codegen_command(
    controller: Annotated[str, typer.Argument(
        metavar="CONTROLLER", help="OUTER+INNER or an alias (`ddmr controllers`).")],
    out: Annotated[Path, typer.Option(
        "--out", "-o", help="Directory to write ddmr_controller.h and .c into.")],
    scenario: Annotated[str, typer.Option(
        "--scenario", "-s", help="Scenario (name or file) whose gains, model, period and "
        "reference are baked in.")] = "thesis-circle",
    precision: Annotated[str, typer.Option(
        "--precision", "-p", metavar="double|float", help="Floating-point type of the C.")]
    = "double",
) -> None:
    """Write a controller as a self-contained C99 library, translated from the laws the
    simulator runs (ddmr_controller.h, ddmr_controller.c)."""
    from ddmr.codegen.library import write_library

    generated = write_library(controller, scenario, precision, out)
    where = "computed on the board" if generated.onboard_reference else "supplied by the caller"
    inputs = "encoder counts" if generated.encoders else "wheel angles"
    outputs = "torques and motor voltages" if generated.actuators else "torques"
    typer.echo(f"wrote {out / 'ddmr_controller.h'} and {out / 'ddmr_controller.c'}: "
               f"{generated.controller}, {generated.precision}, reference {where}, "
               f"inputs {inputs}, outputs {outputs}")


def register(app: typer.Typer) -> None:
    """Add `codegen` to ``app``."""
    app.command("codegen")(codegen_command)
