"""Thermal part of the TEHL solve: flow across the film, generalised Reynolds coefficients, energy equation.

The film is split into ``nz`` layers Z = z/h in [0, 1] (Z = 0 on body 1, Z = 1 on body 2). At each node x:

- shear stress tau(Z) = tau_1 + p' h Z; the wall stress tau_1 makes the shear rate integrate to the sliding
  speed, int_0^h gamma dz = u2 - u1, with gamma = tau/eta (Newtonian) or (tau0/eta) sinh(tau/tau0) (Eyring);
- the velocity u(Z) = u1 + h int_0^Z gamma dZ' and the effective viscosity eta* = tau/gamma per layer give the
  generalised Reynolds equation d/dx(eps_g dp/dx) = d q_c/dx (Yang & Wen 1990, Proc. R. Soc. A 427: 331-348;
  the seed's Eq. 5 with viscosity and density varying across the film) with
  F0 = int dz/eta*, F1 = int z dz/eta*, G(z) = int_0^z dz'/eta*, G1(z) = int_0^z z' dz'/eta*,
  q_c = u1 int rho dz + (u2 - u1) int rho G dz / F0, eps_g = (F1/F0) int rho G dz - int rho G1 dz;
- the energy equation (seed Eq. 12) rho cp (u dT/dx + w dT/dz) = k d2T/dz2 + T (c_th rho0 / rho) u dp/dx
  + tau gamma, written in (x, Z) with the transformed cross-film velocity from continuity, upwinded in x and Z
  by the sign of the velocity, and T = T0 where oil enters the domain: by default in conservation form on
  finite volumes (:mod:`tehl_solver.energy_fv`, energy conserved cell by cell), or in the advective form of the
  earlier solver (``scheme="advective"``), which does not conserve energy in the recirculating inlet;
- the surface temperatures of the two moving solids from the moving heat source (seed Eq. 13, Jaeger):
  T_s(x) = T0 + 1/sqrt(pi rho_s c_s k_s u_s) int q(s) ds / sqrt(x - s), with q the heat flux into the solid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numba as nb
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .energy_fv import FVWalls, fill_energy_band_fv, fv_fluxes
from .energy_linalg import solve_band_with_walls
from .properties import ROELANDS_P_R
from .rheology import DH_A, DH_B, dowson_higginson, roelands, roelands_temperature_factor


@dataclass
class FlowField:
    """Flow across the film at every node (internal)."""

    tau: np.ndarray  # (n, nz) shear stress [Pa]
    gamma: np.ndarray  # (n, nz) shear rate [1/s]
    u: np.ndarray  # (n, nz) velocity [m/s]
    eta_eff: np.ndarray  # (n, nz) effective viscosity [Pa s]


@lru_cache(maxsize=16)
def layer_weights(nz: int) -> tuple[np.ndarray, np.ndarray]:
    """Uniform layer positions Z_k in [0, 1] and trapezoid weights (built once per ``nz``, read-only)."""
    Z = np.linspace(0.0, 1.0, nz)
    wz = np.full(nz, 1.0 / (nz - 1))
    wz[0] = wz[-1] = 0.5 / (nz - 1)
    Z.setflags(write=False)
    wz.setflags(write=False)
    return Z, wz


@lru_cache(maxsize=8)
def _gradient_weights(key: bytes):
    """The weights of :func:`gradient` for the nodes whose float64 bytes are ``key`` (cached: a thermal solve takes
    the gradients of many fields on the same nodes)."""
    dx = np.diff(np.frombuffer(key))
    dx1, dx2 = dx[0:-1], dx[1:]
    weights = (-(dx2) / (dx1 * (dx1 + dx2)), (dx2 - dx1) / (dx1 * dx2), dx1 / (dx2 * (dx1 + dx2)))
    for w in weights:
        w.setflags(write=False)
    return weights, float(dx[0]), float(dx[-1]), bool((dx == dx[0]).all())


def gradient(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``numpy.gradient(f, x, axis=0)`` on non-uniform nodes ``x`` (second-order differences inside, first-order at
    the ends): the same arithmetic, element by element the same result, with the weights of ``x`` computed once
    (numpy sets them up anew on every call, which costs several times the arithmetic on a few hundred nodes)."""
    (a, b, c), dx_0, dx_n, uniform = _gradient_weights(np.ascontiguousarray(x, dtype=float).tobytes())
    if uniform:
        return np.gradient(f, x, axis=0)
    if f.ndim == 2:
        a, b, c = a[:, None], b[:, None], c[:, None]
    out = np.empty_like(f, dtype=float)
    out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    out[0] = (f[1] - f[0]) / dx_0
    out[-1] = (f[-1] - f[-2]) / dx_n
    return out


