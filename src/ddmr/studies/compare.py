"""Compare controllers on identical scenarios: tables, overlay figures and a written verdict.

Every controller runs on every scenario with the scenario's plant, reference, initial state,
disturbance, timing and seed; only ``[controller]`` is replaced by the named controller's
configuration (``ddmr.control.registry``), keeping the scenario's ``torque_limit`` and
``model`` when it sets them. Each run is measured by ``ddmr.metrics.compute_metrics``.

Ranking. Every ranked column (``COLUMNS``) is lower-is-better. Within each scenario, the best
value of a column is the minimum over the runs whose status is ``ok``; values within the column's
resolution (``Column.tie``) of it tie and share the mark. A run is

* ``diverged`` when the kernel stopped it (NaN/Inf or a state beyond 1e10), and
* ``lost`` when it finished but its final or its RMS position error exceeds
  ``min(lost_tol, max(initial position error, LOST_FLOOR))``: it ended, or on average stayed,
  farther from the reference than it started (or than 10 cm, if it started closer), or more
  than ``lost_tol`` (1 m) away;

neither ever wins a column (a low torque from not tracking is not a win), and a ``None``
(undefined, never reached) value never wins either.

``run_comparison`` returns a ``Comparison``; ``write_comparison`` writes ``comparison.csv``,
``comparison.md``, ``comparison.json`` and ``figures/<scenario>/{paths,errors,torques}.png``.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io as _io
import json
import math
import multiprocessing
import os
import re
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

import ddmr
from ddmr.errors import UserError
from ddmr.config import builtin_names, load_scenario, scenario_to_dict, scenario_to_toml
from ddmr.config.schema import (CircleReference, FigureEightReference, LineReference,
                                   Scenario)
from ddmr.sim.results import Divergence

__all__ = ["Column", "COLUMNS", "HEADLINE", "RunRecord", "Comparison", "DEFAULT_LOST_TOL",
           "LOST_FLOOR", "THESIS_SCENARIOS", "lost_threshold", "resolve_controllers",
           "resolve_scenario", "thesis_controllers", "thesis_scenarios",
           "with_controller", "run_comparison", "write_comparison", "verdict", "safe_name"]

DEFAULT_LOST_TOL = 1.0  # [m] a finished run farther than this from the reference lost track
LOST_FLOOR = 0.1  # [m] ... as did one that ends farther than max(its start error, this)
MAX_FIGURE_LINES = 8  # runs per overlay figure (more are unreadable with 10 colours)

THESIS_SCENARIOS = ("thesis-circle", "thesis-circle-from-1-1-0", "thesis-circle-from-2-1-30deg",
                    "thesis-circle-from-1-0-60deg", "thesis-circle-omega2")
_DISTURBED_BUILTIN = "thesis-disturbed"  # = thesis-circle with Table 5.4's disturbances


@dataclass(frozen=True)
class Column:
    """A table column: the max over the ``parts`` metrics of ``compute_metrics`` (both wheels,
    say). If ``ranked``, lower is better and values within ``tie`` (absolute, in ``unit``) of
    the best tie; an unranked column is shown but never marked."""

    key: str
    title: str
    unit: str
    parts: tuple[str, ...]
    tie: float
    ranked: bool = True

    def value(self, metrics: Mapping[str, Any]) -> float | None:
        """The column's value for one run's metrics; None if any part is None or missing."""
        vals = [metrics.get(p) for p in self.parts]
        if any(v is None or not math.isfinite(float(v)) for v in vals):
            return None
        return float(max(float(v) for v in vals))


COLUMNS: tuple[Column, ...] = (
    Column("final_position_error", "final position error", "m", ("final_position_error",), 1e-6),
    Column("final_heading_error", "final heading error", "rad", ("final_heading_error",), 1e-6),
    Column("time_position_within", "time to stay within pos. tol.", "s",
           ("time_position_within",), 1e-3),
    Column("time_heading_within", "time to stay within heading tol.", "s",
           ("time_heading_within",), 1e-3),
    Column("iae_position", "IAE", "m s", ("iae_position",), 1e-9),
    Column("ise_position", "ISE", "m^2 s", ("ise_position",), 1e-12),
    Column("itae_position", "ITAE", "m s^2", ("itae_position",), 1e-9),
    Column("rms_position_error", "RMS position error", "m", ("rms_position_error",), 1e-9),
    Column("peak_tau", "peak torque", "N m", ("peak_tau_r", "peak_tau_l"), 1e-3),
    Column("peak_tau_after_first", "peak torque after t = 0", "N m",
           ("peak_tau_r_after_first", "peak_tau_l_after_first"), 1e-3),
    Column("rms_tau", "RMS torque", "N m", ("rms_tau_r", "rms_tau_l"), 1e-3),
    Column("energy", "energy", "J", ("energy",), 1e-3),
    Column("chattering", "chattering index after t = 0", "N m/s",
           ("chattering_r_after_first", "chattering_l_after_first"), 1e-3),
    Column("spectral_share", "torque power above 50 Hz", "1",
           ("spectral_share_r", "spectral_share_l"), 1e-4),
    Column("switching_rate", "switching rate of s", "1/s",
           ("switching_rate_r", "switching_rate_l"), 1e-3),
    Column("reaching_time", "reaching time of |s| < band", "s",
           ("reaching_time_r", "reaching_time_l"), 1e-3),
    # only the thesis inner law has a G' guard; the others report 0, which is no merit
    Column("guard_count", "G' guard count", "1", ("guard_count",), 0.0, ranked=False),
)
_COLUMN = {c.key: c for c in COLUMNS}

# the criteria the verdict summarises: (column key, phrase)
HEADLINE: tuple[tuple[str, str], ...] = (
    ("final_position_error", "lowest final position error"),
    ("time_position_within", "fastest convergence (time to stay within the position tolerance)"),
    ("chattering", "least chattering (torque total variation after t = 0)"),
    ("energy", "least energy"),
)


@dataclass(frozen=True)
class RunRecord:
    """One controller on one scenario: its raw metrics, ranked values and status."""

    scenario: str
    controller: str
    metrics: dict[str, Any]
    values: dict[str, float | None]
    divergence: Divergence | None
    status: str  # "ok", "lost" or "diverged"
    initial_error: float = math.nan  # [m] position error at t = 0
    lost_threshold: float = math.nan  # [m] final position error above which it is "lost"

    @property
    def status_text(self) -> str:
        if self.divergence is not None:
            return f"diverged at t = {self.divergence.time:.4g} s ({self.divergence.signal})"
        if self.status == "lost":
            final = self.values["final_position_error"]
            which = ("final" if final is None or final > self.lost_threshold else "RMS")
            value = final if which == "final" else self.values["rms_position_error"]
            return (f"lost track: {which} position error {_fmt(value)} m > "
                    f"{self.lost_threshold:.3g} m")
        return "ok"


@dataclass(frozen=True)
class Comparison:
    """Every run of a comparison, the per-scenario best marks and the verdict."""

    controllers: tuple[str, ...]
    controller_configs: dict[str, Any]
    scenarios: tuple[Scenario, ...]
    runs: tuple[RunRecord, ...]
    lost_tol: float
    figures: dict[str, dict[str, str]] = field(default_factory=dict)  # scenario -> kind -> path
    elapsed_s: float = 0.0
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def run(self, scenario: str, controller: str) -> RunRecord:
        index = self._cache.get("index")
        if index is None:
            index = self._cache["index"] = {(r.scenario, r.controller): r for r in self.runs}
        return index[(scenario, controller)]

    def scenario_runs(self, scenario: str) -> list[RunRecord]:
        return [r for r in self.runs if r.scenario == scenario]

    def best(self, scenario: str, column: str) -> list[str]:
        """Controllers holding the best (lowest, ties within resolution) value of ``column`` on
        ``scenario``; only ``ok`` runs with a value compete. Empty if none does."""
        key = ("best", scenario, column)
        if key not in self._cache:
            self._cache[key] = self._best(scenario, column)
        return list(self._cache[key])

    def _best(self, scenario: str, column: str) -> list[str]:
        col = _COLUMN[column]
        if not col.ranked:
            return []
        cands = [(r.values[column], r.controller) for r in self.scenario_runs(scenario)
                 if r.status == "ok" and r.values[column] is not None]
        if not cands:
            return []
        low = min(v for v, _ in cands)
        tol = max(col.tie, 1e-9 * abs(low))
        return [c for v, c in cands if v <= low + tol]

    def best_columns(self, scenario: str, controller: str) -> list[str]:
        return [c.key for c in COLUMNS if controller in self.best(scenario, c.key)]

    @property
    def scenario_names(self) -> list[str]:
        return [s.name for s in self.scenarios]


# ---------------------------------------------------------------------------------------------
# controllers and scenarios

def resolve_controllers(names: Sequence[str]) -> dict[str, Any]:
    """Name -> validated ``CascadeController`` for each name (``ddmr.control.registry``);
    ``UserError`` naming the unknown one."""
    from ddmr.config.registry import controller_config

    out: dict[str, Any] = {}
    for name in names:
        name = name.strip()
        if not name:
            raise UserError("empty controller name in --controllers")
        if name in out:
            continue
        try:
            out[name] = controller_config(name)
        except ValueError as exc:
            raise UserError(str(exc).splitlines()[0]) from None
    if not out:
        raise UserError("no controllers to compare")
    return out


def thesis_controllers() -> list[str]:
    """Every distinct available controller: the aliases first, then each ``OUTER+INNER``
    pairing whose configuration no earlier name already gives."""
    from ddmr.config.registry import available_controllers, controller_config

    names: list[str] = []
    seen: list[dict] = []
    for name in available_controllers():
        dump = controller_config(name).model_dump()
        if dump not in seen:
            seen.append(dump)
            names.append(name)
    return names


def with_controller(scenario: Scenario, controller: Any) -> Scenario:
    """``scenario`` with its ``[controller]`` replaced by ``controller``, keeping the scenario's
    ``torque_limit`` (when finite) and ``model`` (when set)."""
    old = scenario.controller
    update: dict[str, Any] = {}
    limit = getattr(old, "torque_limit", math.inf)
    if math.isfinite(limit) and "torque_limit" in type(controller).model_fields:
        update["torque_limit"] = limit
    if getattr(old, "model", None) is not None and "model" in type(controller).model_fields:
        update["model"] = old.model
    ctrl = controller.model_copy(update=update) if update else controller
    data = scenario_to_dict(scenario)
    data["controller"] = ctrl.model_dump(mode="python", exclude_none=True)
    return Scenario.model_validate(data)


def _disturbed(scenario: Scenario, template: Scenario) -> Scenario:
    data = scenario_to_dict(scenario)
    data["name"] = f"{scenario.name}+disturbed"
    data["description"] = f"{scenario.description}; with Table 5.4's disturbances"
    data["disturbance"] = scenario_to_dict(template)["disturbance"]
    data["seed"] = template.seed
    return Scenario.model_validate(data)


def _new_reference_scenarios(base: Scenario) -> list[Scenario]:
    """Clockwise circle, straight line and figure-eight on the thesis robot and timing."""
    data = scenario_to_dict(base)
    specs = [
        ("circle-cw",
         "Clockwise circle (omega = -1 rad/s), centre (1, 1), radius 1, from (0, 0, 0)",
         CircleReference(omega=-1.0), {"x": 0.0, "y": 0.0, "theta": 0.0}, 10.0),
        ("line", "Straight line y = 0 at 0.5 m/s, starting 0.5 m to its left, heading along it",
         LineReference(), {"x": 0.0, "y": 0.5, "theta": 0.0}, 10.0),
        ("figure-eight", "Figure-eight (Gerono, A = 2 m, omega = 0.5 rad/s, one period), "
         "from (-0.5, 0, 0)", FigureEightReference(), {"x": -0.5, "y": 0.0, "theta": 0.0}, 12.5),
    ]
    out = []
    for name, desc, ref, start, t_final in specs:
        d = dict(data, name=name, description=desc,
                 reference=ref.model_dump(mode="python"),
                 initial=dict(data.get("initial", {}), **start),
                 sim=dict(data.get("sim", {}), t_final=t_final))
        out.append(Scenario.model_validate(d))
    return out


def thesis_scenarios() -> list[Scenario]:
    """The built-in comparison: the thesis scenarios and the clockwise circle, straight line and
    figure-eight, each without and with Table 5.4's disturbances (16 scenarios)."""
    plain = [load_scenario(n) for n in THESIS_SCENARIOS]
    plain += _new_reference_scenarios(plain[0])
    template = load_scenario(_DISTURBED_BUILTIN)
    out = []
    for sc in plain:
        out.append(sc)
        out.append(template if sc.name == "thesis-circle" else _disturbed(sc, template))
    return out


