"""Conservative finite-volume rows of the film energy equation (seed Eq. 12) in the transformed coordinates
(x, Z = z/h), for the banded energy solve of :mod:`tehl_solver.thermal`.

In conservation form, with the transformed cross-film mass flux rho W from continuity,

    d/dx(h rho cp u T) + d/dZ(rho W cp T) = (k/h) d2T/dZ2 + h [T (c_th rho0/rho) u dp/dx + tau gamma],
    d/dx(h rho u) + d/dZ(rho W) = 0,

each interior node (i, k) owns the cell [f_i, f_i+1] x [Z_k - dZ/2, Z_k + dZ/2] (f: the grid's cell faces).
The x-face mass fluxes are the averages of the node values h rho u, shifted by one uniform amount per face so
that their integral across the film is the same at every face (the discrete Reynolds flux; in the cavitated
outlet this is the flux of a film that no longer fills the gap); the Z-face fluxes then follow from the
discrete continuity of every cell, so the convective fluxes telescope and the upwinded scheme (donor cell,
Patankar 1980, *Numerical Heat Transfer and Fluid Flow*, ch. 5) conserves energy cell by cell: the heat made
in the film equals the heat conducted into the walls plus the enthalpy carried out of the domain, to round-off,
over the interior cells. The wall nodes keep the moving-heat-source rows (seed Eq. 13).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .isothermal import _nan_min


def cell_widths(x: np.ndarray) -> np.ndarray:
    """Widths [m] of the cells around the nodes ``x`` (faces half-way between nodes, half cells at the ends)."""
    faces = np.concatenate(([x[0]], 0.5 * (x[1:] + x[:-1]), [x[-1]]))
    return np.diff(faces)


def face_fluxes(h: np.ndarray, rho: np.ndarray, u: np.ndarray, wz: np.ndarray, width: np.ndarray):
    """Mass fluxes of the finite-volume cells.

    Returns
    -------
    Mf : ndarray of shape (n + 1, nz)
        x-face mass flux per unit Z, h rho u [kg/(m s)] (face 0 the inlet boundary, face n the outlet).
    Wf : ndarray of shape (n, nz - 1)
        Z-face flux rho W [kg/(m^2 s)] between layers k and k + 1 of cell i.
    Q : float
        The film's mass flux per unit width [kg/(m s)] that every x-face carries.
    """
    m = h[:, None] * rho * u
    Mf = np.empty((m.shape[0] + 1, m.shape[1]))
    Mf[0] = m[0]
    Mf[-1] = m[-1]
    Mf[1:-1] = 0.5 * (m[1:] + m[:-1])
    Qf = Mf @ wz
    hf = np.concatenate(([h[0]], 0.5 * (h[1:] + h[:-1]), [h[-1]]))
    thin = hf <= 1.2 * hf.min()  # the Hertz zone, where the film carries the Reynolds flux most accurately
    Q = float(np.mean(Qf[thin]))
    Mf += (Q - Qf)[:, None]
    dM = (Mf[1:] - Mf[:-1]) * wz[None, :]  # out - in of every cell, per unit width of the cell's Z extent
    Wf = -np.cumsum(dM[:, :-1], axis=1) / width[:, None]
    return Mf, Wf, Q


@nb.njit(cache=True, nogil=True)
def fv_fluxes(x, h, rho, u, wz):  # pragma: no cover - numba
    """:func:`cell_widths` and :func:`face_fluxes` in one compiled pass, the same arithmetic (the film's mass flux
    Q the mean over the thin film's faces by numpy's pairwise summation, :func:`_pairwise_sum`). Returns
    ``(width, Mf, Wf, Q)``."""
    n, nz = rho.shape
    width = np.empty(n)
    f_lo = x[0]
    for i in range(n):
        f_hi = 0.5 * (x[i + 1] + x[i]) if i < n - 1 else x[n - 1]
        width[i] = f_hi - f_lo
        f_lo = f_hi
    Mf = np.empty((n + 1, nz))
    for k in range(nz):
        Mf[0, k] = h[0] * rho[0, k] * u[0, k]
        prev = Mf[0, k]
        for i in range(1, n):
            m = h[i] * rho[i, k] * u[i, k]
            Mf[i, k] = 0.5 * (m + prev)
            prev = m
        Mf[n, k] = prev
    Qf = np.dot(Mf, wz)
    hf = np.empty(n + 1)
    hf[0], hf[n] = h[0], h[n - 1]
    for i in range(1, n):
        hf[i] = 0.5 * (h[i] + h[i - 1])
    cut = 1.2 * _nan_min(hf)
    thin = np.empty(n + 1)
    count = 0
    for i in range(n + 1):
        if hf[i] <= cut:
            thin[count] = Qf[i]
            count += 1
    Q = _pairwise_sum(thin, 0, count) / count
    for i in range(n + 1):
        dq = Q - Qf[i]
        for k in range(nz):
            Mf[i, k] += dq
    Wf = np.empty((n, nz - 1))
    for i in range(n):
        acc = 0.0
        for k in range(nz - 1):
            acc += (Mf[i + 1, k] - Mf[i, k]) * wz[k]
            Wf[i, k] = -acc / width[i]
    return width, Mf, Wf, Q


@nb.njit(cache=True, nogil=True)
def _pairwise_sum(a, lo, n):  # pragma: no cover - numba
    """numpy's pairwise summation of a[lo:lo + n] (``numpy.add.reduce`` of a contiguous float64 array), the same
    result to the last bit: blocks of up to 128 by :func:`_block_sum`, larger ranges split in two (the first part
    n/2 rounded down to a multiple of 8) and the two sums added; numpy's recursion on an explicit stack (a cached
    numba kernel must not call itself)."""
    los = np.empty(64, np.int64)
    ns = np.empty(64, np.int64)
    phase = np.zeros(64, np.int64)
    lefts = np.empty(64)
    top = 0
    los[0], ns[0] = lo, n
    ret = 0.0
    descending = True
    while True:
        if descending:
            size = ns[top]
            if size <= 128:
                ret = _block_sum(a, los[top], size)
                top -= 1
                descending = False
            else:
                half = size // 2
                half -= half % 8
                top += 1
                los[top], ns[top], phase[top] = los[top - 1], half, 0
            continue
        if top < 0:
            return ret
        if phase[top] == 0:  # the first part is summed: on to the second
            lefts[top] = ret
            phase[top] = 1
            size = ns[top]
            half = size // 2
            half -= half % 8
            top += 1
            los[top], ns[top], phase[top] = los[top - 1] + half, size - half, 0
            descending = True
        else:
            ret = lefts[top] + ret
            top -= 1


@nb.njit(cache=True, nogil=True)
def _block_sum(a, lo, n):  # pragma: no cover - numba
    """numpy's pairwise sum of at most 128 values a[lo:lo + n]: sequential below 8, else eight partial sums."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        b = lo + i
        r0 += a[b]
        r1 += a[b + 1]
        r2 += a[b + 2]
        r3 += a[b + 3]
        r4 += a[b + 4]
        r5 += a[b + 5]
        r6 += a[b + 6]
        r7 += a[b + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@nb.njit(cache=True, nogil=True)
def fill_energy_band_fv(ab_t, rhs, scale, lin, src, width, h, Mf, Wf, rho, u, dpdx, tau, gamma, Mdiag, cp, k_oil,
                        c_th, rho0, jae1, jae2, T0, dZ):  # pragma: no cover - numba
    """Finite-volume energy rows, the rows divided by h (per unit volume, like the advective rows), equilibrated
    (each row divided by its |diagonal|, the factor kept in ``scale``) and written in transposed LAPACK band storage
    ``ab_t[c, kl + ku + r - c] = A[r, c] / |A[r, r]|`` (kl = ku = nz; :func:`tehl_solver.energy_linalg.band_lu_t`);
    ``rhs`` unscaled. Wall rows: the local part of the moving heat source (the upstream part is set by the caller);
    the linear part of the two wall heat fluxes goes into ``lin`` (shape (2, 6, n), as
    :meth:`FVWalls.linear_part`) and their constant part into ``src`` (shape (2, n)): the same coefficients as
    :class:`FVWalls`."""
    n, nz = rho.shape
    off = 2 * nz
    for i in range(n):
        hi = h[i]
        cond = k_oil / (hi * dZ)**2
        wx = cp / (width[i] * hi)
        for k in range(1, nz - 1):
            r = i * nz + k
            me, mw = Mf[i + 1, k], Mf[i, k]
            wn, ws = Wf[i, k] * cp / (hi * dZ), Wf[i, k - 1] * cp / (hi * dZ)
            comp = c_th * rho0 / rho[i, k] * u[i, k] * dpdx[i]
            diag = wx * (max(me, 0.0) - min(mw, 0.0)) + max(wn, 0.0) - min(ws, 0.0) + 2.0 * cond - comp
            sc = 1.0 / abs(diag)
            scale[r] = sc
            ab_t[r, off] = diag * sc
            b = abs(tau[i, k] * gamma[i, k])
            east = wx * min(me, 0.0)
            west = -wx * max(mw, 0.0)
            if i < n - 1:
                ab_t[r + nz, off - nz] = east * sc
            else:
                b -= east * T0  # oil entering through the outlet boundary (reverse flow there) at T0
            if i > 0:
                ab_t[r - nz, off + nz] = west * sc
            else:
                b -= west * T0  # oil entering through the inlet boundary at T0
            rhs[r] = b
            ab_t[r + 1, off - 1] = (min(wn, 0.0) - cond) * sc  # (i, k + 1)
            ab_t[r - 1, off + 1] = (-max(ws, 0.0) - cond) * sc  # (i, k - 1)
        # walls (seed Eq. 13): T_w - jae M_ii q_i = T0 + (upstream part), with q_i the heat flux into the solid
        # from the energy balance of the wall's half cell (FVWalls.fluxes); its local part sits in the band
        half = 0.5 * dZ
        for wall in range(2):
            kw = 0 if wall == 0 else nz - 1
            g = (jae1 if wall == 0 else jae2) * Mdiag[i]
            r = i * nz + kw
            me, mw = Mf[i + 1, kw], Mf[i, kw]
            comp = c_th * rho0 / rho[i, kw] * u[i, kw] * dpdx[i]
            wf = Wf[i, 0] if wall == 0 else -Wf[i, nz - 2]  # flux out of the half cell through its inner face
            # q = c (T_n - T_w) + half h (S + comp T_w) - half (cp/w) (F_e - F_w) - cp wf T_up
            dq_w = -k_oil / (hi * dZ) + half * hi * comp - half * cp / width[i] * (max(me, 0.0) - min(mw, 0.0))
            dq_w -= cp * max(wf, 0.0)
            dq_n = k_oil / (hi * dZ) - cp * min(wf, 0.0)
            diag = 1.0 - g * dq_w
            sc = 1.0 / abs(diag)
            scale[r] = sc
            ab_t[r, off] = diag * sc
            if wall == 0:
                ab_t[r + 1, off - 1] = -g * dq_n * sc
            else:
                ab_t[r - 1, off + 1] = -g * dq_n * sc
            q0 = half * hi * abs(tau[i, kw] * gamma[i, kw])
            west = half * cp / width[i] * max(mw, 0.0)  # dq/dT(i-1)
            east = -half * cp / width[i] * min(me, 0.0)  # dq/dT(i+1)
            lin[wall, 0, i] = dq_w
            lin[wall, 1, i] = dq_n
            if i > 0:
                ab_t[r - nz, off + nz] = -g * west * sc
                lin[wall, 3, i] = west
            else:
                q0 += west * T0
            if i < n - 1:
                ab_t[r + nz, off - nz] = -g * east * sc
                lin[wall, 4, i] = east
            else:
                q0 += east * T0
            src[wall, i] = q0
            rhs[r] = g * q0
    for wall in range(2):
        lin[wall, 5, 0] = 0 if wall == 0 else nz - 1
        lin[wall, 5, 1] = lin[wall, 5, 2] = 1 if wall == 0 else nz - 2


class FVWalls:
    """Heat fluxes into the two solids [W/m^2] from the energy balance of the wall half cells
    [Z_w, Z_w +- dZ/2] of the finite-volume scheme: what the half cell generates, receives by conduction from the
    first interior layer and by convection, and does not carry on downstream goes into the solid. With these
    fluxes in the moving-heat-source rows, the discrete energy balance closes over the whole film.

    The flux is affine in T, q = a_w T_w + a_n T_n + a_up T_w(i-1) + a_dn T_w(i+1) + s (T_n: the first interior
    layer), with the coefficients set up once per energy solve (the same as in :func:`fill_energy_band_fv`).
    """

    def __init__(self, width, h, Mf, Wf, shear, comp, cp, k_oil, dZ, T0):
        nz = Mf.shape[1]
        half = 0.5 * dZ
        self.coefficients = []
        for wall in range(2):
            kw, kn = (0, 1) if wall == 0 else (nz - 1, nz - 2)
            wf = Wf[:, 0] if wall == 0 else -Wf[:, nz - 2]  # out of the half cell through its inner face
            me, mw = Mf[1:, kw], Mf[:-1, kw]
            cond = k_oil / (h * dZ)
            xc = half * cp / width
            a_w = -cond + half * h * comp[:, kw] - xc * (np.maximum(me, 0.0) - np.minimum(mw, 0.0))
            a_w -= cp * np.maximum(wf, 0.0)
            a_n = cond - cp * np.minimum(wf, 0.0)
            a_up = xc * np.maximum(mw, 0.0)
            a_dn = -xc * np.minimum(me, 0.0)
            src = half * h * shear[:, kw]
            src[0] += a_up[0] * T0  # oil entering the domain at T0
            src[-1] += a_dn[-1] * T0
            a_up[0] = a_dn[-1] = 0.0
            self.coefficients.append((kw, kn, a_w, a_n, a_up, a_dn, src))

    def flux(self, T: np.ndarray, wall: int) -> np.ndarray:
        """Heat flux into solid ``wall`` (0: body 1 at Z = 0, 1: body 2 at Z = 1) [W/m^2]."""
        kw, kn, a_w, a_n, a_up, a_dn, src = self.coefficients[wall]
        Tw = T[:, kw]
        q = a_w * Tw + a_n * T[:, kn] + src
        q[1:] += a_up[1:] * Tw[:-1]
        q[:-1] += a_dn[:-1] * Tw[1:]
        return q

    def linear_part(self) -> np.ndarray:
        """The linear part of the two fluxes as :func:`tehl_solver.energy_linalg.wall_operator` takes it: array of
        shape (2, 6, n), per wall the rows a_w, a_n, a_n2 (zero), a_up, a_dn and the layers (kw, kn, kn) in row 5."""
        n = self.coefficients[0][2].size
        lin = np.zeros((2, 6, n))
        for wall, (kw, kn, a_w, a_n, a_up, a_dn, _) in enumerate(self.coefficients):
            lin[wall, 0], lin[wall, 1], lin[wall, 3], lin[wall, 4] = a_w, a_n, a_up, a_dn
            lin[wall, 5, :3] = kw, kn, kn
        return lin

    def fluxes(self, T: np.ndarray):
        """The heat fluxes into solid 1 and solid 2 [W/m^2]."""
        return self.flux(T, 0), self.flux(T, 1)
