"""The design optimiser on a design file (studies.design_optimize) and its CLI command.

Most cases replace the true dynamic runs by a cheap stand-in with a known optimum (the machinery is under test);
one case runs the real oracle on a tiny design (one torque, 5 ms windows) and checks the reported numbers against
direct runs of the same gearboxes.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import studies.design_optimize as design_optimize
from cli import app
from doe.design_file import parse_design, scenario_column
from doe.design_runs import design_columns, load_design_dataset, write_design_dataset
from dynamics.gearbox import load_gearbox, with_values
from dynamics.simulate import simulate
from studies.design_optimize import baseline_point, optimize_design, surrogate_constraints
from studies.html_report import design_optimization_section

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
sense = "{sense}"

[[constraints]]
response = "gearbox.dynamic_factor"
over_scenarios = "max"
max = 1.5
"""
OPTIMUM = np.array([12e-6, 2.5e-3])  # of the stand-in below, inside the constraint (dynamic factor 1.2 there)


def _stand_in_values(X, sense):
    """Objective per scenario and the constraint of the stand-in: a smooth bowl about OPTIMUM (a peak when
    maximised), the 'dynamic factor' rising with the relief depth."""
    U = (np.atleast_2d(X) - OPTIMUM) / np.array([30e-6, 4e-3])
    bowl = 300.0 + 2000.0 * (U[:, 0] ** 2 + 0.5 * U[:, 1] ** 2)
    p2p = bowl if sense == "minimize" else 3000.0 - bowl
    kv = 1.2 + 4.0 * (np.atleast_2d(X)[:, 0] - OPTIMUM[0]) / 30e-6
    return p2p, kv


def _stand_in(space, sense):
    def evaluate(space_, X, *, lubrication=None, workers=1, scheduler=None, first_index=0, **_):
        p2p, kv = _stand_in_values(X, sense)
        rows = []
        for i, (x, f, k) in enumerate(zip(np.atleast_2d(X), p2p, kv, strict=True)):
            row = {c: math.nan for c in design_columns(space)}
            row.update({"index": first_index + i, **dict(zip(space.names, x, strict=True)), "status": "ok",
                        "reason": "", "wall_time": 0.0})
            for s in space.scenarios:
                row[scenario_column("planet-ring.peak_to_peak_n", s)] = f
                row[scenario_column("gearbox.dynamic_factor", s)] = k
            row["objective"], row[space.constraints[0].name] = f, k
            rows.append(row)
        return pd.DataFrame.from_records(rows, columns=design_columns(space))

    def point(task):
        return evaluate(space, [task["x"]], first_index=task["index"]).iloc[0].to_dict()

    return evaluate, point


@pytest.fixture
def stand_in(monkeypatch):
    def install(space, sense="minimize"):
        evaluate, point = _stand_in(space, sense)
        monkeypatch.setattr(design_optimize, "evaluate_design", evaluate)
        monkeypatch.setattr(design_optimize, "design_point", point)
    return install


def _space(sense="minimize", torques="[50.0, 150.0]"):
    return parse_design(DESIGN.format(torques=torques, sense=sense))


def test_the_optimum_of_a_stand_in_is_found_and_reported_as_verified(tmp_path, stand_in):
    space = _space()
    stand_in(space)
    rep = optimize_design(space, tmp_path, budget=20, n_initial=6, batch_size=2, seed=0)
    opt = rep["optimum"]
    x = np.array([opt["x"][k] for k in space.names])
    assert opt["objective"] == _stand_in_values(x, "minimize")[0][0]  # the stand-in's value at the reported point
    assert opt["objective"] - 300.0 < 3.0 and opt["feasible"]  # the bowl's floor is 300 at OPTIMUM
    # the baseline is the gearbox as it is (no relief), the first true point and part of the search
    assert rep["baseline"]["x"] == {k: 0.0 for k in space.names}
    assert rep["baseline_in_search"] and rep["n_true_points"] <= 19
    assert rep["n_dynamic_runs"] == (rep["n_true_points"] + 1) * 2
    assert rep["improvement"] == pytest.approx(1 - opt["objective"] / rep["baseline"]["objective"])
    history = pd.read_csv(tmp_path / "optimize_history.csv")
    assert history["kind"].iloc[0] == "baseline" and len(history) == rep["n_true_points"] + 1
    frame, meta = load_design_dataset(tmp_path / "optimize_runs.parquet")
    assert len(frame) == len(history) and meta["kind"] == "optimizer" and meta["design_hash"] == space.content_hash()
    assert meta["optimizer"]["max_evaluations"] == 19
    for name in ("optimize.md", "optimize.html", "optimize_history.png", "optimize_surface.png", "optimize.json"):
        assert (tmp_path / name).stat().st_size > 0
    md = (tmp_path / "optimize.md").read_text()
    assert "| baseline (the gearbox as it is) |" in md and "| verified optimum |" in md
    assert json.loads((tmp_path / "optimize.json").read_text())["optimum"]["objective"] == opt["objective"]