def _cumtrapz(f: np.ndarray, dZ: float) -> np.ndarray:
    """Cumulative trapezoid along axis 1 (starting at 0)."""
    out = np.zeros_like(f)
    out[:, 1:] = np.cumsum(0.5 * (f[:, 1:] + f[:, :-1]), axis=1) * dZ
    return out


def wall_stress(dpdx, h, eta, u_slide: float, tau0: float, rheology: str, Z, wz):
    """Wall shear stress tau_1 [Pa] at z = 0 so that the shear rate integrates to the sliding speed.

    Parameters
    ----------
    dpdx : ndarray of shape (n,)
        Pressure gradient [Pa/m].
    h : ndarray of shape (n,)
        Film thickness [m].
    eta : ndarray of shape (n, nz)
        Low-shear viscosity in each layer [Pa s].
    u_slide : float
        Sliding speed u2 - u1 [m/s].
    """
    dpdx = np.ascontiguousarray(dpdx, dtype=float)
    h = np.ascontiguousarray(h, dtype=float)
    eta = np.ascontiguousarray(eta, dtype=float)
    Z = np.ascontiguousarray(Z, dtype=float)
    wz = np.ascontiguousarray(wz, dtype=float)
    return _wall_stress(dpdx, h, eta, float(u_slide), float(tau0), rheology == "newtonian", Z, wz)


@nb.njit(cache=True, nogil=True)
def _wall_stress(dpdx, h, eta, u_slide, tau0, newtonian, Z, wz):  # pragma: no cover - numba
    """Node by node: the Newtonian wall stress, or the Eyring one by a safeguarded Newton iteration on
    y(t) = asinh(G(t)/scale) = asinh(u_slide/scale), G(t) = h sum_k wz_k (tau0/eta_k) sinh((t + p' h Z_k)/tau0)
    increasing in t (nearly linear in t even where sinh overflows a plain Newton), bracketed and bisected when a
    step leaves the bracket; the first guess is the exact Eyring wall stress of a film with the harmonic-mean
    viscosity and no p' term."""
    n, nz = eta.shape
    out = np.empty(n)
    phz = np.empty(nz)  # per node: p' h Z_k, wz_k / eta_k and tau0 wz_k / eta_k (the same values every Newton step)
    inv_k = np.empty(nz)
    tinv_k = np.empty(nz)
    for i in range(n):
        hi_ = h[i]
        f0 = 0.0
        f1 = 0.0
        emax = 0.0
        for k in range(nz):
            inv = 1.0 / eta[i, k]
            f0 += wz[k] * inv
            f1 += wz[k] * inv * Z[k]
            emax = max(emax, eta[i, k])
        tau_n = (u_slide - dpdx[i] * hi_ * hi_ * f1) / (hi_ * f0)
        if newtonian:
            out[i] = tau_n
            continue
        ph = dpdx[i] * hi_
        bound = abs(ph) + tau0 * math.asinh(abs(u_slide) * emax / (tau0 * hi_)) + 1.0
        lo, hi = -bound, bound
        scale = hi_ * tau0 * f0
        target = math.asinh(u_slide / scale)
        t = min(max(tau0 * target - 0.5 * ph, lo), hi)
        for k in range(nz):
            phz[k] = ph * Z[k]
            inv_k[k] = wz[k] / eta[i, k]
            tinv_k[k] = tau0 * inv_k[k]
        for _ in range(60):
            G = 0.0
            dG = 0.0
            for k in range(nz):
                arg = min(max((t + phz[k]) / tau0, -700.0), 700.0)
                G += tinv_k[k] * math.sinh(arg)
                dG += inv_k[k] * math.cosh(arg)
            G *= hi_
            dG *= hi_
            q = G / scale
            y = math.asinh(q)
            if y < target:
                lo = t
            if y > target:
                hi = t
            t_new = t - (y - target) * math.sqrt(1.0 + q * q) * scale / dG
            if t_new < lo or t_new > hi:
                t_new = 0.5 * (lo + hi)
            done = abs(t_new - t) / (abs(t) + tau0) < 1e-9
            t = t_new
            if done:
                break
        out[i] = t
    return out


