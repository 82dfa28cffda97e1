"""How the verdicts move with the choices they rest on.

Every claim is evaluated again with one choice changed at a time:

* the guard floor [rad] on |e| in G′ (``GUARD_FLOORS``): every closed-loop run and baseline is
  simulated again with it (the open-loop runs have no controller and are reused);
* the position band [m] of "on the trajectory" (``POS_BANDS``): the same runs are measured
  again (post-processing only, no simulation).

``with_sensitivity`` returns the claims with ``Claim.sensitivity`` filled (choice -> value ->
verdict); ``Claim.depends_on`` then names the choices across which a verdict flips.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from ddmr.analysis.report import Claim
from ddmr.studies.reproduce.claims import evaluate_claims
from ddmr.studies.reproduce.experiments import RUNS, OPEN_LOOP_RUNS, Runs, run_experiments
from ddmr.studies.reproduce.measures import GUARD, POS_BAND

__all__ = ["GUARD_FLOORS", "POS_BANDS", "with_sensitivity", "guard_variant"]

GUARD_FLOORS = (1e-6, 1e-4, 1e-3, 1e-2)  # [rad]
POS_BANDS = (0.01, 0.05, 0.1, 0.2)  # [m]


def guard_variant(runs: Runs, floor: float) -> Runs:
    """``runs`` with every closed-loop run (and baseline) simulated again at guard floor
    ``floor`` [rad]; the open-loop runs are reused."""
    if floor == runs.guard_floor:
        return runs
    closed = tuple(k for k in RUNS if k not in OPEN_LOOP_RUNS)
    out = run_experiments(closed, guard_floor=floor, baselines=True)
    for key in OPEN_LOOP_RUNS:
        out.results[key], out.metrics[key] = runs.results[key], runs.metrics[key]
    return out


def _verdicts(claims: list[Claim]) -> dict[str, str]:
    return {c.id: c.verdict for c in claims}


def with_sensitivity(runs: Runs, claims: list[Claim], *,
                     guard_floors: tuple[float, ...] = GUARD_FLOORS,
                     pos_bands: tuple[float, ...] = POS_BANDS,
                     progress: Callable[[str], None] | None = None) -> list[Claim]:
    """``claims`` (evaluated on ``runs``) with their verdicts at every guard floor and position
    band; ``progress`` is told each step."""
    table: dict[str, dict[str, dict[str, str]]] = {c.id: {} for c in claims}
    base = _verdicts(claims)
    for name, values, variant, unit in (
            (GUARD, guard_floors, guard_variant, "rad"),
            (POS_BAND, pos_bands, lambda R, v: R if v == R.pos_band else R.remeasured(v), "m")):
        for value in values:
            if progress is not None:
                progress(f"sensitivity: {name} {value:g} {unit}")
            current = runs.guard_floor if name == GUARD else runs.pos_band
            verdicts = base if value == current else _verdicts(evaluate_claims(variant(runs,
                                                                                       value)))
            for cid, v in verdicts.items():
                table[cid].setdefault(f"{name} [{unit}]", {})[f"{value:g}"] = v
    return [replace(c, sensitivity=table[c.id]) for c in claims]
