"""The coupling's parts: tables from a predictor, film stiffness in series, early engagement through the film,
and the signs of the friction moments (seed section 3.3, Eqs. 25-28)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from dynamics.contact import dry_law
from dynamics.geometry import set_geometry
from dynamics.integrate import P_PHASE, kernel_force, run_kernel
from dynamics.lubrication import TabulatedLubrication
from dynamics.lumped import lumped_from_gearbox
from dynamics.model import build_model, static_solution
from dynamics.simulate import kernel_arrays

SPEED, TORQUE = 3000.0, 100.0


class LinearFilm:
    """h_c = h0 - slope * w, friction = mu w for srr > 0 only (a predictor with known derivatives)."""

    def __init__(self, h0=1.0e-6, slope=1.0e-12, mu=0.05, only_before_pitch=False):
        self.h0, self.slope, self.mu, self.only_before_pitch = h0, slope, mu, only_before_pitch

    def predict(self, X):
        R, srr, u_e, w = np.asarray(X).T
        friction = self.mu * w * (srr > 0 if self.only_before_pitch else np.sign(srr))
        return np.column_stack([self.h0 - self.slope * w, friction])


@pytest.fixture(scope="module")
def setup(default_gearbox):
    geo = set_geometry(default_gearbox)
    model = build_model(lumped_from_gearbox(default_gearbox, geo), geometry=geo)
    dry = {pair: dry_law(default_gearbox, geo, pair, SPEED) for pair in geo.meshes}
    return default_gearbox, geo, model, dry


def _laws(setup, lubrication=None):
    gb, geo, model, dry = setup
    laws = {p: (lubrication.mesh_law(gb, geo, p, SPEED, TORQUE, law) if lubrication else law) for p, law in dry.items()}
    return [laws[m.pair] for m in model.meshes]


def _first_step(setup, laws, q0, phase=None):
    """Accelerations and mesh forces of the kernel at t = 0 from the displacement q0 at rest."""
    _, geo, model, _ = setup
    arrays = kernel_arrays(model, laws, geo.mesh_frequency(SPEED), 0.0, 0.0)
    arrays = arrays._replace(fext=np.zeros(model.n_dof))
    if phase is not None:
        arrays.prm[:, P_PHASE] = phase
    _, _, A, F = run_kernel(arrays, q0, np.zeros(model.n_dof), 1e-9, 1, 0, 1)
    return A[0], F[0]


def test_tables_hold_the_film_its_local_slope_and_the_friction(setup):
    gb, geo, _, dry = setup
    predictor = LinearFilm(h0=0.8e-6, slope=2.0e-12)
    lub = TabulatedLubrication(predictor, n_x=11, n_w=9, w_max=3e5)
    law = lub.mesh_law(gb, geo, "sun-planet", SPEED, TORQUE, dry["sun-planet"])
    w = law.w
    assert_allclose(law.film_thickness, np.broadcast_to(0.8e-6 - 2.0e-12 * w, law.film_thickness.shape), rtol=1e-12)
    # Eq. 25, local slope: 1/k_oil - 1/k_H = -dh_c/dF = slope / b
    assert_allclose(law.film_compliance, 2.0e-12 / gb.tooth.face_width, rtol=1e-9)
    # friction magnitude mu w, directed by the sliding: it changes sign at the pitch point
    pitch = geo.meshes["sun-planet"].x_pitch
    before, after = law.x < pitch - 1e-3, law.x > pitch + 1e-3  # clear of the smooth sign at the pitch point
    sign_before = np.sign(law.friction_per_width[before, -1])
    assert np.all(sign_before == sign_before[0]) and sign_before[0] != 0
    assert np.all(np.sign(law.friction_per_width[after, -1]) == -sign_before[0])
    assert_allclose(np.abs(law.friction_per_width[after, -1]), 0.05 * w[-1], rtol=0.02)
    # the boundary friction of the dry law is replaced, not added
    assert np.all(law.friction_coefficient == 0.0)


def test_queries_are_clipped_to_the_predictor_box(setup):
    gb, geo, _, dry = setup

    class Boxed(LinearFilm):
        box_ = np.array([[1e-3, -2.0, 0.1, 2e4], [5e-2, 2.0, 30.0, 2e5]])

    lub = TabulatedLubrication(Boxed(), n_x=5, n_w=5)
    grid = lub.tabulate(gb, geo, "planet-ring", SPEED, TORQUE)
    assert grid.w[0] == 2e4 and grid.w[-1] == 2e5


def _state_with_deformation(model, mesh_index, deformation):
    h = model.projection[mesh_index]
    return deformation * h / (h @ h)


def test_film_makes_the_teeth_meet_before_the_dry_gap_closes(setup):
    # seed Eq. 28: with a film the gap is b/2 - h_c; a deformation inside the dry gap but beyond b/2 - h_c loads
    # the pair in the lubricated law only
    gb, _, model, dry = setup
    half_backlash = 0.5 * gb.tooth.backlash
    h_c = 30e-6
    q0 = _state_with_deformation(model, 0, half_backlash - 10e-6)
    _, f_dry = _first_step(setup, _laws(setup), q0)
    no_slope = TabulatedLubrication(LinearFilm(h0=h_c, slope=0.0, mu=0.0), n_x=11, n_w=5, w_max=3e5)
    _, f_lub = _first_step(setup, _laws(setup, no_slope), q0)
    assert f_dry[0] == 0.0
    assert f_lub[0] > 0.0
    # the compression is 20 um for every pair in contact: F = sum_j k_j * 20 um
    law = dry["sun-planet"]
    mesh = model.meshes[0]
    positions = [law.x_start + (mesh.phase + j) * law.base_pitch for j in range(3)]
    k = [np.interp(x, law.x, law.tooth_stiffness) for x in positions if x <= law.x[-1]]
    assert_allclose(f_lub[0], sum(k) * 20e-6, rtol=1e-9)


def test_film_compliance_acts_in_series_with_the_tooth(setup):
    # A film that thins linearly under load, h_c = h0 - slope w, on a pair compressed by c = 5 um beyond its half
    # backlash: F = k (c + h0 - slope F / b) has the closed form F = k_series (c + h0) with
    # k_series = (1/k + slope/b)^-1, the tooth and the film's local-slope stiffness in series (seed Eqs. 25-26).
    # The kernel reads the film between geometric nodes (linear in log w): a chord error below 1e-4 with 49 loads.
    gb, _, model, dry = setup
    half_backlash = 0.5 * gb.tooth.backlash
    q0 = _state_with_deformation(model, 0, half_backlash + 5e-6)
    h0, slope = 1.0e-6, 2.0e-12  # [m], [m/(N/m)] -> film compliance slope / b [m/N]
    soft = TabulatedLubrication(LinearFilm(h0=h0, slope=slope, mu=0.0), n_x=11, n_w=49, w_max=3e5)
    _, f_soft = _first_step(setup, _laws(setup, soft), q0)
    law = dry["sun-planet"]
    mesh = model.meshes[0]
    positions = [law.x_start + (mesh.phase + j) * law.base_pitch for j in range(3)]
    k = np.array([np.interp(x, law.x, law.tooth_stiffness) for x in positions if x <= law.x[-1]])
    k_series = 1.0 / (1.0 / k + slope / gb.tooth.face_width)
    assert_allclose(f_soft[0], k_series.sum() * (5e-6 + h0), rtol=1e-4)
    assert f_soft[0] < 0.99 * k.sum() * (5e-6 + h0)  # softer than the tooth alone


def test_friction_moment_drives_the_slower_driver_forward_before_the_pitch_point(setup):
    # Before the pitch point the sun's flank is the slower surface: the planet's faster flank drags it forward,
    # so friction adds to the sun's acceleration in its driving sense (+u); after it, it brakes the sun.
    gb, _, model, dry = setup
    q0 = _state_with_deformation(model, 0, 0.5 * gb.tooth.backlash + 5e-6)
    sun_u = model.dof("sun", "u")
    law = dry["sun-planet"]
    mesh = set_geometry(gb).meshes["sun-planet"]
    # put a pair just after the start of contact (before the pitch point) and its neighbour in the single zone
    phase = 0.05
    frictionless = TabulatedLubrication(LinearFilm(h0=0.0, slope=0.0, mu=0.0), n_x=21, n_w=5, w_max=3e5)
    only_before = TabulatedLubrication(
        LinearFilm(h0=0.0, slope=0.0, mu=0.08, only_before_pitch=True), n_x=21, n_w=5, w_max=3e5
    )
    a0, _ = _first_step(setup, _laws(setup, frictionless), q0, phase=phase)
    a1, _ = _first_step(setup, _laws(setup, only_before), q0, phase=phase)
    x_first = law.x_start + phase * law.base_pitch
    assert x_first < mesh.x_pitch
    assert a1[sun_u] - a0[sun_u] > 0.0


def test_each_mesh_keeps_its_own_load_grid(setup):
    # Three predictors trained on different load boxes give three different w grids. The kernel must read each
    # mesh's tables on that mesh's own geometric grid and solve each pair's contact with its own film: tooth and
    # film in series at the pair's current load, F = k_t (delta - b/2 + h_c(F / b)) (seed Eqs. 25-28). Second
    # method: the same equation solved by scipy's brentq, with h_c read by np.interp over log w between that
    # mesh's nodes (the film h_c(w) = h0 - slope w, independent of x, is tabulated exactly at the nodes).
    gb, geo, model, dry = setup
    h0, slope = 40e-6, 2.0e-11  # [m], [m/(N/m)]
    boxes = {"sun-planet": (1e4, 1e5), "planet-planet": (8e4, 4e5), "planet-ring": (3e5, 9e5)}

    class Boxed(LinearFilm):
        def __init__(self, w_lo, w_hi):
            super().__init__(h0=h0, slope=slope, mu=0.0)
            self.box_ = np.array([[1e-5, -5.0, 1e-3, w_lo], [1.0, 5.0, 1e3, w_hi]])

    lub = TabulatedLubrication({p: Boxed(*box) for p, box in boxes.items()}, n_x=11, n_w=7)
    laws = _laws(setup, lub)
    arrays = kernel_arrays(model, laws, geo.mesh_frequency(SPEED), 0.0, 0.0)
    for m, law in enumerate(laws):
        assert_allclose(arrays.wgrid[m], [law.w[0], np.log(law.w[1] / law.w[0]), law.w.size], rtol=1e-15)
        assert law.w[0] == boxes[law.pair][0] and law.w[-1] == boxes[law.pair][1]
    q, _ = static_solution(model, TORQUE, mesh_offset=np.full(len(laws), 0.5 * gb.tooth.backlash))
    # the pairs' loads of the previous step: only the solver's starting point
    wstate = np.array([[boxes[law.pair][0] + (0.31 + 0.1 * j) * np.diff(boxes[law.pair])[0] for j in range(4)]
                       for law in laws])
    _, force, _ = kernel_force(arrays, q, np.zeros(model.n_dof), 0.0, wstate=wstate)
    b = gb.tooth.face_width
    for m, (line, law) in enumerate(zip(model.meshes, laws, strict=True)):
        d = model.projection[m] @ q

        def film(w, nodes=law.w):
            return np.interp(np.log(max(w, nodes[0])), np.log(nodes), h0 - slope * nodes)

        expected = 0.0
        for j in range(4):
            s = ((line.phase % 1.0) + j) * law.base_pitch
            if s > law.path_length:
                continue
            k_t = np.interp(law.x_start + s, law.x, law.tooth_stiffness)
            c0 = d - 0.5 * gb.tooth.backlash
            if c0 + film(0.0) <= 0.0:
                continue
            expected += brentq(lambda F, k_t=k_t, c0=c0: F - k_t * (c0 + film(F / b)), 0.0,
                               k_t * (c0 + film(0.0)), xtol=1e-9, rtol=1e-14)
        assert expected > 0
        assert_allclose(force[m], expected, rtol=1e-8, err_msg=law.pair)
