"""The Dask cluster a sweep runs on: a scheduler's address, a ``Client``, or one started here.

What ddmr starts listens on the loopback interface only, its dashboard (HTTP) included — Dask's
own default binds the dashboard to every interface — unless the caller passes ``host`` or
``dashboard_address``. Results come back from the workers by pickle, so only trusted workers
may join a scheduler; for a real cluster pass a ``distributed.security.Security`` (TLS) as
``security`` (docs/sweeps.md).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from ddmr.studies.sweep.errors import SweepError

__all__ = ["LOCAL", "LOOPBACK", "DASHBOARD_ADDRESS", "local_cluster", "dask_client"]

LOCAL = "local"  # the ``scheduler`` value that starts a cluster on this machine
LOOPBACK = "127.0.0.1"
DASHBOARD_ADDRESS = f"{LOOPBACK}:8787"  # Dask's port; a free one is taken if it is in use


def local_cluster(workers: int = 1, *, host: str = LOOPBACK,
                  dashboard_address: str | None = DASHBOARD_ADDRESS, security: Any = None,
                  processes: bool = True, **kwargs: Any):
    """A ``dask.distributed.LocalCluster`` of ``workers`` single-threaded worker processes
    whose scheduler, workers and dashboard listen on ``host`` (default 127.0.0.1) only.

    ``dashboard_address``: ``HOST:PORT`` of the dashboard, None for none. ``security``: a
    ``distributed.security.Security`` (TLS), passed on. Other keywords go to ``LocalCluster``.
    """
    from dask.distributed import LocalCluster

    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes,
                        host=host, dashboard_address=dashboard_address,
                        worker_dashboard_address=None, security=security, **kwargs)


@contextlib.contextmanager
def dask_client(scheduler: Any, workers: int = 1) -> Iterator[Any]:
    """A ``Client`` for ``scheduler``: a ``Client`` itself (left open), ``"local"`` (a
    ``local_cluster`` of ``workers`` processes, closed after) or an address (``tcp://…``)."""
    from dask.distributed import Client

    if isinstance(scheduler, Client):
        yield scheduler
        return
    with contextlib.ExitStack() as stack:
        try:
            if scheduler == LOCAL:
                cluster = stack.enter_context(local_cluster(workers))
                client = stack.enter_context(Client(cluster))
            else:
                client = stack.enter_context(Client(scheduler, timeout="10s"))
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError("scheduler", f"cannot connect to {scheduler}: {exc}") from None
        yield client
