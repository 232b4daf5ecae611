"""A small real design through the real TEHL oracle (tehl_solver.solve), thermal with Eyring rheology."""

import numpy as np
import pytest

from doe.oracle import solver_settings, tehl_oracle
from doe.runner import evaluate_point
from doe.sample import sample_dataset
from doe.schema import INPUTS
from tehl_solver.film_formulas import pan_hamrock_central
from tehl_solver.hertz import dimensionless_groups
from tehl_solver.properties import load_lubricant, load_solid, reduced_modulus


@pytest.fixture(scope="module")
def thermal(tmp_path_factory):
    """Four thermal points of planet-ring (about a second of solves here), serially and on 2 workers. Seed 1 puts two
    of them in the elastic-piezoviscous regime (W >= 1e-5) of the default box, which reaches down to light loads."""
    folder = tmp_path_factory.mktemp("real")
    serial = sample_dataset("planet-ring", 4, 1, folder / "s.parquet", workers=1)
    parallel = sample_dataset("planet-ring", 4, 1, folder / "p.parquet", workers=2)
    return serial, parallel


def _pan_hamrock(row) -> float:
    """Isothermal central film of Pan & Hamrock, ASME J. Tribol. 111 (1989) 246-251 [m]."""
    lub, steel = load_lubricant("iso-vg-32"), load_solid("steel")
    g = dimensionless_groups(row["R"], row["u_e"], row["w"], reduced_modulus(steel, steel), lub.viscosity,
                             lub.pressure_viscosity)
    return pan_hamrock_central(g["W"], g["U"], g["G"]) * row["R"]


def test_real_thermal_design_is_solved_and_recorded(thermal):
    serial, _ = thermal
    frame = serial.frame
    assert serial.n_ok == 4, frame[["status", "reason"]]
    meta = serial.metadata
    assert meta["oracle"] == "doe.oracle.tehl_oracle"
    assert meta["solver"]["thermal"] is True and meta["solver"]["rheology"] == "eyring"
    assert meta["lubricant"]["name"] == "iso-vg-32" and meta["solids"][0]["name"] == "steel"
    assert (frame["iterations"] > 0).all() and (frame["wall_time"] > 0).all()
    assert (frame["h_min"] < frame["h_c"]).all()
    assert (frame["dT_oil_max"] > 0).all()  # shear heating
    assert (np.sign(frame["friction"]) == np.sign(frame["srr"])).all()  # traction is odd in srr


def test_inputs_reach_the_solver_in_the_right_places(thermal):
    """Isothermal h_c within 35 % of Pan & Hamrock where their elastic-piezoviscous regression applies
    (W >= 1e-5; at lighter loads the rigid-piezoviscous film is thicker than it predicts); thermal h_c below the
    isothermal one (inlet heating), not far below, at every point."""
    frame = thermal[0].frame
    settings = solver_settings({"thermal": False})
    lub, steel = load_lubricant("iso-vg-32"), load_solid("steel")
    compared = 0
    for _, row in frame.iterrows():
        iso = evaluate_point(tehl_oracle, 0, {n: row[n] for n in INPUTS}, settings)
        load = dimensionless_groups(row["R"], row["u_e"], row["w"], reduced_modulus(steel, steel), lub.viscosity,
                                    lub.pressure_viscosity)["W"]
        if load >= 1e-5:
            assert iso["h_c"] == pytest.approx(_pan_hamrock(row), rel=0.35)
            compared += 1
        assert 0.5 * iso["h_c"] < row["h_c"] <= 1.02 * iso["h_c"]
    assert compared >= 2


def test_real_results_do_not_depend_on_worker_count(thermal):
    serial, parallel = thermal
    assert serial.metadata["results_hash"] == parallel.metadata["results_hash"]
