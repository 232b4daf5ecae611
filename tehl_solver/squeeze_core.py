"""Transient Reynolds equation of a line contact with the squeeze term: residual, Jacobian and Newton solves.

The isothermal Reynolds equation with the squeeze term (the transient form of seed Eq. 5; Dowson & Higginson,
*Elasto-Hydrodynamic Lubrication*, 1977, ch. 5; Venner & Lubrecht, *Multilevel Methods in Lubrication*,
Elsevier, 2000, ch. 7 for the transient line contact),

    d/dx (rho h^3 / (12 eta) dp/dx) = u_e d(rho h)/dx + d(rho h)/dt,

is written with X = x/b, P = p/p_h, H = h R/b^2, rho = rho0 rho_bar, eta = eta0 eta_bar and a time unit t_ref:

    d/dX (eps dP/dX) - kappa d(rho_bar H)/dX - d(rho_bar H)/dtau = 0,
    eps = rho_bar H^3 / (eta_bar lam),  lam = 12 eta0 R^2 / (b^2 p_h t_ref),  kappa = u_e t_ref / b.

For a rolling contact t_ref = b/u_e (kappa = 1, lam = 12 u_e eta0 R^2 / (b^3 p_h), the steady solver's lambda);
for a pure squeeze film (u_e = 0) kappa = 0. The film is H = H0 + X^2/2 + K P (seed Eqs. 7 and 8, with the
exact influence matrix of :mod:`tehl_solver.influence`; K = 0 for rigid solids). The time derivative is
discretised at the nodes as Q' = a_t Q(P, H0) + s, Q = rho_bar H, which covers the steady problem (a_t = 0,
s = 0), a given squeeze source (a_t = 0, s given) and implicit BDF1/BDF2 time steps (a_t = 1/dtau or
3/(2 dtau), s from the previous levels).

Finite volumes: the cell residual at interior node i is

    F_i = eps_{i+1/2} (P_{i+1} - P_i)/d_i - eps_{i-1/2} (P_i - P_{i-1})/d_{i-1}
          - kappa (w0 C_i + w1 C_{i-1} + w2 C_{i-2}) - width_i Q'_i,

C = rho_bar H with the second-order upwind face values of :mod:`tehl_solver.grid`. Cavitation (p >= 0 with the
Reynolds exit condition, seed Eq. 6) is the complementarity problem min(P_i, -s_i F_i) = 0, s_i = 1/|dF_i/dP_i|,
solved by a semismooth (active-set) Newton method (Houpert & Hamrock, J. Tribol. 108 (1986) 411-420, for the
full-system Newton of EHL line contacts).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .rheology import dowson_higginson, roelands

try:  # dense LU of ~240 unknowns is several times faster on one BLAS thread than on competing ones
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
    threadpool_limits = None


def one_blas_thread(func):
    """Run ``func`` with one BLAS thread (the dense solves of a few hundred unknowns are then fastest)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        if threadpool_limits is None:  # pragma: no cover
            return func(*args, **kwargs)
        with threadpool_limits(limits=1, user_api="blas"):
            return func(*args, **kwargs)

    return wrapper


@dataclass(frozen=True, eq=False)
class Mesh:
    """Nodes, cells and elastic matrix of a dimensionless line-contact grid (the fields of ``grid.Grid``)."""

    X: np.ndarray
    faces: np.ndarray
    width: np.ndarray
    spacing: np.ndarray
    K: np.ndarray
    w0: np.ndarray
    w1: np.ndarray
    w2: np.ndarray

    @property
    def n(self) -> int:
        return self.X.size