def resolve_scenario(source: Scenario | str, overrides: Sequence[str] = ()) -> Scenario:
    """``load_scenario(source, overrides)``, also accepting the names of the scenarios that
    ``thesis_scenarios`` builds (``circle-cw``, ``line+disturbed``, …)."""
    if (isinstance(source, str) and source != "-" and source not in builtin_names()
            and not Path(source).exists()):
        extra = {sc.name: sc for sc in thesis_scenarios()}
        if source in extra:
            return load_scenario(extra[source], overrides)
        if "/" not in source and not source.endswith(".toml"):
            raise UserError(f"unknown scenario {source!r}: not a file, and not a built-in "
                            f"({', '.join(builtin_names())}) or comparison scenario "
                            f"({', '.join(n for n in extra if n not in builtin_names())})")
    return load_scenario(source, overrides)


def safe_name(name: str) -> str:
    """``name`` made safe as a directory name."""
    return re.sub(r"[^A-Za-z0-9._+-]+", "_", name).strip("._") or "scenario"


def _unique_names(scenarios: Sequence[Scenario]) -> list[Scenario]:
    seen: dict[str, int] = {}
    out = []
    for sc in scenarios:
        n = seen.get(sc.name, 0) + 1
        seen[sc.name] = n
        out.append(sc if n == 1 else sc.model_copy(update={"name": f"{sc.name}#{n}"}))
    return out


