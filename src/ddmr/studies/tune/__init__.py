"""Gain tuning: a robust multi-objective search over a controller's declared gains on the fast
batch kernel, kept in an Optuna study (SQLite or PostgreSQL), with its Pareto front, scenario
files and a held-out validation (docs/tuning.md)."""

from ddmr.studies.tune.plan import AGGREGATES, TunePlan, make_plan
from ddmr.studies.tune.report import Report, write_report
from ddmr.studies.tune.search import SearchStats, run_search
from ddmr.studies.tune.storage import open_study, storage_url

__all__ = ["AGGREGATES", "TunePlan", "make_plan", "Report", "write_report", "SearchStats",
           "run_search", "open_study", "storage_url"]
