"""Outputs modelled per unit load (``per_load_outputs``): friction is fitted as the traction coefficient
friction / w and multiplied back by the query's load."""

import numpy as np
import pytest

from surrogates import GP, MLP, RSM, load_model, save_model
from tehl_solver.variables import INPUTS

from .conftest import HI, LO, lhs, tribo_like

W = INPUTS.index("w")
S = INPUTS.index("srr")
BOX = np.vstack([LO, HI])  # the design box the LHS samples: queries inside it are no extrapolation


def _cubic_in_srr_times_w(X):
    """h_c: a smooth positive film; friction: w (0.01 + 0.05 srr - 0.08 srr^3), a load times a cubic in srr."""
    h = 3e-7 * (X[:, INPUTS.index("u_e")] / 5.0) ** 0.7 * (X[:, W] / 1e5) ** -0.13
    mu = 0.01 + 0.05 * X[:, S] - 0.08 * X[:, S] ** 3
    return np.column_stack([h, mu * X[:, W]])


def test_a_polynomial_of_the_traction_coefficient_is_recovered_exactly():
    # friction / w is a cubic in srr: the cubic basis holds it exactly when fitted per unit load (to round-off),
    # while the force itself, w * srr^3, is a quartic the same basis cannot represent
    X, Xq = lhs(80, 1), lhs(50, 2)
    Y, Yq = _cubic_in_srr_times_w(X), _cubic_in_srr_times_w(Xq)
    per_load = RSM(basis="cubic", per_load_outputs=["friction"], box=BOX).fit(X, Y)
    direct = RSM(basis="cubic", box=BOX).fit(X, Y)
    scale = np.abs(Yq[:, 1]).max()
    assert np.abs(per_load.predict(Xq)[:, 1] - Yq[:, 1]).max() < 1e-9 * scale
    assert np.abs(direct.predict(Xq)[:, 1] - Yq[:, 1]).max() > 1e-3 * scale
    assert per_load.per_load_outputs_.tolist() == [False, True] and per_load.load_column_ == W


def test_gp_prediction_and_std_are_those_of_a_gp_on_the_coefficient_times_the_load():
    # second method: a GP fitted directly on mu = friction / w (no per-load transform), scaled by w by hand
    X, Xq = lhs(60, 3), lhs(30, 4)
    Y = tribo_like(X)
    mu = np.column_stack([Y[:, 0], Y[:, 1] / X[:, W]])
    per_load = GP(n_restarts=0, box=BOX).fit(X, Y)
    on_mu = GP(n_restarts=0, per_load_outputs=None, box=BOX).fit(X, mu)
    y1, s1 = per_load.predict(Xq, return_std=True)
    y2, s2 = on_mu.predict(Xq, return_std=True)
    np.testing.assert_allclose(y1[:, 1], y2[:, 1] * Xq[:, W], rtol=1e-9, atol=1e-12 * np.abs(y1[:, 1]).max())
    np.testing.assert_allclose(s1[:, 1], s2[:, 1] * Xq[:, W], rtol=1e-9)
    np.testing.assert_allclose(y1[:, 0], y2[:, 0], rtol=1e-12)  # h_c is modelled as it is in both


def test_auto_takes_friction_and_nothing_without_a_load_column():
    X = lhs(40, 5)
    Y = tribo_like(X)
    assert GP(n_restarts=0).fit(X, Y).per_load_outputs_.tolist() == [False, True]
    assert MLP(hidden=(8,), max_epochs=5, lbfgs_steps=0).fit(X, Y).per_load_outputs_.tolist() == [False, True]
    assert RSM().fit(X, Y).per_load_outputs_.tolist() == [False, False]  # the seed's Eq. (14) as it is
    other = GP(n_restarts=0, input_names=["a", "b", "c", "d"]).fit(X, Y)
    assert not other.per_load_outputs_.any() and other.load_column_ == -1


def test_bad_specifications_name_the_entry_and_the_rule():
    X = lhs(30, 6)
    Y = tribo_like(X)
    with pytest.raises(ValueError, match=r"per_load_outputs entry 'h_x' is not an output.*'friction'"):
        RSM(per_load_outputs=["h_x"]).fit(X, Y)
    X_neg = X.copy()
    X_neg[0, W] = -1.0
    with pytest.raises(ValueError, match=r"divides by the input 'w'.*positive"):
        RSM(per_load_outputs=["friction"]).fit(X_neg, Y)
    with pytest.raises(ValueError, match=r"per_load_outputs must be 'auto', None or a list"):
        RSM(per_load_outputs="yes").fit(X, Y)


def test_registry_round_trip_predicts_bit_for_bit_and_old_rows_load_without_it(tmp_path):
    X, Xq = lhs(50, 7), lhs(20, 8)
    model = GP(n_restarts=0, box=BOX).fit(X, tribo_like(X))
    model_id = save_model(tmp_path / "reg.parquet", model, pair="sun-planet")
    loaded = load_model(tmp_path / "reg.parquet", model_id)
    np.testing.assert_array_equal(loaded.predict(Xq), model.predict(Xq))
    assert loaded.per_load_outputs_.tolist() == [False, True]
    # a state written before the entries existed: every output is modelled as it is
    state = {k: v for k, v in model.get_state().items() if "per_load" not in k and "load_column" not in k}
    old = GP().set_state(state, INPUTS, ("h_c", "friction"))
    assert not old.per_load_outputs_.any()
