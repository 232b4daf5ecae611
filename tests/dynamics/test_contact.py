"""Tests of the contact laws and their use in a run (dynamics.contact)."""

import math

import numpy as np
import pytest

from dynamics.contact import MeshLaw, constant_law, dry_law, lubricated_law, tip_relief
from dynamics.gearbox import GearboxError, default_gearbox_text, load_gearbox, parse_gearbox
from dynamics.geometry import set_geometry
from dynamics.integrate import run_kernel
from dynamics.lumped import LIN_PARKER_1999, lumped_from_dict
from dynamics.model import build_model, static_solution
from dynamics.simulate import kernel_arrays, simulate


@pytest.fixture(scope="module")
def default():
    gearbox = load_gearbox()
    return gearbox, set_geometry(gearbox)


def test_friction_opposes_sliding_and_reverses_at_the_pitch_point(default):
    gearbox, geo = default
    for pair, mg in geo.meshes.items():
        law = dry_law(gearbox, geo, pair, 3000.0)
        speeds = geo.carrier_speeds(3000.0)
        w_a, w_b = speeds[f"{mg.driver.name}_rel"], speeds[f"{mg.driven.name}_rel"]
        v_b = w_b * (law.x + mg.line_length if mg.internal else law.x - mg.line_length)
        sliding = w_a * law.x - v_b
        # the friction on B points along the sliding of A over B: non-negative power transfer to B, losses
        assert np.all(law.friction_coefficient * sliding >= 0), pair
        before = law.x < mg.x_pitch - 1e-4
        after = law.x > mg.x_pitch + 1e-4
        assert np.all(np.sign(law.friction_coefficient[before]) == -np.sign(law.friction_coefficient[after][0]))
        assert np.max(np.abs(law.friction_coefficient)) <= gearbox.mesh.dry_friction_coefficient + 1e-12


def test_tvms_has_one_and_two_pair_zones_and_iso_option(default):
    gearbox, geo = default
    law = dry_law(gearbox, geo, "sun-planet", 3000.0)
    k = law.mesh_stiffness(np.linspace(0, 1, 500, endpoint=False))
    eps = geo.meshes["sun-planet"].contact_ratio
    two_pair = np.mean(k > 1.4 * k.min())
    assert two_pair == pytest.approx(eps - 1, abs=0.03)  # two pairs in contact for (eps - 1) of the cycle
    iso = dry_law(gearbox, geo, "sun-planet", 3000.0, stiffness="iso")
    assert iso.constant_stiffness == pytest.approx(law.mean_stiffness(), rel=0.2)


def test_tip_relief_shapes():
    x = np.linspace(0.0, 10.0, 101)
    lin = tip_relief(x, 0.0, 10.0, 20e-6, 2.0, "linear")
    par = tip_relief(x, 0.0, 10.0, 20e-6, 2.0, "parabolic")
    assert lin[0] == pytest.approx(20e-6) and lin[-1] == pytest.approx(20e-6)
    assert lin[10] == pytest.approx(10e-6) and par[10] == pytest.approx(5e-6)
    assert np.all(lin[25:76] == 0)
    with pytest.raises(ValueError, match="shape must be"):
        tip_relief(x, 0, 10, 1e-6, 1.0, "cubic")


def test_tip_relief_lowers_the_mesh_force_fluctuation_at_light_load():
    text = default_gearbox_text()
    base = parse_gearbox(text)
    relieved = parse_gearbox(text.replace("tip_relief_amount = 0.0 ", "tip_relief_amount = 6.0e-6 ")
                             .replace("tip_relief_length = 0.0 ", "tip_relief_length = 2.0e-3 "))
    assert relieved.mesh.tip_relief_amount == 6e-6
    runs = [simulate(g, 1000.0, 100.0, duration=0.02, transient=0.02) for g in (base, relieved)]
    ptp = [np.ptp(r.mesh_force[:, 0]) for r in runs]
    assert ptp[1] < ptp[0]


def test_lubricated_slot_validates_table_shapes(default):
    gearbox, geo = default
    dry = dry_law(gearbox, geo, "sun-planet", 3000.0)
    w = np.geomspace(2e3, 2e5, 5)
    good = np.zeros((dry.x.size, w.size))
    law = lubricated_law(dry, w, good + 0.3e-6, good, good)
    assert law.lubricated and law.film_thickness.shape == (dry.x.size, 5)
    # the lubricated friction replaces the boundary friction unless asked to keep it
    assert np.all(law.friction_coefficient == 0) and np.any(dry.friction_coefficient != 0)
    kept = lubricated_law(dry, w, good, good, good, keep_boundary_friction=True)
    np.testing.assert_array_equal(kept.friction_coefficient, dry.friction_coefficient)
    with pytest.raises(ValueError, match="film_thickness must have shape"):
        lubricated_law(dry, w, np.zeros((3, 3)), good, good)
    # the kernel reads the loads in log w: a uniform grid (or one starting at w = 0) is refused
    for bad in (np.linspace(2e3, 2e5, 5), np.linspace(0.0, 2e5, 5)):
        with pytest.raises(ValueError, match="w must be a geometric grid"):
            lubricated_law(dry, bad, good, good, good)


