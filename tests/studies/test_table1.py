import json

import numpy as np
import pandas as pd
import pytest

from doe.identity import identity_mismatches, run_identity
from dynamics.gearbox import load_gearbox
from studies.table1 import PAPER_TABLE1, build_table1
from surrogates import list_models, load_model
from tests.surrogates.conftest import tribo_like

CALLS = {"n": 0}


def fake_oracle(inputs, settings, robust):
    """Module-level stand-in for the TEHL solver: the synthetic lubrication-like functions."""
    CALLS["n"] += 1
    hc, fr = tribo_like(np.array([[inputs["R"], inputs["srr"], inputs["u_e"], inputs["w"]]]))[0]
    return {"h_c": float(hc), "friction": float(fr), "iterations": 1}


FAST = {"gp": {"n_restarts": 0}, "mlp": {"hidden": (16,), "max_epochs": 100, "lbfgs_steps": 0}}


def test_builds_the_report_and_reuses_its_datasets(tmp_path):
    out = tmp_path / "t1"
    calls = CALLS["n"]  # other tests' runs of the stand-in oracle count too
    res = build_table1(out, n_train=40, n_test=20, workers=1, families=("rsm", "gp", "mlp"), params=FAST,
                       oracle=fake_oracle, paper_setting=False)
    pairs = ("sun-planet", "planet-planet", "planet-ring")  # default gearbox is a dual-star set
    assert CALLS["n"] - calls == 3 * (40 + 20)
    assert set(res.best) == set(pairs)
    table = pd.read_csv(out / "table1.csv")
    assert len(table) == 3 * 3 * 2  # pairs x families x outputs
    assert set(table["family"]) == {"rsm", "gp", "mlp"}
    # the paper's Table 1 (Zheng et al. 2025) is carried beside this run's rows
    sp = table[table["pair"] == "sun-planet"]
    assert np.allclose(sp["paper_r2"], 0.9415) and np.allclose(sp["paper_rmse"], 0.01634)
    md = (out / "table1.md").read_text()
    assert "| sun-planet | 0.9415 | 0.01634 | rsm | h_c |" in md and "Best family per pair" in md
    # negative film predictions returned as 0 are counted (h_c only) and each such row is stated in the report
    assert (table.loc[table["output"] == "friction", "n_test_clipped"] == 0).all()
    for _, r in table[table["n_test_clipped"] > 0].iterrows():
        assert f"- {r['pair']}, {r['family']}: {r['n_test_clipped']} of {r['n']} test predictions of h_c" in md
    payload = json.loads((out / "table1.json").read_text())
    assert payload["paper_table1"] == PAPER_TABLE1 and payload["settings"]["n_test"] == 20
    assert payload["datasets"]["planet-ring/test"]["reused"] is False
    # stored paths are relative to table1.json, so the folder can be moved whole
    assert payload["registry"] == "registry.parquet"
    assert payload["datasets"]["planet-ring/test"]["path"] == "datasets/planet-ring-test-n20-seed90417.parquet"
    for pair in pairs:
        for output in ("h_c", "friction"):
            png = out / f"parity_{pair}_{output}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the best model of each pair is in the registry and predicts
    model = load_model(res.registry, res.best_model_ids["planet-ring"])
    assert model.predict(np.array([[0.01, 0.1, 3.0, 1e5]])).shape == (1, 2)
    # and it carries the identity of its training design, which matches a run on the same gearbox and pair
    assert identity_mismatches(model.identity_, run_identity(load_gearbox(), "planet-ring")) == []
    assert model.identity_["dataset_hash"] == payload["datasets"]["planet-ring/train"]["content_hash"]
    assert set(model.identity_["box"]) == {"R", "srr", "u_e", "w"}
    # a second run reuses every dataset: no oracle call
    again = build_table1(out, n_train=40, n_test=20, workers=1, families=("rsm",), oracle=fake_oracle,
                         curves=False, paper_setting=False)  # the curves above are those of the first run
    assert CALLS["n"] - calls == 3 * (40 + 20)
    assert json.loads((out / "table1.json").read_text())["datasets"]["sun-planet/train"]["reused"] is True
    assert set(again.table["family"]) == {"rsm"}


