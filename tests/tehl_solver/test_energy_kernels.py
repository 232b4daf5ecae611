"""The compiled kernels of the energy solve and the thermal iteration against the reference ways of computing the
same numbers: the band LU and solve on transposed storage (bit for bit), the fused wall-coupling products (against
the generic ``wall_flux`` path and a dense solve), Anderson's least squares (against numpy's SVD), and the Reynolds
residual terms (against the numpy formula)."""

import importlib

import numpy as np
from numpy.testing import assert_allclose

from tehl_solver.energy_fv import FVWalls
from tehl_solver.energy_linalg import band_lu, band_lu_t, band_solve, band_solve_t, solve_band_with_walls
from tehl_solver.isothermal import _residual_terms
from tests.tehl_solver.thermal_passes import count_thermal_passes

thermal_loop = importlib.import_module("tehl_solver.thermal_loop")


def _band(rng, n, kl, ku):
    ab = np.zeros((2 * kl + ku + 1, n))
    ab[kl:] = rng.standard_normal((kl + ku + 1, n))
    ab[kl + ku] += 0.3  # partial pivoting still swaps rows
    return ab


def test_transposed_band_lu_and_solve_are_the_same_to_the_last_bit():
    rng = np.random.default_rng(11)
    n, kl, ku = 300, 9, 9
    ab = _band(rng, n, kl, ku)
    lu = ab.copy()
    piv, info = band_lu(lu, kl, ku)
    lu_t = np.ascontiguousarray(ab.T)
    piv_t, info_t = band_lu_t(lu_t, kl, ku)
    assert info == info_t == 0 and np.any(piv != np.arange(n))
    assert np.array_equal(piv, piv_t) and np.array_equal(lu, lu_t.T)
    b = rng.standard_normal(n)
    assert np.array_equal(band_solve(lu, kl, ku, piv, b), band_solve_t(lu_t, kl, ku, piv_t, b))


def _fv_walls(rng, n, nz):
    """A finite-volume wall model (:class:`tehl_solver.energy_fv.FVWalls`) with random positive data and some
    reverse flow, so that every coefficient (upstream, downstream, cross-film) is non-zero somewhere."""
    width = rng.uniform(0.5, 1.5, n) * 1e-6
    h = rng.uniform(0.5, 2.0, n) * 1e-6
    Mf = rng.uniform(-0.2, 1.0, (n + 1, nz)) * 1e-3
    Wf = rng.uniform(-1.0, 1.0, (n, nz - 1)) * 1e-4
    shear = rng.uniform(0.0, 1.0, (n, nz)) * 1e9
    comp = rng.uniform(-1.0, 1.0, (n, nz)) * 1e3
    return FVWalls(width, h, Mf, Wf, shear, comp, 2000.0, 0.13, 1.0 / (nz - 1), 313.15)


def _dense_reference(ab, rhs, kl, ku, n, nz, walls, jae, M, T0):
    """The wall rows A_w T - jae M_up q(T) = T0 with q affine (q(T) = Q T + q(0)) in one dense solve."""
    N = n * nz
    A = np.zeros((N, N))
    for c in range(N):
        for r in range(max(0, c - ku), min(N, c + kl + 1)):
            A[r, c] = ab[kl + ku + r - c, c]
    q0 = np.array(walls.fluxes(np.zeros((n, nz))))
    Q = np.zeros((2, n, N))
    for j in range(N):
        e = np.zeros(N)
        e[j] = 1.0
        Q[:, :, j] = np.array(walls.fluxes(e.reshape(n, nz))) - q0
    b = rhs.copy()
    Mup = np.tril(M, -1)
    for w, k0 in enumerate((0, nz - 1)):
        rows = np.arange(n) * nz + k0
        b[rows] += T0 + jae[w] * (Mup @ q0[w])
        A[rows] -= jae[w] * (Mup @ Q[w])
    return np.linalg.solve(A, b).reshape(n, nz)


