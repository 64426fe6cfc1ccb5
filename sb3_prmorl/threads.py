"""How many intra-op threads torch should use on this machine, given what else runs on it.

Torch's OpenMP threads spin while they wait for each other. Where other jobs hold some of the cores, a thread
that loses its core makes every other thread of the pool spin until it gets it back, and a training step can take
many times longer than on one thread (on a 2-core machine busy with other jobs, 500 steps of ``sb3-prmorl train``
took 333 s on two threads and 24-31 s on one). :func:`auto_thread_count` therefore leaves the cores that the load
average says are busy to their jobs, counting a core as busy as soon as the load passes a small idle level: one
thread too few costs at most one core's share, one thread too many can cost most of the run.
"""

from __future__ import annotations

import math
import os

__all__ = ["auto_thread_count", "available_cpus", "configure_torch_threads", "load_average"]

#: Environment variables through which a user has already chosen the thread count (torch reads them at start-up).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS")


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one, else every CPU)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def load_average() -> float:
    """The OS's one-minute load average (runnable jobs, this one included once it runs), 0 where it has none."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average on this OS
        return 0.0


def auto_thread_count(cpus: int | None = None, load: float | None = None, idle_load: float = 0.2) -> int:
    """
    The thread count for a CPU-bound torch job: the CPUs that the other jobs leave free, at least one,
    ``max(1, cpus - ceil(load - idle_load))``.

    :param cpus: CPUs available; ``None``: :func:`available_cpus`
    :param load: the number of runnable jobs; ``None``: :func:`load_average`
    :param idle_load: the load of a machine at rest (short system tasks, this process starting), not counted
    """
    cpus = available_cpus() if cpus is None else cpus
    load = load_average() if load is None else load
    busy = max(0, math.ceil(load - idle_load))
    return max(1, min(cpus, cpus - busy))


def configure_torch_threads(requested: int | None = None) -> tuple[int, str]:
    """
    Set torch's intra-op thread count: ``requested`` if given, else leave what ``OMP_NUM_THREADS`` /
    ``MKL_NUM_THREADS`` chose, else :func:`auto_thread_count`.

    :param requested: an explicit thread count (``--threads``), or ``None``
    :return: the thread count in force and how it was chosen, for a log line
    :raises ValueError: for a ``requested`` below 1
    """
    import torch as th

    if requested is not None:
        if requested < 1:
            raise ValueError(f"the thread count must be >= 1, got {requested}")
        th.set_num_threads(requested)
        return requested, "--threads"
    for variable in THREAD_VARIABLES:
        if os.environ.get(variable):
            return th.get_num_threads(), variable
    cpus, load = available_cpus(), load_average()
    threads = auto_thread_count(cpus, load)
    th.set_num_threads(threads)
    return threads, f"auto: load average {load:.2f} on {cpus} CPUs"