# ---------------------------------------------------------------------------------------------
# running

def lost_threshold(initial_error: float, lost_tol: float = DEFAULT_LOST_TOL) -> float:
    """Final position error [m] above which a finished run counts as having lost track."""
    return min(lost_tol, max(initial_error, LOST_FLOOR))


def _record(scenario: str, controller: str, result: Any, lost_tol: float) -> RunRecord:
    from ddmr.analysis.metrics import compute_metrics, tracking_errors

    metrics = compute_metrics(result)
    values = {c.key: c.value(metrics) for c in COLUMNS}
    initial = float(tracking_errors(result)[0][0])
    threshold = lost_threshold(initial, lost_tol)
    errs = (values["final_position_error"], values["rms_position_error"])
    if result.divergence is not None:
        status = "diverged"
    elif any(e is None or e > threshold for e in errs):
        status = "lost"
    else:
        status = "ok"
    return RunRecord(scenario=scenario, controller=controller, metrics=metrics, values=values,
                     divergence=result.divergence, status=status, initial_error=initial,
                     lost_threshold=threshold)


def _featured(records: list[RunRecord], featured: Sequence[str]) -> list[str]:
    """Which runs the overlay figures show: the ``featured`` controllers, then the others in
    order of (finished-and-tracking first, time to stay within tolerance, final error)."""
    names = [r.controller for r in records]
    chosen = [n for n in featured if n in names][:MAX_FIGURE_LINES]

    def key(r: RunRecord) -> tuple:
        t = r.values["time_position_within"]
        e = r.values["final_position_error"]
        return (r.status != "ok", math.inf if t is None else t, math.inf if e is None else e)

    for r in sorted(records, key=key):
        if len(chosen) >= MAX_FIGURE_LINES:
            break
        if r.controller not in chosen:
            chosen.append(r.controller)
    return [n for n in names if n in chosen]


