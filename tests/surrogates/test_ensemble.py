"""surrogates.ensemble: the ensemble's mean and spread, the band coverage and its calibration."""

import numpy as np
import pytest

from surrogates import make_model
from surrogates.ensemble import Ensemble, band_coverage, calibration_scale, member_predictors, predict_with_std

SMALL_MLP = {"hidden": (4,), "max_epochs": 15, "patience": 5, "lbfgs_steps": 0, "input_names": ["a", "b"],
             "output_names": ["y"], "log_inputs": None, "asinh_inputs": None, "log_outputs": None}


def _data(n=40, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, 2))
    return X, (np.sin(2 * X[:, 0]) + X[:, 1] ** 2)[:, None]


def test_ensemble_mean_and_spread_are_those_of_its_members():
    X, y = _data()
    ens = Ensemble(n_members=3, params=SMALL_MLP, seed=5).fit(X, y)
    P = np.stack([m.predict(X) for m in ens.members_])
    mean, std = ens.predict(X, return_std=True)
    np.testing.assert_allclose(mean, P.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(std, P.std(axis=0, ddof=1), rtol=1e-12)
    assert np.all(std > 0)  # different seeds: different networks
    assert [m.random_state for m in ens.members_] == [5, 6, 7]
    assert len(member_predictors(ens, 2)) == 2
    with pytest.raises(ValueError, match="n_members must be at least 2"):
        Ensemble(n_members=1).fit(X, y)


def test_predict_with_std_where_the_family_has_one():
    X, y = _data()
    rsm = make_model("rsm", input_names=["a", "b"], output_names=["y"], log_inputs=None, asinh_inputs=None,
                     log_outputs=None).fit(X, y[:, 0])
    mean, std = predict_with_std(rsm, X)
    assert std is None and mean.shape == (40,)
    gp = make_model("gp", input_names=["a", "b"], output_names=["y"], log_inputs=None, asinh_inputs=None,
                    log_outputs=None, n_restarts=0).fit(X, y)
    mean, std = predict_with_std(gp, X[:5] + 0.01)
    assert std is not None and np.all(std >= 0)
    samples = member_predictors(gp, 4, seed=1)
    assert len(samples) == 4 and not np.allclose(samples[0].predict(X[:3]), samples[1].predict(X[:3]))


def test_band_coverage_of_exact_gaussian_errors_is_the_nominal_level():
    # y = mean + std * N(0, 1): the 95 % band covers 95 % (binomial sd at n = 20000: 0.15 %)
    rng = np.random.default_rng(3)
    n = 20000
    mean, std = rng.normal(size=(n, 2)), rng.uniform(0.5, 2.0, size=(n, 2))
    y = mean + std * rng.standard_normal((n, 2))
    np.testing.assert_allclose(band_coverage(y, mean, std), 0.95, atol=0.006)
    np.testing.assert_allclose(calibration_scale(y, mean, std), 1.0, atol=0.03)
    # a band half as wide: the factor is 2, and the widened band covers 95 % again
    scale = calibration_scale(y, mean, 0.5 * std)
    np.testing.assert_allclose(scale, 2.0, atol=0.06)
    np.testing.assert_allclose(band_coverage(y, mean, 0.5 * std, scale=scale[0]), 0.95, atol=0.006)


def _tribo_ensemble(n_members=3, seed=11):
    from doe.schema import INPUTS
    from tests.surrogates.conftest import tribo_like

    rng = np.random.default_rng(3)
    lo, hi = np.array([0.003, -0.5, 1.0, 2e4]), np.array([0.02, 0.5, 6.0, 4e5])
    X = lo + rng.random((40, 4)) * (hi - lo)
    params = {"hidden": (6,), "max_epochs": 20, "patience": 5, "lbfgs_steps": 0}
    ens = Ensemble("mlp", n_members=n_members, params=params, seed=seed).fit(X, tribo_like(X))
    assert ens.input_names_ == tuple(INPUTS)
    return ens, X


def test_an_ensemble_round_trips_the_registry_bit_for_bit(tmp_path):
    from surrogates.registry import list_models, load_model, save_model

    ens, X = _tribo_ensemble()
    reg = tmp_path / "registry.parquet"
    model_id = save_model(reg, ens, pair="sun-planet", metrics={"note": "test"})
    assert list_models(reg)["family"].tolist() == ["ensemble"]
    back = load_model(reg, model_id)
    assert isinstance(back, Ensemble) and back.model_id_ == model_id and back.n_members == 3
    Xq = np.vstack([X, 0.5 * (X[1:] + X[:-1])])  # training points and points between them
    mean, std = ens.predict(Xq, return_std=True)
    mean2, std2 = back.predict(Xq, return_std=True)
    assert np.array_equal(mean, mean2) and np.array_equal(std, std2)  # bit for bit, not approximately
    assert np.all(std > 0)
    np.testing.assert_array_equal(back.box_, ens.box_)
    assert [m.random_state for m in back.members_] == [11, 12, 13]
    assert back.members_[0].hidden == (6,)  # tuples come back as tuples: the same hyperparameters, the same id
    assert save_model(tmp_path / "again.parquet", back, pair="sun-planet") == model_id
    # `tribodyn predict --std` on the registry: the ensemble's mean and spread at the point
    from studies.uncertainty import predict_point

    point = dict(zip(("R", "srr", "u_e", "w"), map(float, Xq[-1]), strict=True))
    report = predict_point(reg, "sun-planet", point, model_ids=(f"sun-planet={model_id}",), std=True)
    assert report["family"] == "ensemble"
    # the point predicted alone: a one-row forward pass (a row of a larger batch may round differently in BLAS)
    mean1, std1 = ens.predict(Xq[-1:], return_std=True)
    assert [report["prediction"][k] for k in ("h_c", "friction")] == mean1[0].tolist()
    assert [report["std"][k] for k in ("h_c", "friction")] == std1[0].tolist()
    np.testing.assert_allclose(std1[0], std[-1], rtol=1e-12)  # and it is the batch's row, to rounding


def test_a_malformed_ensemble_row_names_the_entry(tmp_path):
    from surrogates.registry import RegistryIntegrityError, model_from_row, model_row, pack_arrays

    ens, _ = _tribo_ensemble(n_members=2)
    state = ens.get_state()

    def rebuilt(**change):  # a row with consistent hashes whose content does not make an ensemble
        row = model_row(ens, pair="planet-ring")
        if "state" in change:
            import hashlib

            row["parameters"] = pack_arrays(change["state"])
            row["parameters_sha256"] = hashlib.sha256(row["parameters"]).hexdigest()
        if "hyper" in change:
            row["hyperparameters"] = change["hyper"]
        from surrogates.registry import _content_id, _row_hash

        row["id"] = _content_id(row)
        row["row_hash"] = _row_hash(row)
        return row

    missing = {k: v for k, v in state.items() if not k.startswith("member1.")}
    row = rebuilt(state=missing)
    with pytest.raises(RegistryIntegrityError, match=rf"model {row['id']} \('ensemble' family\).*members \[0\].*"
                                                     r"needs \[0, 1\]"):
        model_from_row(row)
    stray = {**state, "weights": np.zeros(2)}
    with pytest.raises(RegistryIntegrityError, match=r"state entry 'weights' is not a member entry"):
        model_from_row(rebuilt(state=stray))
    row = rebuilt(hyper='{"member_family":"svm","n_members":2,"params":null,"seed":0}')
    with pytest.raises(RegistryIntegrityError, match=rf"model {row['id']} .*member_family must be one of "
                                                     r"\['gp', 'mlp', 'rsm'\], 'svm' was given"):
        model_from_row(row)