def flow_field(dpdx, h, eta, u1: float, u2: float, tau0: float, rheology: str, Z, wz) -> FlowField:
    """Shear stress, shear rate, velocity and effective viscosity across the film at every node (one compiled pass:
    :func:`wall_stress`, then the layers)."""
    tau, gamma, u, eta_eff = _flow_layers(
        np.ascontiguousarray(dpdx, dtype=float), np.ascontiguousarray(h, dtype=float),
        np.ascontiguousarray(eta, dtype=float), float(u1), float(u2 - u1), float(tau0), rheology == "newtonian",
        np.ascontiguousarray(Z, dtype=float), np.ascontiguousarray(wz, dtype=float))
    return FlowField(tau=tau, gamma=gamma, u=u, eta_eff=eta_eff)


@nb.njit(cache=True, nogil=True)
def _flow_layers(dpdx, h, eta, u1, u_slide, tau0, newtonian, Z, wz):  # pragma: no cover - numba
    """:func:`flow_field`'s arrays: the wall stress tau_1 (:func:`_wall_stress`), tau = tau_1 + p' h Z, the shear rate
    tau/eta (Newtonian) or (tau0/eta) sinh(tau/tau0) (Eyring, the argument clipped to +-700), eta* = tau/gamma
    (eta where |tau/tau0| < 1e-8) and u = u1 + h int_0^Z gamma dZ' (cumulative trapezoid rule)."""
    tau1 = _wall_stress(dpdx, h, eta, u_slide, tau0, newtonian, Z, wz)
    n, nz = eta.shape
    tau = np.empty((n, nz))
    gamma = np.empty((n, nz))
    u = np.empty((n, nz))
    eta_eff = np.empty((n, nz))
    dZ = Z[1] - Z[0]
    for i in range(n):
        ph = dpdx[i] * h[i]
        for k in range(nz):
            t = tau1[i] + ph * Z[k]
            e = eta[i, k]
            tau[i, k] = t
            if newtonian:
                gamma[i, k] = t / e
                eta_eff[i, k] = e
                continue
            arg = t / tau0
            if arg < -700.0:
                arg = -700.0
            elif arg > 700.0:
                arg = 700.0
            g = (tau0 / e) * math.sinh(arg)
            gamma[i, k] = g
            eta_eff[i, k] = e if abs(arg) < 1e-8 else t / g
        u[i, 0] = u1 + h[i] * 0.0
        acc = 0.0
        for k in range(1, nz):
            acc += 0.5 * (gamma[i, k] + gamma[i, k - 1])
            u[i, k] = u1 + h[i] * (acc * dZ)
    return tau, gamma, u, eta_eff