def _figures(results: dict[str, Any], records: list[RunRecord], names: list[str],
             directory: Path) -> dict[str, str]:
    from ddmr.sim.files import atomic_path
    from ddmr.analysis.plots import plot_errors_overlay, plot_paths_overlay, plot_torques_overlay

    directory.mkdir(parents=True, exist_ok=True)
    runs = [results[n] for n in names]
    status = {r.controller: r.status for r in records}
    figs = {"paths": plot_paths_overlay(runs, names),
            "errors": plot_errors_overlay(runs, names),
            "torques": plot_torques_overlay(runs, names)}
    # keep the path plot on the reference when a shown run went far away (> 3x its size)
    tracking = [results[n] for n in names if status[n] == "ok"]
    near = [(r.signal("x_d"), r.signal("y_d")) for r in runs]
    near += [(r.signal("x"), r.signal("y")) for r in tracking]
    lo_x, hi_x = min(x.min() for x, _ in near), max(x.max() for x, _ in near)
    lo_y, hi_y = min(y.min() for _, y in near), max(y.max() for _, y in near)
    size = max(hi_x - lo_x, hi_y - lo_y, 0.5)
    far = max(max(np.nanmax(np.abs(r.signal("x") - 0.5 * (lo_x + hi_x))),
                  np.nanmax(np.abs(r.signal("y") - 0.5 * (lo_y + hi_y)))) for r in runs)
    if far > 3.0 * size:
        ax = figs["paths"].axes[0]
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(lo_x - 0.1 * size, hi_x + 0.1 * size)
        ax.set_ylim(lo_y - 0.1 * size, hi_y + 0.1 * size)
        ax.set_title("Paths (axes fitted to the reference and the runs that track it)")
    # likewise fit the torque axes to the tracking runs (after the t = 0 transient)
    if tracking and len(tracking) < len(runs):
        for ax, name in zip(figs["torques"].axes, ("tau_r", "tau_l")):
            tails = np.concatenate([r.signal(name)[r.t >= 0.5] for r in tracking])
            tails = tails[np.isfinite(tails)]
            if tails.size:
                lo, hi = float(tails.min()), float(tails.max())
                pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
                ax.set_ylim(lo - pad, hi + pad)
                ax.set_title(f"{ax.get_title()}; runs that diverged or lost track may be off "
                             "scale", fontsize=8)
    for fig in figs.values():
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is not None:
                # loc="best" scans every line point: most of a figure's cost with 8 long runs
                legend.set_loc("upper right")
    paths = {}
    for kind, fig in figs.items():
        path = directory / f"{kind}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=100)
        paths[kind] = str(path)
    return paths


