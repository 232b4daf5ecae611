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
import warnings
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

from .grid import elastic_transposed
from .properties import ROELANDS_P_R
from .rheology import DH_A, DH_B, roelands_temperature_factor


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
def _fill_jacobian(Jt, KT, H, A, dA, B, dB, gf, G, w0, w1, w2, width_in, Pin, Rres):  # pragma: no cover - numba
    """The row-scaled Newton matrix J in one pass over K (instead of a dozen numpy passes), written transposed:
    ``Jt`` (C order) is J^T, so that ``Jt.T`` is J in the Fortran order that LAPACK's dgetrf factorises in place;
    ``KT`` is K^T (C order, :func:`tehl_solver.grid.elastic_transposed`), so that a column of J is written from
    contiguous memory to contiguous memory.

    With eps = H^3 A, C = H B, their derivatives in the local P (deps = H^3 dA, dC = H dB) and e = 3 H^2 A, row r
    (node r + 1) is d R / d P_c = alpha_r K[r+1] + beta_r K[r+2] + gamma_r K[r] + delta2_r K[r-1] (the elastic
    coupling, c = node c + 1) plus the local band (diag, upper, lower, lower2 = second lower) and d R / d H0 in
    column m; every row is scaled by s_r = 1/|J_rr|. A node with P_r <= -s_r R_r is cavitated (the active set of
    :func:`newton_reynolds`): its row becomes P_r = 0. The last row is the load balance (``width_in``). Returns
    ``(s, cav)``.
    """
    m = Pin.size
    s = np.empty(m)
    cav = np.empty(m, dtype=np.bool_)
    coef = np.empty((8, m))  # alpha, beta, gamma, delta2, diag, upper, lower, lower2 of every row
    e = np.empty(m + 2)
    de = np.empty(m + 2)
    for k in range(m + 2):
        e[k] = 3.0 * H[k] * H[k] * A[k]
        de[k] = H[k] ** 3.0 * dA[k]
    for r in range(m):
        e0, e1, e2 = e[r], e[r + 1], e[r + 2]
        de0, de1, de2 = de[r], de[r + 1], de[r + 2]
        a = 0.5 * e1 * (G[r + 1] - G[r]) - w0[r] * B[r + 1]
        b = 0.5 * e2 * G[r + 1]
        g = -0.5 * e0 * G[r] - w1[r] * B[r]
        d = -w2[r] * B[r - 1] if r >= 1 else 0.0
        diag = -(gf[r + 1] + gf[r]) + 0.5 * de1 * (G[r + 1] - G[r]) - w0[r] * (H[r + 1] * dB[r + 1])
        coef[0, r], coef[1, r], coef[2, r], coef[3, r], coef[4, r] = a, b, g, d, diag
        coef[5, r] = gf[r + 1] + 0.5 * de2 * G[r + 1]  # upper
        coef[6, r] = gf[r] - 0.5 * de0 * G[r] - w1[r] * (H[r] * dB[r])  # lower
        coef[7, r] = -w2[r] * (H[r - 1] * dB[r - 1]) if r >= 2 else 0.0  # lower2
        v = a * KT[r + 1, r + 1] + b * KT[r + 1, r + 2] + g * KT[r + 1, r]  # J_rr
        if r >= 1:
            v += d * KT[r + 1, r - 1]
        v += diag
        sr = 1.0 / max(abs(v), 1e-300)
        s[r] = sr
        cv = Pin[r] <= -(sr * Rres[r])
        cav[r] = cv
        col = a + b + g
        if r >= 1:
            col += d
        Jt[m, r] = 0.0 if cv else col * sr
    for c in range(m):  # column c of J (node c + 1): row c of Jt, from column c + 1 of K
        kc = KT[c + 1]
        out = Jt[c]
        out[0] = coef[0, 0] * kc[1] + coef[1, 0] * kc[2] + coef[2, 0] * kc[0]
        for r in range(1, m):
            v = coef[0, r] * kc[r + 1] + coef[1, r] * kc[r + 2] + coef[2, r] * kc[r]
            v += coef[3, r] * kc[r - 1]
            out[r] = v
        out[c] += coef[4, c]
        if c >= 1:
            out[c - 1] += coef[5, c - 1]
        if c + 1 < m:
            out[c + 1] += coef[6, c + 1]
        if c + 2 < m:
            out[c + 2] += coef[7, c + 2]
        for r in range(m):
            out[r] = 0.0 if cav[r] else out[r] * s[r]
        if cav[c]:
            out[c] = 1.0
        out[m] = width_in[c]
    Jt[m, m] = 0.0
    return s, cav


