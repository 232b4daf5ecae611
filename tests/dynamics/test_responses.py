"""Responses of a dynamic run (dynamics.responses) and the pair re-evaluation behind them (dynamics.pair_states)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from dynamics.gearbox import load_gearbox
from dynamics.integrate import kernel_force, run_kernel
from dynamics.lubrication import TabulatedLubrication
from dynamics.pair_states import pair_states
from dynamics.responses import (
    QUANTITIES,
    RQ_PER_RA,
    composite_roughness,
    cycle_mean,
    nominal_sliding_speed,
    system_responses,
)
from dynamics.results import read_result, write_result
from dynamics.simulate import kernel_input, simulate
from dynamics.system import build_system
from tehl_solver.variables import INPUTS


@pytest.fixture(scope="module")
def dry_run():
    return simulate(load_gearbox(), 3000.0, 100.0, duration=0.01, transient=0.01)


def test_pair_forces_sum_to_the_kernels_mesh_forces():
    gearbox = load_gearbox()
    system = build_system(gearbox, 3000.0, 100.0)
    geo = system.geometry
    omega_c, f_mesh = geo.carrier_speeds(3000.0)["carrier"], geo.mesh_frequency(3000.0)
    arrays, q0 = kernel_input(system, 100.0, omega_c, f_mesh, 0.01)
    dt = 1.0 / (48 * f_mesh)
    Q, V, _, F = run_kernel(arrays, q0, np.zeros(q0.size), dt, 200, 100, 1)
    t = (100 + np.arange(Q.shape[0])) * dt
    ps = pair_states(arrays, t, Q, V)
    # the recorded force of a step is the kernel's at that state: the pairs re-evaluated sum to it (to rounding)
    np.testing.assert_allclose(ps.force.sum(axis=2), F, rtol=1e-12, atol=1e-9)
    _, force, _ = kernel_force(arrays, Q[7], V[7], t[7])
    np.testing.assert_allclose(ps.force[7].sum(axis=1), force, rtol=1e-12)
    # dry friction: the boundary coefficient times the pair's load, with the smooth sign of the sliding speed
    on = ps.force != 0
    assert np.all(np.abs(ps.friction[on]) <= 0.1 * np.abs(ps.force[on]) * (1 + 1e-12))
    assert np.all(np.isnan(ps.film))


@pytest.mark.parametrize("contact_solve", ["read", "series"])
def test_lubricated_pair_forces_sum_to_the_kernels_mesh_forces(contact_solve):
    # the table read solves each pair's contact equation from any start: the pairs re-evaluated without the
    # run's previous-step loads give the kernel's lubricated mesh forces (to rounding), with the run's own root
    gearbox = load_gearbox()
    system = build_system(gearbox, 3000.0, 100.0, lubrication=TabulatedLubrication(ConstantTraction(),
                                                                                   out_of_box="clip"))
    geo = system.geometry
    omega_c, f_mesh = geo.carrier_speeds(3000.0)["carrier"], geo.mesh_frequency(3000.0)
    arrays, q0 = kernel_input(system, 100.0, omega_c, f_mesh, 0.01, contact_solve)
    dt = 1.0 / (48 * f_mesh)
    Q, V, _, F = run_kernel(arrays, q0, np.zeros(q0.size), dt, 200, 100, 1)
    ps = pair_states(arrays, (100 + np.arange(Q.shape[0])) * dt, Q, V)
    np.testing.assert_allclose(ps.force.sum(axis=2), F, rtol=1e-10, atol=1e-7)
    on = ps.force != 0
    assert np.all(np.isfinite(ps.film[on])) and np.all(ps.film[on] > 0)
    # traction 0.1 w of the spring load: at most 0.1 of the pair's force plus its damping part
    assert np.all(np.abs(ps.friction[on]) <= 0.1 * np.abs(ps.force[on]) * 1.5)


def test_sliding_speed_vanishes_at_the_pitch_point_and_grows_linearly():
    geo = build_system(load_gearbox(), 3000.0, 100.0).geometry
    for pair, mg in geo.meshes.items():
        u = nominal_sliding_speed(geo, pair, 3000.0, [mg.x_pitch, mg.x_pitch + 1e-3])
        assert abs(u[0]) < 1e-12 * abs(u[1])
        speeds = geo.carrier_speeds(3000.0)
        w_a, w_b = speeds[f"{mg.driver.name}_rel"], speeds[f"{mg.driven.name}_rel"]
        # |u_s| = |w_A - w_B| |x - x_pitch| (internal: both turn the same way in the carrier frame)
        assert abs(u[1]) == pytest.approx(abs(w_a - w_b) * 1e-3, rel=1e-9)


def test_responses_have_every_scope_and_quantity(dry_run):
    r = system_responses(dry_run)
    assert r.keys() == dry_run.responses.keys()
    np.testing.assert_array_equal(list(r.values()), list(dry_run.responses.values()))  # NaN == NaN here
    scopes = [*dry_run.mesh_names, "sun-planet", "planet-planet", "planet-ring", "gearbox"]
    assert set(r) == {f"{s}.{q}" for s in scopes for q in QUANTITIES}
    summary = dry_run.summary()
    for name in dry_run.mesh_names:
        assert r[f"{name}.rms_n"] == pytest.approx(summary["meshes"][name]["rms_n"], rel=1e-12)
        assert r[f"{name}.peak_to_peak_n"] == pytest.approx(summary["meshes"][name]["peak_to_peak_n"], rel=1e-12)
        assert math.isnan(r[f"{name}.min_lambda"])  # dry: no film
        assert 0 < r[f"{name}.power_loss_w"] and 0.9 < r[f"{name}.efficiency"] < 1
    sp = [n for n in dry_run.mesh_names if n.startswith("sun-planet/")]
    assert r["sun-planet.peak_to_peak_n"] == max(r[f"{n}.peak_to_peak_n"] for n in sp)
    assert r["sun-planet.power_loss_w"] == pytest.approx(sum(r[f"{n}.power_loss_w"] for n in sp), rel=1e-12)
    assert r["sun-planet.efficiency"] == min(r[f"{n}.efficiency"] for n in sp)
    total = sum(r[f"{p}.power_loss_w"] for p in ("sun-planet", "planet-planet", "planet-ring"))
    assert r["gearbox.power_loss_w"] == pytest.approx(total, rel=1e-12)
    # gearbox efficiency on the input power T_sun w_sun = 100 N m at 3000 rpm
    assert r["gearbox.efficiency"] == pytest.approx(1 - total / (100.0 * 3000 * math.pi / 30), rel=1e-12)
    assert summary["responses"]["gearbox.min_lambda"] is None  # NaN as JSON null


def test_responses_are_in_the_parquet_metadata(dry_run, tmp_path):
    _, meta = read_result(write_result(dry_run, tmp_path / "run.parquet"))
    assert meta["responses"]["gearbox.power_loss_w"] == pytest.approx(dry_run.responses["gearbox.power_loss_w"])
    assert meta["summary"]["responses"]["planet-ring/1.efficiency"] == dry_run.responses["planet-ring/1.efficiency"]


def test_a_result_without_pair_evaluation_is_refused(dry_run):
    with pytest.raises(ValueError, match="tribology is None"):
        system_responses(replace(dry_run, tribology=None))


def test_cycle_mean_takes_whole_mesh_cycles():
    f_mesh, dt = 100.0, 1.0 / 4800.0  # 48 samples per cycle, 3.5 cycles
    t = np.arange(168) * dt
    series = 2.0 + np.sin(2 * np.pi * f_mesh * t)
    assert cycle_mean(series, dt, f_mesh) == pytest.approx(2.0, abs=1e-12)  # the first 3 cycles: exact
    assert abs(series.mean() - 2.0) > 1e-2  # all 3.5 cycles would not be


def test_composite_roughness_of_the_default_gearbox():
    gearbox = load_gearbox()
    geo = build_system(gearbox, 3000.0, 100.0).geometry
    # [roughness] Ra 0.4 um on every flank: sigma = 1.2533 sqrt(2) 0.4 um = 0.709 um
    assert composite_roughness(gearbox, geo, "sun-planet") == pytest.approx(RQ_PER_RA * math.sqrt(2) * 0.4e-6)
    assert RQ_PER_RA == pytest.approx(1.2533, abs=1e-4)


class ConstantTraction:
    """Stand-in film model: a Dowson-Higginson-like film h_c = 1e-7 (u_e / 5)^0.7 (w / 1e5)^-0.13 (R / 0.01)^0.43 [m]
    and a traction of a constant coefficient, 0.1 w [N/m] (SI)."""

    box_ = np.array([[1e-4, -10.0, 1e-3, 1.0], [1.0, 10.0, 1e3, 1e8]])

    @staticmethod
    def film(R, u_e, w):
        return 1e-7 * (u_e / 5.0) ** 0.7 * (w / 1e5) ** -0.13 * (R / 0.01) ** 0.43

    def predict(self, X):
        X = np.asarray(X, dtype=float)
        R, u_e, w = (X[:, INPUTS.index(name)] for name in ("R", "u_e", "w"))
        return np.column_stack([self.film(R, u_e, w), 0.1 * w])


def test_lubricated_loss_and_lambda_with_a_constant_traction_coefficient(dry_run):
    gearbox = load_gearbox()
    run = simulate(gearbox, 3000.0, 100.0, duration=0.01, transient=0.01,
                   lubrication=TabulatedLubrication(ConstantTraction(), out_of_box="clip"))
    r, dry = run.responses, dry_run.responses
    for pair in ("sun-planet", "planet-planet", "planet-ring", "gearbox"):
        # traction 0.1 w is the dry run's boundary friction mu = 0.1; the film (its thickness, which varies along
        # the path, takes up part of each pair's gap, and its compliance is in series with the teeth) moves the
        # load sharing a little (measured: +1.2 to +1.4 per cent)
        assert r[f"{pair}.power_loss_w"] == pytest.approx(dry[f"{pair}.power_loss_w"], rel=0.03), pair
    geo = build_system(gearbox, 3000.0, 100.0).geometry
    speeds = geo.carrier_speeds(3000.0)
    for pair, mesh in geo.meshes.items():
        x = np.linspace(mesh.x_start, mesh.x_end, 401)
        rho_a, rho_b = mesh.radii_of_curvature(x)
        u_e = 0.5 * (abs(speeds[f"{mesh.driver.name}_rel"]) * rho_a + abs(speeds[f"{mesh.driven.name}_rel"]) * rho_b)
        R = mesh.reduced_radius(x)
        names = [i for i, n in enumerate(run.mesh_names) if n.startswith(pair + "/")]
        heaviest = np.abs(run.mesh_force[:, names]).max() / gearbox.tooth.face_width
        lightest = 0.3 * abs(run.static_mesh_force[names[0]]) / gearbox.tooth.face_width
        sigma = composite_roughness(gearbox, geo, pair)
        # the thinnest film lies between the model's film at the heaviest and at a light load, at the worst place
        lo = ConstantTraction.film(R, u_e, heaviest).min() / sigma
        hi = ConstantTraction.film(R, u_e, lightest).min() / sigma
        assert lo * (1 - 1e-3) <= r[f"{pair}.min_lambda"] <= hi, pair