def _scenario_task(args: tuple) -> tuple[list[RunRecord], dict[str, str]]:
    """Run every controller on one scenario (a worker's unit of work)."""
    from ddmr.sim import simulate

    scenario, controllers, lost_tol, fig_dir, featured = args
    results: dict[str, Any] = {}
    records: list[RunRecord] = []
    for name, config in controllers.items():
        result = simulate(with_controller(scenario, config))
        records.append(_record(scenario.name, name, result, lost_tol))
        results[name] = result
    figures: dict[str, str] = {}
    if fig_dir is not None:
        shown = _featured(records, featured)
        figures = _figures({n: results[n] for n in shown}, records, shown, Path(fig_dir))
    return records, figures


def _pool_context():
    methods = multiprocessing.get_all_start_methods()
    # fork shares the parent's already-compiled numba kernels; elsewhere spawn
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def run_comparison(controllers: Sequence[str] | Mapping[str, Any],
                   scenarios: Sequence[Scenario | str], *, lost_tol: float = DEFAULT_LOST_TOL,
                   figure_dir: str | os.PathLike | None = None,
                   featured: Sequence[str] | None = None, jobs: int | None = None,
                   overrides: Sequence[str] = ()) -> Comparison:
    """Run every controller on every scenario.

    ``controllers``: names (resolved by the registry) or name -> ``CascadeController``.
    ``scenarios``: ``Scenario`` objects or names/paths for ``load_scenario`` (with
    ``overrides``). ``figure_dir``: write overlay figures under ``figure_dir/<scenario>/``
    (None: no figures). ``featured``: controllers always shown in figures (default: the first
    eight). ``jobs``: worker processes (default: min(CPUs, scenarios); 1 runs in-process).
    """
    start = time.perf_counter()
    configs = (dict(controllers) if isinstance(controllers, Mapping)
               else resolve_controllers(controllers))
    scs = _unique_names([resolve_scenario(s, overrides) for s in scenarios])
    if not scs:
        raise UserError("no scenarios to compare")
    if not (lost_tol > 0.0):
        raise UserError(f"lost_tol must be positive, got {lost_tol!r}")
    featured = list(configs)[:MAX_FIGURE_LINES] if featured is None else list(featured)
    tasks = [(sc, configs, lost_tol,
              None if figure_dir is None else str(Path(figure_dir) / safe_name(sc.name)),
              featured) for sc in scs]
    jobs = min(os.cpu_count() or 1, len(tasks)) if jobs is None else max(1, int(jobs))
    if jobs == 1 or len(tasks) == 1:
        done = [_scenario_task(t) for t in tasks]
    else:
        _warm_up(scs[0], next(iter(configs.values())))
        with ProcessPoolExecutor(max_workers=jobs, mp_context=_pool_context()) as pool:
            done = list(pool.map(_scenario_task, tasks))
    runs = tuple(r for records, _ in done for r in records)
    figures = {sc.name: figs for sc, (_, figs) in zip(scs, done) if figs}
    return Comparison(controllers=tuple(configs), controller_configs=configs,
                      scenarios=tuple(scs), runs=runs, lost_tol=lost_tol, figures=figures,
                      elapsed_s=time.perf_counter() - start)


def _warm_up(scenario: Scenario, config: Any) -> None:
    """Load the compiled kernels once in the parent so that forked workers inherit them."""
    from ddmr.analysis.metrics import compute_metrics
    from ddmr.sim import simulate

    short = scenario.model_copy(update={"sim": scenario.sim.model_copy(
        update={"t_final": 10 * scenario.sim.control_period})})
    compute_metrics(simulate(with_controller(short, config)))


