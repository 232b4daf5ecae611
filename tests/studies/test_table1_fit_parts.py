"""Table 1's fits of a pair as several jobs give the one job's scores, models and learning curve."""

from __future__ import annotations

import numpy as np
import pandas as pd

from doe.sample import sample_dataset
from studies.table1 import TEST_SEED, TRAIN_SEED, fit_jobs, fit_pair, merge_fit_parts
from tests.studies.test_table1 import fake_oracle

# a GP with its restarts (the curve's warm chain runs through the sizes) and a small MLP: quick, still seeded
PARAMS = {"gp": {"n_restarts": 1}, "mlp": {"hidden": (16,), "max_epochs": 80, "lbfgs_steps": 2}}
RESULTS = ["family", "output", "r2", "rmse", "nrmse", "mae", "max_abs_error", "n", "n_train", "n_test"]


def test_the_fit_jobs_of_a_pair_give_the_scores_models_and_curve_of_one_job(tmp_path):
    train = sample_dataset("sun-planet", 40, TRAIN_SEED, tmp_path / "train.parquet", oracle=fake_oracle, workers=1)
    test = sample_dataset("sun-planet", 16, TEST_SEED, tmp_path / "test.parquet", oracle=fake_oracle, workers=1)
    task = {"pair": "sun-planet", "train": train, "test": test, "families": ["rsm", "rsm:cubic+log", "gp", "mlp"],
            "params": PARAMS, "curves": True}
    one = fit_pair(task)
    jobs = fit_jobs("dynamic/sun-planet/fit", task)
    # the MLP alone, the other families together; the curve's MLP sizes alone, the other families' curve together
    assert [(j.task["part"], j.task["part_families"], j.task["sizes"]) for j in jobs] == [
        ("fit", ["mlp"], None), ("fit", ["rsm", "rsm:cubic+log", "gp"], None), ("curve", ["mlp"], [30]),
        ("curve", ["mlp"], [20]), ("curve", ["rsm", "rsm:cubic+log", "gp"], [20, 30])]
    parts = merge_fit_parts("sun-planet", train, test, [j.func(j.task) for j in reversed(jobs)])
    a, b = one["comparison"], parts["comparison"]
    pd.testing.assert_frame_equal(a.table[RESULTS[:-3] + ["n_train", "n_test"]],
                                  b.table[RESULTS[:-3] + ["n_train", "n_test"]])
    assert list(a.models) == list(b.models) == task["families"]
    X = test.xy()[0]
    for spec in a.models:
        np.testing.assert_array_equal(a.models[spec].predict(X), b.models[spec].predict(X))
    cols = [c for c in one["curve"].columns if c != "fit_time_s"]  # the fit time is a measurement
    pd.testing.assert_frame_equal(one["curve"][cols], parts["curve"][cols])
    assert sorted(set(parts["curve"]["n"])) == [20, 30, 40]
