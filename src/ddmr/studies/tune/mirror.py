"""The sampler's side of a worker: an in-memory copy of the study that the sampler reads.

Optuna's sampler reads every trial and writes every suggested value separately; against an RDB
that costs tens of milliseconds per trial, more than the trial's runs. So each worker samples in
an in-memory study holding the finished trials of the database (copied in as they appear), and
writes each asked trial to the database in one transaction (``rows``): created *running* with
its gains, the sampler's attributes and a heartbeat, beaten by the heartbeat, then finished
with its values and attributes in a second one. The database
stays the record (what resumes, what several workers share); the copy is rebuilt from it on
start.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from ddmr.studies.tune.rows import writer_for

__all__ = ["Mirror", "Asked"]


@dataclass
class Asked:
    """One trial of a batch: the in-memory trial and its row in the database."""

    mem: object
    trial_id: int
    params: dict


class Mirror:
    """An in-memory study with the database study's sampler and directions."""

    def __init__(self, study) -> None:
        import optuna

        self.db = study
        self.mem = optuna.create_study(directions=study.directions, sampler=study.sampler)
        self.rows = writer_for(study._storage)  # None: the public API, row by row
        self._seen: set[int] = set()

    def sync(self) -> None:
        """Copy in the database's finished trials not yet here (in the database's order)."""
        from optuna.trial import TrialState

        finished = (TrialState.COMPLETE, TrialState.FAIL, TrialState.PRUNED)
        new = [t for t in self.db.get_trials(deepcopy=False, states=finished)
               if t._trial_id not in self._seen]
        for t in new:
            self._seen.add(t._trial_id)
        self.mem.add_trials(copy.deepcopy(new))

    def _take_waiting(self) -> list:
        """Database trials waiting for a retry that this worker now runs."""
        from optuna.exceptions import UpdateFinishedTrialError
        from optuna.trial import TrialState

        storage = self.db._storage
        taken = []
        for t in self.db.get_trials(deepcopy=False, states=(TrialState.WAITING,)):
            try:
                if storage.set_trial_state_values(t._trial_id, state=TrialState.RUNNING):
                    taken.append(t)
            except UpdateFinishedTrialError:
                continue
        return taken

    def _claim(self, template) -> int | None:
        """Write ``template`` as a database trial and make it this worker's running trial
        through Optuna's public API (without the row writer).

        Created *waiting*, given a heartbeat, then set running: a worker killed at any point
        leaves either a waiting trial (which the next worker runs) or a running one with a
        heartbeat (which goes stale and is retried), never a running trial nobody watches.
        None when another worker took the waiting trial first."""
        from optuna.trial import TrialState

        storage = self.db._storage
        trial_id = storage.create_new_trial(self.db._study_id, template)
        storage.record_heartbeat(trial_id)
        return trial_id if storage.set_trial_state_values(trial_id, TrialState.RUNNING) else None

    def _sample(self, dists: dict):
        """A fresh in-memory trial and its frozen copy (gains, sampler's attributes)."""
        trial = self.mem.ask(dists)
        return trial, self.mem._storage.get_trial(trial._trial_id)

    def ask(self, n: int, dists: dict) -> list[Asked]:
        """Up to ``n`` trials: retries waiting in the database first, then fresh ones (with
        the row writer: all written running, with heartbeats, in one transaction)."""
        from optuna.trial import FrozenTrial, TrialState

        out = []
        for t in self._take_waiting()[:n]:
            self.db._storage.record_heartbeat(t._trial_id)
            self.mem.enqueue_trial(t.params)
            out.append(Asked(self.mem.ask(dists), t._trial_id, dict(t.params)))
        if self.rows is not None:
            fresh = [self._sample(dists) for _ in range(n - len(out))]
            ids = self.rows.create_running(self.db._study_id, [
                (f.params, f.distributions, dict(f.system_attrs)) for _, f in fresh])
            return out + [Asked(t, i, dict(f.params)) for (t, f), i in zip(fresh, ids)]
        while len(out) < n:
            trial, frozen = self._sample(dists)
            template = FrozenTrial(
                number=0, state=TrialState.WAITING, value=None, datetime_start=None,
                datetime_complete=None, params=frozen.params, distributions=frozen.distributions,
                user_attrs={}, system_attrs=dict(frozen.system_attrs), intermediate_values={},
                trial_id=0)
            trial_id = self._claim(template)
            if trial_id is None:  # another worker runs it: keep the sampler's copy out of it
                self.mem.tell(trial, state=TrialState.FAIL)
                continue
            out.append(Asked(trial, trial_id, dict(frozen.params)))
        return out

    def tell(self, results: list[tuple[Asked, list | None, dict, dict]]) -> None:
        """Finish each ``(asked, values, user_attrs, constraints)`` (values None: failed) in
        the database (with the row writer: all in one transaction), then here."""
        from optuna.trial import TrialState

        rows = []
        for asked, values, attrs, constraints in results:
            for key, value in constraints.items():
                asked.mem.set_constraint(key, value)
            system = {key: value for key, value in
                      self.mem._storage.get_trial(asked.mem._trial_id).system_attrs.items()
                      if key.startswith("constraints")}
            state = TrialState.FAIL if values is None else TrialState.COMPLETE
            rows.append((asked.trial_id, state, values, attrs, system))
        if self.rows is not None:
            self.rows.finish(rows)  # skips a trial another worker already failed as stale
        else:
            from optuna.exceptions import UpdateFinishedTrialError

            storage = self.db._storage
            for trial_id, state, values, attrs, system in rows:
                try:
                    for key, value in attrs.items():
                        storage.set_trial_user_attr(trial_id, key, value)
                    for key, value in system.items():
                        storage.set_trial_system_attr(trial_id, key, value)
                    storage.set_trial_state_values(trial_id, state=state, values=values)
                except UpdateFinishedTrialError:  # failed as stale by another worker, retried
                    continue
        for (asked, values, _, _), row in zip(results, rows):
            self.mem.tell(asked.mem, values, state=row[1])
            self._seen.add(asked.trial_id)
