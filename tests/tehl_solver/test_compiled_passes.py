"""The compiled passes of the thermal solve against the numpy code they replace, bit for bit (the same expressions
in the same order; numpy's pairwise summation and numpy.gradient's weights reproduced): the gradient, the cell
widths and face fluxes of the finite-volume energy rows, the layer properties (Roelands, seed Eq. 9;
Dowson-Higginson, seed Eq. 10), the isothermal Reynolds coefficients, and the equilibrated energy rows in transposed
band storage with their wall-flux coefficients (against :class:`tehl_solver.energy_fv.FVWalls` and the generic
band path of :func:`tehl_solver.energy_linalg.solve_band_with_walls`)."""

import numpy as np
import pytest

from tehl_solver.energy_fv import FVWalls, _pairwise_sum, cell_widths, face_fluxes, fill_energy_band_fv, fv_fluxes
from tehl_solver.energy_linalg import solve_band_with_walls
from tehl_solver.isothermal import isothermal_coeffs
from tehl_solver.properties import load_lubricant
from tehl_solver.rheology import dowson_higginson, roelands
from tehl_solver.thermal import gradient, layer_properties, layer_weights

OIL = load_lubricant("iso-vg-32")


def _nodes(rng, n):
    return np.cumsum(rng.uniform(0.2, 1.0, n)) * 1e-5


def test_gradient_is_numpys_to_the_last_bit():
    rng = np.random.default_rng(1)
    x = _nodes(rng, 241)
    f, F = rng.standard_normal(241), rng.standard_normal((241, 9))
    assert np.array_equal(gradient(f, x), np.gradient(f, x))
    assert np.array_equal(gradient(F, x), np.gradient(F, x, axis=0))
    uniform = np.linspace(0.0, 1.0, 50)  # numpy's uniform-spacing branch
    assert np.array_equal(gradient(f[:50], uniform), np.gradient(f[:50], uniform))


@pytest.mark.parametrize("n", [1, 7, 8, 9, 127, 128, 129, 200, 255, 256, 263, 1000])
def test_pairwise_sum_is_numpys(n):
    a = np.random.default_rng(n).standard_normal(n) * np.exp(np.random.default_rng(n + 1).uniform(-8, 8, n))
    assert _pairwise_sum(a, 0, n) == np.sum(a)
    assert _pairwise_sum(np.concatenate(([5.0, -3.0], a)), 2, n) == np.sum(a)


def _film(rng, n, nz):
    """Positive film, density and velocities with some reverse flow near the inlet."""
    h = rng.uniform(0.3, 3.0, n) * 1e-6
    h[n // 3 : n // 2] = 0.3e-6  # a flat thin zone: several faces in the mean flux
    rho = rng.uniform(850.0, 1000.0, (n, nz))
    u = rng.uniform(-1.0, 6.0, (n, nz))
    return h, rho, u


def test_cell_widths_and_face_fluxes_in_one_pass():
    rng = np.random.default_rng(5)
    n, nz = 241, 9
    x = _nodes(rng, n)
    h, rho, u = _film(rng, n, nz)
    _, wz = layer_weights(nz)
    width, Mf, Wf, Q = fv_fluxes(x, h, rho, u, wz)
    ref_width = cell_widths(x)
    ref_Mf, ref_Wf, ref_Q = face_fluxes(h, rho, u, wz, ref_width)
    assert np.array_equal(width, ref_width) and np.array_equal(Mf, ref_Mf) and np.array_equal(Wf, ref_Wf)
    assert Q == ref_Q


def test_layer_properties_are_the_numpy_laws():
    rng = np.random.default_rng(8)
    p = rng.uniform(0.0, 2.5e9, 241)
    p[:4] = 0.0
    T = rng.uniform(300.0, 600.0, (241, 9))
    eta, dln = roelands(p[:, None], T, OIL)
    rho_r, drho = dowson_higginson(p[:, None], T, OIL)
    ref = (eta, dln, rho_r * OIL.density, drho / rho_r)
    for got, want in zip(layer_properties(p, T, OIL), ref, strict=True):
        assert np.array_equal(got, want)


def test_isothermal_coefficients_are_the_numpy_formula():
    rng = np.random.default_rng(4)
    ph, lam, T0 = 1.2e9, 0.37, 333.15
    P = rng.uniform(0.0, 1.1, 241)
    P[[0, -1, 7]] = 0.0, 0.0, -0.2  # a negative Newton iterate is treated as zero
    p = ph * P
    eta, dln = roelands(p, T0, OIL)
    rho, drho = dowson_higginson(p, T0, OIL)
    A = rho / (eta / OIL.viscosity * lam)
    ref = (A, A * (drho / rho - dln) * ph, rho, drho * ph)
    for got, want in zip(isothermal_coeffs(ph, lam, T0, OIL)(P), ref, strict=True):
        assert np.array_equal(got, want)


def test_energy_rows_written_equilibrated_and_transposed_solve_as_the_generic_path():
    rng = np.random.default_rng(6)
    n, nz = 40, 7
    N, kl = n * nz, nz
    x = _nodes(rng, n)
    h, rho, u = _film(rng, n, nz)
    dpdx, tau, gamma = rng.standard_normal(n) * 1e12, rng.standard_normal((n, nz)) * 1e6, rng.random((n, nz)) * 1e6
    _, wz = layer_weights(nz)
    width, Mf, Wf, _ = fv_fluxes(x, h, rho, u, wz)
    Mdiag, M = rng.uniform(0.1, 1.0, n), rng.uniform(0.0, 0.05, (n, n))
    consts = (2000.0, 0.13, 6.5e-4, 870.0, 2e-6, 3e-6, 313.15, 1.0 / (nz - 1))
    ab_t, rhs, scale = np.zeros((N, 3 * kl + 1)), np.zeros(N), np.empty(N)
    lin, src = np.zeros((2, 6, n)), np.empty((2, n))
    fill_energy_band_fv(ab_t, rhs, scale, lin, src, width, h, Mf, Wf, rho, u, dpdx, tau, gamma, Mdiag, *consts)
    comp = consts[2] * consts[3] / rho * u * dpdx[:, None]
    walls = FVWalls(width, h, Mf, Wf, np.abs(tau * gamma), comp, consts[0], consts[1], consts[7], consts[6])
    assert np.array_equal(lin, walls.linear_part())
    assert np.array_equal(src, np.array(walls.fluxes(np.zeros((n, nz)))))
    assert np.allclose(ab_t[np.arange(N), 2 * kl], 1.0)  # rows divided by their |diagonal|
    ab = np.zeros((3 * kl + 1, N))  # the same rows unscaled in LAPACK storage: the generic path
    for c in range(N):
        for r in range(max(0, c - kl), min(N, c + kl + 1)):
            ab[2 * kl + r - c, c] = ab_t[c, 2 * kl + r - c] / scale[r]
    T_prev = np.full((n, nz), consts[6])
    args = (kl, kl, n, walls.fluxes, consts[4:6], np.tril(M, -1), consts[6], T_prev)
    generic = solve_band_with_walls(ab, rhs.copy(), *args, rtol=1e-12, linear=walls.linear_part())
    fused = solve_band_with_walls(ab_t, rhs.copy(), *args, rtol=1e-12, linear=lin, scale=scale, constant=src)
    np.testing.assert_allclose(fused, generic, rtol=1e-12)