def mesh_from_nodes(X: np.ndarray, K: np.ndarray | None = None) -> Mesh:
    """Cells and second-order upwind weights (as in :func:`tehl_solver.grid.build_grid`) of nodes ``X`` [-];
    ``K`` the elastic matrix (None: rigid solids, K = 0)."""
    X = np.asarray(X, dtype=float)
    faces = np.concatenate(([X[0]], 0.5 * (X[1:] + X[:-1]), [X[-1]]))
    spacing = np.diff(X)
    r = (faces[2:-1] - X[1:-1]) / spacing[:-1]
    r_prev = np.concatenate(([0.0], r[:-1]))
    K = np.zeros((X.size, X.size)) if K is None else K
    return Mesh(X, faces, np.diff(faces), spacing, K, 1.0 + r, -(1.0 + r + r_prev), r_prev.copy())


def isoviscous_props(P: np.ndarray):
    """Constant viscosity and density: (A, dA/dP, rho_bar, d rho_bar/dP) = (1, 0, 1, 0)."""
    one = np.ones_like(P)
    return one, 0.0 * one, one, 0.0 * one


def isothermal_props(p_h: float, T0: float, lub):
    """``props(P) -> (A, dA/dP, rho_bar, d rho_bar/dP)`` with A = rho_bar/eta_bar of Roelands' viscosity
    (seed Eq. 9) and the Dowson-Higginson density (seed Eq. 10) at the inlet temperature ``T0`` [K]."""

    def props(P):
        p = p_h * np.maximum(P, 0.0)
        eta, dln_eta = roelands(p, T0, lub)
        rho, drho = dowson_higginson(p, T0, lub)
        A = rho * lub.viscosity / eta
        return A, A * (drho / rho - dln_eta) * p_h, rho, drho * p_h

    return props


@dataclass
class Linearisation:
    """Residual and Jacobian blocks at one state (internal).

    ``F`` (m,) cell residuals of the interior nodes; ``J`` (m, m) dF/dP of the interior pressures;
    ``J_h0`` (m,) dF/dH0; ``dQ`` (m, m) dQ/dP and ``dQ_h0`` (m,) dQ/dH0 of Q = rho_bar H at the interior nodes;
    ``H`` (n,) film; ``cav`` (m,) cavitated nodes (active set).
    """

    F: np.ndarray
    J: np.ndarray
    J_h0: np.ndarray
    dQ: np.ndarray
    dQ_h0: np.ndarray
    H: np.ndarray
    Q: np.ndarray
    cav: np.ndarray


def linearise(mesh, props, P, H0, lam, kappa, a_t=0.0, s=None) -> Linearisation:
    """Residual, Jacobian and the active set of the transient Reynolds equation at (P, H0) (module docstring)."""
    X, K = mesh.X, mesh.K
    n = X.size
    m = n - 2
    sp, width = mesh.spacing, mesh.width[1:-1]
    H = H0 + 0.5 * X * X + K @ P
    A, dA, rho, drho = props(P)
    eps = H**3 * A / lam
    e_loc, e_h = H**3 * dA / lam, 3.0 * H * H * A / lam
    C = rho * H
    G = np.diff(P) / sp
    eps_f = 0.5 * (eps[1:] + eps[:-1])
    flux = eps_f * G
    Cm2 = np.concatenate(([0.0], C[:-3]))
    src = np.zeros(m) if s is None else s
    Q = C[1:-1]
    F = flux[1:] - flux[:-1] - kappa * (mesh.w0 * C[1:-1] + mesh.w1 * C[:-2] + mesh.w2 * Cm2) - width * (a_t * Q + src)
    # dF_i / d(node value) for the nodes i+1, i, i-1, i-2 (the film H and the local pressure P)
    d_eps = (0.5 * G[1:], 0.5 * (G[1:] - G[:-1]), -0.5 * G[:-1], 0.0)
    d_C = (0.0, -kappa * mesh.w0 - width * a_t, -kappa * mesh.w1, -kappa * mesh.w2)
    idx = np.arange(1, n - 1)
    J_full = np.zeros((m, n))
    J_h0 = np.zeros(m)
    for off, de, dc in zip((1, 0, -1, -2), d_eps, d_C, strict=True):
        k = idx + off
        ok = k >= 0
        kk = np.where(ok, k, 0)
        cH = (de * e_h[kk] + dc * rho[kk]) * ok
        cL = (de * e_loc[kk] + dc * H[kk] * drho[kk]) * ok
        J_full += cH[:, None] * K[kk]
        J_full[np.arange(m)[ok], kk[ok]] += cL[ok]
        J_h0 += cH
    r = np.arange(m)
    J_full[r, idx + 1] += eps_f[1:] / sp[1:]
    J_full[r, idx] -= eps_f[1:] / sp[1:] + eps_f[:-1] / sp[:-1]
    J_full[r, idx - 1] += eps_f[:-1] / sp[:-1]
    J = J_full[:, 1:-1]
    dQ = rho[1:-1, None] * K[1:-1, 1:-1]
    dQ[r, r] += H[1:-1] * drho[1:-1]
    s_row = 1.0 / np.maximum(np.abs(np.diag(J)), 1e-300)
    cav = P[1:-1] <= -s_row * F
    return Linearisation(F, J, J_h0, dQ, rho[1:-1], H, Q, cav)


