"""A finished search's outputs in its directory.

* ``front.csv`` / ``front.md``: the Pareto front (trial, gains, aggregated objectives, the
  nominal metrics of the point's scenario file, the file), best compromise first marked;
* ``front/trial-NNNNN.toml``: every front point as a scenario; ``ddmr run`` on it gives the
  ``nominal_*`` values of its row bit for bit (fast mode equals ``simulate``; an MPC's runs
  are ``simulate``'s);
* ``pairs.png``: pairwise objective plots;
* ``validation.md`` / ``validation.png``: the best compromise against the default gains on
  ``samples`` held-out robust samples (indices ``samples … 2·samples − 1``, never searched).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ddmr.studies.tune.figures import pairs_figure, validation_figure
from ddmr.studies.tune.front import Point, compromise, feasible_trials, front, write_points
from ddmr.studies.tune.objectives import evaluate, metric_columns, run_batch
from ddmr.studies.tune.plan import TunePlan

__all__ = ["Report", "write_report"]


@dataclass(frozen=True)
class Report:
    """What ``write_report`` found and wrote."""

    feasible: int
    front: list[Point]
    best: Point | None
    files: list[Path]
    validation: dict  # objective -> (tuned, default) aggregated on the held-out samples


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _front_tables(plan: TunePlan, points, best, nominal, tomls, out: Path) -> list[Path]:
    import pandas as pd

    rows = []
    for p, nom, path in zip(points, nominal, tomls):
        row = {"trial": p.number, "best_compromise": p is best}
        row.update(p.params)
        row.update({f"{plan.aggregate}_{o}": v for o, v in zip(plan.objectives, p.values)})
        row.update({f"nominal_{o}": float(v) for o, v in zip(plan.objectives, nom)})
        row["scenario_file"] = str(path.relative_to(out))
        rows.append(row)
    frame = pd.DataFrame(rows)
    frame.to_csv(out / "front.csv", index=False, float_format="%.17g")
    cols = ["trial", "best_compromise"] + [c for c in frame.columns
                                           if c.startswith((plan.aggregate, "nominal"))]
    lines = [f"# Pareto front of {plan.controller}", "",
             f"{len(points)} point(s); objectives aggregated as {plan.aggregate} over "
             f"{plan.runs_per_trial} run(s) per trial; best compromise: nearest the utopia "
             f"point with each objective scaled to [0, 1] over the front.", "",
             _row(cols), _row(["---"] * len(cols))]
    for _, r in frame.iterrows():
        lines.append(_row(f"{r[c]:.6g}" if isinstance(r[c], float) else r[c] for c in cols))
    (out / "front.md").write_text("\n".join(lines) + "\n")
    return [out / "front.csv", out / "front.md"]


def _validate(plan: TunePlan, best: Point, out: Path) -> tuple[dict, list[Path]]:
    held = range(plan.samples, 2 * plan.samples)
    ev = evaluate(plan, [best.params, plan.defaults()], samples=held)
    per_run = np.stack([metric_columns(ev.metrics, o) for o in plan.objectives], axis=-1)
    agg = {o: (float(ev.objectives[0, k]), float(ev.objectives[1, k]))
           for k, o in enumerate(plan.objectives)}
    validation_figure(plan.objectives, per_run[0], per_run[1], out / "validation.png")
    lines = [f"# Validation of trial {best.number} on {len(held)} held-out robust sample(s)",
             "", f"Seeds of samples {held.start}…{held.stop - 1} (the search used "
             f"0…{plan.samples - 1}); {plan.aggregate} over every scenario × sample; "
             f"diverged runs: tuned {int(ev.diverged[0])}, default {int(ev.diverged[1])}.", "",
             _row(["objective", "tuned", "default", "tuned / default"]),
             _row(["---"] * 4)]
    for o, (t, d) in agg.items():
        lines.append(_row([o, f"{t:.6g}", f"{d:.6g}", f"{t / d:.3g}" if d else "—"]))
    (out / "validation.md").write_text("\n".join(lines) + "\n")
    return agg, [out / "validation.md", out / "validation.png"]


def write_report(plan: TunePlan, study, out: Path) -> Report:
    """Write the outputs of the module docstring for ``study`` into ``out``."""
    out = Path(out)
    points = feasible_trials(study)
    pts = front(points)
    best = compromise(pts)
    if best is not None:  # best compromise first
        pts = [best] + [p for p in pts if p is not best]
    files: list[Path] = []
    if not pts:
        return Report(len(points), [], None, files, {})
    nominal = run_batch(plan.scenarios[0], [p.params for p in pts]).metrics
    nominal = np.stack([metric_columns(nominal, o) for o in plan.objectives], axis=-1)
    tomls = write_points(plan, pts, out / "front")
    files += _front_tables(plan, pts, best, nominal, tomls, out)
    pairs_figure(plan.objectives, np.array([p.values for p in points]),
                 np.array([p.values for p in pts]), best.values, out / "pairs.png")
    files.append(out / "pairs.png")
    validation, more = _validate(plan, best, out)
    return Report(len(points), pts, best, files + more + [out / "front"], validation)

