"""`ddmr run`, `ddmr show`, `ddmr scenarios`: simulate one scenario, print one, list them.

``ddmr run`` writes one complete run into its output directory (``ddmr.sim.rundir``: written
beside it, fsynced, then moved into place; nothing of an earlier run stays):

* ``result.h5``: every trace with its unit, provenance and status (``ddmr.io``);
* ``summary.json``: final state, metrics, divergence, provenance;
* ``<stem>.png``: the figures of ``ddmr.plots.run_figures``;
* ``robot.gif`` with ``--animate``;
* ``.ddmr-output``: the marker that says ddmr made the directory.

Before anything is allocated the run's memory and time are estimated (``ddmr.sim.budget``) and
checked against ``--max-memory`` and ``--max-time``.

Exit status: 0 success, 2 a user's mistake (one ``error:`` line), 3 the run diverged (partial
results are still written).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ddmr.commands import naming
from ddmr.commands.progress import QuietOpt, display
from ddmr.errors import EXIT_DIVERGED, UserError, exit_on_user_error

__all__ = ["register", "run_command", "show_command", "scenarios_command", "output_dir_for",
           "write_run", "compile_phase", "described"]

DEFAULT_SCENARIO = "thesis-circle"

ScenarioArg = Annotated[str, typer.Argument(
    metavar="SCENARIO", help="Built-in name (see `ddmr scenarios`), a TOML file, or - for stdin.")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", "-s", metavar="KEY=VALUE",
    help="Override a field, e.g. --set robot.r=0.06 (value is a TOML literal). Repeatable.")]
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="Use --out even if it is a non-empty directory that ddmr did not create, or "
                    "holds another kind of ddmr output: its contents are replaced.")]
MaxMemoryOpt = Annotated[str | None, typer.Option(
    "--max-memory", metavar="SIZE",
    help="Refuse a run estimated to need more memory, e.g. 8G or 512M [default: half the "
         "RAM].")]
MaxTimeOpt = Annotated[float | None, typer.Option(
    "--max-time", metavar="SECONDS", min=0.0,
    help="Refuse a run estimated to take longer [default: no limit].")]


def output_dir_for(scenario, overrides=()) -> Path:
    """Default output directory of a run of ``scenario`` (a ``Scenario``) given ``--set``
    ``overrides``: ``runs/<name>``, or ``runs/<name>-<digest>`` (``ddmr.commands.naming``)."""
    from ddmr.config import scenario_to_dict

    return naming.run_dir(scenario.name, overrides, scenario_to_dict(scenario))


def compile_phase(what: str, seconds: float | None) -> str | None:
    """The progress phase of a first run's compile (``seconds`` None: nothing to compile)."""
    if seconds is None:
        return None
    return (f"compiling the simulation loop for {what} (first use on this machine, about "
            f"{seconds:.0f} s; later runs start at once)")


def described(scenario, overrides=()):
    """``scenario`` with ``(changed with --set KEY=VALUE ...)`` appended to its description for the
    ``overrides`` that change what is simulated (none given, or a ``description`` among them:
    ``scenario`` as it is)."""
    items = [" ".join(o.split()) for o in overrides
             if o.partition("=")[0].strip() not in naming.UNNAMED_KEYS]
    if not items or any(o.partition("=")[0].strip() == "description" for o in overrides):
        return scenario
    changes = " ".join(f"--set {item}" for item in items)
    text = f"{scenario.description} (changed with {changes})".strip()
    return scenario.model_copy(update={"description": text})


def write_run(result, out: Path, *, figures: bool = True,
              animate: bool = False) -> tuple[list[Path], dict]:
    """Write result.h5, summary.json, the figures (and robot.gif) for ``result`` into ``out``;
    return the paths written and the metrics."""
    from ddmr.analysis.metrics import compute_metrics
    from ddmr.sim import files as io

    prov = io.provenance(result)
    written = [out / "result.h5", out / "summary.json"]
    try:
        # traces first: they are the data, everything else is derived from them
        io.write_result_h5(written[0], result, prov)
        metrics = compute_metrics(result)
        io.write_summary(written[1], io.summary(result, metrics, prov))
        if figures:  # figures on their own Agg canvases: no backend, no pyplot
            from ddmr.analysis.plots import run_figures

            for stem, fig in run_figures(result).items():
                path = out / f"{stem}.png"
                with io.atomic_path(path) as tmp:
                    fig.savefig(tmp, format="png")
                written.append(path)
        if animate:
            from ddmr.analysis.animation import write_gif

            path = out / "robot.gif"
            with io.atomic_path(path) as tmp:
                write_gif(result, tmp)
            written.append(path)
    except OSError as exc:
        raise UserError(f"cannot write into {out}: {exc.strerror or exc}") from None
    return written, metrics