def reynolds_coefficients(rho, eta_eff, u1: float, u2: float, Z, wz):
    """Generalised Reynolds coefficients per unit film: eps_g / h^3 [m s/kg * kg/m^3] and q_c / h [kg/(m^2 s)].

    Returns ``(e, c)`` with eps_g = h^3 e and q_c = h c, from the layer viscosities and densities.
    """
    dZ = Z[1] - Z[0]
    inv = 1.0 / eta_eff
    F0 = inv @ wz
    F1 = (inv * Z) @ wz
    G = _cumtrapz(inv, dZ)
    G1 = _cumtrapz(inv * Z, dZ)
    rG = (rho * G) @ wz
    rG1 = (rho * G1) @ wz
    r0 = rho @ wz
    c = u1 * r0 + (u2 - u1) * rG / F0
    e = (F1 / F0) * rG - rG1
    return e, c


@dataclass
class EnergyParameters:
    """Constant data of the energy solve (internal)."""

    T0: float
    k_oil: float
    cp: float
    rho0: float
    c_th: float
    jaeger1: float  # sqrt(b) / sqrt(pi rho1 c1 k1 u1) [K m^2/W]
    jaeger2: float


def solve_energy(
    x, M, h, dpdx, rho, flow: FlowField, prm: EnergyParameters, Z, T_prev, *, sweeps: int = 6,
    exact_walls: bool = False, M_upstream=None, walls: str = "krylov", scheme: str = "conservative",
    rtol: float = 1e-8,
):
    """Solve the energy equation (seed Eq. 12) with moving-heat-source walls (seed Eq. 13).

    Parameters
    ----------
    x : ndarray of shape (n,)
        Node positions [m].
    M : ndarray of shape (n, n)
        Moving-heat-source matrix in X units (times sqrt(b) inside ``prm.jaeger*``).
    h, dpdx : ndarray of shape (n,)
        Film [m] and pressure gradient [Pa/m].
    rho : ndarray of shape (n, nz)
        Density [kg/m^3].
    flow : FlowField
        Velocities, stresses and shear rates.
    prm : EnergyParameters
    Z : ndarray of shape (nz,)
    T_prev : ndarray of shape (n, nz)
        Previous temperatures [K] (start of the sweeps over the lagged upstream wall fluxes).
    sweeps : int
        Sweeps over the lagged upstream part of the heat-source integrals (default path).
    exact_walls : bool
        Couple the walls exactly by dense lower-triangular blocks in a sparse LU (the reference; ~10x slower);
        same as ``walls="sparse"``.
    M_upstream : ndarray of shape (n, n), optional
        Strictly lower part of ``M`` (cached per grid).
    walls : {"krylov", "swept", "sparse"}
        Upstream part of the wall heat-source integrals: exact by GMRES over the banded LU ("krylov", default),
        lagged and swept ``sweeps`` times ("swept", the outer thermal iteration carries on converging it) or
        exact in a sparse LU ("sparse").
    scheme : {"conservative", "advective"}
        Convection terms: conservative finite volumes (:mod:`tehl_solver.energy_fv`, default; energy balance
        exact over the cells) or the advective (non-conservative) upwind differences of the earlier solver.
    rtol : float
        Relative residual of the GMRES of the wall coupling (``walls="krylov"``) [-]; looser values serve the
        early, inexact iterations of the thermal loop.

    Returns
    -------
    T : ndarray of shape (n, nz)
        Temperatures [K], layer 0 on body 1 and layer nz-1 on body 2.
    """
    dZ = Z[1] - Z[0]
    if walls not in ("krylov", "swept", "sparse"):
        raise ValueError(f"walls must be one of ['krylov', 'swept', 'sparse'], {walls!r} was given")
    if scheme not in ("conservative", "advective"):
        raise ValueError(f"scheme must be one of ['conservative', 'advective'], {scheme!r} was given")
    exact_walls = exact_walls or walls == "sparse"
    if scheme == "conservative":
        if exact_walls:
            raise ValueError("walls='sparse' needs scheme='advective' (the reference assembly is advective)")
        return _solve_energy_banded(
            x, M, h, dpdx, rho, None, flow, prm, Z, T_prev, sweeps, M_upstream, walls_krylov=walls == "krylov",
            rtol=rtol,
        )
    # transformed cross-film mass flux from continuity: d(h rho u)/dx + d(rho W)/dZ = 0
    mflux = h[:, None] * rho * flow.u
    dm = gradient(mflux, x)
    rhoW = -_cumtrapz(dm, dZ)
    rhoW -= Z[None, :] * rhoW[:, -1:]  # close the balance at Z = 1 (discretisation error)
    if not exact_walls:
        return _solve_energy_banded(
            x, M, h, dpdx, rho, rhoW, flow, prm, Z, T_prev, sweeps, M_upstream, walls_krylov=walls == "krylov",
            rtol=rtol,
        )

    return _solve_energy_sparse(x, M, h, dpdx, rho, rhoW, flow, prm, Z)


