"""Pools of worker processes that die with the process that started them.

A sweep or a comparison forks its workers (``worker_pool``). Left alone, a worker of a
``ProcessPoolExecutor`` outlives a parent killed by ``kill -9``: it waits forever on a queue
whose other ends its sibling workers still hold. Each worker here therefore asks Linux to kill
it when its parent dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), checks right after that its
parent is still the one that started it (the parent may have died before the call), and polls
the parent's pid in a thread (the only guard where ``prctl`` does not exist). Workers ignore
SIGINT: Ctrl-C is the parent's to handle, and the pool kills its workers on any exception
(``KeyboardInterrupt`` included) instead of waiting for them to finish.

With the ``fork`` start method multiprocessing unlinks its semaphores at once and starts no
resource tracker; under ``spawn`` the tracker exits when the last worker holding its pipe dies.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator

__all__ = ["worker_pool", "pool_context", "bind_to_parent", "PARENT_POLL_S"]

PARENT_POLL_S = 0.5  # seconds between two looks at the parent's pid (the fallback guard)
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_KILL_JOIN_S = 5.0  # seconds to wait for a killed worker to be reaped


def pool_context():
    """fork where the platform has it: the workers start with this process's modules and its
    compiled kernels already loaded; spawn elsewhere."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def _ask_kernel_to_kill_on_parent_death() -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # no libc prctl: the watching thread remains
        pass


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent:
            os._exit(1)


def bind_to_parent(parent: int) -> None:
    """Make this process (a worker started by process ``parent``) die when ``parent`` dies,
    and leave Ctrl-C to ``parent``. The initializer of ``worker_pool``'s workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _ask_kernel_to_kill_on_parent_death()
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="ddmr-parent-watch").start()


def _kill_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Kill ``pool``'s workers now (their tasks are lost) and shut it down without waiting."""
    # no public handle on the processes before Python 3.14 (kill_workers)
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            proc.kill()
    for proc in processes:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            proc.join(_KILL_JOIN_S)


@contextlib.contextmanager
def worker_pool(workers: int) -> Iterator[cf.ProcessPoolExecutor]:
    """A ``ProcessPoolExecutor`` of ``workers`` processes that die with this one.

    On leaving normally it waits for its tasks; on an exception (Ctrl-C's ``KeyboardInterrupt``,
    a ``GeneratorExit``, a failed task) it kills its workers and returns at once."""
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=pool_context(),
                                  initializer=bind_to_parent, initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        _kill_workers(pool)
        raise
    pool.shutdown(wait=True)
