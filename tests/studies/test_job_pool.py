"""The main job's shared workers: the same results as the stages' own maps, on small settings."""

from __future__ import annotations

import os

import numpy as np
import pytest

from doe.datahash import results_hash
from doe.dataset import load_dataset
from dynamics.lubrication import TabulatedLubrication
from studies.cases import Case, StudyCases
from studies.job_pool import Job, JobPool, active_pool, job_pool, run_jobs, run_tasks
from studies.seed_studies import run_studies, run_study
from studies.table1 import build_table1
from tests.studies.pool_tasks import fail, square
from tests.studies.test_seed_studies import FilmModel
from tests.studies.test_table1 import fake_oracle


def test_run_tasks_uses_the_active_pool_and_gives_the_serial_results():
    tasks = [{"x": x} for x in range(6)]
    serial = run_tasks(square, tasks, workers=1)
    with job_pool(2) as pool:
        assert active_pool() is pool and pool.parallel
        done = []
        shared = run_tasks(square, tasks, workers=2, on_done=done.append)
    assert active_pool() is None
    assert [r["x"] for r in shared] == [r["x"] for r in serial] == [x**2 for x in range(6)]
    assert sorted(done) == list(range(6))
    assert {r["pid"] for r in serial} == {os.getpid()} and os.getpid() not in {r["pid"] for r in shared}


def test_jobs_start_after_what_they_need_and_may_add_jobs():
    order = []

    def done(key, result):
        order.append(key)
        return [Job("c", square, {"x": 3}, after=("a", "b"))] if key == "b" else []

    for workers in (1, 2):
        order.clear()
        with job_pool(workers) as pool:
            out = run_jobs(pool, [Job("a", square, {"x": 1}), Job("b", square, {"x": 2}, after=("a",))], done)
        assert order == ["a", "b", "c"] and {k: v["x"] for k, v in out.items()} == {"a": 1, "b": 4, "c": 9}


def test_a_missing_dependency_and_a_failing_job_are_errors():
    pool = JobPool(1)
    with pytest.raises(ValueError, match="not given: z"):
        run_jobs(pool, [Job("a", square, {"x": 1}, after=("z",))])
    with job_pool(2) as pool, pytest.raises(RuntimeError, match="task 5 failed"):
        run_jobs(pool, [Job("a", square, {"x": 1}), Job("b", fail, {"x": 5})])


def test_table1_on_two_workers_gives_the_datasets_and_scores_of_one(tmp_path):
    kw = {"n_train": 30, "n_test": 12, "families": ("rsm", "rsm:cubic+log"), "oracle": fake_oracle,
          "curves": False}
    one = build_table1(tmp_path / "one", workers=1, **kw)
    two = build_table1(tmp_path / "two", workers=2, **kw)
    cols = ["pair", "family", "output", "r2", "rmse", "max_abs_error"]
    for a, b in ((one, two), (one.paper, two.paper)):
        assert a.table[cols].equals(b.table[cols]) and a.best == b.best
    # every design point gives the same results (the wall time per point is a measurement)
    for path in (tmp_path / "one" / "datasets").rglob("*.parquet"):
        twin = tmp_path / "two" / path.relative_to(tmp_path / "one")
        assert results_hash(load_dataset(path).frame) == results_hash(load_dataset(twin).frame)
    assert len(list((tmp_path / "two" / "datasets").rglob("*.parquet"))) == 12


def test_the_studies_in_one_map_give_each_studys_own_result(default_gearbox):
    small = StudyCases({"speed": (Case("2000 rpm", 2000.0, 100.0), Case("3000 rpm", 3000.0, 100.0)),
                        "torque": (Case("100 N m", 3000.0, 100.0), Case("200 N m", 3000.0, 200.0))},
                       source="test", relief_design_torque_nm=100.0)
    lubrication = TabulatedLubrication(FilmModel(), n_x=9, n_w=7, name="film model")
    kw = {"duration": 0.003, "transient": 0.005, "study_cases": small}
    together = run_studies(("speed", "torque"), default_gearbox, lubrication, workers=2, **kw)
    for name in ("speed", "torque"):
        alone = run_study(name, default_gearbox, lubrication, **kw)
        assert together[name].rows == alone.rows and together[name].findings == alone.findings
        assert together[name].settings == alone.settings
        for label, res in alone.histories.items():
            assert np.array_equal(together[name].histories[label].mesh_force, res.mesh_force)


def test_a_detached_job_is_not_waited_for_and_keeps_its_result_in_its_future():
    for workers in (1, 2):
        with job_pool(workers) as pool:
            side = Job("side", square, {"x": 7}, priority=-1, detached=True)
            out = run_jobs(pool, [Job("a", square, {"x": 2}), side])
            assert set(out) == {"a"} and side.future.result()["x"] == 49


def nap(task):
    import time

    time.sleep(task["s"])
    return {"x": task.get("x", 0), "pid": os.getpid()}


def test_the_waiting_detached_jobs_take_the_workers_before_the_last_jobs_on_done():
    # the last job's on_done may be long (Table 1 scores and plots a setting there): a worker that it frees must
    # not idle meanwhile, so the detached jobs still waiting are on the pool's queue by then
    seen = {}
    with job_pool(2) as pool:
        busy = Job("busy", nap, {"s": 1.0}, priority=-1, detached=True)  # holds the second worker
        late = Job("late", nap, {"s": 0.0, "x": 5}, priority=-1, detached=True)

        def done(key, result):
            seen[key] = late.future is not None

        run_jobs(pool, [Job("last", nap, {"s": 0.2}), busy, late], done)
        assert seen == {"last": True} and late.future.result()["x"] == 5 and busy.future.result()["x"] == 0