def _solve_energy_sparse(x, M, h, dpdx, rho, rhoW, flow, prm, Z):
    """The reference path of :func:`solve_energy` (``walls="sparse"``): the advective rows and the walls with the
    dense lower-triangular blocks of their upstream heat-source integrals in one sparse LU (SuperLU)."""
    n, nz = rho.shape
    N = n * nz
    rows, cols, vals, rhs = _sparse_interior_rows(x, h, dpdx, rho, rhoW, flow, prm, Z)
    _sparse_wall_rows(rows, cols, vals, rhs, M, h, prm, n, nz, float(Z[1] - Z[0]))
    r_all, c_all, v_all = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    A = sp.csc_matrix((v_all, (r_all, c_all)), shape=(N, N))
    return spla.splu(A).solve(rhs).reshape(n, nz)


def _sparse_interior_rows(x, h, dpdx, rho, rhoW, flow, prm, Z):
    """COO rows, columns and values of the advective interior rows (upwind convection in x and Z, conduction
    across the film, compression and shear heating; T0 where oil flows in), and the right-hand side."""
    n, nz = rho.shape
    N = n * nz
    dZ = Z[1] - Z[0]
    u = flow.u

    def ix(i, k):
        return i * nz + k

    rows, cols, vals = [], [], []
    rhs = np.zeros(N)
    ii, kk = np.meshgrid(np.arange(n), np.arange(1, nz - 1), indexing="ij")
    ii = ii.ravel()
    kk = kk.ravel()
    me = ix(ii, kk)
    ucell = u[ii, kk]
    conv_x = prm.cp * rho[ii, kk] * ucell
    # upwind in x; the first node takes T0 where oil flows in and the last one its upstream neighbour
    fwd = ucell >= 0.0
    dx_b = np.where(ii > 0, x[np.maximum(ii, 1)] - x[np.maximum(ii - 1, 0)], 1.0)
    dx_f = np.where(ii < n - 1, x[np.minimum(ii + 1, n - 1)] - x[np.minimum(ii, n - 2)], 1.0)
    diag = np.zeros(ii.size)
    # x convection
    up_b = fwd & (ii > 0)
    up_f = (~fwd) & (ii < n - 1)
    inflow = fwd & (ii == 0)
    a_b = np.where(up_b, conv_x / dx_b, 0.0)
    a_f = np.where(up_f, -conv_x / dx_f, 0.0)
    diag += a_b + a_f
    rows += [me[up_b], me[up_f]]
    cols += [ix(ii[up_b] - 1, kk[up_b]), ix(ii[up_f] + 1, kk[up_f])]
    vals += [-a_b[up_b], -a_f[up_f]]
    # Z convection
    wv = prm.cp * rhoW[ii, kk] / (h[ii] * dZ)
    pos = wv >= 0.0
    diag += np.abs(wv)
    rows += [me[pos], me[~pos]]
    cols += [ix(ii[pos], kk[pos] - 1), ix(ii[~pos], kk[~pos] + 1)]
    vals += [-wv[pos], wv[~pos]]
    # conduction across the film
    cond = prm.k_oil / (h[ii] * dZ) ** 2
    diag += 2.0 * cond
    rows += [me, me]
    cols += [ix(ii, kk - 1), ix(ii, kk + 1)]
    vals += [-cond, -cond]
    # compression heating (linear in T) and shear heating
    comp = prm.c_th * prm.rho0 / rho[ii, kk] * ucell * dpdx[ii]
    diag -= comp
    rhs[me] = np.abs(flow.tau[ii, kk] * flow.gamma[ii, kk])
    # inflow nodes take the inlet temperature: zero their couplings, unit diagonal
    act = (~inflow).astype(float)
    for j in range(len(vals)):
        vals[j] = vals[j] * act[np.searchsorted(me, rows[j])]
    diag = np.where(inflow, 1.0, diag)
    rhs[me[inflow]] = prm.T0
    rows.append(me)
    cols.append(me)
    vals.append(diag)

    return rows, cols, vals, rhs