def test_fused_wall_products_give_the_generic_and_the_dense_solution():
    rng = np.random.default_rng(3)
    n, nz = 14, 5
    kl = ku = nz
    ab = np.zeros((2 * kl + ku + 1, n * nz))
    ab[kl:] = rng.uniform(-1.0, 1.0, (kl + ku + 1, n * nz))
    ab[kl + ku] = nz * 3.0  # diagonally dominant
    rhs = rng.uniform(-1.0, 1.0, n * nz)
    walls = _fv_walls(rng, n, nz)
    M = rng.uniform(0.0, 0.05, (n, n))
    jae, T0 = (2e-6, 3e-6), 313.15
    T_prev = np.full((n, nz), T0)
    args = (kl, ku, n, walls.fluxes, jae, np.tril(M, -1), T0, T_prev)
    generic = solve_band_with_walls(ab.copy(), rhs.copy(), *args, rtol=1e-12)
    fused = solve_band_with_walls(ab.copy(), rhs.copy(), *args, rtol=1e-12, linear=walls.linear_part())
    ref = _dense_reference(ab, rhs, kl, ku, n, nz, walls, jae, M, T0)
    assert_allclose(fused, ref, rtol=1e-10)
    assert_allclose(generic, ref, rtol=1e-10)
    assert np.max(np.abs(np.tril(M, -1) @ np.array(walls.fluxes(ref))[0])) > 0.0  # the coupling is not idle


def test_anderson_least_squares_matches_numpy_where_the_history_is_well_conditioned():
    rng = np.random.default_rng(7)
    dF = rng.standard_normal((6, 500))
    f = rng.standard_normal(500)
    ref, *_ = np.linalg.lstsq(dF.T, f, rcond=1e-10)
    assert_allclose(thermal_loop._least_squares(dF, f), ref, rtol=1e-9, atol=1e-12)
    dF[3] = dF[1] * (1.0 + 1e-9)  # a nearly repeated row is left out, not blown up
    gamma = thermal_loop._least_squares(dF, f)
    assert np.all(np.isfinite(gamma)) and np.max(np.abs(gamma)) < 10.0


def test_reynolds_residual_terms_match_the_formula():
    rng = np.random.default_rng(2)
    n = 61
    H, A, B, P = rng.uniform(0.5, 1.5, n), rng.random(n), rng.random(n), rng.random(n)
    sp = rng.uniform(0.1, 0.2, n - 1)
    w0, w1, w2 = rng.random((3, n - 2))
    g, G, R = _residual_terms(H, A, B, P, sp, w0, w1, w2)
    eps, C = H**3 * A, H * B
    g_ref = 0.5 * (eps[1:] + eps[:-1]) / sp
    G_ref = np.diff(P) / sp
    C2 = np.concatenate(([0.0], C[:-3]))
    flux = g_ref * G_ref * sp
    R_ref = (flux[1:] - flux[:-1]) - (w0 * C[1:-1] + w1 * C[:-2] + w2 * C2)
    assert_allclose(g, g_ref, rtol=1e-14)
    assert_allclose(G, G_ref, rtol=1e-14)
    assert_allclose(R, R_ref, rtol=1e-12, atol=1e-14 * np.max(np.abs(R_ref)))


def test_a_point_the_robust_pass_leaves_unconverged_gets_the_last_more_damped_pass(monkeypatch):
    """With the robust mixing spoilt (1.8: over-relaxed), the extreme corner of the gear
    envelope (p_h ~ 2.8 GPa, sliding 34 m/s) is left to the last pass (mixing 0.2), which converges it to the
    answer of the default settings (within the iteration's tolerance, as in test_warm_batch)."""
    from tehl_solver import Contact, solve

    solve_mod = importlib.import_module("tehl_solver.solve")
    c = Contact(R=0.0025, u_e=24.0, srr=1.4, w=5.5e5)
    ref = solve(c)
    passes = []
    inner = solve_mod._thermal

    def counted(*args, **kwargs):
        out = inner(*args, **kwargs)
        passes.append((kwargs.get("beta"), out[5]))
        return out

    monkeypatch.setattr(solve_mod, "_thermal", counted)
    monkeypatch.setattr(solve_mod, "_COARSE_THERMAL_MIN", 10**9)  # the passes from the isothermal solution
    monkeypatch.setattr(thermal_loop, "_MIXING", (0.5, 1.8))
    r = solve(c)
    assert passes[-1] == (thermal_loop._LAST_MIXING, True) and not any(ok for _, ok in passes[:-1])
    assert_allclose(r.h_c, ref.h_c, rtol=1e-3)
    assert_allclose(r.dT_oil_max, ref.dT_oil_max, rtol=1e-3)


