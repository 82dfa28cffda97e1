"""Resumable Monte-Carlo and grid sweeps over one scenario (``ddmr sweep``).

A sweep is planned from its parameters alone (``plan``: ``SweepPlan``, run ``i``'s inputs and
seed), its chunks of runs are simulated here, on local processes or on Dask (``runner``), every
finished chunk is a file in the sweep's directory, so a sweep started again finishes only the
missing ones (``store``), and the merged table is summarised in ``summary.md`` with figures
(``summary``). Dask clusters that ddmr starts listen on 127.0.0.1 only (``cluster``). Errors
are ``SweepError``, Ctrl-C ``SweepInterrupted`` (``errors``). See ``docs/sweeps.md``.
"""

from ddmr.studies.sweep.cluster import local_cluster
from ddmr.studies.sweep.errors import SweepError, SweepInterrupted, SweepMismatch
from ddmr.studies.sweep.plan import (DEFAULT_CHUNK_SIZE, GridSpec, SweepPlan, VarySpec,
                                     parse_grid, parse_vary, plan_from_options, validate_plan)
from ddmr.studies.sweep.runner import (SweepOutcome, chunk_columns, chunk_table, compute_chunk,
                                       run_sweep)
from ddmr.studies.sweep.store import FORMAT_VERSION, read_runs, record
from ddmr.studies.sweep.summary import write_summary

__all__ = ["VarySpec", "GridSpec", "SweepPlan", "SweepOutcome", "SweepError", "SweepMismatch",
           "SweepInterrupted", "local_cluster",
           "parse_vary", "parse_grid", "plan_from_options", "validate_plan", "compute_chunk",
           "chunk_columns", "chunk_table", "run_sweep", "read_runs", "record", "write_summary",
           "FORMAT_VERSION", "DEFAULT_CHUNK_SIZE"]
