"""`ddmr export`: a run's result.h5 in another format (CSV, Parquet, .mat, netCDF, ROS 2 bag).

Writes one file, atomically, beside result.h5 unless ``--out`` says where; see docs/export.md
for what each format holds. Exit status: 0 written, 2 a user's mistake (no result.h5, unknown
format, a library not installed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ddmr.errors import UserError, exit_on_user_error

__all__ = ["register", "export_command", "FORMAT_NAMES"]

FORMAT_NAMES = ("csv", "parquet", "mat", "netcdf", "mcap")  # ddmr.sim.export.FORMATS' keys


def _result_file(run: Path) -> Path:
    """RUN's result.h5 (RUN may be the directory or the file itself)."""
    path = run / "result.h5" if run.is_dir() else run
    if not path.is_file():
        raise UserError(f"RUN_DIR {run}: no result.h5 there (write one with `ddmr run`)")
    return path


@exit_on_user_error
def export_command(
    run_dir: Annotated[Path, typer.Argument(
        metavar="RUN_DIR", help="A run's output directory (or its result.h5).")],
    fmt: Annotated[str | None, typer.Option(
        "--format", "-f", metavar="|".join(FORMAT_NAMES),
        help="Output format [default: from the --out suffix].")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="File to write [default: RUN_DIR/result.<suffix>].")] = None,
) -> None:
    """Export a run's traces (with units and provenance) as CSV, Parquet, MATLAB .mat,
    netCDF or a ROS 2 bag (.mcap)."""
    from ddmr.sim.export import FORMATS, export_result, format_for
    from ddmr.sim.files import read_result_h5

    source = _result_file(run_dir)
    fmt = format_for(fmt, out)
    target = out if out is not None else source.with_suffix(FORMATS[fmt][0])
    if target.resolve() == source.resolve():
        raise UserError(f"--out {target}: that is the result.h5 being read")
    if not target.parent.is_dir():
        raise UserError(f"--out {target}: directory {target.parent} does not exist")
    result, attrs = read_result_h5(source)
    written = export_result(result, target, fmt, attrs)
    typer.echo(f"wrote {written} ({fmt}, {len(result.t)} samples)")


def register(app: typer.Typer) -> None:
    """Add `export` to ``app``."""
    app.command("export")(export_command)
