"""Adaptive sampling: stopping rule, resume after a kill in a round, batch diversity, recorded history, LOO."""

import json

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from doe.dataset import load_dataset
from doe.sequential import candidate_pool, select_batch, snap_to_pool
from surrogates import GP
from surrogates.adaptive import AdaptiveSettings, adaptive_sample, voronoi_weights
from tehl_solver.variables import INPUTS
from tests.studies.test_table1 import fake_oracle
from tests.surrogates.conftest import lhs, tribo_like

FAST = {"n_restarts": 0}
STATE = {"calls": 0, "kill_at": None}


def killing_oracle(inputs, settings, robust):
    """The stand-in oracle, interrupted (as by Ctrl-C) at its ``kill_at``-th call."""
    STATE["calls"] += 1
    if STATE["kill_at"] is not None and STATE["calls"] == STATE["kill_at"]:
        raise KeyboardInterrupt
    return fake_oracle(inputs, settings, robust)


def _run(path, oracle=fake_oracle, resume=False, **kw):
    settings = AdaptiveSettings(**{"n0": 20, "batch": 10, "budget": 60, "gp_params": FAST, **kw})
    return adaptive_sample("sun-planet", path, settings=settings, workers=1, oracle=oracle, resume=resume)


def test_an_unreachable_target_stops_exactly_at_the_budget(tmp_path):
    res = _run(tmp_path / "a.parquet", target_r2=1 - 1e-12, budget=45)
    assert res.stopped == "budget" and res.n_points == 45  # 20 + 10 + 10 + 5: the last batch is cut
    assert [h["n_points"] for h in res.history] == [20, 30, 40, 45]
    assert all(h["streak"] == 0 for h in res.history)


def test_it_stops_at_the_first_round_whose_estimate_meets_the_target(tmp_path):
    res = _run(tmp_path / "a.parquet", target_r2=0.9995, budget=200)
    assert res.stopped == "target" and res.n_points < 200
    met = [min(v["r2"] for v in h["estimate"].values()) >= 0.9995 for h in res.history]
    assert [h["met"] for h in res.history] == met
    # the rule itself: the first round at which the estimate has met the target at two rounds in a row
    first = next(i for i in range(1, len(met)) if met[i] and met[i - 1])
    assert len(res.history) == first + 1
    assert all(v["r2"] >= 0.9995 for v in res.estimate.values())
    # an NRMSE target on top can only keep it running longer
    strict = _run(tmp_path / "b.parquet", target_r2=0.9995, target_nrmse=1e-9, budget=res.n_points + 10)
    assert strict.stopped == "budget" and strict.n_points == res.n_points + 10


def test_the_history_is_recorded_in_the_dataset(tmp_path):
    res = _run(tmp_path / "a.parquet", target_r2=1 - 1e-12, budget=40)
    ds = load_dataset(tmp_path / "a.parquet")
    meta = ds.metadata["adaptive"]
    assert meta["stopped"] == "budget" and meta["settings"]["budget"] == 40
    hist = meta["history"]
    assert [h["round"] for h in hist] == [0, 1, 2] and [h["n_points"] for h in hist] == [20, 30, 40]
    assert hist[0]["criterion"] is None  # the start is a Latin hypercube, no criterion
    for h in hist[1:]:
        c = h["criterion"]
        assert c["max"] >= c["batch_mean"] >= c["mean"] > 0  # the batch is chosen among the highest scores
    assert set(hist[-1]["estimate"]) == {"h_c", "friction"}
    assert ds.metadata["sampler"]["method"] == "adaptive" and len(ds.frame) == 40
    assert sorted(ds.frame["index"]) == list(range(40))
    assert meta["estimate"] == hist[-1]["estimate"] == res.estimate
    # no journal or checkpoint is left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.parquet"]


def test_a_kill_in_the_middle_of_a_round_loses_only_that_rounds_unfinished_points(tmp_path):
    reference = _run(tmp_path / "ref.parquet", target_r2=1 - 1e-12, budget=50)
    STATE.update(calls=0, kill_at=20 + 10 + 4)  # the 4th point of round 2
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "a.parquet", oracle=killing_oracle, target_r2=1 - 1e-12, budget=50)
    journal = json.loads((tmp_path / "a.parquet.adaptive.json").read_text())
    assert len(journal["rounds"]) == 3 and "history" not in journal["rounds"][2]
    assert not (tmp_path / "a.parquet").exists()
    with pytest.raises(ValueError, match="resume it"):
        _run(tmp_path / "a.parquet", oracle=killing_oracle, target_r2=1 - 1e-12, budget=50)
    STATE.update(calls=0, kill_at=None)
    res = _run(tmp_path / "a.parquet", oracle=killing_oracle, resume=True, target_r2=1 - 1e-12, budget=50)
    # 3 points of round 2 were checkpointed; the killed one, the rest of round 2 and round 3 run now
    assert STATE["calls"] == 50 - 33
    a, b = res.dataset.frame, reference.dataset.frame
    np.testing.assert_allclose(a[["R", "srr", "u_e", "w"]].to_numpy(), b[["R", "srr", "u_e", "w"]].to_numpy(),
                               rtol=1e-12)
    assert [h["n_points"] for h in res.history] == [h["n_points"] for h in reference.history]
    # resuming a finished run returns it without an oracle call; another target or oracle is another run
    again = _run(tmp_path / "a.parquet", oracle=killing_oracle, resume=True, target_r2=1 - 1e-12, budget=50)
    assert again.n_points == 50 and STATE["calls"] == 50 - 33
    for kw in ({"oracle": killing_oracle, "target_r2": 0.99}, {"target_r2": 1 - 1e-12}):
        with pytest.raises(ValueError, match="another run"):
            _run(tmp_path / "a.parquet", resume=True, budget=50, **kw)


