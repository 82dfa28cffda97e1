"""The Pareto front of a finished search, its best compromise, and its scenario files.

Feasible trials are the finished ones whose every constraint holds on every run. The front is
their non-dominated set (all objectives minimised). The *best compromise* is the front point
nearest the utopia point after scaling each objective to [0, 1] over the front (Euclidean
distance; ties: the lower trial number); with one objective it is the best trial.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ddmr.config.loader import scenario_to_toml
from ddmr.config.variations import scenario_for
from ddmr.studies.tune.plan import TunePlan

__all__ = ["Point", "feasible_trials", "pareto_mask", "front", "compromise", "write_points"]


@dataclass(frozen=True)
class Point:
    """One finished trial: its number, gains by scenario key and aggregated objectives."""

    number: int
    params: dict
    values: tuple[float, ...]


def feasible_trials(study) -> list[Point]:
    """Finished trials whose constraints (``constraints:*`` system attributes) are all ≤ 0."""
    from optuna.trial import TrialState

    out = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        cons = [v for k, v in t.system_attrs.items() if k.startswith("constraints")]
        flat = [x for v in cons for x in (v if isinstance(v, (list, tuple)) else [v])]
        if all(x <= 0.0 for x in flat):
            out.append(Point(t.number, dict(t.params), tuple(t.values)))
    return sorted(out, key=lambda p: p.number)


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """True for the rows of ``values`` (n, k) that no other row dominates."""
    n = values.shape[0]
    keep = np.ones(n, dtype=bool)
    for i in range(n):
        others = np.delete(values, i, axis=0)
        dominated = np.all(others <= values[i], axis=1) & np.any(others < values[i], axis=1)
        keep[i] = not dominated.any()
    return keep


def front(points: list[Point]) -> list[Point]:
    """The non-dominated points (duplicated values kept once, the earliest trial)."""
    if not points:
        return []
    values = np.array([p.values for p in points])
    _, first = np.unique(values, axis=0, return_index=True)
    unique = [points[i] for i in sorted(first)]
    mask = pareto_mask(np.array([p.values for p in unique]))
    return [p for p, m in zip(unique, mask) if m]


def compromise(points: list[Point]) -> Point | None:
    """The best compromise of a front (module docstring)."""
    if not points:
        return None
    v = np.array([p.values for p in points])
    span = v.max(axis=0) - v.min(axis=0)
    scaled = (v - v.min(axis=0)) / np.where(span > 0, span, 1.0)
    return points[int(np.argmin(np.linalg.norm(scaled, axis=1)))]


def write_points(plan: TunePlan, points: list[Point], folder: Path) -> list[Path]:
    """Each point as a scenario file ``front/trial-NNNNN.toml``: the first scenario with the
    point's gains, which ``ddmr run`` runs as the nominal case."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for p in points:
        sc = scenario_for(plan.scenarios[0], p.params)
        sc = sc.model_copy(update={"name": f"{plan.scenarios[0].name}-tuned-{p.number}"})
        path = folder / f"trial-{p.number:05d}.toml"
        path.write_text(scenario_to_toml(sc))
        paths.append(path)
    return paths
