"""An account of a job's time: one JSON line per task and per stage, when asked for (off by default).

With the environment variable :data:`TRACE_VARIABLE` set to a file path, every task that a
:class:`studies.job_pool.JobPool` runs (on a worker or in this process) and every stage of the main job appends
one JSON line to that file: what ran (``kind``: the task function; ``label``: the job's key or the map's task
number), in which process (``pid``), when (``t0``, ``t1``: wall clock [s, ``time.time``]) and the CPU time its
process spent on it (``cpu``: :func:`time.process_time` difference [s], numba compilations and cache loads of
a worker's first task of a kind included). The file is appended to by several processes, one ``write`` of a
whole line each (``O_APPEND``), so lines never interleave. ``benchmarks/profile_main_job.py`` sums it up by
stage, task kind and worker (busy and idle time).

Nothing here changes what a task computes; without the variable the wrappers are not even installed.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable

__all__ = ["TRACE_VARIABLE", "trace_path", "traced_call", "record", "stage_timer"]

TRACE_VARIABLE = "TRIBODYN_JOB_TRACE"
"""Environment variable naming the trace file (unset or empty: no trace)."""


def trace_path() -> str | None:
    """The trace file of this process (None: tracing is off)."""
    return os.environ.get(TRACE_VARIABLE) or None


def record(entry: dict) -> None:
    """Append one JSON line to the trace file (nothing when tracing is off)."""
    path = trace_path()
    if path is None:
        return
    line = (json.dumps(entry, default=str) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
    finally:
        os.close(fd)


def traced_call(payload: tuple) -> object:
    """``func(task)`` with its wall and CPU time recorded (module-level, for worker processes):
    ``payload = (func, task, label)``."""
    func, task, label = payload
    t0, c0 = time.time(), time.process_time()
    try:
        return func(task)
    finally:
        record({"what": "task", "kind": f"{func.__module__}.{func.__qualname__}", "label": str(label),
                "pid": os.getpid(), "t0": t0, "t1": time.time(), "cpu": time.process_time() - c0})


class stage_timer:  # noqa: N801 - used as a context manager, like a function
    """Record a stage of this process (``what = "stage"``): its wall span and this process's CPU time in it."""

    def __init__(self, name: str):
        self.name = name

    def __enter__(self) -> stage_timer:
        self.t0, self.c0 = time.time(), time.process_time()
        return self

    def __exit__(self, *exc) -> None:
        record({"what": "stage", "kind": self.name, "label": self.name, "pid": os.getpid(), "t0": self.t0,
                "t1": time.time(), "cpu": time.process_time() - self.c0})


def wrap(func: Callable, task, label) -> tuple[Callable, object]:
    """``(func, task)`` as submitted: unchanged when tracing is off, else :func:`traced_call` with its payload."""
    if trace_path() is None:
        return func, task
    return traced_call, (func, task, label)


def _proc_cpu(pid: int) -> float | None:
    """User + system CPU time of a live process [s] from ``/proc`` (None where it cannot be read)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def record_workers(executor) -> None:
    """Record every live worker's whole CPU time (``what = "worker"``) before a pool stops, and this process's."""
    if trace_path() is None:
        return
    for pid in list(getattr(executor, "_processes", None) or {}):
        record({"what": "worker", "kind": "worker", "label": "worker", "pid": pid, "t0": None, "t1": time.time(),
                "cpu": _proc_cpu(pid)})
    record({"what": "main", "kind": "main", "label": "main", "pid": os.getpid(), "t0": None, "t1": time.time(),
            "cpu": time.process_time()})