def test_a_batch_stays_diverse_where_the_criterion_peaks():
    cand = candidate_pool(2048, 4, 3)
    centre = np.full(4, 0.5)
    score = np.exp(-np.sum((cand - centre) ** 2, axis=1) / 0.02)  # one narrow peak
    k, radius = 8, 8 ** (-1 / 4)
    pick = select_batch(cand, score, np.zeros((0, 4)), k)
    top = np.argsort(score)[-k:]
    assert len(set(pick.tolist())) == k
    assert pick[0] == np.argmax(score)  # the first pick is the criterion's maximum
    # the plain top-k huddles at the peak; the penalised batch spreads over the penalty radius
    assert pdist(cand[top]).min() < 0.25 * radius
    assert pdist(cand[pick]).min() >= 0.5 * radius
    # yet it stays near the peak: every pick scores above the pool's median
    assert score[pick].min() > np.median(score)
    # with a flat criterion the batch is a maximin fill away from the existing points
    existing = cand[:1]
    flat = select_batch(cand, np.ones(len(cand)), existing, 1)
    assert np.isclose(np.linalg.norm(cand[flat[0]] - existing[0]), np.linalg.norm(cand - existing[0], axis=1).max())


def test_snapping_to_a_pool_gives_distinct_nearest_points():
    pool = candidate_pool(256, 2, 0)
    idx = snap_to_pool(pool[[5, 5, 7]], pool)
    assert idx[0] == 5 and idx[2] == 7 and idx[1] not in (5, 7) and len(set(idx)) == 3


@pytest.mark.parametrize("mirror", [None, "srr"])
def test_gp_leave_one_out_matches_a_direct_solve(mirror):
    # Rasmussen & Williams (2006) Eq. 5.12 against the posterior mean of each row from the other rows (and,
    # with the mirror augmentation, without the row's mirror image), by a direct linear solve; to 1e-8 of range
    X = lhs(40, 1)
    Y = tribo_like(X)
    gp = GP(n_restarts=0, mirror_input=mirror).fit(X, Y)
    loo = gp.loo_predict()
    n = len(X)
    for j in range(2):
        m = int(gp.n_rows_[j])
        L = gp.L_[j, :m, :m]
        K = L @ L.T
        t = K @ gp.alpha_[:m, j]
        src = gp._mirror_source
        for i in range(0, n, 7):
            drop = {i} | ({n + k for k, s in enumerate(src) if s == i} if m > n else set())
            keep = [r for r in range(m) if r not in drop]
            mu = K[i, keep] @ np.linalg.solve(K[np.ix_(keep, keep)], t[keep])
            v = (mu + (gp._trend_matrix(gp.X_train_[j, i:i + 1]) @ gp.beta_[:, j])[0]) * gp.y_std_[j] + gp.y_mean_[j]
            v = np.exp(v) if gp.log_outputs_[j] else v
            v = v * X[i, INPUTS.index("w")] if gp.per_load_outputs_[j] else v  # friction is modelled as friction / w
            assert abs(v - loo[i, j]) < 1e-8 * np.ptp(Y[:, j])
    # and it is a real hold-out estimate: its error exceeds the in-sample error
    assert np.abs(loo - Y).max() > 10 * np.abs(gp.predict(X) - Y).max()


def test_settings_are_checked():
    with pytest.raises(ValueError, match="budget must be at least n0 = 40, 30 was given"):
        AdaptiveSettings(budget=30)
    with pytest.raises(ValueError, match="target_r2 must be in"):
        AdaptiveSettings(target_r2=1.0)
    with pytest.raises(ValueError, match="estimate must be one of"):
        AdaptiveSettings(estimate="holdout")


def test_voronoi_weights_are_the_shares_of_the_box_nearest_to_each_point():
    # two points at x = 0.25 and 0.75 of the unit square split it in halves; a third on top of the first
    # crowds it: its cell and the first's share one half (Monte Carlo on 4096 Sobol' points, to 2 %)
    pool = candidate_pool(4096, 2, 0)
    w = voronoi_weights(np.array([[0.25, 0.5], [0.75, 0.5]]), pool)
    np.testing.assert_allclose(w, [0.5, 0.5], atol=0.02)
    w = voronoi_weights(np.array([[0.25, 0.5], [0.75, 0.5], [0.25, 0.51]]), pool)
    assert abs(w[1] - 0.5) < 0.02 and abs(w[0] + w[2] - 0.5) < 0.02