def _sparse_wall_rows(rows, cols, vals, rhs, M, h, prm, n: int, nz: int, dZ: float):
    """Append the wall rows (seed Eq. 13) to the COO lists and set their right-hand side, in place."""
    i_all = np.arange(n)

    def ix(i, k):
        return i * nz + k

    # walls (seed Eq. 13): T_w,i - c sum_{j<=i} M_ij q_j(T) = T0, with the heat flux into the solid
    # q = k (-3 T_w + 4 T_1 - T_2) / (2 dZ h), the upstream part as dense lower-triangular blocks (reference)
    coef = prm.k_oil / (2.0 * dZ * h)
    for wall, jae in ((0, prm.jaeger1), (nz - 1, prm.jaeger2)):
        sgn = 1 if wall == 0 else -1  # towards the oil: +Z for body 1, -Z for body 2
        k1, k2 = wall + sgn, wall + 2 * sgn
        il, jl = _tril(n)
        g = jae * M[il, jl] * coef[jl]
        rw = ix(il, wall)
        rows += [rw, rw, rw, ix(i_all, wall)]
        cols += [ix(jl, wall), ix(jl, k1), ix(jl, k2), ix(i_all, wall)]
        vals += [3.0 * g, -4.0 * g, g, np.ones(n)]
        rhs[ix(i_all, wall)] = prm.T0


@nb.njit(cache=True, nogil=True)
def _fill_energy_band(ab_t, rhs, scale, x, h, u, rho, rhoW, dpdx, tau, gamma, Mdiag, cp, k_oil, c_th, rho0, jae1,
                      jae2, T0, dZ):  # pragma: no cover - numba
    """Advective energy rows, equilibrated (each row divided by its |diagonal|, the factor kept in ``scale``) in
    transposed LAPACK band storage ``ab_t[c, kl + ku + r - c] = A[r, c] / |A[r, r]|`` (kl = ku = nz), and their
    right-hand side, unscaled (walls: set later by the sweeps); the same rows as the sparse assembly of
    :func:`solve_energy`."""
    n, nz = rho.shape
    off = 2 * nz  # kl + ku
    for i in range(n):
        hd = h[i] * dZ
        cond = k_oil / hd**2
        for k in range(1, nz - 1):
            r = i * nz + k
            uc = u[i, k]
            conv = cp * rho[i, k] * uc
            fwd = uc >= 0.0
            a_b = conv / (x[i] - x[i - 1]) if (fwd and i > 0) else 0.0
            a_f = -conv / (x[i + 1] - x[i]) if ((not fwd) and i < n - 1) else 0.0
            wv = cp * rhoW[i, k] / hd
            comp = c_th * rho0 / rho[i, k] * uc * dpdx[i]
            diag = a_b + a_f + abs(wv) + 2.0 * cond - comp
            inflow = fwd and i == 0
            if inflow:  # oil enters at T0: unit row
                scale[r] = 1.0
                ab_t[r, off] = 1.0
                rhs[r] = T0
                continue
            sc = 1.0 / abs(diag)
            scale[r] = sc
            ab_t[r, off] = diag * sc
            rhs[r] = abs(tau[i, k] * gamma[i, k])
            if i > 0:  # (i - 1, k): r - c = nz
                ab_t[r - nz, off + nz] = -a_b * sc
            if i < n - 1:  # (i + 1, k): r - c = -nz
                ab_t[r + nz, off - nz] = -a_f * sc
            ab_t[r - 1, off + 1] = ((-(wv if wv >= 0.0 else 0.0)) - cond) * sc  # (i, k - 1)
            ab_t[r + 1, off - 1] = ((0.0 if wv >= 0.0 else wv) - cond) * sc  # (i, k + 1)
        # walls (seed Eq. 13), local part of the heat-source integral: T_w + c M_ii (3 T_w - 4 T_1 + T_2)
        coef = k_oil / (2.0 * dZ * h[i])
        for wall in range(2):
            g = (jae1 if wall == 0 else jae2) * Mdiag[i] * coef
            r = i * nz if wall == 0 else i * nz + nz - 1
            step = 1 if wall == 0 else -1  # towards the oil
            diag = 1.0 + 3.0 * g
            sc = 1.0 / abs(diag)
            scale[r] = sc
            ab_t[r, off] = diag * sc
            ab_t[r + step, off - step] = -4.0 * g * sc
            ab_t[r + 2 * step, off - 2 * step] = g * sc


