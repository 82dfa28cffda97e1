"""Where a search lives: an Optuna study in an RDB (SQLite in the output directory by default,
PostgreSQL or any SQLAlchemy URL to share one study between machines), with heartbeats.

A worker records a heartbeat for each of its running trials every ``heartbeat`` seconds; a
trial whose heartbeat is older than ``GRACE_FACTOR × heartbeat`` (its worker died) is marked
failed by the next worker that looks, and ``RetryFailedTrialCallback`` enqueues it again with
the same gains.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterable
from pathlib import Path

from ddmr.errors import UserError
from ddmr.studies.tune.plan import TunePlan

__all__ = ["STUDY_NAME", "GRACE_FACTOR", "storage_url", "open_study", "Heartbeat", "sampler_for"]

STUDY_NAME = "ddmr-tune"
GRACE_FACTOR = 3.0


def storage_url(out: Path, storage: str | None) -> str:
    """``storage`` as given, or SQLite at ``out/study.db``."""
    if storage:
        if "://" not in storage:
            raise UserError(f"--storage {storage!r}: expected a database URL such as "
                            f"sqlite:///study.db or postgresql://user@host/db")
        return storage
    return f"sqlite:///{Path(out).resolve() / 'study.db'}"


def sampler_for(plan: TunePlan, population: int):
    """NSGA-II for several objectives, TPE for one; both seeded, both honouring the constraints
    that ``Trial.set_constraint`` records."""
    import optuna

    if len(plan.objectives) > 1:
        return optuna.samplers.NSGAIISampler(population_size=population, seed=plan.seed)
    return optuna.samplers.TPESampler(seed=plan.seed, multivariate=True, n_startup_trials=10)


def _quiet_optuna() -> None:
    """Optuna's notes on experimental features (heartbeats, ask-and-tell with heartbeats) are
    about its API, not about the user's search."""
    import warnings

    import optuna

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used")


_FAST_COMMITS = []


def _sqlite_fast_commits() -> None:
    """SQLite in WAL mode with synchronous=NORMAL: a commit no longer waits for the disk (tens
    of milliseconds each on a slow one, and a trial writes a row per gain); a killed process
    still loses no committed trial (only a power cut could lose the last commits)."""
    if _FAST_COMMITS:
        return
    import sqlite3

    from sqlalchemy import event
    from sqlalchemy.engine import Engine

    def pragmas(conn, _record) -> None:
        if isinstance(conn, sqlite3.Connection):
            cur = conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.close()

    event.listen(Engine, "connect", pragmas)
    _FAST_COMMITS.append(pragmas)


def _create(plan: TunePlan, url: str, heartbeat: float, population: int):
    import optuna

    storage = optuna.storages.RDBStorage(
        url, heartbeat_interval=max(1, int(round(heartbeat))),
        grace_period=max(2, int(round(GRACE_FACTOR * heartbeat))),
        heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(
            max_retry=3),
        engine_kwargs={"pool_pre_ping": True})
    return optuna.create_study(
        study_name=STUDY_NAME, storage=storage, load_if_exists=True,
        directions=["minimize"] * len(plan.objectives), sampler=sampler_for(plan, population))


def open_study(plan: TunePlan, url: str, *, heartbeat: float, population: int):
    """The search's study (created, or loaded to resume); ``UserError`` when the storage holds a
    search with another plan, or cannot be reached."""
    import optuna
    import sqlalchemy

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    _quiet_optuna()
    if url.startswith("sqlite"):
        _sqlite_fast_commits()
    for attempt in range(5):
        try:
            study = _create(plan, url, heartbeat, population)
            break
        except sqlalchemy.exc.IntegrityError:
            # two workers creating the schema at once: the loser finds it on the next try
            time.sleep(0.5 * (attempt + 1))
        except (sqlalchemy.exc.SQLAlchemyError, ImportError, ValueError) as exc:
            raise UserError(f"--storage {url}: {str(exc).splitlines()[0]}") from None
    else:
        raise UserError(f"--storage {url}: could not create the study's tables")
    record = json.dumps(plan.record(), sort_keys=True)
    held = study.user_attrs.get("plan")
    if held is None:
        study.set_user_attr("plan", record)
    elif held != record:
        raise UserError(f"--storage {url} holds a search with other settings (controller, "
                        f"scenarios, gains, objectives, robust samples or seed): use another "
                        f"--out or --storage")
    return study


class Heartbeat:
    """Records a heartbeat for ``trial_ids`` every ``interval`` seconds until closed (their
    first one came with them: ``Mirror.ask`` gives each trial it returns a heartbeat)."""

    def __init__(self, study, trial_ids: Iterable[int], interval: float) -> None:
        self._storage = study._storage
        self._ids = list(trial_ids)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(interval,), daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        for trial_id in self._ids:
            self._storage.record_heartbeat(trial_id)

    def _run(self, interval: float) -> None:
        while not self._stop.wait(interval):
            self._beat()

    def __enter__(self) -> Heartbeat:
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