def test_a_too_small_budget_is_refused_before_any_sampling(tmp_path):
    calls = CALLS["n"]
    with pytest.raises(ValueError, match="can be fitted on 5 training points; the smallest budget is 10"):
        build_table1(tmp_path, n_train=5, n_test=20, oracle=fake_oracle)
    assert CALLS["n"] == calls and not (tmp_path / "datasets").exists()


def test_a_small_budget_skips_the_families_it_cannot_fit_with_a_note(tmp_path):
    # 30 points: the seed's 23-term polynomial fits, the 35-term cubic does not
    # (no learning curves: the first test's run has a family that cannot be fitted on the curve's first size)
    res = build_table1(tmp_path, n_train=30, n_test=12, workers=1, families=("rsm", "rsm:cubic+log", "gp"),
                       params=FAST, oracle=fake_oracle, curves=False, paper_setting=False)
    assert set(res.table["family"]) == {"rsm", "gp"}
    md = (tmp_path / "table1.md").read_text()
    assert "Note: rsm:cubic+log skipped: it needs at least 35 training points, 30 were given." in md


def test_symmetry_follows_the_solids():
    from surrogates.compare import family_params, symmetry_params

    steel = {"name": "steel", "youngs_modulus": 2.1e11}
    assert symmetry_params({"solids": [steel, dict(steel)]}) == {"mirror_input": "srr"}
    assert symmetry_params({"solids": [steel, {**steel, "youngs_modulus": 1.1e11}]}) == {}
    assert symmetry_params({}) == {}
    p = family_params(["rsm", "gp", "mlp"], {"solids": [steel, steel]}, {"mlp": {"mirror_input": None}})
    assert p == {"rsm": {}, "gp": {"mirror_input": "srr"}, "mlp": {"mirror_input": None}}


def failing_oracle(inputs, settings, robust):
    """An oracle whose every solve fails (as a broken solver installation would)."""
    raise RuntimeError("solver unavailable")


def test_mostly_failed_datasets_are_refused_with_the_first_reason(tmp_path):
    with pytest.raises(ValueError, match=r"sun-planet train dataset .*only 0 of 40 oracle solves succeeded.*"
                                         r"solver unavailable"):
        build_table1(tmp_path / "t1", n_train=40, n_test=20, workers=1, families=("rsm",), oracle=failing_oracle)


def test_adaptive_training_designs_report_their_stopping_estimate_beside_the_test(tmp_path):
    from surrogates.adaptive import AdaptiveSettings

    out = tmp_path / "t1"
    settings = AdaptiveSettings(n0=20, batch=10, budget=40, target_r2=0.99, gp_params={"n_restarts": 0})
    calls = CALLS["n"]
    res = build_table1(out, n_test=20, workers=1, families=("rsm", "gp"), params=FAST, oracle=fake_oracle,
                       adaptive=settings, paper_setting=False)
    sizes = {pair: d["n_points"] for pair, d in res.adaptive.items()}
    assert set(sizes) == {"sun-planet", "planet-planet", "planet-ring"}
    assert all(20 <= n <= 40 for n in sizes.values())
    assert CALLS["n"] - calls == sum(sizes.values()) + 3 * 20  # every oracle point once, none for the curves
    payload = json.loads((out / "table1.json").read_text())
    for pair, d in payload["adaptive"].items():
        assert d["stopped"] in ("target", "budget")
        assert d["stopped"] == "budget" or min(v["r2"] for v in d["estimate"].values()) >= 0.99
        # the test R2 beside the estimate is the one of the Table 1 rows
        rows = res.table[(res.table["pair"] == pair) & (res.table["family"] == "gp")]
        assert d["test_r2"]["gp"] == pytest.approx(dict(zip(rows["output"], rows["r2"], strict=True)), abs=0)
    md = (out / "table1.md").read_text()
    assert "## Adaptive training designs" in md and "estimated R2 h_c" in md
    assert "[sun-planet](learning_curves_sun-planet.png)" in md
    curves = pd.read_csv(out / "learning_curves.csv")
    assert set(curves["design"]) == {"adaptive"} and curves["n"].max() <= 40
    # a second run reuses the adaptive designs
    calls = CALLS["n"]
    build_table1(out, n_test=20, workers=1, families=("gp",), params=FAST, oracle=fake_oracle, adaptive=settings,
                 curves=False, paper_setting=False)
    assert CALLS["n"] == calls


