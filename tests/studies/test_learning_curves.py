"""Learning curves: sizes, rows and files; an exactly representable response has R2 = 1 on the curve."""

import numpy as np
import pandas as pd

from studies.learning_curves import curve_sizes, learning_curve, write_learning_curves
from tests.surrogates.conftest import lhs


def test_curve_sizes_are_spread_and_end_at_the_full_design():
    assert curve_sizes(100) == [20, 47, 73, 100]
    assert curve_sizes(100, steps=[20, 30, 40, 50, 60, 70, 80, 90]) == [20, 50, 70, 100]  # indices 0, 3, 5, 8 of 9
    assert curve_sizes(30, steps=[10, 20, 30]) == [20, 30]  # below n_min is left out


def test_a_response_in_the_basis_is_fitted_exactly_from_the_basis_size_on(tmp_path):
    # the seed's 23-term polynomial (Zheng et al. 2025, Eq. 14) holds every linear function: with >= 23 points
    # least squares recovers it exactly (R2 = 1 to round-off), with fewer the family is not fitted at all
    X, Xt = lhs(60, 1), lhs(30, 2)
    coef = np.array([[2e-5, 0.0], [1e-8, 3.0], [1e-9, 0.1], [1e-13, 1e-5]])

    def f(X):
        return 1e-7 + X @ coef

    table = learning_curve("sun-planet", "lhs", X, f(X), Xt, f(Xt), [15, 23, 40, 60], ["rsm"])
    assert sorted(set(table["n"])) == [23, 40, 60]
    assert np.all(table["r2"] > 1 - 1e-9) and np.all(table["nrmse"] < 1e-6)
    files = write_learning_curves(table, tmp_path, target_r2=0.999)
    assert pd.read_csv(files["learning_curves_csv"]).shape[0] == len(table) == 3 * 2
    assert files["learning_curves_sun-planet"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_gp_fits_start_from_the_previous_size_and_score_as_cold_ones(monkeypatch):
    # warm: each size's GP starts from the previous (nested, smaller) size's hyperparameters without restarts;
    # on a smooth response the warm and cold curves agree (here to 1e-6 of R2; Table 1's datasets: 5e-6)
    import studies.learning_curves as lc

    X, Xt = lhs(60, 1), lhs(30, 2)

    def f(X):
        return np.column_stack([1e-7 * (1.0 + 0.3 * np.sin(X[:, 1] * 3.0)) * (X[:, 0] / X[:, 0].mean()) ** 0.5,
                                0.05 + 0.01 * np.tanh(5.0 * X[:, 1])])

    calls = []
    compare = lc.compare_families

    def spy(*args, **kw):
        out = compare(*args, **kw)
        calls.append((kw["params"], out.models))
        return out

    monkeypatch.setattr(lc, "compare_families", spy)
    warm = learning_curve("sun-planet", "lhs", X, f(X), Xt, f(Xt), [40, 20, 60], ["gp"])
    assert [p.get("gp", {}).get("n_restarts") for p, _ in calls] == [None, 0, 0]
    for (params, _), (_, previous) in zip(calls[1:], calls[:-1], strict=True):
        np.testing.assert_array_equal(params["gp"]["theta0"], previous["gp"].theta_)
    cold = learning_curve("sun-planet", "lhs", X, f(X), Xt, f(Xt), [20, 40, 60], ["gp"], warm=False)
    assert all(not p for p, _ in calls[3:])
    assert warm["n"].tolist() == cold["n"].tolist() == [20, 20, 40, 40, 60, 60]
    np.testing.assert_allclose(warm["r2"], cold["r2"], rtol=0, atol=1e-6)
