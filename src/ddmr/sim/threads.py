"""How many threads a compiled batch uses, and calling a kernel with that many."""

from __future__ import annotations

import numpy as np

from ddmr.errors import ScenarioError

__all__ = ["resolve_threads", "call_with_threads"]


def resolve_threads(workers: int | None) -> int:
    """``workers`` checked and capped at numba's thread count (None: all of them)."""
    import numba

    limit = numba.config.NUMBA_NUM_THREADS
    if workers is None:
        return limit
    if (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
            or workers < 1):
        raise ScenarioError(f"workers must be a positive integer, got {workers!r}")
    return min(int(workers), limit)


def call_with_threads(kernel, n_threads: int, args: tuple) -> None:
    """Call a numba kernel with ``n_threads`` threads (the thread count is restored after)."""
    import numba

    previous = numba.get_num_threads()
    numba.set_num_threads(n_threads)
    try:
        kernel(*args)
    finally:
        numba.set_num_threads(previous)