@dataclass
class NewtonResult:
    """Outcome of :func:`newton` (internal)."""

    P: np.ndarray
    H0: float
    lin: Linearisation
    iterations: int
    residual: float
    converged: bool


def _reduced(lin: Linearisation):
    """Active-set Newton matrix (m, m) and right-hand side: Reynolds rows where pressurised, P_i = 0 rows where
    cavitated."""
    J = lin.J.copy()
    ci = np.flatnonzero(lin.cav)
    J[ci, :] = 0.0
    J[ci, ci] = 1.0
    return J, ci


def newton(mesh, props, P, H0, lam, kappa, *, a_t=0.0, s=None, load=None, tol=1e-9, max_iter=80,
           max_step=0.5) -> NewtonResult:
    """Semismooth Newton solve for the interior pressures (and H0 when ``load`` is given).

    Parameters
    ----------
    mesh : Mesh or grid.Grid
        Dimensionless grid.
    props : callable
        ``props(P) -> (A, dA/dP, rho_bar, d rho_bar/dP)``.
    P : ndarray of shape (n,)
        Initial pressure [-]; H0 : float initial (or prescribed) rigid approach [-].
    lam, kappa : float
        Poiseuille and Couette groups (module docstring).
    a_t, s : float, ndarray of shape (n - 2,)
        Time-derivative form Q' = a_t Q + s.
    load : float or None
        None: H0 is fixed; else the load balance sum(width P) = ``load`` (pi/2 in Hertz units, seed Eq. 11)
        fixes H0.
    tol : float
        Tolerance on the step (relative to max P and to the central film) and on the scaled residual [-].
    """
    X = mesh.X
    n = X.size
    m = n - 2
    P = np.array(P, dtype=float)
    P[0] = P[-1] = 0.0
    width = mesh.width[1:-1]
    i0 = int(np.argmin(np.abs(X)))
    residual, lin = math.inf, None
    for it in range(1, max_iter + 1):
        lin = linearise(mesh, props, P, H0, lam, kappa, a_t, s)
        J, ci = _reduced(lin)
        scale = 1.0 / np.maximum(np.abs(np.diag(lin.J)), 1e-300)
        Pin = P[1:-1]
        rhs = -lin.F.copy()
        rhs[ci] = -Pin[ci]
        pmax = max(float(Pin.max()), 1e-30)
        res_rows = np.where(lin.cav, Pin, scale * lin.F)
        residual = float(np.max(np.abs(res_rows))) / pmax
        if load is None:
            M, b = J, rhs
        else:
            load_err = float(width @ Pin) - load
            residual = max(residual, abs(load_err) / load)
            Jh = lin.J_h0.copy()
            Jh[ci] = 0.0
            M = np.block([[J, Jh[:, None]], [width[None, :], np.zeros((1, 1))]])
            b = np.concatenate((rhs, [-load_err]))
        try:
            delta = _equilibrated_solve(M, b)
        except (ValueError, np.linalg.LinAlgError):
            break
        if not np.all(np.isfinite(delta)):
            break
        dP, dH0 = delta[:m], (float(delta[m]) if load is not None else 0.0)
        big = float(np.max(np.abs(dP)))
        lam_s = min(1.0, max_step / big) if big > 0 else 1.0
        h_old = lin.H
        for _ in range(30):  # keep the film positive
            P_new = P.copy()
            P_new[1:-1] = np.maximum(Pin + lam_s * dP, 0.0)
            H0_new = H0 + lam_s * dH0
            H_new = H0_new + 0.5 * X * X + mesh.K @ P_new
            if H_new.min() > 0.05 * h_old.min():
                break
            lam_s *= 0.5
        step = max(lam_s * big / pmax, abs(lam_s * dH0) / max(abs(float(h_old[i0])), 1e-30))
        P, H0 = P_new, H0_new
        if step < tol and lam_s == 1.0 and residual < 1e3 * tol:
            lin = linearise(mesh, props, P, H0, lam, kappa, a_t, s)
            return NewtonResult(P, H0, lin, it, max(step, residual), True)
    return NewtonResult(P, H0, lin, it, residual if math.isfinite(residual) else math.inf, False)