@nb.njit(cache=True, nogil=True)
def _release_outlet(X, P, reach, two):  # pragma: no cover - numba
    """Move the outlet (cavitation) front downstream in one go where the pressure still falls steeply (in place).

    An active-set Newton releases a cavitated node only when its neighbour upstream is pressurised, so a front
    that starts too far upstream creeps back one node per iteration. Near the Reynolds exit (P = dP/dX = 0,
    seed Eq. 6) the pressure falls like (X_f - X)^2, so sqrt(P) extrapolated linearly from the last two
    pressurised nodes estimates the front X_f; nodes up to ``reach`` times that distance get positive trial
    pressures and join the Reynolds rows (an overshoot is cut back by the next Newton step). At a converged
    front the extrapolation ends at the front and nothing changes. (Compiled into :func:`_newton_update`.) ``two``
    is 2.0, passed at run time: the trial pressures are squared by libm's pow(v, 2.0), as Python's ``v ** 2``
    squares them (pow may differ from v * v in the last bit, and the compiler would fold a constant exponent).
    """
    n = P.size
    k = 0
    for i in range(1, n):  # the first maximum, as numpy.argmax
        if P[i] > P[k]:
            k = i
    c = -1
    for i in range(k, n):
        if P[i] <= 0.0:
            c = i
            break
    if c < 0 or c - 2 < k or c >= n - 1:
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
    while j < n - 1 and X[j] < x_f:
        P[j] = math.pow(q1 * (x_f - X[j]) / (x_f - X[c - 1]), two)
        j += 1


@nb.njit(cache=True, nogil=True)
def _newton_rhs(P, s, Rres, cav, width_in):  # pragma: no cover - numba
    """Right-hand side of a Newton step of :func:`newton_reynolds` (the complementarity rows -P_i on the cavitated
    nodes and -s_i R_i on the others, then the load balance), its residual max(max |row| / max P, |load error|)
    and max(max P, 1e-12), in one pass (NaN propagates as in the numpy expressions it replaces)."""
    m = Rres.size
    load_err = np.dot(width_in, P[1 : m + 1]) - 0.5 * math.pi
    rhs = np.empty(m + 1)
    big = 0.0
    pm = P[1]
    nan = False
    for r in range(m):
        p = P[r + 1]
        sR = s[r] * Rres[r]
        if cav[r]:
            rhs[r] = -p
            v = abs(p)
        else:
            rhs[r] = -sR
            v = abs(sR)
        if v != v:
            nan = True
        elif v > big:
            big = v
        if p != p or pm != pm:
            pm = math.nan
        elif p > pm:
            pm = p
    rhs[m] = -load_err
    pmax = 1e-12 if 1e-12 > pm else pm
    res = (math.nan if nan else big) / pmax
    le = abs(load_err)
    return rhs, (le if le > res else res), pmax


@nb.njit(cache=True, nogil=True)
def _newton_update(X, K, P, H0, H, delta, max_step, i0, pmax, two):  # pragma: no cover - numba
    """The damped Newton update of :func:`newton_reynolds` from its step ``delta`` (pressures at the interior nodes,
    then the approach): the step cut to ``max_step`` in P and halved (at most 30 times) until the film stays above
    a twentieth of the old minimum, the pressures cut at zero, the outlet released (:func:`_release_outlet`).
    Returns ``(P, H0, H, step, lam, status)``, step = the relative size of the step taken; status 0, or 1 where
    ``delta`` is not finite (nothing updated), 2 where the new state is not; ``two`` = 2.0 (:func:`_release_outlet`)."""
    n = P.size
    m = n - 2
    for r in range(m + 1):
        if not math.isfinite(delta[r]):
            return P, H0, H, math.inf, 0.0, 1
    dH0 = delta[m]
    big = 0.0
    for r in range(m):
        v = abs(delta[r])
        if v > big:
            big = v
    lam = 1.0
    if big > 0:
        q = max_step / big
        lam = q if q < 1.0 else 1.0
    hc = abs(H[i0])
    hc_scale = 1e-12 if 1e-12 > hc else hc
    h_floor = 0.05 * _nan_min(H)
    X2 = 0.5 * X * X
    for _ in range(30):
        P_new = P.copy()
        for r in range(m):
            v = P[r + 1] + lam * delta[r]
            P_new[r + 1] = v if v >= 0.0 else 0.0
        H0_new = H0 + lam * dH0
        H_new = H0_new + X2 + np.dot(K, P_new)
        if _nan_min(H_new) > h_floor:
            break
        lam *= 0.5
    a, b = lam * big / pmax, abs(lam * dH0) / hc_scale
    step = b if b > a else a
    _release_outlet(X, P_new, 3.0, two)
    ok = math.isfinite(H0_new)
    for i in range(n):
        ok = ok and math.isfinite(P_new[i])
    return P_new, H0_new, H_new, step, lam, 0 if ok else 2


