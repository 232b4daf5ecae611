"""The runner's lubricated mesh loss against an independent reference (dynamics.lubricated_loss).

Reference: the TEHL oracle's friction per width at each tooth pair's (R, srr, u_e, w) along the path of contact, at
the dry set's quasi-static pair loads, times b |u_s|, averaged over a mesh cycle with a Gauss rule between the
contact changes. No film table is involved. The runner: the same oracle through small film tables (9 x 13 nodes per
pair type), its kernel over one mesh period at low speed (default gearbox, 500 rpm, 100 N m). The oracle here is the
isothermal one on the solver's coarse grid (Newtonian film, Eyring traction), so that the module takes ~20 s; the
job's thermal oracle is compared in benchmarks/bench_lubricated_loss.py (numbers in docs/power_loss.md).
"""

import numpy as np
import pytest

from dynamics.gearbox import load_gearbox
from dynamics.lubricated_loss import (
    contact_phase_rule,
    lubricated_path_losses,
    oracle_pair_power,
    runner_cycle,
)
from dynamics.lubrication import TabulatedLubrication
from dynamics.oracle_predictors import OraclePredictor
from dynamics.simulate import simulate
from tests.dynamics.test_responses import ConstantTraction

SPEED, TORQUE, NODES = 500.0, 100.0, 3
MESHES = ("sun-planet/1", "planet-planet/1", "planet-ring/1")
#: per mesh: the table's error (its friction against the oracle's at the same pair loads, at the rule's phases) and
#: the whole difference runner - reference (smooth sign in both), per cent of the reference. Measured (9 x 13 table):
#: table +0.0 to +0.9 % (sun-planet, planet-planet), +8.4 to +8.6 % (planet-ring: its friction rises steeply with
#: srr at the start of the approach, between the 9 positions); total -0.0 %, -0.6 %, +4.5 %.
TABLE_TOL = {"sun-planet/1": 0.02, "planet-planet/1": 0.02, "planet-ring/1": 0.12}
TOTAL_TOL = {"sun-planet/1": 0.02, "planet-planet/1": 0.02, "planet-ring/1": 0.07}


@pytest.fixture(scope="module")
def case():
    gearbox = load_gearbox()
    oracle = OraclePredictor.for_gearbox(gearbox, thermal=False, grid="coarse")
    phases, weights = contact_phase_rule(gearbox, SPEED, TORQUE, NODES)
    lubrication = TabulatedLubrication(oracle, n_x=9, n_w=13, out_of_box="clip")
    run = runner_cycle(gearbox, SPEED, TORQUE, lubrication, phases, weights)
    ref = lubricated_path_losses(gearbox, SPEED, TORQUE, oracle, meshes=MESHES, nodes=NODES,
                                 sliding_reference=lubrication.sliding_reference)
    return gearbox, oracle, lubrication, run, ref, weights


def test_phase_rule_and_bad_input():
    gearbox = load_gearbox()
    phases, weights = contact_phase_rule(gearbox, SPEED, TORQUE, 2)
    assert weights.sum() == pytest.approx(1.0, abs=1e-12) and np.all(weights > 0)
    assert np.all(np.diff(phases) > 0) and 0 < phases[0] and phases[-1] < 1
    # a polynomial of degree 3 in the phase is integrated exactly by 2 Gauss points per segment
    assert weights @ phases**3 == pytest.approx(0.25, rel=1e-12)
    with pytest.raises(ValueError, match="nodes"):
        contact_phase_rule(gearbox, SPEED, TORQUE, 0)
    with pytest.raises(ValueError, match="unknown mesh"):
        lubricated_path_losses(gearbox, SPEED, TORQUE, OraclePredictor(), meshes=["sun-ring/1"])
    with pytest.raises(ValueError, match="sliding_reference"):
        lubricated_path_losses(gearbox, SPEED, TORQUE, OraclePredictor(), sliding_reference=0.0)
    with pytest.raises(ValueError, match="phases"):
        runner_cycle(gearbox, SPEED, TORQUE, None, phases, weights[:-1])
    with pytest.raises(ValueError, match="w be positive"):
        oracle_pair_power(OraclePredictor(), None, "sun-planet", SPEED, np.zeros(2), np.array([1.0, -1.0]), 0.01)


