"""`ddmr reproduce TARGET [--out DIR] [--quiet]`: rerun a publication's experiments, report.

The only target is ``thesis`` (chapter 5 of the thesis the package follows). A user mistake
(unknown target, an output path that cannot be written) prints one line and exits 2; Ctrl-C
prints one line and exits 130.
"""

from __future__ import annotations

import time
from pathlib import Path

import typer

from ddmr.commands import naming
from ddmr.commands.interrupt import exit_on_interrupt
from ddmr.commands.progress import QUIET_HELP, display
from ddmr.errors import EXIT_USAGE, UserError

TARGETS = {"thesis": "thesis chapter 5: Figs 5.2-5.7, 5.9-5.22 and the claims made about them"}
DEFAULT_OUT = {"thesis": naming.OUTPUT_ROOT / "reproduce-thesis"}


@exit_on_interrupt("rerun the same command to reproduce again")
def reproduce_cmd(
        target: str = typer.Argument(..., help="What to reproduce: " + ", ".join(TARGETS)),
        out: Path | None = typer.Option(None, "--out", help="Output directory "
                                        "(default: runs/reproduce-<target>)"),
        force: bool = typer.Option(False, "--force", help="Replace --out even if ddmr did not "
                                   "create it."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP)) -> None:
    """Rerun every experiment of a target, write one PNG per figure, claims.json and a
    self-contained report.html."""
    try:
        if target not in TARGETS:
            raise UserError(f"unknown target {target!r}; known: {', '.join(TARGETS)}")
        out_dir = out if out is not None else DEFAULT_OUT[target]
        from ddmr.sim import rundir
        from ddmr.studies.reproduce import reproduce_thesis  # heavy imports only when needed

        start = time.perf_counter()
        command = f"ddmr reproduce {target} --out {out_dir}"
        try:
            with rundir.staged(out_dir, "reproduce", force=force) as tmp, \
                    display(quiet) as progress:
                rep = reproduce_thesis(tmp, command=command, progress=progress)
        except OSError as exc:
            raise UserError(f"--out {out_dir}: cannot write: {exc.strerror or exc}") from None
        elapsed = time.perf_counter() - start
    except UserError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_USAGE) from None
    counts = rep.counts()
    typer.echo(f"reproduced {len(rep.figures)} thesis figures (+{len(rep.comparisons)} "
               f"comparisons) in {elapsed:.1f} s -> {out_dir}")
    typer.echo(f"claims: {counts['confirmed']} confirmed, {counts['refuted']} refuted, "
               f"{counts['not measurable']} not measurable (see {out_dir / 'report.html'})")
    for claim in rep.claims:
        typer.echo(f"  {claim.verdict:<14} {claim.id}")


def register(app: typer.Typer) -> None:
    """Add `reproduce` to ``app``."""
    app.command("reproduce")(reproduce_cmd)
