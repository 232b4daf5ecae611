"""Squeeze-film damping in the pair law (dynamics.integrate, dynamics.squeeze_film, TabulatedLubrication).

A single tooth pair on a mass is a one-sided spring-damper; while it stays compressed its free decay must be the
closed-form damped oscillator x(t) = A e^(-zeta w_n t) (cos w_d t + zeta/sqrt(1 - zeta^2) sin w_d t) (e.g.
Thomson & Dahleh, Theory of Vibration with Applications, 5th ed., 1998, Sec. 2.6), with the squeeze damping
c = k^2 r / b of a film of compliance rate r per unit width in series with springs of total stiffness k/b per
width (docs/coupling.md), beside (mode "add") or in place of (mode "replace") the empirical c_m k/k_ref.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dynamics.contact import dry_law
from dynamics.geometry import set_geometry
from dynamics.integrate import (
    N_PARAM,
    P_CM,
    P_DX,
    P_HB,
    P_KREF,
    P_LEN,
    P_LUB,
    P_NPAIR,
    P_PITCH,
    P_SQE,
    P_SQZ,
    P_WIDTH,
    P_X0,
    P_XS,
    KernelArrays,
    run_kernel,
)
from dynamics.lubrication import TabulatedLubrication
from dynamics.simulate import simulate
from dynamics.squeeze_film import DampingGrid, onto
from tehl_solver.variables import INPUTS

MASS, K_TOOTH, K_FILM, WIDTH = 1.0, 2.0e8, 4.0e8, 0.01  # [kg], [N/m], [N/m], [m]
K_PAIR = 1.0 / (1.0 / K_TOOTH + 1.0 / K_FILM)  # series stiffness of tooth and film [N/m]
PRELOAD, A0 = 2.0e3, 2.0e-6  # static force [N] and initial offset from equilibrium [m] (stays compressed)


def _single_pair(zeta_m: float, zeta_s: float, mode: int, entering: bool = True) -> KernelArrays:
    """One DOF and one tabulated, lubricated mesh with one pair held at x = 0 (f_mesh = 0): tooth K_TOOTH and
    film compliance 1/K_FILM in series, empirical damping zeta_m and squeeze damping zeta_s of that spring.

    The film thins under the pair's force F = w b as h_c = -F / K_FILM (zero film at zero load, so that the
    equilibrium is PRELOAD / K_PAIR), tabulated on a fine geometric w grid (1000 loads over 1e4-1e6 N/m: the
    kernel's chord error in log w is below 1e-5 of A0)."""
    nx, nw = 2, 1000
    c_crit = 2.0 * math.sqrt(K_PAIR * MASS)
    rate = zeta_s * c_crit * WIDTH / K_PAIR**2  # c = k^2 r / b  ->  r [m^2 s/N]
    prm = np.zeros((1, N_PARAM))
    prm[0, [P_LEN, P_PITCH, P_KREF, P_WIDTH, P_NPAIR, P_DX, P_LUB]] = 1.0, 10.0, K_PAIR, WIDTH, 1, 1.0, 1.0
    prm[0, [P_XS, P_X0, P_HB]] = 0.0, 0.0, 0.0
    prm[0, P_CM] = zeta_m * c_crit
    prm[0, P_SQZ], prm[0, P_SQE] = mode, 1.0 if entering else 0.0
    z2, z3 = np.zeros((1, nx)), np.zeros((1, nx, nw))
    w = np.geomspace(1e4, 1e6, nw)
    film = np.broadcast_to(-w * WIDTH / K_FILM, (1, nx, nw)).copy()
    return KernelArrays(
        minv=np.array([1.0 / MASS]), K=np.zeros((1, 1)), C=np.zeros((1, 1)), H=np.ones((1, 1)),
        GF0=np.zeros((1, 1)), GF1=np.zeros((1, 1)), prm=prm, fm=0.0, ktab=np.full((1, nx), K_TOOTH), rtab=z2,
        mutab=z2, wgrid=np.array([[1e4, np.log(w[1] / w[0]), nw]]), hctab=film, fwtab=z3,
        cotab=np.full((1, nx, nw), 1.0 / K_FILM), fext=np.array([PRELOAD]), sqtab=np.full((1, nx, nw), rate))


def _decay(arrays: KernelArrays, t_end: float = 0.01, dt: float = 2e-7):
    q_eq = PRELOAD / K_PAIR
    n = int(round(t_end / dt))
    Q, _, _, _ = run_kernel(arrays, np.array([q_eq + A0]), np.zeros(1), dt, n, 0, 1)
    return (np.arange(Q.shape[0])) * dt, Q[:, 0] - q_eq


def _closed_form(t, zeta):
    wn = math.sqrt(K_PAIR / MASS)
    wd = wn * math.sqrt(1.0 - zeta**2)
    return A0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta**2) * np.sin(wd * t))


