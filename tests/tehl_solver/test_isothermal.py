"""Isothermal EHL solve: dry limit, classical regressions, grid convergence, mass flow."""

import itertools
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tehl_solver import Contact, load_lubricant, load_solid, solve
from tehl_solver.film_formulas import dowson_higginson_minimum, pan_hamrock_central, pan_hamrock_minimum
from tehl_solver.hertz import dimensionless_groups
from tehl_solver.properties import reduced_modulus
from tehl_solver.rheology import dowson_higginson, roelands

LUB = load_lubricant()
STEEL = load_solid()
E_RED = reduced_modulus(STEEL, STEEL)


def test_dry_limit_is_hertz():
    # heavy load, very low speed: the EHL pressure tends to the Hertz ellipse (Johnson 1985, Eq. 4.45)
    r = solve(Contact(R=0.02, u_e=0.02, srr=0.0, w=6e5), thermal=False)
    X = r.x / r.b
    inside = np.abs(X) < 0.9
    ellipse = np.sqrt(1.0 - X[inside] ** 2)
    assert_allclose(r.p_max / r.p_hertz, 1.0, atol=2e-3)
    assert np.sqrt(np.mean((r.p[inside] / r.p_hertz - ellipse) ** 2)) < 2e-3
    assert_allclose(np.trapezoid(r.p, r.x), 6e5, rtol=2e-3)  # load balance (seed Eq. 11)


# gear-like EHL conditions, Moes M >= 2 (elastic-piezoviscous regime where the regressions were fitted)
CASES = [
    (R, u, w)
    for R, u, w in itertools.product([5e-3, 1e-2, 4e-2], [1.0, 10.0], [5e4, 4e5])
    if dimensionless_groups(R, u, w, E_RED, LUB.viscosity, LUB.pressure_viscosity)["M"] >= 2.0
]


@pytest.mark.parametrize(("R", "u_e", "w"), CASES)
def test_film_matches_classical_regressions(R, u_e, w):
    """Pan & Hamrock (1989) and Dowson & Higginson (1977) line-contact films.

    The regressions fit numerical solutions to within a few per cent, but with other discretisations and
    grids and with Roelands/Barus viscosity details that differ from this solver; published comparisons of
    independent codes against them scatter by 5-15 %. Measured here: h_c/h_PH = 1.01-1.15 (the largest at the
    highest speed and load parameters of the set, U = 2.4e-10, M = 16), h_min/h_PH = 1.02-1.10, h_min/h_DH =
    0.93-1.01. Tolerance: 18 % on h_c (Pan-Hamrock), 12 % on h_min (Pan-Hamrock and Dowson-Higginson).
    """
    r = solve(Contact(R=R, u_e=u_e, srr=0.0, w=w), thermal=False)
    g = dimensionless_groups(R, u_e, w, E_RED, LUB.viscosity, LUB.pressure_viscosity)
    assert r.converged
    assert_allclose(r.h_c, pan_hamrock_central(g["W"], g["U"], g["G"]) * R, rtol=0.18)
    assert_allclose(r.h_min, pan_hamrock_minimum(g["W"], g["U"], g["G"]) * R, rtol=0.12)
    assert_allclose(r.h_min, dowson_higginson_minimum(g["W"], g["U"], g["G"]) * R, rtol=0.12)
    assert r.h_min < r.h_c


@pytest.mark.parametrize(("R", "u_e", "w"), [(0.01, 2.0, 1e5), (0.02, 5.0, 3e5), (0.005, 1.0, 4e5)])
def test_grid_convergence(R, u_e, w):
    c = Contact(R=R, u_e=u_e, srr=0.0, w=w)
    default = solve(c, thermal=False)
    fine = solve(c, thermal=False, grid=4 * 240 + 1)
    assert default.x.size == 241 and fine.x.size == 961
    assert_allclose(default.h_c, fine.h_c, rtol=0.01)
    assert_allclose(default.p_c, fine.p_c, rtol=0.01)


def test_mass_flow_is_conserved():
    """Mass flow q = rho (h u_e - h^3 p' / (12 eta)) is constant over the pressurised film (seed Eq. 5)."""
    c = Contact(R=0.01, u_e=2.0, srr=0.0, w=1e5)
    r = solve(c, thermal=False)
    pf = 0.5 * (r.p[1:] + r.p[:-1])
    hf = 0.5 * (r.h[1:] + r.h[:-1])
    eta, _ = roelands(pf, c.T0, LUB)
    rho, _ = dowson_higginson(pf, c.T0, LUB)
    q = rho * (hf * c.u_e - hf**3 / (12 * eta) * np.diff(r.p) / np.diff(r.x))
    xf = 0.5 * (r.x[1:] + r.x[:-1]) / r.b
    wet = (r.p[1:] > 0) & (r.p[:-1] > 0)
    # where the Couette and Poiseuille terms do not nearly cancel (X > -0.9) the estimate is accurate
    zone = wet & (xf > -0.9)
    q_out = q[zone][-1]
    # 5 %: the worst face is at the outlet pressure spike, where h^3/eta at the face pressure differs from the
    # scheme's mean of the node values; elsewhere the spread is below 0.1 %
    dev = np.abs(q[zone] / q_out - 1.0)
    assert np.max(dev) < 0.05
    assert np.median(dev) < 1e-3
    # and it equals the Couette flow of the film at the cavitation boundary, where dp/dx = 0
    i_cav = np.flatnonzero(r.p > 0)[-1] + 1
    assert_allclose(q_out, c.u_e * r.h[i_cav], rtol=0.03)


def test_film_shape_and_outlet():
    r = solve(Contact(R=0.01, u_e=2.0, srr=0.0, w=2e5), thermal=False)
    X = r.x / r.b
    # the constriction lies in the outlet, the central pressure is close to Hertz at moderate load
    assert X[np.argmin(np.where(r.p > 0, r.h, np.inf))] > 0.5
    assert_allclose(r.p_c / r.p_hertz, 1.0, atol=0.05)
    assert math.isclose(r.mu, r.friction / 2e5)


@pytest.mark.parametrize(("R", "u_e", "w"), [(0.0258, 6.9, 229.0), (0.0258, 6.9, 573.0), (0.0063, 0.42, 229.0)])
def test_very_light_loads_reach_the_rigid_isoviscous_limit(R, u_e, w):
    # Martin (1916), rigid isoviscous cylinder with the Reynolds exit condition: h0 = 4.9 eta0 u_e R / w. These
    # are the lightest corners of the default gearbox's design spaces (R up to 25.8 mm, u_e up to 6.9 m/s, w down
    # to 229 N/m); the film there is 100-1000 Hertz half-widths thick (H = h R / b^2 up to 3e4), so the inlet must
    # reach several thousand b upstream. Piezoviscosity at p_max < 1.1 MPa (alpha p < 0.03) adds < 1 %; tolerance 1.5 %.
    r = solve(Contact(R=R, u_e=u_e, srr=0.0, w=w), thermal=False, rheology="newtonian")
    martin = 4.9 * LUB.viscosity * u_e * R / w
    assert r.h_c == pytest.approx(martin, rel=0.015)
    assert r.p_max < 1.1e6