def _final_error(metrics: dict) -> str:
    """`, final position error … m` when the controller tracks a reference."""
    err = metrics.get("final_position_error")
    if err is None:
        return ""
    head = metrics.get("final_heading_error")
    head = math.nan if head is None else head
    return f", final position error {err:.4g} m, heading error {head:.4g} rad"


def _check_resources(resolved, record, figures: bool, max_memory: str | None,
                     max_time: float | None) -> None:
    """Refuse, before anything is allocated, a run over the memory or time budget, or one
    whose text cannot be written."""
    from ddmr.sim.budget import check_budget, estimate_resources, parse_size
    from ddmr.sim.files import check_text

    limit = None if max_memory is None else parse_size(max_memory)
    check_text(resolved.model_dump(mode="json"))
    check_budget(resolved, estimate_resources(resolved, record, figures=figures),
                 max_memory=limit, max_time=max_time, figures=figures)


def _simulate(resolved, record, progress):
    """The run: the compiled loop (its compile phase shown), or an MPC's Python loop, which
    keeps every sample (docs/mpc.md)."""
    from ddmr.sim.inputs import build_inputs
    from ddmr.sim.simulate import simulate, simulate_inputs

    if getattr(resolved.controller, "type", None) == "mpc":
        return simulate(resolved)
    inputs = build_inputs(resolved)
    phase = compile_phase(inputs.controller_name, inputs.compile_estimate())
    if phase is not None:
        progress(phase)
    return simulate_inputs(inputs, resolved, record=record)


@exit_on_user_error
def run_command(
    scenario: ScenarioArg = DEFAULT_SCENARIO,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Output directory [default: runs/<scenario name>, plus -<digest> "
                            "of the --set fields when there are any]; replaced as a whole by "
                            "each run.")] = None,
    set_: SetOpt = None,
    figures: Annotated[bool, typer.Option(help="Write the PNG figures.")] = True,
    animate: Annotated[bool, typer.Option(help="Also write robot.gif.")] = False,
    every: Annotated[int, typer.Option(
        "--every", min=1, help="Keep every K-th control sample in the traces (the metrics use "
                               "all of them); a long run needs K times less memory.")] = 1,
    metrics_only: Annotated[bool, typer.Option(
        "--metrics-only", help="Keep no traces: final state and metrics only (no figures).")
    ] = False,
    force: ForceOpt = False,
    max_memory: MaxMemoryOpt = None,
    max_time: MaxTimeOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Simulate SCENARIO and write traces (result.h5), summary.json and figures."""
    from ddmr.config import load_scenario
    from ddmr.sim import rundir

    resolved = load_scenario(scenario, set_ or ())
    record = None if metrics_only else every
    figures, animate = figures and not metrics_only, animate and not metrics_only
    _check_resources(resolved, record, figures, max_memory, max_time)
    out_dir = out if out is not None else output_dir_for(resolved, set_ or ())
    with rundir.staged(out_dir, "run", force=force) as tmp:
        with display(quiet) as progress:
            result = _simulate(resolved, record, progress)
        written, metrics = write_run(result, tmp, figures=figures, animate=animate)
    n = result.samples
    if result.divergence is not None:
        typer.echo(f"{result.divergence.message()}; partial results ({n} samples) in "
                   f"{out_dir}", err=True)
        raise typer.Exit(EXIT_DIVERGED)
    kept = "" if result.full else f", {len(result.t)} kept"
    T = resolved.sim.control_period
    typer.echo(f"{resolved.name}: simulated {(n - 1) * T:.6g} s ({n} samples{kept})"
               f"{_final_error(metrics)}")
    typer.echo(f"wrote {out_dir}/: " + ", ".join(p.name for p in written))


@exit_on_user_error
def show_command(
    scenario: ScenarioArg = DEFAULT_SCENARIO,
    set_: SetOpt = None,
) -> None:
    """Print SCENARIO fully resolved as TOML (which `ddmr run -` accepts); with --set, its
    description ends with "(changed with --set KEY=VALUE ...)"."""
    from ddmr.config import load_scenario, scenario_to_toml

    resolved = described(load_scenario(scenario, set_ or ()), set_ or ())
    typer.echo(scenario_to_toml(resolved), nl=False)


def scenarios_command() -> None:
    """List the built-in scenarios."""
    from ddmr.config import builtin_description, builtin_names

    names = builtin_names()
    width = max(map(len, names))
    for name in names:
        typer.echo(f"{name:<{width}}  {builtin_description(name)}")


def register(app: typer.Typer) -> None:
    """Add `run`, `show` and `scenarios` to ``app``."""
    app.command("run")(run_command)
    app.command("show")(show_command)
    app.command("scenarios")(scenarios_command)