# the columns that differ between two runs: wall-clock times, and the registry ids, which hash the training
# dataset's content, its per-point wall times included
TIMES = ["fit_time_s", "predict_time_s", "model_id"]


def test_the_papers_setting_is_scored_beside_the_dynamic_box_which_stays_unchanged(tmp_path):
    from doe.dataset import load_dataset
    from dynamics.kinematics import mesh_kinematics

    kw = {"n_train": 30, "n_test": 12, "workers": 1, "families": ("rsm",), "params": FAST,
          "oracle": fake_oracle, "curves": False}
    alone = build_table1(tmp_path / "alone", paper_setting=False, **kw)
    calls = CALLS["n"]
    both = build_table1(tmp_path / "both", **kw)
    assert CALLS["n"] - calls == 2 * 3 * (30 + 12)  # each setting samples its own designs
    # the dynamic box's rows are those of a run without the paper's setting, to the last digit
    a, b = pd.read_csv(tmp_path / "alone" / "table1.csv"), pd.read_csv(tmp_path / "both" / "table1.csv")
    pd.testing.assert_frame_equal(a.drop(columns=TIMES), b.drop(columns=TIMES), check_exact=True)
    assert both.best == alone.best
    # the paper's setting: the quasi-static kinematics of the seed's studies (Zheng et al. 2025, sections 4.2
    # and 5: 500-4000 rpm, 25-400 N m on the default gearbox), no margin, every variable linear
    paper = both.paper
    ops = paper.settings["operating_points"]
    assert [500.0, 25.0] in ops and [4000.0, 100.0] in ops and [3000.0, 400.0] in ops
    meta = load_dataset(tmp_path / "both" / paper.datasets["planet-ring/test"]["path"]).metadata
    box = {v["name"]: v for v in meta["design_space"]["variables"]}
    assert {v["scale"] for v in box.values()} == {"linear"}
    gb = load_gearbox()
    loads = np.concatenate([mesh_kinematics(gb, "planet-ring", n, t).w for n, t in ops])
    assert box["w"]["low"] == pytest.approx(loads.min(), rel=1e-12)
    assert box["w"]["high"] == pytest.approx(loads.max(), rel=1e-12)
    assert set(paper.table["pair"]) == set(both.best) and set(paper.table["family"]) == {"rsm"}
    p = pd.read_csv(tmp_path / "both" / "table1_paper.csv")
    sp = p[(p["pair"] == "sun-planet") & (p["family"] == "rsm")]
    assert np.allclose(sp["paper_r2"], 0.9415)  # Zheng et al. 2025, Table 1
    md = (tmp_path / "both" / "table1.md").read_text()
    for text in ("## Both settings side by side", "## The loop's dynamic box", "## The paper's own setting",
                 "| sun-planet | 0.9415 | 0.01634 | paper's |", "| sun-planet | 0.9415 | 0.01634 | dynamic box |",
                 "- In the paper's own setting the seed's polynomial scores R2 h_c ",
                 "- On the loop's dynamic box the seed's polynomial scores R2 h_c ",
                 "[residuals_paper_rsm.png](residuals_paper_rsm.png)",
                 "RMS residual of the seed's polynomial on the heaviest third of the test loads"):
        assert text in md, text
    r2 = p[(p["family"] == "rsm") & (p["output"] == "h_c")]["r2"]
    assert f"h_c {r2.min():.4f}-{r2.max():.4f}" in both.summary["paper"]
    assert (tmp_path / "both" / "residuals_paper_rsm.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    payload = json.loads((tmp_path / "both" / "table1.json").read_text())
    assert payload["paper_setting"]["best"] == paper.best and payload["summary"] == both.summary
    assert payload["paper_setting"]["datasets"]["sun-planet/train"]["path"] == (
        "datasets/paper/sun-planet-train-n30-seed20250.parquet")
    # the paper's models are in a registry of their own, with their own box; the loop's registry is unchanged
    assert len(list_models(both.registry)) == len(list_models(alone.registry)) == 3
    model = load_model(tmp_path / "both" / "registry_paper.parquet", paper.best_ids["planet-ring"])
    assert model.identity_["box"]["w"] == pytest.approx([box["w"]["low"], box["w"]["high"]])
