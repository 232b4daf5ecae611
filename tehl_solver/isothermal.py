"""Newton-Raphson full-system solve of the Reynolds equation, film shape and load balance.

Dimensionless Hertz units: X = x/b, P = p/p_h, H = h R / b^2. On a uniform grid with nodes X_0..X_{n-1}
(P_0 = P_{n-1} = 0, seed Eq. 6) the conservative finite-volume Reynolds residual (seed Eq. 5) at node i is

    R_i = [eps_{i+1/2} (P_{i+1} - P_i) - eps_{i-1/2} (P_i - P_{i-1})] / d^2 - (C_i - C_{i-1}) / d,

with the Poiseuille coefficient eps = H^3 A(P) and the Couette flux C = H B(P) (first-order upwind, the
flow runs in +X). Isothermally A = rho/(eta lambda), B = rho with lambda = 12 u_e eta0 R^2 / (b^3 p_h); the
thermal solver supplies A and B of the generalised Reynolds equation instead. The film (seed Eq. 7, 8) is
H = H0 + X^2/2 + K P and the load balance (seed Eq. 11) d sum P = pi/2.

Cavitation (p >= 0 with the Reynolds exit condition) is the complementarity problem
min(P_i, -s_i R_i) = 0, solved by a semismooth (primal-dual active-set) Newton method: a node whose pressure is
below its scaled Reynolds defect takes the row P_i = 0, the others the Reynolds row, and the Jacobian carries the
dense elastic coupling dH/dP = K and the rigid approach dH/dH0 = 1 (Houpert & Hamrock 1986, J. Tribol. 108:
411-420, full-system Newton for line contacts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

from .rheology import dowson_higginson, roelands


@dataclass
class NewtonOutcome:
    """Result of :func:`newton_reynolds` (internal, mutable)."""

    P: np.ndarray
    H0: float
    H: np.ndarray
    iterations: int
    residual: float
    converged: bool
    factors: tuple | None = None  # (LU factors, row scales, active set) of the last Newton matrix


def film(H0: float, X: np.ndarray, K: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Dimensionless film H = H0 + X^2/2 + K P (seed Eqs. 7 and 8)."""
    return H0 + 0.5 * X * X + K @ P


@nb.njit(cache=True, nogil=True)
def _fill_jacobian(J, K, alpha, beta, gamma, delta2, diag, upper, lower, lower2):  # pragma: no cover - numba
    """Row-scaled Reynolds rows of the Newton matrix in one pass over K (instead of a dozen numpy passes).

    Row r (node r + 1): d R / d P_c = alpha_r K[r+1] + beta_r K[r+2] + gamma_r K[r] + delta2_{r-1} K[r-1]
    (the elastic coupling, c = node c + 1) plus the local band (diag, upper, lower, lower2 = second lower) and
    d R / d H0 in column m; every row is scaled by s_r = 1/|J_rr|, which is returned.
    """
    m = alpha.size
    s = np.empty(m)
    for r in range(m):
        a, b, g = alpha[r], beta[r], gamma[r]
        d = delta2[r - 1] if r >= 1 else 0.0
        for c in range(m):
            v = a * K[r + 1, c + 1] + b * K[r + 2, c + 1] + g * K[r, c + 1]
            if r >= 1:
                v += d * K[r - 1, c + 1]
            J[r, c] = v
        J[r, r] += diag[r]
        if r < m - 1:
            J[r, r + 1] += upper[r]
        if r >= 1:
            J[r, r - 1] += lower[r]
        if r >= 2:
            J[r, r - 2] += lower2[r]
        col = a + b + g
        if r >= 1:
            col += d
        sr = 1.0 / max(abs(J[r, r]), 1e-300)
        s[r] = sr
        for c in range(m):
            J[r, c] *= sr
        J[r, m] = col * sr
    return s


def _release_outlet(X: np.ndarray, P: np.ndarray, reach: float = 3.0) -> None:
    """Move the outlet (cavitation) front downstream in one go where the pressure still falls steeply.

    An active-set Newton releases a cavitated node only when its neighbour upstream is pressurised, so a front
    that starts too far upstream creeps back one node per iteration. Near the Reynolds exit (P = dP/dX = 0,
    seed Eq. 6) the pressure falls like (X_f - X)^2, so sqrt(P) extrapolated linearly from the last two
    pressurised nodes estimates the front X_f; nodes up to ``reach`` times that distance get positive trial
    pressures and join the Reynolds rows (an overshoot is cut back by the next Newton step). At a converged
    front the extrapolation ends at the front and nothing changes.
    """
    k = int(np.argmax(P))
    zero = np.flatnonzero(P[k:] <= 0.0)
    if zero.size == 0:
        return
    c = k + int(zero[0])
    if c - 2 < k or c >= P.size - 1:
        return
    q1, q2 = math.sqrt(P[c - 1]), math.sqrt(P[c - 2])
    if not (q2 > q1 > 0.0):
        return
    slope = (q1 - q2) / (X[c - 1] - X[c - 2])
    dist = -q1 / slope
    if X[c - 1] + dist <= X[c + 1]:  # the front is within a node of its estimate: leave it to Newton
        return
    x_f = X[c - 1] + reach * dist
    j = c
    while j < P.size - 1 and X[j] < x_f:
        P[j] = (q1 * (x_f - X[j]) / (x_f - X[c - 1])) ** 2
        j += 1