@nb.njit(cache=True, nogil=True)
def _nan_min(a):  # pragma: no cover - numba
    """numpy.min of a 1-d array (NaN if any entry is NaN)."""
    out = a[0]
    for v in a:
        if v != v:
            return v
        if v < out:
            out = v
    return out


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
        if lu is None or not chord:
            try:
                lu, s, cav = _newton_matrix(grid, K, A, dA, B, dB, H, g, G, P[inner], Rres)
            except (ValueError, np.linalg.LinAlgError):
                break
        rhs, residual, pmax = _newton_rhs(P, s, Rres, cav, width_in)  # complementarity rows, load balance
        P_new, H0_new, H_new, step, lam, status = _newton_update(X, K, P, H0, H, _lu_solve(lu, rhs), max_step,
                                                                 i0, pmax, 2.0)
        if status == 1:
            break
        P, H0, H = P_new, H0_new, H_new
        if status == 2:
            break
        if step < tol and lam == 1.0:
            if chord and _ACTIVE_CHECK and _wetter(grid, coeffs, P, H, s, cav, tol):
                lu = None  # the kept active set holds a node that the converged state pressurises: a new matrix
                continue
            return NewtonOutcome(P, H0, H, it, max(residual, step), True, (lu, s, cav))
    return NewtonOutcome(P, H0, H, it, residual if math.isfinite(residual) else math.inf, False, None)


#: chord solves check their kept active set at convergence (:func:`_wetter`)
_ACTIVE_CHECK = True


def _wetter(grid, coeffs, P, H, s, cav, tol: float) -> bool:
    """Whether the state (P, H) that chord steps with the kept active set ``cav`` (and row scales ``s``) converged to
    has a cavitated node whose Reynolds defect asks for pressure: s_i R_i > 10 tol max P on a node of ``cav`` (the
    complementarity condition min(P_i, -s_i R_i) = 0 violated). Chord steps cannot move the cavitation front, so a
    front kept from an earlier state (a warm start's, or the last settled thermal iteration's) would otherwise stay
    where it was (upstream of the solution's front: a shorter pressurised film)."""
    Rres = _reynolds_residual(grid, coeffs, P, H)[3]
    pmax = max(float(np.max(P)), 1e-12)
    return bool(np.any(cav & (s * Rres > 10.0 * tol * pmax)))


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
    The matrix is filled in Fortran order and factorised in place by LAPACK's dgetrf (what
    ``scipy.linalg.lu_factor`` calls, without its copy into Fortran order). Raises ValueError or LinAlgError when
    the matrix cannot be factorised."""
    m = Pin.size
    Jt = np.empty((m + 1, m + 1))
    s, cav = _fill_jacobian(Jt, elastic_transposed(grid), H, A, dA, B, dB, g, G, grid.w0, grid.w1, grid.w2,
                            grid.width[1:-1], Pin, Rres)
    lu, piv, info = lapack.dgetrf(Jt.T, overwrite_a=True)
    if info < 0:  # pragma: no cover - dgetrf reports only illegal arguments
        raise ValueError(f"illegal value in {-info}th argument of internal getrf")
    if info > 0:  # as scipy.linalg.lu_factor: a singular matrix is reported, and its solves give inf / nan
        warnings.warn(f"Diagonal number {info} is exactly zero. Singular matrix.", sla.LinAlgWarning, stacklevel=2)
    return (lu, piv), s, cav


def isothermal_coeffs(ph: float, lam: float, T0: float, lub):
    """Return ``coeffs(P)`` of the isothermal Newtonian Reynolds equation (A = rho/(eta lambda), B = rho): the
    arithmetic of :func:`tehl_solver.rheology.roelands` and :func:`tehl_solver.rheology.dowson_higginson` at T0,
    node by node in one compiled pass."""
    thermal = float(roelands_temperature_factor(T0, lub))
    c_term = float(lub.thermal_expansion * (np.asarray(T0) - lub.reference_temperature))
    args = (float(ph), float(lam), float(lub.viscosity), float(lub.roelands_a), float(lub.roelands_z), thermal, c_term)

    def coeffs(P):
        return _isothermal_coefficients(np.ascontiguousarray(P, dtype=float), *args)

    return coeffs


@nb.njit(cache=True, nogil=True)
def _isothermal_coefficients(P, ph, lam, eta0, a, z, thermal, c_term):  # pragma: no cover - numba
    """``(A, dA, B, dB)`` of :func:`isothermal_coeffs` (Roelands and Dowson-Higginson, seed Eqs. 9 and 10)."""
    n = P.size
    A = np.empty(n)
    dA = np.empty(n)
    B = np.empty(n)
    dB = np.empty(n)
    for i in range(n):
        p = ph * P[i]
        if not (p >= 0.0 or p != p):
            p = 0.0
        base = 1.0 + p / ROELANDS_P_R
        pz = base**z
        eta = eta0 * math.exp(a * (pz * thermal - 1.0))
        dln = a * z * pz / base / ROELANDS_P_R * thermal
        q = 1.0 + DH_B * p
        rho = 1.0 + DH_A * p / q - c_term
        drho = DH_A / (q * q)
        Ai = rho / (eta / eta0 * lam)
        A[i] = Ai
        dA[i] = Ai * (drho / rho - dln) * ph
        B[i] = rho
        dB[i] = drho * ph
    return A, dA, B, dB
