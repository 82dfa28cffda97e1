"""The thesis's claims of superiority over earlier sliding-mode designs (chapters 1 and 6),
measured against the ``BASELINE_INNER`` laws under the same outer law, scenarios and seeds."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ddmr.analysis.fmt import number
from ddmr.analysis.report import Claim
from ddmr.studies.reproduce.experiments import (BASELINE_INNER, BASELINE_SCENARIOS, RUNS, Runs,
                                                baseline_key)
from ddmr.studies.reproduce.measures import GUARD, POS_BAND, choices, verdict

__all__ = ["claim_superior_convergence", "claim_superior_precision", "claim_less_chattering"]

Metric = Callable[[dict[str, Any]], float | None]
Table = dict[str, dict[str, float | None]]


def _baseline_table(runs: Runs, metric: Metric) -> Table:
    """scenario key -> {"thesis": value, inner: value, ...} of ``metric`` (None: undefined or
    diverged)."""
    table: Table = {}
    for key in BASELINE_SCENARIOS:
        row = {"thesis": metric(runs.metrics[key])}
        for inner in BASELINE_INNER:
            m = runs.metrics.get(baseline_key(key, inner))
            row[inner] = None if m is None or m.get("diverged") else metric(m)
        table[key] = row
    return table


def _tally(table: Table, resolution: float) -> tuple[int, int, dict[str, int]]:
    """(wins, losses, losses per baseline) of the thesis over every scenario × baseline pair:
    it loses where it is undefined or worse than a defined baseline value by over
    ``resolution``."""
    wins = losses = 0
    beaten_by: dict[str, int] = {}
    for row in table.values():
        ours = row["thesis"]
        for inner in BASELINE_INNER:
            other = row[inner]
            if other is None:
                wins += 1
            elif ours is None or ours > other + resolution:
                losses += 1
                beaten_by[inner] = beaten_by.get(inner, 0) + 1
            else:
                wins += 1
    return wins, losses, beaten_by


def _summary(table: Table, unit: str) -> str:
    """Per scenario, the thesis's value beside the best baseline's."""
    def cell(v: float | None) -> str:
        return "—" if v is None else number(v, 3, unit=unit, missing="none")

    def best_baseline(row: dict[str, float | None]) -> float | None:
        return min((v for n, v in row.items() if n != "thesis" and v is not None), default=None)

    return "; ".join(f"{RUNS[k][0]}: thesis {cell(row['thesis'])}, best baseline "
                     f"{cell(best_baseline(row))}" for k, row in table.items())


def _superiority_claim(runs: Runs, cid: str, claim: str, thesis_value: str, label: str,
                       unit: str, metric: Metric, resolution: float, why_word: str,
                       band: bool = False) -> Claim:
    """The thesis is "better" on ``metric`` (lower is better) if it is no worse than every
    baseline inner law on every scenario, within ``resolution``."""
    if baseline_key(BASELINE_SCENARIOS[0], next(iter(BASELINE_INNER))) not in runs.metrics:
        return Claim(cid, "—", claim, thesis_value, "baselines not run", "not measurable",
                     "needs the baseline runs", "run the full reproduction")
    table = _baseline_table(runs, metric)
    wins, losses, beaten_by = _tally(table, resolution)
    worst = ", ".join(f"{BASELINE_INNER[n]} ({c}/{len(table)})" for n, c in
                      sorted(beaten_by.items(), key=lambda kv: -kv[1])) or "none"
    measured = {f"{k}|{n}": (math.nan if v is None else float(v))
                for k, row in table.items() for n, v in row.items()}
    return Claim(
        cid, "ch. 1, 6", claim, thesis_value,
        f"{label}: thesis no worse in {wins} of {wins + losses} scenario × baseline pairs; "
        f"{_summary(table, unit)}",
        verdict(losses == 0),
        f"lower {label} is better; confirmed only if the thesis inner law is within "
        f"{number(resolution, 2, unit=unit, missing='none')} of or better than every baseline "
        f"({', '.join(BASELINE_INNER)}) on every scenario "
        f"({', '.join(RUNS[k][0] for k in BASELINE_SCENARIOS)}), all under the thesis outer law",
        f"beaten by: {worst}. {why_word}", measured,
        choices(runs, GUARD, *((POS_BAND,) if band else ()),
                resolution=number(resolution, 2, unit=unit, missing="none"),
                baseline_gains="their documented defaults"))


def _worse_wheel(m: dict[str, Any], name: str, suffix: str = "") -> float | None:
    """The larger of metric ``name`` over the two wheels (None if either is undefined)."""
    right, left = m.get(f"{name}_r{suffix}"), m.get(f"{name}_l{suffix}")
    return None if right is None or left is None else max(right, left)


def claim_superior_convergence(runs: Runs) -> Claim:
    return _superiority_claim(
        runs, "superior-convergence", "faster convergence than earlier sliding-mode designs",
        "faster", f"time to enter and stay within {runs.pos_band * 100:g} cm", "s",
        lambda m: m.get("time_position_within"), 1e-3,
        "Same outer law, plant, scenarios and seeds: the differences come from the inner loop "
        "alone.", band=True)


def claim_superior_precision(runs: Runs) -> Claim:
    return _superiority_claim(
        runs, "superior-precision", "higher precision than earlier sliding-mode designs",
        "more precise", "final position error", "m",
        lambda m: m.get("final_position_error"), 1e-6,
        "Same outer law, plant, scenarios and seeds: the differences come from the inner loop "
        "alone; undisturbed, every law ends within micrometres, so the disturbed run decides.")


def claim_less_chattering(runs: Runs) -> Claim:
    return _superiority_claim(
        runs, "less-chattering", "less chattering than earlier sliding-mode designs",
        "less chattering", "torque total variation per second after the first period (worse wheel)",
        "N m/s", lambda m: _worse_wheel(m, "chattering", "_after_first"), 1e-3,
        "The quick reaching law keeps a switching term (ρ_max + σ) sign s, which at a 1 kHz "
        "sample rate makes the torque switch every few samples; boundary-layer laws do not.")