def _solve_energy_banded(x, M, h, dpdx, rho, rhoW, flow, prm, Z, T_prev, sweeps, M_upstream, walls_krylov=True,
                         rtol=1e-8):
    """Default path of :func:`solve_energy`: the finite-difference (advective, ``rhoW`` given) or finite-volume
    (conservative, ``rhoW`` None) rows written straight into LAPACK band storage (neighbours in x are nz unknowns
    apart) by one compiled pass; the upstream part of the wall heat-source integrals either solved exactly by
    GMRES (``walls_krylov``, default) or lagged and swept (:mod:`tehl_solver.energy_linalg`)."""
    n, nz = rho.shape
    N = n * nz
    dZ = float(Z[1] - Z[0])
    kl = ku = nz
    rhs = np.zeros(N)
    consts = (float(prm.cp), float(prm.k_oil), float(prm.c_th), float(prm.rho0), float(prm.jaeger1),
              float(prm.jaeger2), float(prm.T0), dZ)
    Mdiag = np.ascontiguousarray(np.diagonal(M))
    Moff = np.tril(M, -1) if M_upstream is None else M_upstream
    jae = (prm.jaeger1, prm.jaeger2)
    if rhoW is None:  # conservative finite volumes (rho W from the discrete continuity of every cell)
        _, wz = layer_weights(nz)
        width, Mf, Wf, _ = fv_fluxes(x, h, rho, flow.u, wz)  # cell_widths and face_fluxes in one compiled pass
        # equilibrated rows in transposed band storage, the walls' flux coefficients beside them (one pass)
        ab_t = np.zeros((N, 2 * kl + ku + 1))
        scale, linear, src = np.empty(N), np.zeros((2, 6, n)), np.empty((2, n))
        fill_energy_band_fv(ab_t, rhs, scale, linear, src, width, h, Mf, Wf, rho, flow.u, dpdx, flow.tau, flow.gamma,
                            Mdiag, *consts)
        wall_flux = None
        if not walls_krylov:  # the swept walls evaluate the fluxes of whole temperature fields
            comp = prm.c_th * prm.rho0 / rho * flow.u * dpdx[:, None]
            wall_flux = FVWalls(width, h, Mf, Wf, np.abs(flow.tau * flow.gamma), comp, prm.cp, prm.k_oil, dZ,
                                prm.T0).fluxes
        return solve_band_with_walls(ab_t, rhs, kl, ku, n, wall_flux, jae, Moff, prm.T0, T_prev, krylov=walls_krylov,
                                     sweeps=sweeps, rtol=rtol, linear=linear, scale=scale, constant=src)
    ab_t = np.zeros((N, 2 * kl + ku + 1))
    scale = np.empty(N)
    _fill_energy_band(ab_t, rhs, scale, x, h, flow.u, rho, rhoW, dpdx, flow.tau, flow.gamma, Mdiag, *consts)
    coef = prm.k_oil / (2.0 * dZ * h)

    def wall_flux(T):
        return (coef * (-3.0 * T[:, 0] + 4.0 * T[:, 1] - T[:, 2]),
                coef * (-3.0 * T[:, -1] + 4.0 * T[:, -2] - T[:, -3]))

    linear = np.zeros((2, 6, n))  # the same one-sided differences as coefficients
    for wall, layers in enumerate(((0, 1, 2), (nz - 1, nz - 2, nz - 3))):
        linear[wall, 0], linear[wall, 1], linear[wall, 2] = -3.0 * coef, 4.0 * coef, -coef
        linear[wall, 5, :3] = layers
    return solve_band_with_walls(ab_t, rhs, kl, ku, n, wall_flux, jae, Moff, prm.T0, T_prev, krylov=walls_krylov,
                                 sweeps=sweeps, rtol=rtol, linear=linear, scale=scale)


