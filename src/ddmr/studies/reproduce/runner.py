"""``reproduce_thesis``: run chapter 5, check its claims, render its figures and write them with
``claims.json`` and a self-contained ``report.html`` (``ddmr.analysis.report``), each atomically."""

from __future__ import annotations

import datetime as _dt
import html
import json
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ddmr._version import __version__
from ddmr.analysis.report import (Claim, FigureEntry, Provenance, claims_to_json,
                                  render_report)
from ddmr.sim.files import atomic_path, git_commit, jsonable
from ddmr.studies.reproduce.claims import evaluate_claims
from ddmr.studies.reproduce.experiments import NOTES, Runs, run_experiments
from ddmr.studies.reproduce.figures import DPI, render_figures
from ddmr.studies.reproduce.robots import robot_rows, robot_table_html, table_html
from ddmr.studies.reproduce.navigation_rows import NAV_COLUMNS, NAV_LABELS, navigation_rows
from ddmr.studies.reproduce.sensing_rows import SENSING_COLUMNS, SENSING_LABELS, sensing_rows
from ddmr.studies.reproduce.slip_rows import SLIP_COLUMNS, SLIP_LABELS, slip_rows
from ddmr.studies.reproduce.sensitivity import with_sensitivity

__all__ = ["Reproduction", "reproduce_thesis"]


@dataclass
class Reproduction:
    """What ``reproduce_thesis`` produced."""

    out_dir: Path
    runs: Runs
    claims: list[Claim]
    figures: list[FigureEntry]
    comparisons: list[FigureEntry]
    provenance: Provenance
    files: list[Path] = field(default_factory=list)
    robots: list[dict] = field(default_factory=list)  # robot_rows(): the real-robot section

    def counts(self) -> dict[str, int]:
        return {v: sum(c.verdict == v for c in self.claims)
                for v in ("confirmed", "refuted", "not measurable")}


def _write_bytes(path: Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def _provenance(command: str, start: float) -> Provenance:
    """Version, commit, date, command, runtime since ``start`` (``time.perf_counter``), Python
    and platform of this reproduction."""
    return Provenance(
        version=__version__, commit=git_commit() or "unknown",
        date=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S"), command=command,
        runtime_s=time.perf_counter() - start, python=sys.version.split()[0],
        platform=platform.platform())


def _write_files(out: Path, figures: list[FigureEntry], comparisons: list[FigureEntry],
                 claims: list[Claim], prov: Provenance, robots: list[dict],
                 sensing: list[dict], navigation: list[dict], slip: list[dict]) -> list[Path]:
    """Write every figure's PNG, ``claims.json`` and ``report.html`` into ``out``."""
    files = []
    for entry in figures + comparisons:
        _write_bytes(out / entry.file, entry.png)
        files.append(out / entry.file)
    claims_json = json.dumps(jsonable(claims_to_json(claims, prov)), indent=2, allow_nan=False,
                             ensure_ascii=False)
    _write_bytes(out / "claims.json", claims_json.encode("utf-8"))
    page = render_report(figures, claims, comparisons=comparisons, notes=list(NOTES),
                         provenance=prov, robots_html=robot_table_html(robots, html.escape),
                         sensing_html=table_html(sensing, SENSING_LABELS, SENSING_COLUMNS,
                                                 html.escape),
                         navigation_html=table_html(navigation, NAV_LABELS, NAV_COLUMNS,
                                                    html.escape),
                         slip_html=table_html(slip, SLIP_LABELS, SLIP_COLUMNS, html.escape))
    _write_bytes(out / "report.html", page.encode("utf-8"))
    robots_json = json.dumps(jsonable({"rows": robots, "sensing": sensing,
                                       "navigation": navigation, "slip": slip}), indent=2,
                             allow_nan=False)
    _write_bytes(out / "robots.json", robots_json.encode("utf-8"))
    return files + [out / "claims.json", out / "robots.json", out / "report.html"]


def reproduce_thesis(out_dir: str | Path, *, dpi: int = DPI,
                     command: str = "ddmr.studies.reproduce.reproduce_thesis",
                     sensitivity: bool = True, progress=False) -> Reproduction:
    """Run chapter 5, write its figures, ``claims.json`` and ``report.html`` into ``out_dir``
    (created if missing; each file replaced atomically). ``sensitivity``: also evaluate every
    claim at the other guard floors and position bands (``ddmr.studies.reproduce.sensitivity``;
    a few seconds more). ``progress``: a ``ddmr.studies.progress.Progress`` callback, or True
    for a display on stderr (when it is a terminal)."""
    from ddmr.studies.progress import progress_context  # not at import: loads no shared module

    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with progress_context(progress) as report:
        runs = run_experiments(progress=report)
        report("checking the claims")
        claims = evaluate_claims(runs)
        if sensitivity:
            report("checking how the verdicts depend on the guard floor and the bands")
            claims = with_sensitivity(runs, claims)
        report("the thesis cascade on the real robot presets")
        robots = robot_rows()
        report("the thesis cascade with real sensing")
        sensing = sensing_rows()
        report("the thesis cascade on planned references")
        navigation = navigation_rows()
        report("the thesis cascade and baselines when the wheels slip")
        slip = slip_rows()
        report("rendering the figures")
        figures, comparisons = render_figures(runs, dpi=dpi)
        report("writing the report")
        prov = _provenance(command, start)
        files = _write_files(out, figures, comparisons, claims, prov, robots, sensing,
                             navigation, slip)
    return Reproduction(out, runs, claims, figures, comparisons, prov, files, robots)
