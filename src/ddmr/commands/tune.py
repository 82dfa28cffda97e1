"""`ddmr tune`: search a controller's declared gains for several objectives, robustly.

    ddmr tune thesis --scenario thesis-circle --objective final_position_error,energy \\
        --constraint 'peak_tau<=1.5' --robust initial.x=-1:1 --robust robot.m_c=5:7 \\
        --samples 32 --trials 400 --out runs/tune-thesis

Writes DIR/study.db (the Optuna study, unless --storage names a database), front.csv,
front.md, front/trial-NNNNN.toml, pairs.png, validation.md and validation.png. The same
command resumes a killed search. See docs/tuning.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ddmr.commands.interrupt import exit_on_interrupt
from ddmr.commands.progress import QuietOpt, display
from ddmr.errors import UserError, exit_on_user_error

__all__ = ["register", "tune_command"]


@exit_on_interrupt("rerun the same command to resume")
@exit_on_user_error
def tune_command(
    controller: Annotated[str, typer.Argument(
        metavar="CONTROLLER", help="OUTER+INNER, an alias (see `ddmr controllers`) or mpc.")],
    scenario: Annotated[list[str], typer.Option(
        "--scenario", metavar="S", help="Built-in name or TOML file. Repeatable.")],
    objective: Annotated[str, typer.Option(
        "--objective", metavar="M1,M2,...", help="Metrics to minimise, comma-separated.")],
    trials: Annotated[int, typer.Option("--trials", "-n", help="Trials in the study.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")],
    constraint: Annotated[list[str] | None, typer.Option(
        "--constraint", metavar="M<=B", help="Must hold on every run. Repeatable.")] = None,
    robust: Annotated[list[str] | None, typer.Option(
        "--robust", metavar="KEY=LOW:HIGH",
        help="A field drawn uniformly per robust sample. Repeatable.")] = None,
    samples: Annotated[int, typer.Option("--samples", help="Robust samples per trial.")] = 1,
    aggregate: Annotated[str, typer.Option(
        "--aggregate", help="Over a trial's runs: cvar (mean of the worst 25 %), mean or "
                            "worst.")] = "cvar",
    bound: Annotated[list[str] | None, typer.Option(
        "--bound", metavar="KEY=LOW:HIGH",
        help="Search range of a gain, e.g. controller.inner.k1=0.5:5. Repeatable.")] = None,
    search: Annotated[str, typer.Option(
        "--search", help="Whose declared ranges to search: outer, inner or outer,inner.")
    ] = "outer,inner",
    storage: Annotated[str | None, typer.Option(
        "--storage", metavar="URL",
        help="Database URL (postgresql://…) [default: sqlite in --out].")] = None,
    workers: Annotated[int, typer.Option("--workers", "-w", help="Local worker processes.")
                       ] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Sampler and robust-sample seed.")] = 0,
    batch: Annotated[int | None, typer.Option(
        "--batch", help="Trials per kernel call [default: enough for 256 runs, ≥ 8].")] = None,
    heartbeat: Annotated[float, typer.Option(
        "--heartbeat", help="Heartbeat interval [s]; a trial silent 3× as long is retried.")
    ] = 10.0,
    quiet: QuietOpt = False,
    force: Annotated[bool, typer.Option("--force", help="Write into --out even if ddmr did not "
                                                        "create it.")] = False,
) -> None:
    """Tune CONTROLLER's gains on the scenarios for the objectives; write the Pareto front."""
    from ddmr.config import load_scenario, validate_seed
    from ddmr.sim import rundir
    from ddmr.studies.tune import make_plan, open_study, run_search, storage_url, write_report

    seed = validate_seed(seed, "--seed")
    if batch is not None and batch < 1:
        raise UserError(f"--batch must be at least 1, got {batch}")
    plan = make_plan(controller, [load_scenario(s) for s in scenario], objectives=objective,
                     constraints=constraint or (), robust=robust or (), bounds=bound or (),
                     samples=samples, seed=seed, aggregate=aggregate,
                     search=[s.strip() for s in search.split(",")])
    out = rundir.claim(out, "tune", force=force)
    url = storage_url(out, storage)
    with display(quiet) as shown:
        stats = run_search(plan, url, trials, workers=workers, heartbeat=heartbeat,
                           batch=batch, progress=shown)
    study = open_study(plan, url, heartbeat=heartbeat, population=batch or 8)
    report = write_report(plan, study, out)
    typer.echo(f"{plan.controller}: {stats.trials} trial(s) run now, {report.feasible} "
               f"feasible in the study, {len(report.front)} on the front")
    if report.best is not None:
        typer.echo(f"best compromise: trial {report.best.number}: " + ", ".join(
            f"{o}={v:.4g}" for o, v in zip(plan.objectives, report.best.values)))
    typer.echo(f"wrote {out}/: " + ", ".join(p.name for p in report.files))


def register(app: typer.Typer) -> None:
    """Add `tune` to ``app``."""
    app.command("tune")(tune_command)