@pytest.mark.parametrize(("zeta_m", "zeta_s", "mode", "zeta"), [
    (0.04, 0.0, 0, 0.04),  # no squeeze term: the empirical damping alone
    (0.0, 0.05, 2, 0.05),  # squeeze in place of the empirical damping
    (0.04, 0.05, 1, 0.09),  # squeeze beside it: the two add
    (0.04, 0.05, 2, 0.05),  # replace ignores c_m
])
def test_free_decay_of_one_pair_is_the_damped_oscillator(zeta_m, zeta_s, mode, zeta):
    t, x = _decay(_single_pair(zeta_m, zeta_s, mode))
    # RK4 at w_n dt = 2.3e-3: phase and amplitude errors far below 1e-6 of A0 over 18 periods
    assert_allclose(x, _closed_form(t, zeta), rtol=0, atol=1e-4 * A0)


def test_without_damping_the_pair_rings_undamped():
    t, x = _decay(_single_pair(0.0, 0.0, 0))
    assert_allclose(x, _closed_form(t, 0.0), rtol=0, atol=1e-4 * A0)


def test_an_entering_pair_gets_no_squeeze_damping_when_told_so():
    # the kernel's pair loads are zero on the first step (explicit coupling): only that step differs
    on, off = _single_pair(0.0, 0.05, 2, entering=True), _single_pair(0.0, 0.05, 2, entering=False)
    _, x_on = _decay(on, t_end=4e-7)
    _, x_off = _decay(off, t_end=4e-7)
    assert x_on[1] != x_off[1]


def test_the_kernel_reads_no_squeeze_table_where_the_mode_is_none():
    plain = _single_pair(0.04, 0.0, 0)
    garbage = plain._replace(sqtab=np.full_like(plain.sqtab, 1e-9))  # would damp enormously if read
    none = plain._replace(sqtab=None)
    results = [_decay(a, t_end=1e-3)[1] for a in (plain, garbage, none)]
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])


class PowerRate:
    """c/k^2 = a (R/10 mm) (w/1e5 N/m)^-0.8: a power law in w, which log-log interpolation reproduces exactly."""

    def __init__(self, a=3e-17):
        self.a = a

    def predict(self, X):
        X = np.asarray(X, dtype=float)
        R, w = X[:, INPUTS.index("R")], X[:, INPUTS.index("w")]
        return self.a * (R / 0.01) * (w / 1e5) ** -0.8


class FlatFilm:
    def predict(self, X):
        return np.column_stack([np.full(len(X), 5e-7), np.zeros(len(X))])


def test_interpolation_of_the_rate_is_exact_for_a_power_law_in_w():
    x = np.linspace(0.0, 1.0, 3)
    w = np.geomspace(1e4, 1e6, 5)
    grid = DampingGrid("p", x, w, np.outer([1.0, 2.0, 4.0], (w / 1e5) ** -0.8))
    w_new = np.linspace(1e4, 1e6, 17)
    got = onto(np.array([0.0, 1.0]), w_new, grid)
    assert_allclose(got, np.outer([1.0, 4.0], (w_new / 1e5) ** -0.8), rtol=1e-12)


def test_tables_hold_the_rate_and_the_switch_leaves_runs_bit_identical(default_gearbox):
    gb = default_gearbox
    geo = set_geometry(gb)
    dry = dry_law(gb, geo, "sun-planet", 3000.0)
    lub = TabulatedLubrication(FlatFilm(), n_x=11, n_w=5, w_max=3e5, damping=PowerRate(), squeeze=True)
    law = lub.mesh_law(gb, geo, "sun-planet", 3000.0, 100.0, dry)
    grid = lub.damping_grids["sun-planet"]
    # at the coarse grid's positions the rate is linear in R, exact in w: within the x interpolation error
    R = np.interp(dry.x, grid.x, np.log(grid.compliance_rate[:, 0] / (3e-17 * (grid.w[0] / 1e5) ** -0.8)))
    expect = 3e-17 * np.exp(R)[:, None] * (law.w[None, :] / 1e5) ** -0.8
    assert_allclose(law.compliance_rate, expect, rtol=1e-9)
    assert law.squeeze == "add"
    run = dict(duration=0.004, transient=0.002)
    base = TabulatedLubrication(FlatFilm(), out_of_box="clip")
    a = simulate(gb, 3000.0, 100.0, lubrication=base, **run)
    b = simulate(gb, 3000.0, 100.0, lubrication=base.variant(damping=PowerRate(), squeeze=False), **run)
    c = simulate(gb, 3000.0, 100.0, lubrication=base.variant(damping=PowerRate(), squeeze=True), **run)
    assert np.array_equal(a.mesh_force, b.mesh_force)
    assert a.settings == b.settings  # the settings of a run without the term do not mention it
    assert not np.array_equal(a.mesh_force, c.mesh_force)
    assert c.settings["lubrication_model"]["squeeze"]["mode"] == "add"


