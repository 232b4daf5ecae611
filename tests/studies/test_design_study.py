"""The design level of the gear system: true dynamic runs per design point (doe.design_runs), their datasets, the
system surrogates and Sobol' indices (studies.design_study) and the adaptive design (studies.design_adaptive).

Tiny designs and 5 ms windows: the machinery is under test; the physics of a run is tested in tests/dynamics.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import doe.design_runs as doe_design_runs
from doe.design_file import parse_design
from doe.design_runs import (
    design_columns,
    design_provenance,
    evaluate_design,
    load_design_dataset,
    write_design_dataset,
)
from dynamics.gearbox import load_gearbox, with_values
from dynamics.integrate import InstabilityError
from dynamics.lubrication import TabulatedLubrication
from dynamics.simulate import simulate
from studies.design_adaptive import adaptive_design, round_checkpoint
from studies.design_study import fit_design, sample_design
from surrogates.adaptive import AdaptiveSettings
from surrogates.registry import list_models

DESIGN = """
[design]
name = "tiny tip relief"
speed_rpm = 3000.0
torques_nm = {torques}
duration = 0.005

[[variables]]
key = "mesh.tip_relief_amount"
low = 0.0
high = 30.0e-6
unit = "m"

[[variables]]
key = "mesh.tip_relief_length"
low = 0.0
high = 4.0e-3
unit = "m"

[objective]
response = "planet-ring.peak_to_peak_n"
over_scenarios = "max"