def test_the_stagnation_rule_lets_a_steadily_converging_heavy_point_finish_its_default_pass(monkeypatch):
    """A heavy, fast-sliding point (p_h ~ 1.1 GPa, sliding 25 m/s, oil rise ~ 200 K) whose default pass still changes
    its outputs by more than 30 times the tolerance at the 20th iteration, but whose temperature change per
    iteration keeps falling, converges in that pass (to the robust tolerance) instead of being handed to the robust
    retry from the start; its answer is the robust retry's within the iteration's tolerances (today's robust
    answer: the rule switched off)."""
    from tehl_solver import Contact, solve

    assert thermal_loop._progressing([8.0, 7.0, 5.0, 4.0, 3.9])
    assert not thermal_loop._progressing([8.0, 7.0, 5.0, 4.5, 4.1]) and not thermal_loop._progressing([8.0, 3.0])
    c = Contact(R=0.011443, u_e=21.34, srr=-1.16, w=3.62e5)
    passes = count_thermal_passes(monkeypatch)
    r = solve(c)
    assert len(passes) == 1 and passes[0][0] is False and passes[0][1] > 20 and passes[0][2]
    monkeypatch.setattr(thermal_loop, "_PROGRESS", 0.0)  # the rule off: the stagnation hands over at iteration 20
    passes.clear()
    ref = solve(c)
    assert [p[0] for p in passes] == [False, True]
    assert_allclose(r.h_c, ref.h_c, rtol=3e-4)
    assert_allclose(r.friction, ref.friction, rtol=3e-4)
    assert_allclose(r.dT_oil_max, ref.dT_oil_max, rtol=3e-4)
    assert_allclose(r.p_max, ref.p_max, rtol=3e-4)


def test_default_tolerance_rules():
    """The stagnation rules of the default pass on synthetic histories (tolerance 1e-4): before the 20th iteration
    or once converged nothing happens; above 30x the tolerance a falling temperature change carries on to the
    robust tolerance (to 45 iterations), a flat one hands over; between 1x and 30x a flat or flickering one hands
    over from the 30th iteration, a slowly falling one carries on."""
    rule = thermal_loop._default_tolerance
    flat, falling = [4.0, 3.0, 5.0, 3.5, 4.0], [8.0, 7.0, 5.0, 4.0, 3.0]
    assert rule(19, 1.0, 1e-4, flat) == 1e-4 and rule(40, 5e-5, 1e-4, flat) == 1e-4
    assert rule(25, 5e-3, 1e-4, flat) is None and rule(25, 5e-3, 1e-4, falling) == thermal_loop._TOL[1]
    assert rule(45, 5e-3, 1e-4, falling) is None
    flat8, slow8 = [3.3, 4.4, 3.2, 4.5, 3.6, 5.8, 3.6, 4.1], [0.2, 0.16, 0.13, 0.11, 0.09, 0.08, 0.07, 0.06]
    assert rule(29, 2e-3, 1e-4, flat8) == 1e-4 and rule(30, 2e-3, 1e-4, flat8) is None
    assert rule(30, 2e-3, 1e-4, slow8) == 1e-4  # falls by ~12 % per iteration: a slow linear convergence


def test_a_default_pass_stuck_near_its_tolerance_hands_over_at_the_30th_iteration(monkeypatch):
    """A heavy point (R = 3.1 mm, p_h ~ 2.1 GPa) whose default pass hovers with output changes of 1-30x the
    tolerance and a flat temperature change of 2-6 K per iteration: it hands over to the robust retry at the 30th
    iteration instead of running to the 60th; the robust retry starts from the isothermal solution either way, so the
    answer is the same (to rounding) as with the rule off. (The point is above ``_ROBUST_PH``: with that rule on, it
    runs the same robust pass alone, so the same answer again.)"""
    from tehl_solver import Contact, solve

    c = Contact(R=0.0030671547207441873, u_e=1.8907076661382867, srr=0.8633847588065287, w=363128.6310791348)
    passes = count_thermal_passes(monkeypatch)
    heavy = solve(c)
    assert [p[0] for p in passes] == [True] and passes[0][2]
    monkeypatch.setattr(thermal_loop, "_ROBUST_PH", float("inf"))  # the default pass, whose rule this test is about
    passes.clear()
    r = solve(c)
    assert [(p[0], p[1]) for p in passes[:1]] == [(False, thermal_loop._STALL_AT)] and passes[-1][0] and passes[-1][2]
    monkeypatch.setattr(thermal_loop, "_STALL_AT", 10**6)  # the rule off: the default pass runs to its 60th iteration
    passes.clear()
    ref = solve(c)
    assert passes[0][:2] == (False, 60) and passes[-1][2]
    for name in ("h_c", "h_min", "friction", "p_max", "dT_oil_max"):
        assert_allclose(getattr(r, name), getattr(ref, name), rtol=1e-9)
        assert getattr(heavy, name) == getattr(r, name)
