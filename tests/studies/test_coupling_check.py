"""studies.coupling_check: the oracle's table points on worker processes give the serial check."""

from __future__ import annotations

import numpy as np

import studies.coupling_check as cc
from studies.job_pool import job_pool
from tests.studies.test_seed_studies import FilmModel


class CheapOracle(FilmModel):
    """Stands in for the thermal TEHL oracle (the machinery is under test, not the solve): a film 3 % thicker."""

    n_solves = 0

    @classmethod
    def for_gearbox(cls, gearbox, **kw):
        return cls()

    def predict(self, X):
        Y = super().predict(X)
        return Y * np.array([1.03, 1.0])


def test_the_oracle_on_workers_gives_the_serial_check(default_gearbox, monkeypatch):
    monkeypatch.setattr(cc, "OraclePredictor", CheapOracle)
    kw = {"duration": 0.003, "grid": (5, 3)}
    serial = cc.coupling_check(default_gearbox, {p: FilmModel() for p in ("sun-planet", "planet-planet",
                                                                          "planet-ring")}, workers=1, **kw)
    parallel = cc.coupling_check(default_gearbox, {p: FilmModel() for p in ("sun-planet", "planet-planet",
                                                                            "planet-ring")}, workers=2, **kw)
    assert serial["oracle_solves"] == parallel["oracle_solves"] == 3 * 5 * 3
    assert serial["meshes"] == parallel["meshes"]  # bit for bit
    assert serial["worst_rms_rel_diff"] > 0  # the thicker film does change the forces


def test_on_the_job_pool_every_oracle_row_is_solved_ahead_and_the_check_is_the_same(default_gearbox, monkeypatch):
    monkeypatch.setattr(cc, "OraclePredictor", CheapOracle)
    kw = {"duration": 0.003, "grid": (5, 3)}
    models = {p: FilmModel() for p in ("sun-planet", "planet-planet", "planet-ring")}
    serial = cc.coupling_check(default_gearbox, models, workers=1, **kw)

    def no_misses(*args, **kwargs):
        raise AssertionError("a table row of the oracle run was not among the rows solved ahead")

    with job_pool(2):
        monkeypatch.setattr(cc, "run_tasks", no_misses)
        ahead = cc.coupling_check(default_gearbox, models, workers=2, **kw)
    assert ahead["oracle_solves"] == 3 * 5 * 3 and ahead["meshes"] == serial["meshes"]  # bit for bit


def test_rows_sent_by_an_earlier_step_are_the_rows_asked_for_and_the_check_is_the_same(default_gearbox,
                                                                                      monkeypatch):
    # the main job sends the oracle run's rows to Table 1's idle workers before the surrogates exist, on the box
    # of the training designs; the check then takes them instead of solving them again
    from studies.job_pool import run_jobs

    monkeypatch.setattr(cc, "OraclePredictor", CheapOracle)
    kw = {"duration": 0.003, "grid": (5, 3)}
    models = {p: FilmModel() for p in ("sun-planet", "planet-planet", "planet-ring")}
    serial = cc.coupling_check(default_gearbox, models, workers=1, **kw)
    jobs, early = cc.oracle_row_jobs(default_gearbox, {p: None for p in models}, speed_rpm=3000.0, torque_nm=100.0,
                                     grid=kw["grid"])
    assert len(jobs) == 3 * 5 * 3 and all(job.detached for job in jobs)
    sent = []
    prefetch = cc._MappedOracle.prefetch

    def spy(self, X, pool):
        prefetch(self, X, pool)
        sent.append(len(self.ahead))

    monkeypatch.setattr(cc._MappedOracle, "prefetch", spy)
    with job_pool(2) as pool:
        run_jobs(pool, jobs)  # all detached: on the pool's queue
        check = cc.coupling_check(default_gearbox, models, workers=2, early=early, **kw)
    assert sent and max(sent) == 0  # no row was sent again
    assert check["oracle_solves"] == 3 * 5 * 3 and check["meshes"] == serial["meshes"]  # bit for bit
    assert check["wall_oracle_s"] > 0
