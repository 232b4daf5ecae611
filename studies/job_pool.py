"""One set of worker processes for the whole main job, and a small scheduler of dependent tasks on it.

Every parallel stage of the main job maps a module-level function over tasks (:func:`doe.sweep_runner.run_tasks`).
Run one after the other, each map starts its own processes, and each new process loads the compiled kernels
(numba's cache) again before its first task; the second core waits at the end of every map for the last task of
the first. :class:`JobPool` keeps one set of worker processes for the job (started once, each loading the kernels
once), :func:`run_tasks` is ``run_tasks`` on it while a pool is active (:func:`job_pool`), and :func:`run_jobs`
runs a graph of tasks (a fit after the two designs it needs) on it, so that no core waits at a barrier between
steps that do not depend on each other.

The workers are the DOE runner's (:func:`doe.workers.init_worker`: one BLAS thread per process, forked where
:func:`doe.workers.resolve_start_method` allows it), and every task is the same function of its inputs wherever
it runs, so the results do not depend on the pool: the same bytes as the stage maps of their own.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import get_context

from doe import sweep_runner
from doe.workers import init_worker, one_thread, resolve_start_method
from studies import job_trace

__all__ = ["Job", "JobPool", "active_pool", "job_pool", "run_jobs", "run_tasks"]

_ACTIVE: JobPool | None = None


def _worker_count(workers: int | None) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, {workers!r} was given")
    return workers


class JobPool:
    """Worker processes shared by the steps of one job (``workers`` = 1: every task runs in this process).

    Parameters
    ----------
    workers : int or None
        Worker processes (None: every core).
    """

    def __init__(self, workers: int | None = None):
        self.workers = _worker_count(workers)
        self.pid = os.getpid()
        self._executor = None
        if self.workers > 1:
            # torch's thread pool does not survive a fork: spawn when this process has loaded it already
            method = "spawn" if "torch" in sys.modules else resolve_start_method("auto")
            self._executor = ProcessPoolExecutor(max_workers=self.workers, mp_context=get_context(method),
                                                 initializer=init_worker)
            # start the workers now, with this process as it is before any stage has loaded torch or plotted
            self._executor.submit(os.getpid).result()

    @property
    def parallel(self) -> bool:
        """Whether the tasks run in worker processes (False: in this process, one after the other)."""
        return self._executor is not None

    def submit(self, func: Callable, task, label=None) -> Future:
        """``func(task)`` on a worker (a finished future when the pool is serial); ``label`` names the task in
        the job's trace (:mod:`studies.job_trace`, when it is on)."""
        func, task = job_trace.wrap(func, task, label)
        if self._executor is not None:
            return self._executor.submit(func, task)
        future: Future = Future()
        try:
            with one_thread():
                future.set_result(func(task))
        except Exception as exc:  # noqa: BLE001 - handed to the caller through the future, as a worker would
            future.set_exception(exc)
        return future

    def map(self, func: Callable, tasks: Sequence, on_done: Callable[[int], None] | None = None) -> list:
        """``[func(task) for task in tasks]`` on the workers, in task order; ``on_done(i)`` as each finishes."""
        done = on_done or (lambda i: None)
        futures = {self.submit(func, task, i): i for i, task in enumerate(tasks)}
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in sorted(finished, key=futures.get):
                f.result()  # a task's error is raised here, as soon as it happens
                done(futures[f])
        return [f.result() for f in futures]

    def close(self) -> None:
        """Stop the workers (tasks not started are cancelled)."""
        if self._executor is not None:
            job_trace.record_workers(self._executor)
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None


def active_pool() -> JobPool | None:
    """The pool of the job running in this process (None outside :func:`job_pool`, and in its workers)."""
    pool = _ACTIVE
    return pool if pool is not None and pool.pid == os.getpid() else None


@contextlib.contextmanager
def job_pool(workers: int | None = None):
    """Make a :class:`JobPool` the active one for the block (stops its workers at the end)."""
    global _ACTIVE
    previous, pool = _ACTIVE, JobPool(workers)
    _ACTIVE = pool
    try:
        yield pool
    finally:
        _ACTIVE = previous
        pool.close()


