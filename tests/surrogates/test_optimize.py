"""The constrained optimiser on surrogates, on analytic problems with known optima.

References of the known optima:
- Branin-Hoo: f* = 0.397887 at (-pi, 12.275), (pi, 2.275), (9.42478, 2.475) (L. C. W. Dixon, G. P. Szego,
  "Towards Global Optimisation 2", North-Holland 1978; S. Surjanovic, D. Bingham, Virtual Library of Simulation
  Experiments, "Branin function").
- A quadratic with a linear constraint: min (x - 1)^2 + (y - 2)^2 s.t. x + y <= 2 is the projection of (1, 2) on
  the line: (0.5, 1.5), f* = 0.5 (closed form, KKT conditions).
- Gardner et al., "Bayesian optimization with inequality constraints", ICML 2014, section 5.1: min
  cos(2x) cos(y) + sin(x) s.t. cos(x) cos(y) - sin(x) sin(y) <= 0.5 on [0, 6]^2; the reference is a 601 x 601 grid
  of the true functions polished by SLSQP (f* = -2 at (3 pi / 2, 0)).
- A linear objective with a small disk as the feasible set (2 % of the box, so the initial design has no feasible
  point): min x + y s.t. (x - 2)^2 + (y - 2)^2 <= 0.25, f* = 4 - 0.5 sqrt(2) at (2 - 0.5/sqrt(2), same).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
from scipy.stats import norm, qmc

from surrogates.optimize import (
    Constraint,
    constrained_minimize,
    expected_improvement,
    fit_process,
    probability_of_feasibility,
)

BRANIN_MINIMA = np.array([[-math.pi, 12.275], [math.pi, 2.275], [9.42478, 2.475]])


def branin(X):
    x, y = X[:, 0], X[:, 1]
    b, c, t = 5.1 / (4 * math.pi**2), 5 / math.pi, 1 / (8 * math.pi)
    return (y - b * x**2 + c * x - 6) ** 2 + 10 * (1 - t) * np.cos(x) + 10


def gardner(X):
    x, y = X[:, 0], X[:, 1]
    return np.cos(2 * x) * np.cos(y) + np.sin(x), (np.cos(x) * np.cos(y) - np.sin(x) * np.sin(y))[:, None]


def test_expected_improvement_matches_its_limits_and_a_quadrature():
    # at mu = best: EI = s phi(0) = s / sqrt(2 pi); at s = 0: max(best - mu, 0)
    assert expected_improvement(1.0, 0.3, 1.0) == pytest.approx(0.3 / math.sqrt(2 * math.pi), rel=1e-12)
    assert expected_improvement([0.2, 2.0], [0.0, 0.0], 1.0) == pytest.approx([0.8, 0.0])
    # E[max(best - Y, 0)], Y ~ N(0.4, 0.5^2), by quadrature of the definition
    y = np.linspace(0.4 - 12 * 0.5, 0.4 + 12 * 0.5, 200001)
    ref = np.trapezoid(np.maximum(0.7 - y, 0.0) * norm.pdf(y, 0.4, 0.5), y)
    assert expected_improvement(0.4, 0.5, 0.7) == pytest.approx(ref, rel=1e-6)


def test_probability_of_feasibility_of_one_and_two_sided_bounds():
    assert probability_of_feasibility(2.0, 1.0, None, 2.0) == pytest.approx(0.5)
    assert probability_of_feasibility(0.0, 1.0, -1.0, 1.0) == pytest.approx(norm.cdf(1) - norm.cdf(-1), rel=1e-12)
    assert probability_of_feasibility([0.5, 1.5], [0.0, 0.0], 1.0, None).tolist() == [0.0, 1.0]


def test_the_gp_standard_deviation_is_calibrated_on_a_smooth_function():
    # 1.96 sd should cover about 95 % of the hold-out errors; ML hyperparameters must not make it over-confident
    def fun(U):
        return np.sin(3 * U[:, 0]) * np.cos(2 * U[:, 1]) + U[:, 0] ** 2

    U = qmc.LatinHypercube(d=2, seed=1).random(20)
    gp = fit_process(U, fun(U))
    T = np.random.default_rng(5).random((400, 2))
    mu, sd = gp.predict(T, return_std=True)
    z = np.abs(mu - fun(T)) / sd
    assert 0.90 <= np.mean(z < 1.96)
    assert np.mean(z < 0.1) < 0.5  # and not uselessly wide either


def test_branin_reaches_the_known_optimum_within_the_budget():
    res = constrained_minimize(branin, [[-5.0, 0.0], [10.0, 15.0]], batch_size=3, max_evaluations=30, seed=1)
    assert res.n_evaluations <= 30
    assert res.f - 0.397887 < 2e-3  # 0.5 % of f*, with 30 evaluations
    assert np.min(np.linalg.norm(BRANIN_MINIMA - res.x, axis=1)) < 0.05
    # the reported value is the true function's at the reported point, and it is a row of the history
    assert res.f == branin(res.x[None, :])[0]
    assert res.history["f"].iloc[res.index] == res.f
    best = res.history["best_so_far"].to_numpy()
    assert np.all(np.diff(best) <= 0) and best[-1] == res.f


def test_a_quadratic_with_a_linear_constraint_lands_on_the_kkt_point():
    def quad(X):
        return (X[:, 0] - 1) ** 2 + (X[:, 1] - 2) ** 2, (X[:, 0] + X[:, 1])[:, None]

    res = constrained_minimize(quad, [[-3.0, -3.0], [3.0, 3.0]], [Constraint("sum", upper=2.0)], batch_size=2,
                               max_evaluations=25, seed=0)
    assert res.feasible and res.constraints["sum"] <= 2.0
    assert res.f - 0.5 < 1e-3
    assert np.allclose(res.x, [0.5, 1.5], atol=0.02)
    assert res.history["feasible"].iloc[res.index]


def test_gardners_problem_against_a_grid_of_the_true_functions():
    g = np.linspace(0.0, 6.0, 601)
    P = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    f, c = gardner(P)
    start = P[np.argmin(np.where(c[:, 0] <= 0.5, f, np.inf))]
    ref = scipy.optimize.minimize(lambda p: gardner(p[None])[0][0], start, method="SLSQP", bounds=[(0, 6)] * 2,
                                  constraints=[{"type": "ineq", "fun": lambda p: 0.5 - gardner(p[None])[1][0, 0]}])
    assert ref.fun == pytest.approx(-2.0, abs=1e-6)
    # the constraint stated as a lower bound on its negative: both ends of Constraint are exercised
    res = constrained_minimize(lambda X: (gardner(X)[0], -gardner(X)[1]), [[0.0, 0.0], [6.0, 6.0]],
                               [Constraint("minus_c", lower=-0.5)], batch_size=3, max_evaluations=40, seed=0)
    assert res.feasible and res.n_evaluations <= 40
    assert res.f - ref.fun < 1e-2


def test_a_small_feasible_set_is_found_from_an_infeasible_initial_design():
    def disk(X):
        return X[:, 0] + X[:, 1], ((X[:, 0] - 2) ** 2 + (X[:, 1] - 2) ** 2)[:, None]

    res = constrained_minimize(disk, [[-3.0, -3.0], [3.0, 3.0]], [Constraint("r2", upper=0.25)], batch_size=2,
                               max_evaluations=30, seed=0)
    initial = res.history[res.history["kind"] == "initial"]
    assert not initial["feasible"].any()  # the search had to find the feasible set by itself
    assert res.feasible and res.f - (4 - 0.5 * math.sqrt(2)) < 1e-2


def test_failed_evaluations_are_recorded_and_never_the_optimum():
    def holes(X):
        f = (X[:, 0] - 0.3) ** 2 + (X[:, 1] - 0.6) ** 2
        return np.where(X[:, 0] > 0.8, np.nan, f)

    res = constrained_minimize(holes, [[0.0, 0.0], [1.0, 1.0]], n_initial=12, batch_size=2, max_evaluations=20,
                               seed=3)
    assert res.history["failed"].any()
    assert np.isfinite(res.f) and not res.history["failed"].iloc[res.index]
    assert res.f < 1e-3


def test_given_evaluations_start_the_search_and_do_not_count_against_the_budget():
    X0 = qmc.LatinHypercube(d=2, seed=4).random(8) * [15.0, 15.0] + [-5.0, 0.0]
    calls = []

    def counted(X):
        calls.append(len(X))
        return branin(X)

    res = constrained_minimize(counted, [[-5.0, 0.0], [10.0, 15.0]], initial=(X0, branin(X0)), n_initial=8,
                               batch_size=2, max_evaluations=6, seed=0)
    assert (res.history["kind"] == "given").sum() == 8
    assert sum(calls) == res.n_evaluations <= 6
    assert len(res.history) == 8 + res.n_evaluations


@pytest.mark.parametrize("kwargs, match", [
    ({"bounds": [[0.0, 1.0]]}, "bounds must have shape"),
    ({"bounds": [[0.0, 1.0], [1.0, 1.0]]}, "upper > lower"),
    ({"max_evaluations": 5}, "max_evaluations"),
    ({"batch_size": 0}, "batch_size"),
    ({"names": ["a"]}, "names"),
])
def test_bad_problems_are_refused_with_the_parameter_named(kwargs, match):
    args = {"bounds": [[0.0, 0.0], [1.0, 1.0]], "n_initial": 5, **kwargs}
    with pytest.raises(ValueError, match=match):
        constrained_minimize(lambda X: X[:, 0], args.pop("bounds"), **args)


def test_a_constraint_needs_an_end_and_an_evaluate_its_shapes():
    with pytest.raises(ValueError, match="give lower, upper or both"):
        Constraint("g")
    with pytest.raises(ValueError, match="must not exceed"):
        Constraint("g", lower=2.0, upper=1.0)
    with pytest.raises(ValueError, match="constraints of shape"):
        constrained_minimize(lambda X: (X[:, 0], X), [[0.0, 0.0], [1.0, 1.0]], [Constraint("g", upper=1.0)])


def test_a_worst_case_of_two_parts_lands_on_their_crossing():
    # min max((x - 1)^2 + y^2, (x + 1)^2 + y^2) on [-2, 2]^2: the parts cross at x = 0, f* = 1 at (0, 0)
    # (each part alone has its minimum, 0, at x = +-1, where the max is 4)
    def parts(X):
        P = np.column_stack([(X[:, 0] - 1) ** 2 + X[:, 1] ** 2, (X[:, 0] + 1) ** 2 + X[:, 1] ** 2])
        return P.max(axis=1), None, P

    res = constrained_minimize(parts, [[-2.0, -2.0], [2.0, 2.0]], n_parts=2, combine="max", batch_size=2,
                               max_evaluations=20, seed=0)
    assert res.f - 1.0 < 5e-3 and np.allclose(res.x, [0.0, 0.0], atol=0.05)
    assert res.settings["n_parts"] == 2 and res.settings["combine"] == "max"


def test_the_log_objective_finds_branin_and_refuses_a_non_positive_value():
    res = constrained_minimize(branin, [[-5.0, 0.0], [10.0, 15.0]], log_objective=True, batch_size=3,
                               max_evaluations=30, seed=1)
    assert res.f - 0.397887 < 2e-3
    with pytest.raises(ValueError, match="log_objective needs a positive objective"):
        constrained_minimize(lambda X: X[:, 0] - 0.5, [[0.0, 0.0], [1.0, 1.0]], log_objective=True,
                             max_evaluations=8)
    with pytest.raises(ValueError, match="combine must be one of"):
        constrained_minimize(branin, [[-5.0, 0.0], [10.0, 15.0]], n_parts=2, combine="median")


def test_the_local_phase_refines_the_other_basins_of_branin():
    # Branin has three minima of equal depth (Dixon & Szego 1978): in the local phase the points after the first
    # of each batch are exploitation points of the other basins (rows "basin"), each near a known minimum that
    # is not the one of the best evaluation: inside the other valleys (f below 1.5, where Branin spans 0.4 to 308
    # over the box), within 10 % of the box's width of their minima (measured: 0.7-1.3 after 2-3 steps)
    res = constrained_minimize(branin, [[-5.0, 0.0], [10.0, 15.0]], log_objective=True, batch_size=3,
                               max_evaluations=30, local_share=0.4, seed=1)
    h = res.history
    basin = h[h["kind"] == "basin"]
    assert len(basin) >= 2
    X = basin[["x0", "x1"]].to_numpy()
    nearest = np.argmin(np.linalg.norm(X[:, None, :] - BRANIN_MINIMA[None, :, :], axis=2), axis=1)
    d = np.linalg.norm(X - BRANIN_MINIMA[nearest], axis=1)
    assert np.all(d < 1.5), d
    assert np.all(basin["f"] < 1.5)
    best = np.argmin(np.linalg.norm(BRANIN_MINIMA - res.x, axis=1))
    assert set(nearest.tolist()) == set(range(3)) - {best}  # both other basins are refined, never the best one's
    assert res.f - 0.397887 < 2e-3