def test_a_maximised_objective_is_maximised(tmp_path, stand_in):
    space = _space(sense="maximize")
    stand_in(space, "maximize")
    rep = optimize_design(space, tmp_path, budget=16, n_initial=6, batch_size=2, seed=1)
    assert 2700.0 - rep["optimum"]["objective"] < 5.0 and rep["improvement"] > 0


def test_a_dataset_of_another_design_is_refused(tmp_path, stand_in):
    other = _space(torques="[150.0]")
    evaluate, _ = _stand_in(other, "minimize")
    frame = evaluate(other, [[1e-6, 1e-3], [2e-5, 3e-3]])
    write_design_dataset(tmp_path / "other.parquet", frame, {"design_hash": other.content_hash()})
    space = _space()
    stand_in(space)
    with pytest.raises(ValueError, match="made for another design"):
        optimize_design(space, tmp_path / "out", data=tmp_path / "other.parquet")


def test_the_contact_loss_share_gets_its_slack_and_the_baseline_its_file_values():
    space = parse_design(DESIGN.format(torques="[150.0]", sense="minimize").replace(
        'response = "gearbox.dynamic_factor"', 'response = "gearbox.contact_loss_share"').replace("max = 1.5",
                                                                                                  "max = 0.0"))
    (c,) = surrogate_constraints(space)
    assert c.upper == 0.0 and c.slack == design_optimize.SHARE_SLACK
    assert baseline_point(space).tolist() == [0.0, 0.0]  # the default gearbox has no relief


def test_a_real_tiny_design_reports_the_numbers_of_direct_runs(tmp_path):
    space = _space(torques="[150.0]")
    rep = optimize_design(space, tmp_path, budget=4, n_initial=3, batch_size=1, seed=0)
    ring = lambda r: max(np.ptp(r.mesh_force[:, i]) for i, n in enumerate(r.mesh_names)  # noqa: E731
                         if n.startswith("planet-ring"))
    base = simulate(load_gearbox(), 3000.0, 150.0, duration=0.005)
    assert rep["baseline"]["objective"] == pytest.approx(ring(base), rel=1e-12)
    x = rep["optimum"]["x"]
    gb = with_values(load_gearbox(), "mesh", tip_relief_amount=x["mesh.tip_relief_amount"],
                     tip_relief_length=x["mesh.tip_relief_length"])
    again = simulate(gb, 3000.0, 150.0, duration=0.005)
    assert rep["optimum"]["objective"] == pytest.approx(ring(again), rel=1e-12)
    assert rep["optimum"]["constraints"]["max(gearbox.dynamic_factor)"] == pytest.approx(
        float(np.max(again.dynamic_factor())), rel=1e-12)
    assert rep["n_true_points"] <= 3 and rep["n_dynamic_runs"] == rep["n_true_points"] + 1  # one torque


def test_the_cli_runs_the_optimiser_and_refuses_a_bad_budget(tmp_path, stand_in, monkeypatch):
    design = tmp_path / "d.toml"
    design.write_text(DESIGN.format(torques="[50.0, 150.0]", sense="minimize"))
    stand_in(parse_design(design.read_text()))
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    res = runner.invoke(app, ["design", "optimize", str(design), "--out", "opt", "--budget", "10", "--n-initial",
                              "5", "--batch", "2", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["optimum"]["feasible"]
    bad = runner.invoke(app, ["design", "optimize", str(design), "--out", "opt2", "--budget", "1"])
    assert bad.exit_code == 2 and "--budget" in bad.output and bad.output.count("Error:") == 1


@pytest.fixture(scope="module")
def small_optimization(tmp_path_factory):
    """The folder of one small optimisation of the stand-in (read by the two report tests below)."""
    folder = tmp_path_factory.mktemp("small-optimization")
    space = _space()
    evaluate, point = _stand_in(space, "minimize")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(design_optimize, "evaluate_design", evaluate)
        mp.setattr(design_optimize, "design_point", point)
        optimize_design(space, folder, budget=8, n_initial=5, batch_size=2, seed=0)
    return folder


def test_the_html_section_embeds_the_plots_and_refuses_a_folder_without_a_report(tmp_path, small_optimization):
    section = design_optimization_section(small_optimization)
    assert section.startswith('<section class="design-optimization"') and section.count("data:image/png;base64") == 2
    assert "verified optimum" in section
    with pytest.raises(ValueError, match="optimize.md"):
        design_optimization_section(tmp_path / "nothing")


def test_the_report_page_shows_an_optimisation_written_into_the_job_folder(tmp_path, small_optimization):
    from studies.html_report import DESIGN_FOLDER, markdown_to_html

    (tmp_path / "report.md").write_text("# Job\n\nText.\n")
    assert "design-optimization" not in markdown_to_html(tmp_path / "report.md")
    shutil.copytree(small_optimization, tmp_path / DESIGN_FOLDER)  # as the main job writes it beside its report
    page = markdown_to_html(tmp_path / "report.md")
    assert page.count('id="design-optimization"') == 1 and "verified optimum" in page