def newton_reynolds(
    grid,
    coeffs,
    P: np.ndarray,
    H0: float,
    *,
    tol: float = 1e-8,
    max_iter: int = 60,
    max_step: float = 0.5,
    chord: bool = False,
    factors: tuple | None = None,
) -> NewtonOutcome:
    """Solve Reynolds + film + load balance for P (interior nodes) and H0 by semismooth Newton.

    Parameters
    ----------
    grid : Grid
        Dimensionless grid with its elastic matrix and upwind weights (:func:`tehl_solver.grid.build_grid`).
    coeffs : callable
        ``coeffs(P) -> (A, dA, B, dB)``, arrays of shape (n,), with eps = H^3 A and C = H B and their
        derivatives with respect to the local P (at fixed H).
    P : ndarray of shape (n,)
        Initial pressure [-] (end values are forced to zero).
    H0 : float
        Initial rigid approach [-].
    tol : float
        Convergence tolerance on the Newton step (relative to max P and to H_c) [-].
    max_iter : int
        Maximum Newton iterations.
    max_step : float
        Largest pressure change per iteration [-] (damping).
    chord : bool
        Keep the Jacobian (and active set) of the first iteration (chord steps, for inexact inner solves).
    factors : tuple, optional
        With ``chord``: the ``factors`` of an earlier outcome (a nearby state) to take the chord steps with, instead
        of a new Jacobian.
    """
    X, K = grid.X, grid.K
    n = X.size
    m = n - 2
    width_in = grid.width[1:-1]
    P = np.array(P, dtype=float)
    P[0] = P[-1] = 0.0
    inner = slice(1, n - 1)
    i0 = int(np.argmin(np.abs(X)))
    H = film(H0, X, K, P)
    residual = math.inf
    it = 0
    lu, s, cav = factors if (chord and factors is not None) else (None, None, None)
    for it in range(1, max_iter + 1):
        (A, dA, B, dB), g, G, Rres = _reynolds_residual(grid, coeffs, P, H)
        # active set: min(P_i, -s_i R_i) = 0 with s_i = 1/|J_ii|
        Pin = P[inner]
        load_err = float(width_in @ Pin) - 0.5 * math.pi
        if lu is None or not chord:
            try:
                lu, s, cav = _newton_matrix(grid, K, A, dA, B, dB, H, g, G, Pin, Rres)
            except (ValueError, np.linalg.LinAlgError):
                break
        sR = s * Rres
        rhs = np.append(np.where(cav, -Pin, -sR), -load_err)  # complementarity rows, then the load balance
        pmax = max(float(Pin.max()), 1e-12)
        residual = max(float(np.max(np.abs(np.where(cav, Pin, sR)))) / pmax, abs(load_err))
        delta = _lu_solve(lu, rhs)
        if not np.all(np.isfinite(delta)):
            break
        dP = delta[:m]
        dH0 = float(delta[m])
        big = float(np.max(np.abs(dP)))
        lam = min(1.0, max_step / big) if big > 0 else 1.0
        hc_scale = max(abs(float(H[i0])), 1e-12)
        lam, P_new, H0_new, H_new = _positive_film_step(X, K, P, H0, H, inner, Pin, dP, dH0, lam)
        step = max(lam * big / pmax, abs(lam * dH0) / hc_scale)
        _release_outlet(X, P_new)
        P, H0, H = P_new, H0_new, H_new
        if not (np.all(np.isfinite(P)) and math.isfinite(H0)):
            break
        if step < tol and lam == 1.0:
            return NewtonOutcome(P, H0, H, it, max(residual, step), True, (lu, s, cav))
    return NewtonOutcome(P, H0, H, it, residual if math.isfinite(residual) else math.inf, False, None)


def _lu_solve(lu, rhs):
    """``scipy.linalg.lu_solve(lu, rhs)`` by LAPACK's dgetrs directly (the same solution, without the wrapper's
    checks, which cost as much as the solve on ~240 unknowns)."""
    x, info = lapack.dgetrs(lu[0], lu[1], rhs)
    if info != 0:  # pragma: no cover - dgetrs reports only illegal arguments
        raise ValueError(f"dgetrs failed (info {info})")
    return x


