"""`ddmr compare`: run several controllers on identical scenarios and rank them.

    ddmr compare --controllers thesis,kanayama+pid [--scenario S ...] [--out DIR] [--quiet]
    ddmr compare thesis [--out DIR]          # built-in: every controller, the thesis scenarios
    ddmr compare thesis --tuned [--tune-trials N --tune-samples S ...]   # default vs tuned gains

``DIR`` defaults to ``runs/compare-<preset or controllers>[-<digest>]`` (``naming``).
Writes ``comparison.csv``, ``comparison.md``, ``comparison.json`` and overlay figures under
``DIR/figures/<scenario>/`` (see ``ddmr.studies.compare`` and docs/compare.md). Unknown
names: one ``error:`` line, exit status 2. Runs that diverge are recorded, not fatal. Ctrl-C
stops the workers: one line, exit status 130. ``--tuned`` (``tuned_compare``) tunes every
controller with one budget first, keeping the studies in ``DIR-tuning``, and writes the
comparison with default and with tuned gains and ``ranking.md``: whether the ranking changes.
"""

from __future__ import annotations

import shlex
import time
from pathlib import Path
from typing import Annotated

import typer

from ddmr.commands import naming
from ddmr.commands.interrupt import exit_on_interrupt
from ddmr.commands.progress import QuietOpt, display
from ddmr.commands.tuned_compare import (SeedOpt, TuneDirOpt, TunedOpt, TuneObjectiveOpt,
                                         TuneRobustOpt, TuneSamplesOpt, TuneScenarioOpt,
                                         TuneTrialsOpt)
from ddmr.errors import UserError, exit_on_user_error

__all__ = ["register", "compare_command", "PRESETS"]

PRESETS = ("thesis", "realistic")


@exit_on_interrupt("the workers are stopped; rerun the same command to compare again (--tuned "
                   "keeps its finished trials and resumes)")
@exit_on_user_error
def compare_command(
    preset: Annotated[str | None, typer.Argument(
        metavar="[PRESET]",
        help="'thesis': every available controller on the thesis scenarios, the clockwise "
             "circle, the straight line and the figure-eight, each with and without Table "
             "5.4's disturbances. 'realistic': every controller and the thesis cascade with "
             "anti-windup on the real robot presets (docs/robots.md).")] = None,
    controllers: Annotated[str | None, typer.Option(
        "--controllers", "-c", metavar="A,B,...",
        help="Comma-separated controller names (OUTER+INNER or an alias, e.g. "
             "thesis,kanayama+pid).")] = None,
    scenario: Annotated[list[str] | None, typer.Option(
        "--scenario", metavar="S",
        help="Built-in scenario, TOML file, or a scenario of the thesis set (circle-cw, line, "
             "figure-eight, NAME+disturbed); repeatable (default: the thesis set).")] = None,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", "-s", metavar="KEY=VALUE",
        help="Override a field of every scenario (TOML literal); repeatable.")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Output directory [default: runs/compare-<PRESET or controllers>, "
                            "plus -<digest> of the --scenario and --set arguments when there "
                            "are any].")] = None,
    jobs: Annotated[int | None, typer.Option(
        help="Worker processes (default: one per CPU).")] = None,
    figures: Annotated[bool, typer.Option(help="Write the overlay figures.")] = True,
    lost_tol: Annotated[float, typer.Option(
        help="Metres. A finished run lost track if its final or RMS position error exceeds "
             "min(LOST_TOL, max(its initial error, 0.1 m)).")] = 1.0,
    force: Annotated[bool, typer.Option("--force", help="Replace --out even if ddmr did not "
                                                        "create it.")] = False,
    quiet: QuietOpt = False,
    tuned: TunedOpt = False,
    tune_trials: TuneTrialsOpt = None,
    tune_samples: TuneSamplesOpt = None,
    tune_objective: TuneObjectiveOpt = None,
    tune_scenario: TuneScenarioOpt = None,
    tune_robust: TuneRobustOpt = None,
    tune_dir: TuneDirOpt = None,
    seed: SeedOpt = None,
) -> None:
    """Compare controllers on identical scenarios and seeds; write tables, figures, verdict."""
    from ddmr.commands import tuned_compare, tuned_gains
    from ddmr.sim import rundir
    from ddmr.studies import compare as cmp

    start = time.perf_counter()
    budget = tuned_compare.budget_from_options(tuned, tune_trials, tune_samples, tune_objective,
                                               tune_scenario, tune_robust, tune_dir, seed)
    if preset is not None and preset not in PRESETS:
        raise UserError(f"unknown comparison {preset!r}; built-in: {', '.join(PRESETS)}")
    if preset is None and controllers is None:
        raise UserError("give --controllers A,B,... or a built-in comparison (ddmr compare "
                        "thesis)")
    configs, scenarios = _selection(preset, controllers, scenario, budget is not None)
    names = list(configs)
    if out is None:
        label = (preset or "_".join(names)) + ("-tuned" if budget else "")
        out = naming.compare_dir(label, scenario or (), set_ or ())
    plans = tuned_gains.make_plans(list(configs), budget, set_ or ()) if budget else None
    staging = rundir.stage(out, "compare", force=force, in_place=True)  # before simulating
    featured = [n for n in ("thesis", "thesis-literal", "fierro-lewis", "gftsm-any")
                if n in configs] if len(configs) > cmp.MAX_FIGURE_LINES else None
    fig_dir = (out / "tuned" if budget else out) / "figures" if figures else None
    kwargs = dict(jobs=jobs, figure_dir=fig_dir, featured=featured, lost_tol=lost_tol)
    command = _command(preset, controllers, scenario, set_, out,
                       tuned_compare.budget_argv(budget, tune_dir))
    line = None
    with display(quiet) as progress:
        if budget is not None:
            comp, line, paths = tuned_compare.run_tuned(
                configs, scenarios, budget, plans, out=out, tune_dir=tune_dir, staging=staging,
                overrides=set_ or (), compare_kwargs=kwargs, progress=progress, command=command)
        else:
            comp = cmp.run_comparison(configs, scenarios, overrides=set_ or (),
                                      progress=progress, **kwargs)
            paths = cmp.write_comparison(comp, out, command=command)
            staging.commit()
    _print_summary(comp, line, paths, fig_dir, time.perf_counter() - start)