# ---------------------------------------------------------------------------------------------
# verdict

def _fmt(v: float | None) -> str:
    return "—" if v is None else f"{v:.4g}"


def _wins(comp: Comparison, column: str) -> dict[str, list[str]]:
    """controller -> scenarios where it holds the best ``column`` value (ties shared)."""
    wins: dict[str, list[str]] = {c: [] for c in comp.controllers}
    for sc in comp.scenario_names:
        for c in comp.best(sc, column):
            wins[c].append(sc)
    return wins


def _leaders(wins: dict[str, list[str]], k: int = 3) -> list[tuple[str, int]]:
    """Every controller with the most wins, then the next ``k``."""
    ranked = sorted(((c, len(s)) for c, s in wins.items() if s), key=lambda x: (-x[1], x[0]))
    n_top = sum(1 for _, n in ranked if ranked and n == ranked[0][1])
    return ranked[:n_top + k]


def verdict(comp: Comparison, *, thesis: str = "thesis") -> str:
    """A short verdict generated from the table (markdown bullet list). Win counts are numbers
    of scenarios where a controller holds the column's best value; ties share the win."""
    n_sc = len(comp.scenarios)
    lines: list[str] = []
    for column, phrase in HEADLINE:
        wins = _wins(comp, column)
        leaders = _leaders(wins)
        if not leaders:
            lines.append(f"- **{phrase.capitalize()}**: no run tracked any scenario.")
            continue
        top = leaders[0][1]
        first = [c for c, n in leaders if n == top]
        rest = ", ".join(f"{c} {n}" for c, n in leaders if n != top)
        lines.append(f"- **{phrase.capitalize()}**: {' and '.join(first)} on {top} of {n_sc} "
                     f"scenarios" + (f"; next: {rest}" if rest else "") + ".")
    # overall: headline wins summed
    total: dict[str, int] = {c: 0 for c in comp.controllers}
    for column, _ in HEADLINE:
        for c, s in _wins(comp, column).items():
            total[c] += len(s)
    robust = [c for c in comp.controllers
              if all(comp.run(sc, c).status == "ok" for sc in comp.scenario_names)]
    best_total = max(total.values()) if total else 0
    if best_total:
        overall = [c for c, n in total.items() if n == best_total]
        lines.append(f"- **Most headline wins** ({len(HEADLINE)} criteria × {n_sc} scenarios): "
                     f"{' and '.join(overall)} with {best_total}.")
    lines.append(f"- **Tracked every scenario** (never diverged or lost track): "
                 f"{len(robust)} of {len(comp.controllers)} controllers"
                 + (f" ({_short_list(robust)})." if robust else "."))
    if thesis in comp.controllers:
        lines.extend(_thesis_lines(comp, thesis))
    bad = [r for r in comp.runs if r.status != "ok"]
    if bad:
        by_ctrl: dict[str, list[RunRecord]] = {}
        for r in bad:
            by_ctrl.setdefault(r.controller, []).append(r)
        n_div = sum(r.status == "diverged" for r in bad)
        lines.append(f"- **Diverged or lost track**: {len(bad)} of {len(comp.runs)} runs "
                     f"({n_div} diverged, {len(bad) - n_div} lost track).")
        lines.extend(_failure_lines(comp))
        lines.append("- **Every diverged or lost run**, by controller:")
        for c, rs in by_ctrl.items():
            lines.append(f"  - {c}: " + "; ".join(f"{r.scenario} ({r.status_text})" for r in rs))
    else:
        lines.append("- **Diverged or lost track**: none.")
    return "\n".join(lines)


def _failure_lines(comp: Comparison) -> list[str]:
    """Per scenario with failures: how many controllers failed, and the outer laws that failed
    with every inner law they were paired with."""
    outer = {c: getattr(getattr(cfg, "outer", None), "law", c)
             for c, cfg in comp.controller_configs.items()}
    groups: dict[str, list[str]] = {}
    for c in comp.controllers:
        groups.setdefault(outer[c], []).append(c)
    out = []
    for sc in comp.scenario_names:
        failed = [c for c in comp.controllers if comp.run(sc, c).status != "ok"]
        if not failed:
            continue
        whole = [o for o, cs in groups.items() if len(cs) > 1 and all(c in failed for c in cs)]
        others = [c for c in failed if outer[c] not in whole]
        text = f"  - {sc}: {len(failed)} of {len(comp.controllers)} controllers fail"
        if whole:
            text += f", among them every one with outer law {', '.join(whole)}"
        if others:
            text += ("; also " if whole else ": ") + _short_list(others)
        out.append(text)
    return out