@lru_cache(maxsize=8)
def _tril(n: int):
    il, jl = np.tril_indices(n)
    il.setflags(write=False)
    jl.setflags(write=False)
    return il, jl


def layer_properties(p, T, lub, temperature_factor=None):
    """Viscosity, d ln(eta)/dp, density and d ln(rho)/dp in each layer for pressures ``p`` (n,) [Pa]
    (``temperature_factor``: the Roelands temperature part of ``T``, if already at hand): the arithmetic of
    :func:`tehl_solver.rheology.roelands` and :func:`tehl_solver.rheology.dowson_higginson`, in one compiled pass
    for the thermal solve's shapes (p of shape (n,), T of shape (n, nz))."""
    p = np.asarray(p)
    T = np.asarray(T)
    if p.ndim != 1 or T.ndim != 2 or p.dtype != np.float64 or T.dtype != np.float64:
        eta, dln_eta = roelands(p[:, None], T, lub, temperature_factor)
        rho_r, drho = dowson_higginson(p[:, None], T, lub)
        return eta, dln_eta, rho_r * lub.density, drho / rho_r
    tf = roelands_temperature_factor(T, lub) if temperature_factor is None else temperature_factor
    return _layer_properties(np.ascontiguousarray(p), np.ascontiguousarray(T), np.ascontiguousarray(tf, dtype=float),
                             float(lub.viscosity), float(lub.roelands_a), float(lub.roelands_z), float(lub.density),
                             float(lub.thermal_expansion), float(lub.reference_temperature))


@nb.njit(cache=True, nogil=True)
def _layer_properties(p, T, tf, eta0, a, z, rho0, c_th, T_ref):  # pragma: no cover - numba
    """:func:`layer_properties` node by node (seed Eqs. 9 and 10), the same expressions as the numpy ones."""
    n, nz = T.shape
    eta = np.empty((n, nz))
    dln = np.empty((n, nz))
    rho = np.empty((n, nz))
    dlr = np.empty((n, nz))
    az = a * z
    for i in range(n):
        pi = p[i] if (p[i] >= 0.0 or p[i] != p[i]) else 0.0
        base = 1.0 + pi / ROELANDS_P_R
        pz = base**z
        q = 1.0 + DH_B * pi
        dh = DH_A * pi / q
        drho = DH_A / (q * q)
        for k in range(nz):
            t = tf[i, k]
            eta[i, k] = eta0 * math.exp(a * (pz * t - 1.0))
            dln[i, k] = az * pz / base / ROELANDS_P_R * t
            rr = 1.0 + dh - c_th * (T[i, k] - T_ref)
            rho[i, k] = rr * rho0
            dlr[i, k] = drho / rr
    return eta, dln, rho, dlr


def surface_coefficient(solid, speed: float, b: float) -> float:
    """sqrt(b / (pi rho c k u)) of the moving-heat-source formula in X units [K m^2/W]."""
    return math.sqrt(b / (math.pi * solid.thermal_inertia * speed))