def run_tasks(func: Callable, tasks: Sequence[Mapping], *, workers: int | None = 1, scheduler: str | None = None,
              start_method: str = "auto", on_done: Callable[[int], None] | None = None) -> list:
    """:func:`doe.sweep_runner.run_tasks`, on the active job pool when the call asks for local workers (``workers``
    None or the pool's count) and the pool has several: the same results, without starting processes."""
    pool = active_pool()
    tasks = list(tasks)
    if (pool is not None and pool.parallel and scheduler is None and len(tasks) > 1
            and (workers is None or workers == pool.workers)):
        return pool.map(func, tasks, on_done)
    return sweep_runner.run_tasks(func, tasks, workers=workers, scheduler=scheduler, start_method=start_method,
                                  on_done=on_done)


@dataclass
class Job:
    """One task of a graph: ``func(task)`` once the jobs named in ``after`` are done; of the ready jobs the one of
    highest ``priority`` starts first (then the order of :func:`run_jobs`' list). A ``detached`` job fills a
    worker that has nothing else to do and is not waited for: :func:`run_jobs` returns once the others are done;
    a detached job not started by the time the last of them finishes goes on the pool's queue then, before that
    job's ``on_done`` runs here; its ``future`` (set when it is submitted) holds its result."""

    key: str
    func: Callable
    task: object
    after: tuple = ()
    priority: int = 0
    detached: bool = False
    future: Future | None = field(default=None, compare=False, repr=False)
    order: int = field(default=0, compare=False)


def run_jobs(pool: JobPool, jobs: Iterable[Job], on_done: Callable[[str, object], Iterable[Job]] | None = None) -> dict:
    """Run a graph of jobs on ``pool``, at most one per worker in flight, the highest-priority ready job first.

    ``on_done(key, result)`` is called in this process as each job that is not detached finishes and may return
    new jobs. Returns ``{key: result}`` of those jobs. A job's error is raised as soon as it happens (the jobs in
    flight are left to finish).
    """
    waiting, results, running = {}, {}, {}
    counter = 0

    def add(new: Iterable[Job]) -> None:
        nonlocal counter
        for job in new:
            if job.key in waiting or job.key in results or job.key in {j.key for j in running.values()}:
                raise ValueError(f"job {job.key!r} was given twice")
            job.order, counter = counter, counter + 1
            waiting[job.key] = job

    def owed() -> bool:
        return any(not j.detached for j in (*waiting.values(), *running.values()))

    add(jobs)
    while owed():
        ready = sorted((j for j in waiting.values() if all(a in results for a in j.after)),
                       key=lambda j: (-j.priority, j.order))
        for job in _to_start(ready, running, pool):
            del waiting[job.key]
            job.future = pool.submit(job.func, job.task, job.key)
            running[job.future] = job
        if not running:
            missing = sorted({a for j in waiting.values() for a in j.after if a not in results})
            raise ValueError(f"jobs wait for jobs that are not given: {', '.join(missing)}")
        finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
        for f in sorted(finished, key=lambda f: running[f].order):
            job = running.pop(f)
            if job.detached:
                continue
            results[job.key] = f.result()
            if on_done is None:
                continue
            if not owed():  # the last job known: the detached ones take the workers while on_done runs here
                _submit_detached(waiting, pool)
            add(on_done(job.key, results[job.key]) or ())
    _submit_detached(waiting, pool)  # detached jobs that found no idle worker: on the pool's queue
    return results


def _submit_detached(waiting: dict, pool: JobPool) -> None:
    """Put the waiting detached jobs on the pool's queue (their ``future`` set), in their order."""
    for job in sorted((j for j in waiting.values() if j.detached), key=lambda j: (-j.priority, j.order)):
        del waiting[job.key]
        job.future = pool.submit(job.func, job.task, job.key)


def _to_start(ready: list, running: dict, pool: JobPool) -> list:
    """The ready jobs to submit now: twice as many as the workers (one per worker waits in the queue, so that no
    worker idles while this process handles a finished job, which may take seconds: Table 1 scores and plots a
    setting there), a detached job only for a worker with nothing to do."""
    if not pool.parallel:
        return ready[:1]
    out, busy = [], len(running)
    for job in ready:
        if busy >= pool.workers * (1 if job.detached else 2):
            continue
        out.append(job)
        busy += 1
    return out