def _short_list(names: Sequence[str], k: int = 12) -> str:
    return ", ".join(names[:k]) + (f", … ({len(names) - k} more)" if len(names) > k else "")


def _thesis_lines(comp: Comparison, thesis: str) -> list[str]:
    out = []
    lost = [sc for sc in comp.scenario_names if comp.run(sc, thesis).status != "ok"]
    ok = [sc for sc in comp.scenario_names if sc not in lost]
    for column, phrase in HEADLINE[:3]:
        wins = _wins(comp, column)[thesis]
        losses = []
        for sc in ok:
            if sc in wins:
                continue
            winners = comp.best(sc, column)
            if winners:
                losses.append(f"{sc} ({_fmt(comp.run(sc, thesis).values[column])} vs "
                              f"{_fmt(comp.run(sc, winners[0]).values[column])} "
                              f"{_COLUMN[column].unit} by {winners[0]})")
        text = (f"- **{thesis}**, {phrase}: best on {len(wins)} of {len(comp.scenarios)}"
                + (f" ({', '.join(wins)})" if wins else ""))
        if losses:
            text += f"; behind on {len(losses)}: " + "; ".join(losses[:4])
            text += f"; … ({len(losses) - 4} more)" if len(losses) > 4 else ""
        out.append(text + ".")
    if lost:
        out.append(f"- **{thesis}** fails on {len(lost)} of {len(comp.scenarios)} scenarios: "
                   + "; ".join(f"{sc} ({comp.run(sc, thesis).status_text})" for sc in lost)
                   + ".")
    return out


# ---------------------------------------------------------------------------------------------
# writing

def _raw_keys(comp: Comparison) -> list[str]:
    """Scalar metric keys of ``compute_metrics`` (in first-seen order), not already columns."""
    keys: list[str] = []
    for r in comp.runs:
        for k, v in r.metrics.items():
            if (k not in keys and k not in _COLUMN and k != "diverged"
                    and (v is None or isinstance(v, (int, float)))):
                keys.append(k)
    return keys


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)
    return str(v)


def comparison_csv(comp: Comparison) -> str:
    """The flat table: one row per scenario × controller; ranked columns, then every other
    scalar metric, then ``best`` (the ranked columns this row wins, ``;``-separated)."""
    raw = _raw_keys(comp)
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["scenario", "controller", "status", "divergence_time", "divergence_signal"]
               + [c.key for c in COLUMNS] + raw + ["best"])
    for r in comp.runs:
        div = r.divergence
        w.writerow([r.scenario, r.controller, r.status,
                    "" if div is None else repr(div.time), "" if div is None else div.signal]
                   + [_csv_value(r.values[c.key]) for c in COLUMNS]
                   + [_csv_value(r.metrics.get(k)) for k in raw]
                   + [";".join(comp.best_columns(r.scenario, r.controller))])
    return buf.getvalue()


def _md_table(comp: Comparison, scenario: str) -> list[str]:
    head = "| controller | status | " + " | ".join(
        f"{c.title} [{c.unit}]" for c in COLUMNS) + " |"
    lines = [head, "|" + "---|" * (len(COLUMNS) + 2)]
    best = {c.key: set(comp.best(scenario, c.key)) for c in COLUMNS}
    for r in comp.scenario_runs(scenario):
        cells = []
        for c in COLUMNS:
            text = _fmt(r.values[c.key])
            cells.append(f"**{text}**" if r.controller in best[c.key] else text)
        lines.append(f"| {r.controller} | {r.status_text} | " + " | ".join(cells) + " |")
    return lines


def _md_summary(comp: Comparison) -> list[str]:
    heads = [c for c, _ in HEADLINE]
    lines = ["| controller | ok | lost track | diverged | "
             + " | ".join(f"best {_COLUMN[h].title}" for h in heads) + " |",
             "|" + "---|" * (4 + len(heads))]
    wins = {h: _wins(comp, h) for h in heads}
    for c in comp.controllers:
        st = [comp.run(sc, c).status for sc in comp.scenario_names]
        lines.append(f"| {c} | {st.count('ok')} | {st.count('lost')} | {st.count('diverged')} | "
                     + " | ".join(str(len(wins[h][c])) for h in heads) + " |")
    return lines