[[constraints]]
response = "gearbox.contact_loss_share"
max = 0.0
"""


@pytest.fixture
def space():
    return parse_design(DESIGN.format(torques="[50.0, 150.0]"))


def test_a_design_point_is_the_direct_run_of_its_gearbox(space):
    frame = evaluate_design(space, [[10e-6, 2e-3], [0.0, 0.0]])
    assert list(frame.columns) == design_columns(space) and list(frame["status"]) == ["ok", "ok"]
    # the same run by hand: the gearbox file's tip relief set with with_values, simulate, its recorded responses
    gb = with_values(load_gearbox(), "mesh", tip_relief_amount=10e-6, tip_relief_length=2e-3)
    direct = simulate(gb, 3000.0, 150.0, duration=0.005).responses
    assert frame.loc[0, "planet-ring.peak_to_peak_n@150Nm"] == direct["planet-ring.peak_to_peak_n"]
    assert frame.loc[0, "gearbox.efficiency@150Nm"] == direct["gearbox.efficiency"]
    row = frame.loc[0]
    assert row["objective"] == max(row["planet-ring.peak_to_peak_n@50Nm"], row["planet-ring.peak_to_peak_n@150Nm"])
    assert row["max(gearbox.contact_loss_share)"] == max(row["gearbox.contact_loss_share@50Nm"],
                                                         row["gearbox.contact_loss_share@150Nm"])
    # the variable reaches the run: 10 um of relief changes the planet-ring force fluctuation by more than 10 %
    assert abs(frame.loc[0, "objective"] / frame.loc[1, "objective"] - 1.0) > 0.1
    assert math.isnan(row["gearbox.min_lambda@50Nm"])  # dry: no film, no film model's box
    assert math.isnan(row["out_of_box_load@50Nm"])


def test_resume_reads_the_journal_and_a_foreign_journal_is_refused(space, tmp_path, monkeypatch):
    X = np.array([[5e-6, 1e-3], [20e-6, 3e-3]])
    journal = tmp_path / "d.jsonl"
    first = evaluate_design(space, X, checkpoint=journal)

    def no_run(*args, **kwargs):
        raise AssertionError("a resumed run of finished points must not simulate")

    monkeypatch.setattr("doe.design_runs.simulate", no_run)
    again = evaluate_design(space, X, checkpoint=journal, resume=True)
    cols = [c for c in first.columns if not c.startswith("wall_time")]
    pd.testing.assert_frame_equal(first[cols], again[cols])
    with pytest.raises(ValueError, match="checkpoint of an interrupted run exists"):
        evaluate_design(space, X, checkpoint=journal)
    with pytest.raises(ValueError, match="belongs to another run"):
        evaluate_design(space, X[:1], checkpoint=journal, resume=True)


def test_a_diverging_scenario_is_recorded_not_raised(space, monkeypatch):
    def diverge_at_150(gearbox, speed, torque, **kw):
        if torque == 150.0:
            raise InstabilityError("the state grew without bound")
        return simulate(gearbox, speed, torque, **kw)

    monkeypatch.setattr("doe.design_runs.simulate", diverge_at_150)
    row = evaluate_design(space, [[0.0, 0.0]]).loc[0]
    assert row["status"] == "failed" and "150Nm: InstabilityError" in row["reason"]
    assert math.isnan(row["planet-ring.peak_to_peak_n@150Nm"]) and math.isnan(row["objective"])
    assert row["planet-ring.peak_to_peak_n@50Nm"] > 0


def test_a_tehl_design_refuses_to_run_dry(space):
    tehl = parse_design(DESIGN.format(torques="[50.0]").replace('name = "tiny tip relief"',
                                                                 'name = "t"\nlubrication = "tehl"\nmodels = "x"'))
    with pytest.raises(ValueError, match="lubrication = \"tehl\""):
        evaluate_design(tehl, [[0.0, 0.0]])
    with pytest.raises(ValueError, match="outside the design's bounds"):
        evaluate_design(space, [[40e-6, 0.0]])


def test_sample_design_writes_a_verified_dataset_with_provenance(space, tmp_path):
    out = tmp_path / "train.parquet"
    report = sample_design(space, 3, 0, out)
    assert report["n_ok"] == 3 and not (tmp_path / "train.parquet.checkpoint.jsonl").exists()
    frame, meta = load_design_dataset(out)
    assert meta["design_hash"] == space.content_hash() and meta["gearbox_hash"] == space.gearbox.content_hash()
    assert meta["design_file_hash"] == space.file_hash() and meta["film_models"] is None
    assert meta["sampler"]["seed"] == 0 and len(frame) == 3
    table = pq.read_table(out)  # change one value, keep the metadata: the loader refuses the file
    values = table.column("objective").to_numpy().copy()
    values[0] += 1.0
    pq.write_table(table.set_column(table.schema.get_field_index("objective"), "objective", [values]), out)
    with pytest.raises(ValueError, match="do not match the stored content hash"):
        load_design_dataset(out)


def _synthetic(space, path, n, seed):
    """A design dataset whose objective is the exact function 1000 + 500 u1 + 250 u2 of the unit coordinates."""
    unit = np.random.default_rng(seed).random((n, 2))
    X = space.from_unit(unit)
    frame = pd.DataFrame({c: np.full(n, np.nan) for c in design_columns(space)})
    frame["index"] = np.arange(n)
    frame[list(space.names)] = X
    frame["objective"] = 1000.0 + 500.0 * unit[:, 0] + 250.0 * unit[:, 1]
    frame["max(gearbox.contact_loss_share)"] = 0.25 + 1e-12 * unit[:, 0]  # constant but for round-off
    frame["status"], frame["reason"] = "ok", ""
    write_design_dataset(path, frame, {"design_hash": space.content_hash(), "seed": seed})
    return path


def test_fit_design_scores_and_sobol_of_an_exact_function(space, tmp_path):
    train = _synthetic(space, tmp_path / "a.parquet", 30, 0)
    test = _synthetic(space, tmp_path / "b.parquet", 15, 1)
    registry = tmp_path / "reg.parquet"
    report = fit_design(space, train, test, families=("rsm:quadratic", "gp"),
                        outputs=["objective", "max(gearbox.contact_loss_share)"], registry=registry, n_base=1024)
    assert report["best"]["max(gearbox.contact_loss_share)"]["family"] is None
    assert "constant on the test design" in report["best"]["max(gearbox.contact_loss_share)"]["note"]
    best = report["best"]["objective"]
    assert best["r2"] > 0.9999 and best["note"] == ""
    # Sobol' indices of an additive linear function of independent uniform inputs: S_i = c_i^2 / sum c^2
    # (Saltelli et al., Global Sensitivity Analysis: The Primer, Wiley 2008, section 1.2.5): 0.8 and 0.2
    sobol = {r["input"]: r for r in report["sobol"]}
    assert sobol["mesh.tip_relief_amount"]["ST"] == pytest.approx(0.8, abs=0.05)
    assert sobol["mesh.tip_relief_length"]["S1"] == pytest.approx(0.2, abs=0.05)
    models = list_models(registry)
    assert len(models) == 2 and set(report["model_ids"].values()) == set(models["id"])
    with pytest.raises(ValueError, match="independent"):
        fit_design(space, train, train, outputs=["objective"])
    other = parse_design(DESIGN.format(torques="[50.0]"))
    with pytest.raises(ValueError, match="another design"):
        fit_design(other, train, test, outputs=["objective"])


def test_adaptive_design_runs_rounds_to_its_budget(tmp_path):
    space = parse_design(DESIGN.format(torques="[150.0]"))
    settings = AdaptiveSettings(target_r2=0.999999, budget=14, n0=10, batch=4, n_candidates=64, confirm=1)
    out = tmp_path / "adaptive.parquet"
    report = adaptive_design(space, out, settings=settings, outputs=["objective"])
    frame, meta = load_design_dataset(out)
    assert report["n_points"] == len(frame) and list(frame["index"]) == list(range(len(frame)))
    assert meta["kind"] == "adaptive" and meta["adaptive"]["history"][0]["n_points"] == 10
    if report["stopped"] == "budget":
        assert len(frame) == 14 and report["rounds"] == 2
    assert not round_checkpoint(out, 0).exists()


class LinearFilm:
    """A film predictor with a known law (h_c = 1 um - 1e-12 w, friction 0.05 w sign(srr)), named like a
    registered model; module-level, so that the runner could ship it to worker processes."""

    model_id_, family = "linear-film-test", "test"

    def predict(self, X):
        R, srr, u_e, w = np.asarray(X).T
        return np.column_stack([1.0e-6 - 1.0e-12 * w, 0.05 * w * np.sign(srr)])


def test_a_tehl_design_runs_with_its_film_model_and_records_it():
    tehl = parse_design(DESIGN.format(torques="[150.0]").replace(
        'name = "tiny tip relief"', 'name = "t"\nlubrication = "tehl"\nmodels = "x"').replace(
        '[[constraints]]\nresponse = "gearbox.contact_loss_share"\nmax = 0.0',
        '[[constraints]]\nresponse = "gearbox.min_lambda"\nmin = 1.0'))
    law = TabulatedLubrication(LinearFilm(), name="linear film", out_of_box="clip")
    row = evaluate_design(tehl, [[10e-6, 2e-3]], lubrication=law).loc[0]
    direct = simulate(tehl.gearbox_at([10e-6, 2e-3]), 3000.0, 150.0, duration=0.005, lubrication=law).responses
    assert row["status"] == "ok"
    assert row["gearbox.min_lambda@150Nm"] == direct["gearbox.min_lambda"]
    # lambda = h_c / sigma with sigma = sqrt(pi/2) sqrt(2) 0.4 um (ground flanks): below the unloaded 1 um film's
    assert 0.0 < row["min(gearbox.min_lambda)"] < 1.0e-6 / (math.sqrt(math.pi / 2) * math.sqrt(2) * 0.4e-6)
    assert 0.0 <= row["out_of_box_load@150Nm"] <= 1.0  # recorded for every lubricated run
    film = design_provenance(tehl, law)["film_models"]
    assert film["models"]["planet-ring"]["model_id"] == "linear-film-test"


def test_an_interrupted_adaptive_design_resumes_to_the_same_rows(tmp_path, monkeypatch):
    space = parse_design(DESIGN.format(torques="[150.0]"))
    settings = AdaptiveSettings(target_r2=0.999999, budget=14, n0=10, batch=4, n_candidates=64, confirm=1)
    whole = adaptive_design(space, tmp_path / "whole.parquet", settings=settings, outputs=["objective"])
    real, calls, ran = doe_design_runs.run_tasks, [], []

    def interrupted(func, tasks, **kw):
        calls.append(len(tasks))
        if len(calls) == 7:  # round 0: 5 batches of 2 points; round 1: the second batch
            raise KeyboardInterrupt
        return real(func, tasks, **kw)

    monkeypatch.setattr(doe_design_runs, "run_tasks", interrupted)
    out = tmp_path / "cut.parquet"
    with pytest.raises(KeyboardInterrupt):
        adaptive_design(space, out, settings=settings, outputs=["objective"])
    assert round_checkpoint(out, 1).exists() and not out.exists()
    monkeypatch.setattr(doe_design_runs, "run_tasks", lambda func, tasks, **kw: ran.append(len(tasks)) or
                        real(func, tasks, **kw))
    resumed = adaptive_design(space, out, settings=settings, outputs=["objective"], resume=True)
    assert sum(ran) == 2  # only the two points of the interrupted batch ran again
    a, _ = load_design_dataset(tmp_path / "whole.parquet")
    b, _ = load_design_dataset(out)
    cols = [c for c in a.columns if not c.startswith("wall_time")]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert resumed["history"] == whole["history"]