def _lin_parker_run(laws_for, q_scale=1.0, v0=None, n_steps=4000, dt=2e-6, damping_ratio=0.0):
    model = build_model(lumped_from_dict(dict(LIN_PARKER_1999, k_carrier_u=1e8,
                                              mesh_damping_ratio=damping_ratio)))
    laws = [laws_for(m.pair, model.mesh_stiffness[i]) for i, m in enumerate(model.meshes)]
    hb = np.array([law.half_backlash for law in laws])
    arrays = kernel_arrays(model, laws, 1000.0, 0.0, 0.0)
    arrays = arrays._replace(fext=model.load_vector(200.0))
    q0, _ = static_solution(model, 200.0, mesh_offset=hb)
    v = np.zeros(model.n_dof) if v0 is None else v0(model)
    Q, V, _, F = run_kernel(arrays, q0 * q_scale, v, dt, n_steps, 0, 1)
    return model, laws, Q, V, F


def _table_law(pair, k, half_backlash=50e-6, film=None):
    # three-point tables: a pair of constant stiffness k / 2 over a path of 1.5 base pitches
    x = np.linspace(0.0, 15e-3, 3)
    law = MeshLaw(pair, x, 10e-3, np.full(3, 0.5 * k), np.zeros(3), np.zeros(3), half_backlash, 0.02)
    if film is None:
        return law
    w = np.array([1e2, 1e7])  # a geometric grid: the tables are read in log w
    shape = (3, 2)
    return lubricated_law(law, w, np.full(shape, film), np.zeros(shape), np.zeros(shape))


def test_thick_film_makes_teeth_meet_early():
    # Eq. 28: the gap of a pair is b/2 - h_c; with h_c = b/2 + 1 um (b/2 = 5 um) the teeth carry the same load at a
    # mesh approach smaller by h_c (they "meet early").
    h_c = 6e-6
    dry = _lin_parker_run(lambda pair, k: _table_law(pair, k, 5e-6), n_steps=20000, damping_ratio=0.1)
    wet = _lin_parker_run(lambda pair, k: _table_law(pair, k, 5e-6, film=h_c), n_steps=20000, damping_ratio=0.1)
    delta_dry = (dry[0].projection @ dry[2][-5000:].T).mean(axis=1)
    delta_wet = (wet[0].projection @ wet[2][-5000:].T).mean(axis=1)
    np.testing.assert_allclose(delta_dry - delta_wet, h_c, rtol=0.05)
    np.testing.assert_allclose(wet[4][-5000:].mean(axis=0), dry[4][-5000:].mean(axis=0), rtol=0.02)


def test_damping_never_makes_teeth_stick():
    # Start compressed and separating fast, with heavy mesh damping: the contact force must stay >= 0 and drop
    # to exactly 0 while the teeth are apart, although k c + c delta' < 0 there (the clipped law acted).
    def separating(model):
        return -3.0 * model.projection[0] / np.linalg.norm(model.projection[0])

    model, laws, Q, V, F = _lin_parker_run(lambda pair, k: constant_law(pair, k, 50e-6), v0=separating,
                                           n_steps=3000, damping_ratio=0.5)
    sp = 0
    delta = Q @ model.projection[sp]
    rate = V @ model.projection[sp]
    assert np.all(F[delta > -50e-6, sp] >= 0.0)  # no tension unless the back flanks are in contact
    spring = model.mesh_stiffness[sp] * (delta - 50e-6) + model.mesh_damping[sp] * rate
    clipped = (delta > 50e-6) & (spring < 0)
    assert clipped.any()
    assert np.all(F[clipped, sp] == 0.0)
    assert np.any(delta < 50e-6)  # contact was lost


def test_lumped_table_in_gearbox_file():
    text = default_gearbox_text() + "\n[lumped]\nk_sp = 4.0e8\nk_pp = 4.0e8\nk_pr = 6.0e8\n"
    gearbox = parse_gearbox(text)
    r = simulate(gearbox, 3000.0, 100.0, duration=0.01, transient=0.01)
    assert np.all(np.isfinite(r.mesh_force))
    with pytest.raises(GearboxError, match="unknown key 'lumped.k_spring'"):
        parse_gearbox(default_gearbox_text() + "\n[lumped]\nk_spring = 1.0\n")
    assert math.isfinite(r.mesh_frequency)