def comparison_markdown(comp: Comparison, *, command: str | None = None,
                        base: Path | None = None) -> str:
    n_sc, n_c = len(comp.scenarios), len(comp.controllers)
    lines = ["# Controller comparison", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    lines += [f"{n_c} controllers × {n_sc} scenarios = {len(comp.runs)} runs, ddmr "
              f"{ddmr.__version__}, {comp.elapsed_s:.1f} s.", "", "## Verdict", "",
              verdict(comp), "", "## How to read the tables", "",
              "Every column except the G' guard count (shown, not ranked: only the thesis "
              "inner law has the guard) is ranked, and **lower is better**. In each scenario the best value of a "
              "column is in **bold**; values within the column's resolution of the best (e.g. "
              "1 µm for position errors, 1 ms for times, 1 mN m for torques) tie and are all "
              "bold. Runs that diverged or lost track (ended, or on average (RMS) "
              f"stayed, farther from the reference than they started, or than {LOST_FLOOR:g} m if they started closer, or "
              f"more than {comp.lost_tol:g} m away) and undefined values (—: never reached, "
              "not reported) "
              "never win. Columns that cover both wheels take the worse (larger) wheel. "
              "Switching rate, reaching time and guard count are measured on each inner law's "
              "own sliding variable, so they compare like with like only between sliding-mode "
              "laws.", "", "## Summary", ""]
    lines += _md_summary(comp)
    lines += ["", "## Results per scenario", ""]
    for sc in comp.scenarios:
        lines += [f"### {sc.name}", "", sc.description or "", ""]
        figs = comp.figures.get(sc.name, {})
        if figs:
            links = []
            for kind, path in figs.items():
                rel = os.path.relpath(path, base) if base is not None else path
                links.append(f"[{kind}]({Path(rel).as_posix()})")
            lines += ["Figures: " + ", ".join(links), ""]
        lines += _md_table(comp, sc.name) + [""]
    return "\n".join(lines)


def comparison_json(comp: Comparison, *, command: str | None = None) -> dict[str, Any]:
    from ddmr.sim.files import git_commit, jsonable

    return jsonable({
        "ddmr_version": ddmr.__version__,
        "git_commit": git_commit(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": command,
        "elapsed_s": comp.elapsed_s,
        "lost_tol": comp.lost_tol,
        "rule": "within each scenario, lowest value per column wins (ties within the column's "
                "resolution); runs with status 'diverged' or 'lost' and None values never win; "
                "'lost': final or RMS position error > min(lost_tol, max(initial error, "
                "lost_floor))",
        "lost_floor": LOST_FLOOR,
        "columns": [{"key": c.key, "title": c.title, "unit": c.unit, "parts": list(c.parts),
                     "ranked": c.ranked, "lower_is_better": True if c.ranked else None,
                     "tie": c.tie} for c in COLUMNS],
        "controllers": {n: tomli_w.dumps({"controller": cfg.model_dump(
            mode="python", exclude_none=True)}) for n, cfg in comp.controller_configs.items()},
        "scenarios": [{"name": sc.name, "seed": sc.seed, "toml": scenario_to_toml(sc)}
                      for sc in comp.scenarios],
        "note": "each run is its scenario with [controller] replaced by the controller's table, "
                "keeping the scenario's torque_limit (if finite) and model (if set)",
        "runs": [{"scenario": r.scenario, "controller": r.controller, "status": r.status,
                  "status_text": r.status_text, "initial_position_error": r.initial_error,
                  "lost_threshold": r.lost_threshold,
                  "divergence": None if r.divergence is None else {
                      "signal": r.divergence.signal, "time": r.divergence.time,
                      "value": r.divergence.value},
                  "values": r.values, "best": comp.best_columns(r.scenario, r.controller),
                  "metrics": r.metrics} for r in comp.runs],
        "figures": comp.figures,
        "verdict": verdict(comp),
    })


def write_comparison(comp: Comparison, out: str | os.PathLike, *,
                     command: str | None = None) -> list[Path]:
    """Write comparison.csv, comparison.md and comparison.json into ``out``; return them."""
    from ddmr.sim.files import atomic_write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "comparison.csv", out / "comparison.md", out / "comparison.json"]
    atomic_write_text(paths[0], comparison_csv(comp))
    atomic_write_text(paths[1], comparison_markdown(comp, command=command, base=out))
    atomic_write_text(paths[2], json.dumps(comparison_json(comp, command=command), indent=1,
                                           allow_nan=False) + "\n")
    return paths
