"""Resumable Monte-Carlo and grid sweeps over one scenario (``ddmr sweep``).

A sweep is planned from the command's parameters alone (``SweepPlan``):

* ``--grid key=v1,v2,…`` options span a cartesian product of *grid points* (the last option
  varies fastest); without ``--grid`` there is one point.
* ``--runs R`` runs per grid point (1 when only ``--grid`` is given). Run ``i`` (0 ≤ i < N,
  N = points × R) is run ``i % R`` of grid point ``i // R``.
* Run ``i``'s random stream is the i-th child of ``SeedSequence(S)``, i.e.
  ``SeedSequence(S, spawn_key=(i,))`` = ``SeedSequence(S).spawn(N)[i]``. It draws the run's
  ``--vary key=LOW:HIGH`` values (uniform, in the order the options are given) from
  ``default_rng(child)`` and seeds the scenario's disturbance (``build_inputs(scenario, child)``),
  so run ``i`` is reproducible alone from (S, i) and does not depend on N.

Runs are simulated in chunks of ``chunk_size`` consecutive run ids by the batch kernel
(``ddmr.sim.batch``). Each finished chunk is written to ``DIR/chunks/chunk-NNNNN.parquet``
(temporary file + rename, so a file that exists is complete). A sweep started again with the same
parameters skips the chunks on disk; one whose parameters differ from ``DIR/sweep.json`` is
refused. When every chunk exists they are merged, sorted by run id, into ``DIR/runs.parquet``, and
``DIR/summary.md`` with figures is written. See ``docs/sweeps.md``.
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import json
import math
import multiprocessing
import os
import re
import tomllib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ddmr.errors import UserError
from ddmr.config.schema import Scenario

__all__ = ["VarySpec", "GridSpec", "SweepPlan", "SweepOutcome", "parse_vary", "parse_grid",
           "compute_chunk", "run_sweep", "read_runs", "FORMAT_VERSION", "DEFAULT_CHUNK_SIZE"]

FORMAT_VERSION = 1
DEFAULT_CHUNK_SIZE = 256  # a multiple of the fast mode's lane group (64 runs)
_CHUNK_RE = re.compile(r"^chunk-(\d{5,})\.parquet$")


# ---------------------------------------------------------------------------------------------
# the plan

@dataclass(frozen=True)
class VarySpec:
    """A scenario field drawn uniformly from [low, high) for every run."""

    key: str
    low: float
    high: float


@dataclass(frozen=True)
class GridSpec:
    """A scenario field stepped through ``values`` (one grid axis)."""

    key: str
    values: tuple[Any, ...]


def _check_key(key: str, option: str, text: str) -> str:
    key = key.strip()
    if not key or any(not p for p in key.split(".")) or key == "seed":
        raise UserError(f"{option} {text!r}: expected dotted.key=…, e.g. initial.x (and not "
                        f"'seed', which --seed sets)")
    return key


def _literal(raw: str) -> Any:
    raw = raw.strip()
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def parse_vary(text: str) -> VarySpec:
    """``"initial.x=-0.5:0.5"`` -> VarySpec (``UserError`` when malformed)."""
    key, sep, rng = text.partition("=")
    key = _check_key(key, "--vary", text)
    low_s, colon, high_s = rng.partition(":")
    if not sep or not colon:
        raise UserError(f"--vary {text!r}: expected dotted.key=LOW:HIGH, e.g. initial.x=-0.5:0.5")
    try:
        low, high = float(low_s), float(high_s)
    except ValueError:
        raise UserError(f"--vary {text!r}: LOW and HIGH must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high)) or not low <= high:
        raise UserError(f"--vary {text!r}: needs finite LOW <= HIGH")
    return VarySpec(key, low, high)


def parse_grid(text: str) -> GridSpec:
    """``"robot.m_c=5,6,7"`` -> GridSpec (values are TOML literals; ``UserError`` if malformed)."""
    key, sep, vals = text.partition("=")
    key = _check_key(key, "--grid", text)
    items = [v for v in vals.split(",")]
    if not sep or not vals.strip() or any(not v.strip() for v in items):
        raise UserError(f"--grid {text!r}: expected dotted.key=v1,v2,…, e.g. robot.m_c=5,6,7")
    values = tuple(_literal(v) for v in items)
    numbers = [isinstance(v, (int, float)) and not isinstance(v, bool) for v in values]
    if all(numbers):
        if not all(isinstance(v, int) for v in values):
            values = tuple(float(v) for v in values)
    elif len({type(v) for v in values}) > 1:
        raise UserError(f"--grid {text!r}: values must all be numbers or all of one kind")
    return GridSpec(key, values)


@dataclass(frozen=True)
class SweepPlan:
    """Everything that determines a sweep's table (``record`` is what ``sweep.json`` keeps)."""

    scenario: Scenario
    runs_per_point: int
    seed: int
    vary: tuple[VarySpec, ...] = ()
    grid: tuple[GridSpec, ...] = ()
    chunk_size: int = DEFAULT_CHUNK_SIZE
    mode: str = "fast"
    source: str = ""

    def __post_init__(self) -> None:
        if self.runs_per_point < 1:
            raise UserError(f"--runs must be at least 1, got {self.runs_per_point}")
        if self.seed < 0:
            raise UserError(f"--seed must be a non-negative integer, got {self.seed}")
        if self.chunk_size < 1:
            raise UserError(f"--chunk-size must be at least 1, got {self.chunk_size}")
        keys = [v.key for v in self.vary] + [g.key for g in self.grid]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise UserError(f"{dup[0]} is given more than once in --vary/--grid")

    @property
    def points(self) -> list[tuple[Any, ...]]:
        return list(itertools.product(*(g.values for g in self.grid)))

    @property
    def n_points(self) -> int:
        return math.prod(len(g.values) for g in self.grid)

    @property
    def n_runs(self) -> int:
        return self.n_points * self.runs_per_point

    @property
    def n_chunks(self) -> int:
        return -(-self.n_runs // self.chunk_size)

    def chunk_runs(self, chunk: int) -> range:
        return range(chunk * self.chunk_size, min((chunk + 1) * self.chunk_size, self.n_runs))

    def seed_sequence(self, run_id: int) -> np.random.SeedSequence:
        """Run ``run_id``'s stream: the ``run_id``-th child of ``SeedSequence(seed)``."""
        return np.random.SeedSequence(self.seed, spawn_key=(run_id,))

    def inputs(self, run_id: int) -> dict[str, Any]:
        """The varied inputs of run ``run_id`` (grid values, then drawn values)."""
        point = self._point(run_id // self.runs_per_point)
        out = {g.key: v for g, v in zip(self.grid, point)}
        if self.vary:
            rng = np.random.default_rng(self.seed_sequence(run_id))
            for spec in self.vary:
                out[spec.key] = float(rng.uniform(spec.low, spec.high))
        return out

    def _point(self, index: int) -> tuple[Any, ...]:
        values = []
        for g in reversed(self.grid):
            index, j = divmod(index, len(g.values))
            values.append(g.values[j])
        return tuple(reversed(values))

    def variation(self, run_id: int) -> dict[str, Any]:
        """The ``simulate_batch`` variation of run ``run_id`` (inputs plus its seed)."""
        return {**self.inputs(run_id), "seed": self.seed_sequence(run_id)}

    def record(self) -> dict[str, Any]:
        """The parameters ``sweep.json`` keeps; a restart must match them exactly."""
        from ddmr.config import scenario_to_toml

        return {
            "format": FORMAT_VERSION,
            "scenario": scenario_to_toml(self.scenario),
            "runs_per_point": self.runs_per_point,
            "seed": self.seed,
            "vary": [[v.key, v.low, v.high] for v in self.vary],
            "grid": [[g.key, list(g.values)] for g in self.grid],
            "chunk_size": self.chunk_size,
            "mode": self.mode,
            "n_runs": self.n_runs,
        }


# ---------------------------------------------------------------------------------------------
# one chunk -> a table

def _input_columns(plan: SweepPlan) -> list[str]:
    return [g.key for g in plan.grid] + [v.key for v in plan.vary]


def _schema(plan: SweepPlan):
    import pyarrow as pa

    from ddmr.analysis.metrics import METRIC_NAMES

    fields = [pa.field("run_id", pa.int64()), pa.field("grid_point", pa.int64())]
    for g in plan.grid:
        sample = pa.array(list(g.values))
        fields.append(pa.field(g.key, sample.type))
    fields += [pa.field(v.key, pa.float64()) for v in plan.vary]
    fields += [pa.field("seed", pa.int64()), pa.field("seed_spawn_key", pa.list_(pa.int64())),
               pa.field("diverged", pa.bool_()), pa.field("samples", pa.int64()),
               pa.field("bad_signal", pa.string())]
    fields += [pa.field(m, pa.float64()) for m in METRIC_NAMES]
    return pa.schema(fields)


def compute_chunk(plan: SweepPlan, chunk: int, *, workers: int | None = 1):
    """Simulate chunk ``chunk`` of ``plan``; returns its rows as a ``pyarrow.Table``.

    Runs in whichever process calls it (the local pool, a Dask worker). ``workers`` = 1 uses the
    serial batch kernel, safe in any thread.
    """
    import pyarrow as pa

    from ddmr.analysis.metrics import METRIC_NAMES
    from ddmr.kernel.model.dynamics import STATE_NAMES
    from ddmr.sim.batch import simulate_batch

    run_ids = list(plan.chunk_runs(chunk))
    inputs = [plan.inputs(i) for i in run_ids]
    variations = [{**inp, "seed": plan.seed_sequence(i)} for inp, i in zip(inputs, run_ids)]
    result = simulate_batch(plan.scenario, variations, mode=plan.mode, workers=workers)
    signals = (STATE_NAMES + ("tau_r", "tau_l", "tau_ext_r", "tau_ext_l")
               + tuple(result.report_names))
    columns: dict[str, Any] = {
        "run_id": run_ids,
        "grid_point": [i // plan.runs_per_point for i in run_ids],
    }
    for key in _input_columns(plan):
        columns[key] = [inp[key] for inp in inputs]
    columns["seed"] = [plan.seed] * len(run_ids)
    columns["seed_spawn_key"] = [list(k) for k in result.seed_spawn_keys]
    columns["diverged"] = result.diverged.tolist()
    columns["samples"] = result.rows.tolist()
    columns["bad_signal"] = [signals[b] if b >= 0 else "" for b in result.bad_signal]
    for j, name in enumerate(METRIC_NAMES):
        # undefined / never reached (NaN in the batch, None in compute_metrics) -> null
        columns[name] = pa.array(result.metrics[:, j], type=pa.float64(), from_pandas=True)
    return pa.table(columns, schema=_schema(plan))


# ---------------------------------------------------------------------------------------------
# directory layout, resume

def _chunk_path(out: Path, chunk: int) -> Path:
    return out / "chunks" / f"chunk-{chunk:05d}.parquet"


def _finished_chunks(out: Path, n_chunks: int) -> set[int]:
    done = set()
    chunk_dir = out / "chunks"
    if not chunk_dir.is_dir():
        return done
    for path in chunk_dir.iterdir():
        m = _CHUNK_RE.match(path.name)
        if m and int(m.group(1)) < n_chunks:
            done.add(int(m.group(1)))
    return done


def _describe_difference(old: dict[str, Any], new: dict[str, Any]) -> str:
    names = {"scenario": "the scenario", "runs_per_point": "--runs", "seed": "--seed",
             "vary": "--vary", "grid": "--grid", "chunk_size": "--chunk-size",
             "mode": "--mode", "format": "the sweep format", "n_runs": "the number of runs"}
    for key in names:
        if old.get(key) != new.get(key):
            if key == "scenario":
                return "the scenario differs"
            return f"{names[key]} was {old.get(key)!r}, now {new.get(key)!r}"
    return "parameters differ"


def _prepare(out: Path, plan: SweepPlan) -> None:
    from ddmr.sim.files import atomic_write_text

    try:
        (out / "chunks").mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise UserError(f"--out {out}: exists and is not a directory") from None
    except OSError as exc:
        raise UserError(f"--out {out}: cannot create directory: {exc.strerror}") from None
    record = plan.record()
    meta = out / "sweep.json"
    if meta.exists():
        try:
            old = json.loads(meta.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise UserError(f"{meta}: unreadable ({exc}); remove the directory to start over"
                            ) from None
        if old != record:
            raise UserError(f"{out} holds a different sweep ({_describe_difference(old, record)}"
                            f"); use another --out or the recorded parameters")
    else:
        if any(_finished_chunks(out, 10**9)):
            raise UserError(f"{out}/chunks holds chunk files but no sweep.json; refusing to mix")
        atomic_write_text(meta, json.dumps(record, indent=2) + "\n")
    # leftovers of a killed writer are never complete files
    for path in (out / "chunks").glob(".chunk-*"):
        path.unlink(missing_ok=True)


def _write_chunk(out: Path, chunk: int, table) -> None:
    import pyarrow.parquet as pq

    from ddmr.sim.files import atomic_path

    with atomic_path(_chunk_path(out, chunk)) as tmp:
        pq.write_table(table, tmp)


# ---------------------------------------------------------------------------------------------
# executors

def _local_chunk(plan: SweepPlan, chunk: int):  # pragma: no cover - runs in child processes
    return compute_chunk(plan, chunk, workers=1)


def _iter_local(plan: SweepPlan, todo: Sequence[int], workers: int):
    if workers == 1 or len(todo) <= 1:
        for c in todo:
            yield c, compute_chunk(plan, c, workers=workers)
        return
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending = {pool.submit(_local_chunk, plan, c): c for c in todo}
        try:
            for fut in cf.as_completed(pending):
                yield pending[fut], fut.result()
        finally:
            for fut in pending:
                fut.cancel()


def _dask_chunk(plan: SweepPlan, chunk: int):
    return compute_chunk(plan, chunk, workers=1)


def _iter_dask(plan: SweepPlan, todo: Sequence[int], scheduler: Any):
    from dask.distributed import Client, as_completed

    try:
        client = scheduler if isinstance(scheduler, Client) else Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    own = client is not scheduler
    try:
        plan_future = client.scatter(plan, broadcast=True)
        # ``workers`` is also a keyword of Client.submit (placement), so pass ours positionally
        futures = [client.submit(_dask_chunk, plan_future, c, pure=False,
                                 key=f"ddmr-sweep-chunk-{c}-{os.getpid()}-{id(plan)}")
                   for c in todo]
        index = {f.key: c for f, c in zip(futures, todo)}
        for fut in as_completed(futures):
            yield index[fut.key], fut.result()
    finally:
        if own:
            client.close()


# ---------------------------------------------------------------------------------------------
# the sweep

@dataclass
class SweepOutcome:
    """What ``run_sweep`` did: run counts, chunks computed now vs found on disk, paths."""

    out: Path
    n_runs: int
    n_chunks: int
    computed: list[int] = field(default_factory=list)
    reused: list[int] = field(default_factory=list)
    diverged: int = 0
    files: list[Path] = field(default_factory=list)


def _resolve_workers(workers: int | None) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    return workers


def run_sweep(plan: SweepPlan, out: str | os.PathLike, *, workers: int | None = None,
              scheduler: Any = None, progress: bool = True, figures: bool = True,
              on_chunk: Callable[[int], None] | None = None) -> SweepOutcome:
    """Run (or finish) ``plan`` into directory ``out``; returns a ``SweepOutcome``.

    ``workers``: local processes (default: all cores; 1 computes in this process).
    ``scheduler``: a Dask scheduler address (``tcp://…``) or a ``dask.distributed.Client``;
    chunks then run on the cluster and are written here as they arrive. ``on_chunk`` is called
    with each chunk index after its file is written.
    """
    from tqdm import tqdm

    out = Path(out)
    n_workers = _resolve_workers(workers)
    _validate_plan(plan)
    _prepare(out, plan)
    done = _finished_chunks(out, plan.n_chunks)
    todo = [c for c in range(plan.n_chunks) if c not in done]
    outcome = SweepOutcome(out=out, n_runs=plan.n_runs, n_chunks=plan.n_chunks,
                           reused=sorted(done))
    runs_done = sum(len(plan.chunk_runs(c)) for c in done)
    bar = tqdm(total=plan.n_runs, initial=runs_done, unit="run", disable=not progress,
               desc=f"sweep {plan.scenario.name}", dynamic_ncols=True)
    try:
        if todo:
            source = (_iter_dask(plan, todo, scheduler) if scheduler is not None
                      else _iter_local(plan, todo, n_workers))
            for chunk, table in source:
                _write_chunk(out, chunk, table)
                outcome.computed.append(chunk)
                bar.update(table.num_rows)
                if on_chunk is not None:
                    on_chunk(chunk)
    finally:
        bar.close()
    table = _merge(out, plan)
    outcome.diverged = int(sum(table.column("diverged").to_pylist()))
    outcome.files = [out / "runs.parquet", out / "sweep.json"]
    outcome.files += write_summary(out, plan, table, figures=figures)
    return outcome


def _validate_plan(plan: SweepPlan) -> None:
    """Fail early, with one line, on keys or values the scenario rejects: the first run of every
    grid point and each --vary range's two ends."""
    from ddmr.config.variations import scenario_for

    base = plan.scenario.model_dump(mode="python")
    checks: list[dict[str, Any]] = []
    for p in range(plan.n_points):
        point = dict(zip((g.key for g in plan.grid), plan._point(p)))
        for ends in (("low",), ("high",)) if plan.vary else ((),):
            extra = {v.key: getattr(v, ends[0]) for v in plan.vary} if ends else {}
            checks.append({**point, **extra})
        if len(checks) > 64:
            break
    for overrides in checks:
        try:
            scenario_for(plan.scenario, overrides, base)
        except UserError as exc:
            raise UserError(f"sweep inputs {overrides}: {exc}") from None


def _merge(out: Path, plan: SweepPlan):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ddmr.sim.files import atomic_path

    schema = _schema(plan)
    tables = []
    for c in range(plan.n_chunks):
        path = _chunk_path(out, c)
        try:
            t = pq.read_table(path)
        except (OSError, pa.ArrowInvalid) as exc:
            raise UserError(f"{path}: unreadable ({exc}); delete it and run the sweep again"
                            ) from None
        if not t.schema.equals(schema):
            raise UserError(f"{path}: its columns do not match this sweep; delete it and rerun")
        tables.append(t)
    table = pa.concat_tables(tables).sort_by("run_id") if tables else schema.empty_table()
    ids = table.column("run_id").to_numpy()
    if ids.shape[0] != plan.n_runs or not np.array_equal(ids, np.arange(plan.n_runs)):
        raise UserError(f"{out}/chunks does not hold runs 0…{plan.n_runs - 1} exactly; delete "
                        f"the directory and start over")
    with atomic_path(out / "runs.parquet") as tmp:
        pq.write_table(table, tmp)
    return table


def read_runs(out: str | os.PathLike):
    """``DIR/runs.parquet`` of a finished sweep as a pandas DataFrame."""
    import pandas as pd

    return pd.read_parquet(Path(out) / "runs.parquet")


# ---------------------------------------------------------------------------------------------
# summary and figures

_SUMMARY_METRICS = ("final_position_error", "final_heading_error", "rms_position_error",
                    "time_position_within", "peak_tau_r_after_first", "energy", "guard_count")


def _fmt(x: Any) -> str:
    if isinstance(x, (float, np.floating)):
        return "—" if not math.isfinite(x) else f"{x:.4g}"
    return str(x)


def write_summary(out: Path, plan: SweepPlan, table, *, figures: bool = True,
                  worst: int = 10) -> list[Path]:
    """Write ``summary.md`` (statistics, worst runs with their inputs) and the figures
    ``final_errors.png``, ``convergence_time.png``; returns the paths written."""
    from ddmr.sim.files import atomic_write_text

    df = table.to_pandas()
    written: list[Path] = []
    inputs = _input_columns(plan)
    lines = [f"# Sweep of `{plan.scenario.name}`", "",
             f"- runs: {plan.n_runs} ({plan.n_points} grid point(s) × {plan.runs_per_point})",
             f"- seed: {plan.seed} (run i uses `SeedSequence({plan.seed}, spawn_key=(i,))`)",
             f"- mode: {plan.mode}; chunks: {plan.n_chunks} of {plan.chunk_size} runs"]
    for v in plan.vary:
        lines.append(f"- vary `{v.key}` uniform in [{v.low:g}, {v.high:g})")
    for g in plan.grid:
        lines.append(f"- grid `{g.key}` = {', '.join(map(str, g.values))}")
    n_div = int(df["diverged"].sum())
    lines += [f"- diverged: {n_div} of {plan.n_runs}", "", "## Metrics", "",
              "| metric | mean | median | 95th pct | max | defined |", "|---|---|---|---|---|---|"]
    for m in _SUMMARY_METRICS:
        col = df[m].to_numpy(dtype=float)
        ok = col[np.isfinite(col)]
        if ok.size:
            lines.append(f"| {m} | {_fmt(ok.mean())} | {_fmt(np.median(ok))} | "
                         f"{_fmt(np.percentile(ok, 95))} | {_fmt(ok.max())} | {ok.size} |")
        else:
            lines.append(f"| {m} | — | — | — | — | 0 |")
    key = "final_position_error"
    ranked = df.assign(_k=df[key].fillna(np.inf)).sort_values(["_k", "run_id"],
                                                               ascending=[False, True])
    ranked = ranked[ranked["diverged"] | np.isfinite(ranked[key])].head(worst)
    lines += ["", f"## Worst runs (by {key}; diverged runs first)", ""]
    if len(ranked):
        cols = ["run_id", *inputs, "diverged", key, "rms_position_error",
                "time_position_within"]
        lines.append("| " + " | ".join(cols) + " |")
        lines.append("|" + "---|" * len(cols))
        for _, row in ranked.iterrows():
            lines.append("| " + " | ".join(_fmt(row[c]) for c in cols) + " |")
    else:
        lines.append("No run has a position error (open-loop scenario).")
    if figures:
        written += _figures(out, df, lines)
    path = out / "summary.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    written.insert(0, path)
    return written


def _figures(out: Path, df, lines: list[str]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ddmr.sim.files import atomic_path

    written: list[Path] = []
    lines += ["", "## Figures", ""]
    specs = (("final_errors.png", "final_position_error", "final position error [m]",
              "Distribution of final position errors"),
             ("convergence_time.png", "time_position_within",
              "time to enter and stay within the position tolerance [s]",
              "Convergence-time histogram"))
    for name, col, xlabel, title in specs:
        values = df[col].to_numpy(dtype=float)
        ok = values[np.isfinite(values)]
        if not ok.size:
            lines.append(f"- {title}: no finite values (figure skipped)")
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
        try:
            positive = ok[ok > 0]
            if col == "final_position_error" and positive.size == ok.size and \
                    ok.max() / max(ok.min(), 1e-300) > 100:
                bins = np.geomspace(ok.min(), ok.max(), 40)
                ax.set_xscale("log")
            else:
                bins = 40
            ax.hist(ok, bins=bins, color="tab:blue", edgecolor="white")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("runs")
            never = values.size - ok.size
            ax.set_title(title + (f" ({never} runs never/undefined)" if never else ""))
            fig.tight_layout()
            path = out / name
            with atomic_path(path) as tmp:
                fig.savefig(tmp, format="png")
        finally:
            plt.close(fig)
        written.append(path)
        lines.append(f"- ![{title}]({name})")
    return written


def plan_from_options(scenario: Scenario, *, runs: int | None, seed: int,
                      vary: Iterable[str] = (), grid: Iterable[str] = (),
                      chunk_size: int = DEFAULT_CHUNK_SIZE, mode: str = "fast",
                      source: str = "") -> SweepPlan:
    """A ``SweepPlan`` from the CLI's option strings (``UserError`` on any mistake)."""
    from ddmr.sim.batch import MODES

    vary_specs = tuple(parse_vary(v) for v in vary)
    grid_specs = tuple(parse_grid(g) for g in grid)
    if mode not in MODES:
        raise UserError(f"--mode must be one of {', '.join(MODES)}, got {mode!r}")
    if runs is None:
        if not grid_specs:
            raise UserError("give --runs N (and/or --grid key=v1,v2,…)")
        runs = 1
    return SweepPlan(scenario=scenario, runs_per_point=int(runs), seed=int(seed),
                     vary=vary_specs, grid=grid_specs, chunk_size=int(chunk_size), mode=mode,
                     source=source)
