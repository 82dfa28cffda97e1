"""A trial's rows written in one transaction, straight into Optuna's RDB tables.

Optuna's public storage API writes each gain in its own statements (a lookup of the trial,
a check of earlier distributions, an insert: about 2 ms each, 26 gains for the thesis law),
which costs more per trial than the trial's runs. This writer inserts a batch's trials, their
gains, sampler attributes and first heartbeats in one transaction, and finishes them (values,
attributes, states) in another, through the same SQLAlchemy models, so stock Optuna reads the
database as if it had written it. The models are Optuna internals: the writer is used only
for the Optuna majors it follows (``_FOLLOWS``); ``writer_for`` returns None otherwise, and
the caller keeps to the public API.
"""

from __future__ import annotations

import json
from datetime import datetime

__all__ = ["RowWriter", "writer_for"]

_FOLLOWS = (4, 5)  # Optuna majors whose trial tables these rows follow


def writer_for(storage) -> RowWriter | None:
    """A writer for ``storage`` (an Optuna study's storage), or None where it is not an RDB
    storage of a major this module follows."""
    import optuna

    try:
        major = int(optuna.__version__.split(".")[0])
        from optuna.storages._rdb import models
        from optuna.storages._rdb.storage import _create_scoped_session
    except (ImportError, ValueError):
        return None
    rdb = getattr(storage, "_backend", storage)
    if major not in _FOLLOWS or not isinstance(rdb, optuna.storages.RDBStorage):
        return None
    needed = ("TrialModel", "TrialParamModel", "TrialValueModel", "TrialUserAttributeModel",
              "TrialSystemAttributeModel", "TrialHeartbeatModel", "StudyModel")
    if not all(hasattr(models, name) for name in needed):
        return None
    return RowWriter(rdb, models, _create_scoped_session)


class RowWriter:
    """Creates running trials and finishes them, one transaction each."""

    def __init__(self, rdb, models, scoped) -> None:
        self._rdb, self._m, self._scoped = rdb, models, scoped

    def create_running(self, study_id: int, trials: list[tuple[dict, dict, dict]]) -> list[int]:
        """New *running* trials, one per ``(params, distributions, system_attrs)`` (params as
        the sampler gave them), each with a heartbeat; their ids. One transaction: a worker
        killed mid-way leaves none of them, or all running with heartbeats (retried once
        stale)."""
        from optuna.distributions import distribution_to_json
        from optuna.trial import TrialState

        m = self._m
        with self._scoped(self._rdb.scoped_session) as session:
            # the study's row lock serialises trial numbers between workers, as Optuna does
            m.StudyModel.find_or_raise_by_id(study_id, session, for_update=True)
            now = datetime.now()
            made = [m.TrialModel(study_id=study_id, number=None, state=TrialState.RUNNING,
                                 datetime_start=now) for _ in trials]
            session.add_all(made)
            session.flush()  # ids, consecutive for this study while its row is locked
            first = made[0].count_past_trials(session) if made else 0
            for i, trial in enumerate(made):
                trial.number = first + i
            ids = [t.trial_id for t in made]
            self._insert(session, m.TrialParamModel, [
                {"trial_id": tid, "param_name": k, "param_value": d[k].to_internal_repr(v),
                 "distribution_json": distribution_to_json(d[k])}
                for tid, (params, d, _) in zip(ids, trials) for k, v in params.items()])
            self._insert(session, m.TrialSystemAttributeModel, [
                {"trial_id": tid, "key": k, "value_json": json.dumps(v)}
                for tid, (_, _, attrs) in zip(ids, trials) for k, v in attrs.items()])
            self._insert(session, m.TrialHeartbeatModel, [{"trial_id": tid} for tid in ids])
        return ids

    def finish(self, trials: list[tuple[int, object, list | None, dict, dict]]) -> set[int]:
        """For each ``(trial_id, state, values, user_attrs, system_attrs)``: record the values
        (None for a failed trial), the attributes and the state, all in one transaction;
        returns the ids it left alone because they were already finished: a worker whose
        heartbeat was late finds its trial failed as stale by another, which retries it with the
        same gains (``ddmr.studies.tune.storage``)."""
        m = self._m
        ids = [row[0] for row in trials]
        with self._scoped(self._rdb.scoped_session) as session:
            held = {t.trial_id: t for t in session.query(m.TrialModel).filter(
                m.TrialModel.trial_id.in_(ids)).with_for_update()}
            finished = {tid for tid, t in held.items() if t.state.is_finished()}
            trials = [row for row in trials if row[0] not in finished]
            values = []
            for trial_id, state, vals, _, _ in trials:
                for objective, v in enumerate(vals or ()):
                    stored, kind = m.TrialValueModel.value_to_stored_repr(v)
                    values.append({"trial_id": trial_id, "objective": objective,
                                   "value": stored, "value_type": kind})
            self._replace(session, m.TrialUserAttributeModel, {r[0]: r[3] for r in trials})
            self._replace(session, m.TrialSystemAttributeModel, {r[0]: r[4] for r in trials})
            self._insert(session, m.TrialValueModel, values)
            now = datetime.now()
            for trial_id, state, _, _, _ in trials:
                held[trial_id].state = state
                held[trial_id].datetime_complete = now
        return finished

    @staticmethod
    def _insert(session, model, rows: list[dict]) -> None:
        from sqlalchemy import insert

        if rows:
            session.execute(insert(model), rows)

    def _replace(self, session, model, attrs: dict[int, dict]) -> None:
        """Set each trial's ``attrs`` (replacing rows of the same keys: a retried trial's
        copies of its first run's attributes)."""
        from sqlalchemy import and_, delete, or_

        attrs = {tid: a for tid, a in attrs.items() if a}
        if not attrs:
            return
        session.execute(delete(model).where(or_(*[
            and_(model.trial_id == tid, model.key.in_(list(a))) for tid, a in attrs.items()])))
        self._insert(session, model, [{"trial_id": tid, "key": k, "value_json": json.dumps(v)}
                                      for tid, a in attrs.items() for k, v in a.items()])
