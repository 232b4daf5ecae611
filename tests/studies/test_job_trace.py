"""The job's trace: one line per task of the pool and per stage when asked for, nothing wrapped otherwise."""

from __future__ import annotations

import json
import os

from studies import job_trace
from studies.job_pool import Job, job_pool, run_jobs
from tests.studies.pool_tasks import square


def test_every_task_and_stage_is_recorded_with_its_process_and_times(tmp_path, monkeypatch):
    path = tmp_path / "trace.jsonl"
    monkeypatch.setenv(job_trace.TRACE_VARIABLE, str(path))
    with job_pool(2) as pool:
        with job_trace.stage_timer("sampling"):
            out = run_jobs(pool, [Job("a", square, {"x": 2}), Job("b", square, {"x": 3}, after=("a",))])
    assert {k: v["x"] for k, v in out.items()} == {"a": 4, "b": 9}  # the results are the tasks' own
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    tasks = [e for e in lines if e["what"] == "task"]
    assert sorted(e["label"] for e in tasks) == ["a", "b"]
    assert {e["kind"] for e in tasks} == {"tests.studies.pool_tasks.square"}
    assert {e["pid"] for e in tasks} == {out["a"]["pid"], out["b"]["pid"]} and os.getpid() not in {e["pid"]
                                                                                                   for e in tasks}
    assert all(e["t1"] >= e["t0"] and e["cpu"] >= 0 for e in tasks)
    stage = [e for e in lines if e["what"] == "stage"]
    assert [e["kind"] for e in stage] == ["sampling"] and stage[0]["pid"] == os.getpid()
    # each started worker's whole CPU time when the pool stops; the executor starts its processes on demand, so
    # with b waiting on a the second worker may never have been started
    workers = [e for e in lines if e["what"] == "worker"]
    assert 1 <= len(workers) <= 2 and all(e["cpu"] is not None and e["cpu"] >= 0 for e in workers)
    assert {e["pid"] for e in tasks} <= {e["pid"] for e in workers}


def test_without_the_variable_nothing_is_wrapped_or_written(tmp_path, monkeypatch):
    monkeypatch.delenv(job_trace.TRACE_VARIABLE, raising=False)
    assert job_trace.wrap(square, {"x": 1}, "a") == (square, {"x": 1})
    job_trace.record({"what": "task"})  # no file to write: nothing happens
    assert list(tmp_path.iterdir()) == []