def test_squeeze_options_are_validated():
    with pytest.raises(ValueError, match="needs a damping predictor"):
        TabulatedLubrication(FlatFilm(), squeeze=True)
    with pytest.raises(ValueError, match="squeeze_mode"):
        TabulatedLubrication(FlatFilm(), damping=PowerRate(), squeeze=True, squeeze_mode="none")
    with pytest.raises(ValueError, match="n_w_damping"):
        TabulatedLubrication(FlatFilm(), damping=PowerRate(), n_w_damping=1)


def test_a_load_floor_holds_the_rate_of_lighter_loads_at_the_floor(default_gearbox):
    gb = default_gearbox
    geo = set_geometry(gb)
    dry = dry_law(gb, geo, "sun-planet", 3000.0)
    options = dict(n_x=5, n_w=9, w_max=3e5, damping=PowerRate(), squeeze=True)
    free = TabulatedLubrication(FlatFilm(), **options).mesh_law(gb, geo, "sun-planet", 3000.0, 100.0, dry)
    held = TabulatedLubrication(FlatFilm(), **options, squeeze_w_floor=1.2e5).mesh_law(
        gb, geo, "sun-planet", 3000.0, 100.0, dry)
    light, heavy = held.w < 1.2e5, held.w >= 1.2e5
    assert light.any() and heavy.any()
    assert np.array_equal(held.compliance_rate[:, heavy], free.compliance_rate[:, heavy])
    # below the floor: the power law at the floor, (1.2e5 / 1e5)^-0.8 times 3e-17 (R/10 mm)
    ratio = held.compliance_rate[:, light] / free.compliance_rate[:, light]
    assert_allclose(ratio, np.broadcast_to((1.2e5 / held.w[light]) ** -0.8, ratio.shape), rtol=1e-9)
    with pytest.raises(ValueError, match="squeeze_w_floor"):
        TabulatedLubrication(FlatFilm(), squeeze_w_floor=-1.0)


def test_the_damping_rate_of_one_pair_is_c_over_m():
    from dynamics.integrate import squeeze_damping_rate

    c_crit = 2.0 * math.sqrt(K_PAIR * MASS)
    assert squeeze_damping_rate(_single_pair(0.04, 0.0, 0)) == 0.0  # no squeeze: no bound
    assert math.isclose(squeeze_damping_rate(_single_pair(0.0, 0.05, 2)), 0.05 * c_crit / MASS, rel_tol=1e-12)
    assert math.isclose(squeeze_damping_rate(_single_pair(0.04, 0.05, 1)), 0.09 * c_crit / MASS, rel_tol=1e-12)


class HugeRate:
    """c/k^2 = 1e-12 m^2 s/N, 3e4 times the oracle's value at the static load: dampers the default step cannot
    integrate explicitly (c/m dt >> 2.8)."""

    def predict(self, X):
        return np.full(len(X), 1e-12)


def test_a_very_stiff_squeeze_damper_shortens_the_step_instead_of_diverging(default_gearbox):
    base = TabulatedLubrication(FlatFilm(), out_of_box="clip")
    # 0.7 ms at the limited step are 75 000 steps: at the default step such a damper diverges within a few
    plain = simulate(default_gearbox, 3000.0, 100.0, duration=0.0005, transient=0.0002, lubrication=base)
    stiff = simulate(default_gearbox, 3000.0, 100.0, duration=0.0005, transient=0.0002,
                     lubrication=base.variant(damping=HugeRate(), squeeze=True, squeeze_mode="replace"))
    assert stiff.settings["squeeze_step_limit_s"] < plain.time_step
    assert stiff.time_step == stiff.settings["squeeze_step_limit_s"]
    assert np.all(np.isfinite(stiff.mesh_force))
    assert "squeeze_step_limit_s" not in plain.settings