def active_solve(lin: Linearisation, rhs: np.ndarray) -> np.ndarray:
    """Solve J dP = rhs on the pressurised nodes of ``lin`` (dP = 0 on the cavitated ones) [-]."""
    J, ci = _reduced(lin)
    b = np.array(rhs, dtype=float)
    b[ci] = 0.0
    return _equilibrated_solve(J, b)


def _equilibrated_solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``M x = b`` with rows, then columns, scaled to unit largest entry: at light loads the long inlet's cells and
    the load row differ by many decades in scale (the unscaled matrix's rcond fell to 1e-23 there)."""
    r = 1.0 / np.maximum(np.max(np.abs(M), axis=1), 1e-300)
    c = 1.0 / np.maximum(np.max(np.abs(M * r[:, None]), axis=0), 1e-300)
    return c * sla.solve(M * r[:, None] * c[None, :], b * r, check_finite=False)


def rigid_squeeze_closed_form(R: float, h0: float, V: float, eta: float) -> float:
    """Load per unit length [N/m] of the rigid isoviscous squeeze film of a cylinder approaching a plane.

    d/dx (h^3 dp/dx) = -12 eta V with h = h0 + x^2/(2R) and p -> 0 far away gives p = 6 eta V R / h^2 and
    w = 3 sqrt(2) pi eta V R^1.5 / h0^1.5, the integral of 6 eta V R/h^2 over x (the classical squeeze film
    of a cylinder near a plane, e.g. in the squeeze-film chapter of Hamrock, Schmid & Jacobson, *Fundamentals
    of Fluid Film Lubrication*, 2nd ed., Marcel Dekker, 2004; the constant is derived here and checked by
    quadrature in the tests, the textbook page itself could not be consulted).
    """
    return 3.0 * math.sqrt(2.0) * math.pi * eta * V * R**1.5 / h0**1.5


def rigid_squeeze_load(R: float, h0: float, V: float, eta: float, *, nodes: int = 401, extent: float = 20.0):
    """The same squeeze film solved numerically by :func:`newton` (K = 0, isoviscous, no
    entrainment) on ``nodes`` nodes over |x| <= ``extent`` sqrt(2 R h0); returns (w [N/m], NewtonResult)."""
    b = math.sqrt(2.0 * R * h0)
    p_ref = 6.0 * eta * V * R / h0**2
    t_ref = 12.0 * eta * R**2 / (b**2 * p_ref)  # lam = 1
    u = np.linspace(-1.0, 1.0, nodes)
    mesh = mesh_from_nodes(extent * np.sinh(3.0 * u) / math.sinh(3.0))
    Vb = V * R / b**2 * t_ref
    out = newton(mesh, isoviscous_props, np.zeros(nodes), h0 * R / b**2, 1.0, 0.0, s=np.full(nodes - 2, -Vb))
    return p_ref * b * float(mesh.width @ out.P), out