def _selection(preset: str | None, controllers: str | None, scenario: list[str] | None,
               tuned: bool) -> tuple[dict, list]:
    """The controllers (name -> configuration) and scenarios a comparison runs."""
    from ddmr.studies import compare as cmp

    realistic = preset == "realistic"
    if realistic and tuned:
        raise UserError("--tuned tunes on one scenario set for every controller; 'realistic' "
                        "has a robot per preset: tune with ddmr tune --scenario "
                        "turtlebot3-burger-circle … and compare with --controllers")
    if controllers is not None:
        configs = cmp.resolve_controllers(controllers.split(","))
    else:
        configs = cmp.realistic_controllers() if realistic else cmp.resolve_controllers(
            cmp.thesis_controllers())
        # the MPC baseline (docs/mpc.md); --tuned tunes it in its Python loop (docs/mpc.md)
        configs.update(cmp.resolve_controllers(["mpc"]))
    scenarios = scenario if scenario else (cmp.realistic_scenarios() if realistic
                                           else cmp.thesis_scenarios())
    return configs, scenarios


def _print_summary(comp, line: str | None, paths: list[Path], fig_dir: Path | None,
                   elapsed: float) -> None:
    """The verdict (and, with --tuned, the ranking's), the run count, time and files."""
    from ddmr.studies import compare as cmp

    print(cmp.verdict(comp) + (f"\n\nDefault against tuned gains: {line}." if line else ""))
    print(f"\n{len(comp.runs)} runs in {elapsed:.1f} s; wrote " + ", ".join(str(p) for p in paths)
          + (f" and {sum(len(f) for f in comp.figures.values())} figures under {fig_dir}"
             if comp.figures else ""))


def _command(preset: str | None, controllers: str | None, scenario: list[str] | None,
             set_: list[str] | None, out: Path, extra: list[str]) -> str:
    """The command line recorded in the outputs."""
    argv = ([preset] if preset else []) + (["--controllers", controllers] if controllers else [])
    argv += [a for s in scenario or () for a in ("--scenario", s)]
    argv += [a for s in set_ or () for a in ("--set", s)] + ["--out", str(out)] + extra
    return "ddmr compare " + " ".join(shlex.quote(a) for a in argv)


def register(app: typer.Typer) -> None:
    """Add this module's commands to ``app``."""
    app.command("compare")(compare_command)