def test_the_reference_quadrature_has_converged(case):
    gearbox, oracle, lubrication, _, ref, _ = case
    # 2 against 3 Gauss points per segment between contact changes (measured: 2e-5 to 3e-5 relative)
    coarse = lubricated_path_losses(gearbox, SPEED, TORQUE, oracle, meshes=MESHES, nodes=2,
                                    sliding_reference=lubrication.sliding_reference)
    np.testing.assert_allclose(coarse["loss_w"], ref["loss_w"], rtol=1e-3)
    np.testing.assert_allclose(coarse["loss_law_w"], ref["loss_law_w"], rtol=1e-3)


def test_the_runners_pair_friction_is_the_oracles_at_its_pair_load(case):
    gearbox, oracle, lubrication, run, ref, weights = case
    b = gearbox.tooth.face_width
    for k, name in enumerate(MESHES):
        m = run["mesh_names"].index(name)
        x, force, friction = run["x"][:, m], run["force"][:, m], run["friction"][:, m]
        on = np.isfinite(x) & (force > 0)
        power, u_s = oracle_pair_power(oracle, run["geometry"], run["pairs"][m], SPEED, x[on], force[on] / b, b)
        smooth = np.abs(np.tanh(u_s / lubrication.sliding_reference))  # the runner's friction direction
        law = np.zeros(x.shape)
        law[on] = power * smooth
        # the runner's friction power at the rule's phases (table friction times the nominal sliding speed) against
        # the oracle's at the same pair loads
        table_error = (run["loss_sampled_w"][m] - weights @ law.sum(axis=1)) / ref["loss_w"][k]
        assert abs(table_error) < TABLE_TOL[name], (name, table_error)
        # pair by pair where the friction is not small: the table's friction force against the oracle's
        oracle_force = power / np.abs(u_s) * smooth
        big = oracle_force > 0.2 * oracle_force.max()
        # the friction has the sign of the sliding speed (driver over driven), as the kernel applies it
        assert np.all(np.sign(friction[on][big]) == np.sign(u_s[big])), name
        rel = np.abs(np.abs(friction[on][big]) - oracle_force[big]) / oracle_force[big]
        assert np.median(rel) < TABLE_TOL[name], (name, np.median(rel))


def test_the_runners_lubricated_loss_against_the_quasi_static_reference(case):
    _, _, _, run, ref, _ = case
    for k, name in enumerate(MESHES):
        m = run["mesh_names"].index(name)
        total = run["loss_w"][m] + run["vibration_w"][m]
        # the table error, the load sharing with the film and the friction moments, and the vibration
        assert total == pytest.approx(ref["loss_law_w"][k], rel=TOTAL_TOL[name]), name
        # the vibration's part of the sliding speed takes a few tenths of a per cent (measured -0.10 to -0.20 %)
        assert abs(run["vibration_w"][m]) < 5e-3 * ref["loss_w"][k], name
        # the smooth sign tanh(u_s / 0.05 m/s) removes friction near the pitch point (measured 0.5-1.3 %)
        assert 0 < 1 - ref["loss_law_w"][k] / ref["loss_w"][k] < 0.03, name
        # the film and the friction moments move the mean mesh force a little (measured -0.4 to -1.4 %)
        assert run["mesh_force_n"][m] == pytest.approx(ref["mesh_force_n"][k], rel=0.02), name


def test_the_one_period_run_is_the_runners_loss():
    # runner_cycle (one mesh period, every step) against simulate's responses (4 periods, 1200 samples per mesh
    # period) with the same tables; a cheap stand-in film model (constant traction coefficient 0.1) suffices here.
    # Measured: within 7e-4 on all 12 meshes
    gearbox = load_gearbox()
    phases, weights = contact_phase_rule(gearbox, SPEED, TORQUE, 2)
    lubrication = TabulatedLubrication(ConstantTraction(), n_x=9, n_w=13, out_of_box="clip")
    run = runner_cycle(gearbox, SPEED, TORQUE, lubrication, phases, weights)
    result = simulate(gearbox, SPEED, TORQUE, duration=4 * run["mesh_period_s"], lubrication=lubrication,
                      samples_per_mesh=1200)
    losses = [result.responses[f"{name}.power_loss_w"] for name in run["mesh_names"]]
    np.testing.assert_allclose(run["loss_w"] + run["vibration_w"], losses, rtol=2e-3)