def _reynolds_residual(grid, coeffs, P, H):
    """The coefficients ``coeffs(P)``, face conductances g = eps_{i+1/2} / dX, face gradients G = dP/dX and the
    finite-volume Reynolds residual R_i at the interior nodes (module docstring)."""
    A, dA, B, dB = coeffs(P)
    g, G, Rres = _residual_terms(H, A, B, P, grid.spacing, grid.w0, grid.w1, grid.w2)
    return (A, dA, B, dB), g, G, Rres


@nb.njit(cache=True, nogil=True)
def _residual_terms(H, A, B, P, sp, w0, w1, w2):  # pragma: no cover - numba
    """Face conductances g = (eps_i + eps_{i+1}) / (2 dX) with eps = H^3 A, face gradients G = dP/dX and the
    residual R_i = g_{i+1/2} G_{i+1/2} dX - g_{i-1/2} G_{i-1/2} dX - (w0 C_i + w1 C_{i-1} + w2 C_{i-2}) with
    C = H B at the interior nodes (module docstring), in one pass."""
    n = H.size
    g = np.empty(n - 1)
    G = np.empty(n - 1)
    for f in range(n - 1):
        e0 = H[f] ** 3 * A[f]
        e1 = H[f + 1] ** 3 * A[f + 1]
        g[f] = 0.5 * (e1 + e0) / sp[f]
        G[f] = (P[f + 1] - P[f]) / sp[f]
    R = np.empty(n - 2)
    for r in range(n - 2):
        c2 = H[r - 1] * B[r - 1] if r >= 1 else 0.0
        R[r] = (g[r + 1] * G[r + 1] * sp[r + 1] - g[r] * G[r] * sp[r]) - (
            w0[r] * (H[r + 1] * B[r + 1]) + w1[r] * (H[r] * B[r]) + w2[r] * c2)
    return g, G, R


def _newton_matrix(grid, K, A, dA, B, dB, H, g, G, Pin, Rres):
    """LU factors of the row-scaled Newton matrix of :func:`newton_reynolds`, the row scales s_i = 1/|J_ii| and the
    active (cavitated) set min(P_i, -s_i R_i) = 0, whose rows become P_i = 0; the last row is the load balance.
    Raises ValueError or LinAlgError when the matrix cannot be factorised."""
    w0, w1, w2 = grid.w0, grid.w1, grid.w2
    m = Pin.size
    H3 = H**3
    deps = H3 * dA
    dC = H * dB
    e = 3.0 * H * H * A
    upper = g[1:] + 0.5 * deps[2:] * G[1:]
    lower = g[:-1] - 0.5 * deps[:-2] * G[:-1] - w1 * dC[:-2]
    diag = -(g[1:] + g[:-1]) + 0.5 * deps[1:-1] * (G[1:] - G[:-1]) - w0 * dC[1:-1]
    alpha = 0.5 * e[1:-1] * (G[1:] - G[:-1]) - w0 * B[1:-1]
    beta = 0.5 * e[2:] * G[1:]
    gamma = -0.5 * e[:-2] * G[:-1] - w1 * B[:-2]
    delta2 = -w2[1:] * B[:-3]  # rows of nodes 2..n-2
    J = np.empty((m + 1, m + 1))
    lower2 = np.zeros(m)
    lower2[2:] = -w2[2:] * dC[1:-3]
    s = _fill_jacobian(J, K, alpha, beta, gamma, delta2, diag, upper, lower, lower2)
    cav = Pin <= -(s * Rres)
    if cav.any():
        ci = np.flatnonzero(cav)
        J[ci, :] = 0.0
        J[ci, ci] = 1.0
    J[m, :m] = grid.width[1:-1]
    J[m, m] = 0.0
    lu = sla.lu_factor(J, overwrite_a=True, check_finite=False)
    return lu, s, cav


def _positive_film_step(X, K, P, H0, H, inner, Pin, dP, dH0, lam):
    """Shorten the Newton step ``lam`` until the film stays above a twentieth of the old minimum (at most 30
    halvings); returns the step and the new pressure (cut at zero), approach and film."""
    for _ in range(30):
        P_new = P.copy()
        P_new[inner] = np.maximum(Pin + lam * dP, 0.0)
        H0_new = H0 + lam * dH0
        H_new = film(H0_new, X, K, P_new)
        if H_new.min() > 0.05 * H.min():
            break
        lam *= 0.5
    return lam, P_new, H0_new, H_new


def isothermal_coeffs(ph: float, lam: float, T0: float, lub):
    """Return ``coeffs(P)`` of the isothermal Newtonian Reynolds equation (A = rho/(eta lambda), B = rho)."""

    def coeffs(P):
        p = ph * P
        eta, dln_eta = roelands(p, T0, lub)
        rho, drho = dowson_higginson(p, T0, lub)
        eta_bar = eta / lub.viscosity
        A = rho / (eta_bar * lam)
        dA = A * (drho / rho - dln_eta) * ph
        return A, dA, rho, drho * ph

    return coeffs
