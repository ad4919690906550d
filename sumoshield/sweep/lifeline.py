"""Pool workers that end with the sweep that started them.

A sweep killed with SIGKILL (the OOM killer, ``kill -9``, a CI timeout) runs no
``finally``: :func:`~sumoshield.sweep.backends._kill` never terminates its pool,
and the workers sat idle for good (173 MB each, reparented to init). Each worker
therefore watches its parent itself, two ways:

* on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the worker the
  moment its parent dies, even in the middle of a SUMO step. The signal follows
  the parent *thread* that started the worker; the local backend creates its pools
  on the thread that runs the sweep, which lives as long as the pool;
* everywhere, a daemon thread that polls :func:`os.getppid` every
  :data:`POLL_S` and exits the process when the parent is no longer the one that
  started it (a worker waiting for a task holds no GIL, so the thread runs).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Final

from sumoshield.sweep.task import ignore_sigint

POLL_S: Final[float] = 0.5
"""Seconds between two looks at the parent's pid (the fallback watch)."""
PR_SET_PDEATHSIG: Final[int] = 1
"""``prctl`` option: the signal a process gets when its parent dies (linux/prctl.h)."""
ORPHAN_EXIT_STATUS: Final[int] = 3
"""Exit status of a worker that outlived its sweep."""


def set_death_signal() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux only).

    Returns:
        Whether the request was made (False off Linux, or without a C library).
    """
    if not sys.platform.startswith("linux"):
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6", use_errno=True)
        return bool(libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


def watch_parent(parent_pid: int, poll_s: float = POLL_S) -> threading.Thread:
    """Start a daemon thread that ends this process once ``parent_pid`` is gone."""

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(poll_s)
        os._exit(ORPHAN_EXIT_STATUS)  # no cleanup owed: the sweep that owned us is dead

    thread = threading.Thread(target=watch, name="sumoshield-parent-watch", daemon=True)
    thread.start()
    return thread


def init_worker(parent_pid: int) -> None:
    """Pool worker initialiser: Ctrl-C is the parent's, and the worker dies with it."""
    ignore_sigint()
    set_death_signal()
    if os.getppid() != parent_pid:  # the parent died before the request took hold
        os._exit(ORPHAN_EXIT_STATUS)
    watch_parent(parent_pid)


def spawn_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool with the spawn start method (one libsumo per process) whose
    workers end with this process, even when it is killed (:func:`init_worker`):
    for the sweeps and for every tool that runs simulations in parallel."""
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=init_worker,
        initargs=(os.getpid(),),
    )
