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
        from sqlalchemy import insert

        m = self._m
        ids = []
        with self._scoped(self._rdb.scoped_session) as session:
            # the study's row lock serialises trial numbers between workers, as Optuna does
            m.StudyModel.find_or_raise_by_id(study_id, session, for_update=True)
            for params, dists, system_attrs in trials:
                trial = m.TrialModel(study_id=study_id, number=None,
                                     state=TrialState.RUNNING, datetime_start=datetime.now())
                session.add(trial)
                session.flush()
                trial.number = trial.count_past_trials(session)
                tid = trial.trial_id
                session.execute(insert(m.TrialParamModel), [
                    {"trial_id": tid, "param_name": k,
                     "param_value": dists[k].to_internal_repr(v),
                     "distribution_json": distribution_to_json(dists[k])}
                    for k, v in params.items()])
                self._attrs(session, m.TrialSystemAttributeModel, tid, system_attrs)
                session.add(m.TrialHeartbeatModel(trial_id=tid))
                ids.append(tid)
        return ids

    def finish(self, trials: list[tuple[int, object, list | None, dict, dict]]) -> None:
        """For each ``(trial_id, state, values, user_attrs, system_attrs)``: record the values
        (None for a failed trial), the attributes and the state, all in one transaction;
        raises Optuna's ``UpdateFinishedTrialError`` (and writes none) when one is already
        finished."""
        from sqlalchemy import insert

        m = self._m
        with self._scoped(self._rdb.scoped_session) as session:
            for trial_id, state, values, user_attrs, system_attrs in trials:
                trial = m.TrialModel.find_or_raise_by_id(trial_id, session, for_update=True)
                self._rdb.check_trial_is_updatable(trial_id, trial.state)
                self._attrs(session, m.TrialUserAttributeModel, trial_id, user_attrs)
                self._attrs(session, m.TrialSystemAttributeModel, trial_id, system_attrs)
                if values is not None:
                    rows = []
                    for objective, v in enumerate(values):
                        stored, kind = m.TrialValueModel.value_to_stored_repr(v)
                        rows.append({"trial_id": trial_id, "objective": objective,
                                     "value": stored, "value_type": kind})
                    session.execute(insert(m.TrialValueModel), rows)
                trial.state = state
                trial.datetime_complete = datetime.now()

    @staticmethod
    def _attrs(session, model, trial_id: int, attrs: dict) -> None:
        """Set ``attrs`` (replacing rows of the same keys, e.g. a retried trial's copies)."""
        from sqlalchemy import delete, insert

        if not attrs:
            return
        session.execute(delete(model).where(model.trial_id == trial_id,
                                            model.key.in_(list(attrs))))
        session.execute(insert(model), [{"trial_id": trial_id, "key": k,
                                         "value_json": json.dumps(v)}
                                        for k, v in attrs.items()])
