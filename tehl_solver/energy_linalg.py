"""Linear algebra of the banded energy solve: row equilibration, band LU (LAPACK's algorithm, compiled), and the
coupling of the wall rows through the upstream part of the moving-heat-source integrals (seed Eq. 13), either
exact by GMRES or lagged and swept."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy.linalg import solve_triangular

from .errors import ConvergenceError

#: relative tolerance of the GMRES on the wall parts (their error enters T scaled by the wall coefficients)
_RTOL = 1e-8


@nb.njit(inline="always")
def _u(i):  # pragma: no cover - numba
    """An index known to be >= 0 as an unsigned integer: numba then indexes without the wrap-around of negative
    indices (a select per access that keeps LLVM from vectorising the band loops)."""
    return np.uint64(i)


def equilibrate_rows(ab: np.ndarray, kl: int, ku: int) -> np.ndarray:
    """Scale every row of the band matrix ``ab`` (LAPACK storage, ``ab[kl + ku + r - c, c] = A[r, c]``) by
    1/|A[r, r]| in place; returns the row factors (multiply the right-hand side by them)."""
    scale = 1.0 / np.abs(ab[kl + ku])
    _scale_band_rows(ab, scale, kl, ku)
    return scale


@nb.njit(cache=True, nogil=True)
def _scale_band_rows(ab, scale, kl, ku):  # pragma: no cover - numba
    off = kl + ku
    N = ab.shape[1]
    for c in range(N):
        for d in range(-ku, kl + 1):
            r = c + d
            if 0 <= r < N:
                ab[off + d, c] *= scale[r]


@nb.njit(cache=True, nogil=True)
def band_lu(ab, kl, ku):  # pragma: no cover - numba
    """LU factorisation with partial pivoting of the band matrix ``ab`` in place (LAPACK storage with ``kl`` extra
    rows for the fill-in, ``ab[kl + ku + r - c, c] = A[r, c]``): LAPACK's unblocked dgbtf2 (Anderson et al. 1999,
    LAPACK Users' Guide, 3rd ed.) written out, the same factors and pivots without the per-column BLAS calls that
    dominate dgbtrf's time for a band as narrow as the energy equation's. Returns ``(piv, info)``: 0-based pivot
    rows and 0 or, if U[j, j] is exactly zero, j + 1."""
    n = ab.shape[1]
    kv = ku + kl
    piv = np.zeros(n, dtype=np.int64)
    for j in range(ku + 1, min(kv, n)):  # fill-in elements of the first columns
        for i in range(kv - j, kl):
            ab[i, j] = 0.0
    ju = 0
    info = 0
    for j in range(n):
        if j + kv < n:  # fill-in elements of column j + kv
            for i in range(kl):
                ab[i, j + kv] = 0.0
        km = min(kl, n - j - 1)
        jp = 0
        best = abs(ab[kv, j])
        for i in range(1, km + 1):
            v = abs(ab[kv + i, j])
            if v > best:
                best = v
                jp = i
        piv[j] = jp + j
        if ab[kv + jp, j] != 0.0:
            ju = max(ju, min(j + ku + jp, n - 1))
            if jp != 0:  # swap rows j and j + jp over columns j..ju
                for c in range(j, ju + 1):
                    a = ab[kv + jp + j - c, c]
                    ab[kv + jp + j - c, c] = ab[kv + j - c, c]
                    ab[kv + j - c, c] = a
            if km > 0:
                inv = 1.0 / ab[kv, j]
                for i in range(1, km + 1):
                    ab[kv + i, j] *= inv
                for c in range(j + 1, ju + 1):
                    f = ab[kv + j - c, c]
                    if f != 0.0:
                        for i in range(1, km + 1):
                            ab[kv + i + j - c, c] -= ab[kv + i, j] * f
        elif info == 0:
            info = j + 1
    return piv, info


@nb.njit(cache=True, nogil=True)
def band_lu_t(ab_t, kl, ku):  # pragma: no cover - numba
    """:func:`band_lu` on the transposed storage ``ab_t = ab.T`` (C-contiguous, row c: column c of the band): the
    same operations in the same order (the same factors and pivots to the last bit), each column of the band read
    from contiguous memory. The factors are left in ``ab_t`` for :func:`band_solve_t`. The indices are unsigned
    (``_u``): numba then drops the wrap-around of negative indices, and the inner loops vectorise."""
    n = ab_t.shape[0]
    kv = ku + kl
    piv = np.zeros(n, dtype=np.int64)
    for j in range(ku + 1, min(kv, n)):
        for i in range(kv - j, kl):
            ab_t[j, i] = 0.0
    ju = 0
    info = 0
    for j in range(n):
        rowj = ab_t[_u(j)]
        if j + kv < n:
            rowf = ab_t[_u(j + kv)]
            for i in range(kl):
                rowf[_u(i)] = 0.0
        km = min(kl, n - j - 1)
        jp = 0
        best = abs(rowj[_u(kv)])
        for i in range(1, km + 1):
            v = abs(rowj[_u(kv + i)])
            if v > best:
                best = v
                jp = i
        piv[j] = jp + j
        if rowj[_u(kv + jp)] != 0.0:
            ju = max(ju, min(j + ku + jp, n - 1))
            if jp != 0:
                for c in range(j, ju + 1):
                    rowc = ab_t[_u(c)]
                    a = rowc[_u(kv + jp + j - c)]
                    rowc[_u(kv + jp + j - c)] = rowc[_u(kv + j - c)]
                    rowc[_u(kv + j - c)] = a
            if km > 0:
                inv = 1.0 / rowj[_u(kv)]
                for i in range(1, km + 1):
                    rowj[_u(kv + i)] *= inv
                for c in range(j + 1, ju + 1):
                    rowc = ab_t[_u(c)]
                    base = kv + j - c
                    f = rowc[_u(base)]
                    if f != 0.0:
                        for i in range(1, km + 1):
                            rowc[_u(base + i)] -= rowj[_u(kv + i)] * f
        elif info == 0:
            info = j + 1
    return piv, info


@nb.njit(cache=True, nogil=True)
def band_solve(lu, kl, ku, piv, b):  # pragma: no cover - numba
    """Solution of A x = b from the factors of :func:`band_lu` (LAPACK's dgbtrs, no transpose, one right-hand
    side)."""
    n = b.size
    kd = kl + ku
    x = b.copy()
    for j in range(n - 1):
        lm = min(kl, n - j - 1)
        p = piv[j]
        if p != j:
            t = x[p]
            x[p] = x[j]
            x[j] = t
        xj = x[j]
        if xj != 0.0:
            for i in range(1, lm + 1):
                x[j + i] -= lu[kd + i, j] * xj
    for j in range(n - 1, -1, -1):
        xj = x[j] / lu[kd, j]
        x[j] = xj
        if xj != 0.0:
            for i in range(max(0, j - kd), j):
                x[i] -= lu[kd + i - j, j] * xj
    return x


@nb.njit(cache=True, nogil=True)
def band_solve_t(lu_t, kl, ku, piv, b):  # pragma: no cover - numba
    """:func:`band_solve` with the factors transposed (``lu_t = lu.T``, C-contiguous): the same operations in the
    same order (the same solution to the last bit), each column of the factors read from contiguous memory, with
    unsigned indices (:func:`band_lu_t`)."""
    n = b.size
    kd = kl + ku
    x = b.copy()
    for j in range(n - 1):
        lm = min(kl, n - j - 1)
        p = piv[j]
        if p != j:
            t = x[_u(p)]
            x[_u(p)] = x[_u(j)]
            x[_u(j)] = t
        xj = x[_u(j)]
        if xj != 0.0:
            row = lu_t[_u(j)]
            for i in range(1, lm + 1):
                x[_u(j + i)] -= row[_u(kd + i)] * xj
    for j in range(n - 1, -1, -1):
        row = lu_t[_u(j)]
        xj = x[_u(j)] / row[_u(kd)]
        x[_u(j)] = xj
        if xj != 0.0:
            off = kd - j
            for i in range(max(0, j - kd), j):
                x[_u(i)] -= row[_u(off + i)] * xj
    return x


@nb.njit(cache=True, nogil=True)
def wall_operator(lu_t, kl, ku, piv, scale, nz, v, lin, Moff, jae1, jae2):  # pragma: no cover - numba
    """One product of the wall coupling in one compiled pass: z = A^-1 S v (the band solve of the wall parts ``v``,
    2n values, added to the wall rows) and (I - K) v with K v = jae M_up q_lin(z) (:func:`wall_upstream`)."""
    n = v.size // 2
    N = n * nz
    b = np.zeros(N)
    for i in range(n):
        b[i * nz] += v[i]
        b[i * nz + nz - 1] += v[n + i]
    for r in range(N):
        b[r] *= scale[r]
    z = band_solve_t(lu_t, kl, ku, piv, b)
    return z, v - wall_upstream(z, nz, lin, Moff, jae1, jae2)


@nb.njit(cache=True, nogil=True)
def wall_upstream(z, nz, lin, Moff, jae1, jae2):  # pragma: no cover - numba
    """The linear part of the walls' upstream heat-source terms, jae_w M_up q_lin,w(z), of the temperatures ``z``
    (flat, n * nz) [K]: 2n values, wall 1 first.

    ``lin`` (shape (2, 6, n)) holds for each wall the linear part of its heat flux, q_lin = a_w T_w + a_n T_n +
    a_n2 T_n2 + a_up T_w(i-1) + a_dn T_w(i+1) (rows a_w, a_n, a_n2, a_up, a_dn and the layers kw, kn, kn2 in
    row 5, entries 0-2); ``Moff`` is the strictly lower part of the moving-heat-source matrix."""
    n = lin.shape[2]
    out = np.empty(2 * n)
    q = np.empty((2, n))
    for w in range(2):
        kw, kn, kn2 = int(lin[w, 5, 0]), int(lin[w, 5, 1]), int(lin[w, 5, 2])
        for i in range(n):
            qi = lin[w, 0, i] * z[i * nz + kw] + lin[w, 1, i] * z[i * nz + kn] + lin[w, 2, i] * z[i * nz + kn2]
            if i > 0:
                qi += lin[w, 3, i] * z[(i - 1) * nz + kw]
            if i < n - 1:
                qi += lin[w, 4, i] * z[(i + 1) * nz + kw]
            q[w, i] = qi
    # both walls in one pass over the rows of M_up (the same sums in the same order, half the memory traffic), four
    # rows at a time: eight independent sums in flight instead of two (each still summed in the order j = 0, 1, ...)
    q0, q1 = q[0], q[1]
    i = 0
    while i + 4 <= n:
        r0, r1, r2, r3 = Moff[_u(i)], Moff[_u(i + 1)], Moff[_u(i + 2)], Moff[_u(i + 3)]
        a0 = a1 = a2 = a3 = b0 = b1 = b2 = b3 = 0.0
        for j in range(i):
            uj = _u(j)
            x, y = q0[uj], q1[uj]
            m0, m1, m2, m3 = r0[uj], r1[uj], r2[uj], r3[uj]
            a0 += m0 * x
            b0 += m0 * y
            a1 += m1 * x
            b1 += m1 * y
            a2 += m2 * x
            b2 += m2 * y
            a3 += m3 * x
            b3 += m3 * y
        for j in range(i, i + 3):  # the rest of rows i + 1 .. i + 3 (j < row), in order
            uj = _u(j)
            x, y = q0[uj], q1[uj]
            if j < i + 1:
                a1 += r1[uj] * x
                b1 += r1[uj] * y
            if j < i + 2:
                a2 += r2[uj] * x
                b2 += r2[uj] * y
            a3 += r3[uj] * x
            b3 += r3[uj] * y
        out[i], out[i + 1], out[i + 2], out[i + 3] = jae1 * a0, jae1 * a1, jae1 * a2, jae1 * a3
        out[n + i], out[n + i + 1], out[n + i + 2], out[n + i + 3] = jae2 * b0, jae2 * b1, jae2 * b2, jae2 * b3
        i += 4
    for r in range(i, n):
        row = Moff[_u(r)]
        acc1 = 0.0
        acc2 = 0.0
        for j in range(r):
            m = row[_u(j)]
            acc1 += m * q0[_u(j)]
            acc2 += m * q1[_u(j)]
        out[r] = jae1 * acc1
        out[n + r] = jae2 * acc2
    return out


def solve_band_with_walls(ab, rhs, kl, ku, n, wall_flux, jae, Moff, T0, T_prev, *, krylov=True, sweeps=6,
                          rtol=_RTOL, linear=None, scale=None, constant=None):
    """Temperatures of shape (n, nz) [K] from the band rows ``ab``, ``rhs`` (wall rows: their local part) and the
    walls' upstream heat-source parts y_w = jae_w (M_up q_w(T)) added to the wall rows with T0.

    The rows are equilibrated first: conduction rows scale like k/(h dZ)^2 (up to 1e16 in thin films), wall rows
    like 1, and partial pivoting on the unscaled band loses the wall rows' digits (SuperLU equilibrates by
    itself). With ``krylov`` the upstream parts are the unknowns of the linear fixed point y = K y + y_b with
    K y = jae M_up (q(A^-1 S y) - q(0)) (q may hold a constant part), solved by restarted GMRES (Saad & Schultz
    1986, SIAM J. Sci. Stat. Comput. 7: 856-869), one band back-substitution per iteration: the same
    temperatures as a sparse LU with the dense wall blocks (to the GMRES tolerance), where plain sweeps may
    diverge, at a few per cent of its cost. Otherwise the upstream part is lagged and swept ``sweeps`` times,
    starting from ``T_prev``. ``rtol`` is the GMRES tolerance (relative residual) [-]; an iteration of the
    outer thermal loop far from its solution may take a looser one than the default (inexact inner solve).
    ``linear``: the linear part of ``wall_flux`` as coefficient arrays (:func:`wall_operator`'s ``lin``), with which
    the GMRES products run compiled (the same operator; without it they call ``wall_flux``).
    ``scale``: ``ab`` is already equilibrated, by these row factors, and in transposed storage (``ab.T`` of the
    above, as :func:`tehl_solver.energy_fv.fill_energy_band_fv` writes it; it is factorised in place).
    ``constant``: with ``linear``, the constant part of the two wall fluxes (shape (2, n)), q_w(0); ``wall_flux``
    is then needed only by the swept walls.
    """
    N = rhs.size
    nz = N // n
    if scale is None:
        scale = equilibrate_rows(ab, kl, ku)
        lu_t = np.ascontiguousarray(ab.T)  # row j: column j of the band (contiguous for the factorisation and solves)
    else:
        lu_t = ab
    piv, info = band_lu_t(lu_t, kl, ku)
    if info != 0:
        raise ConvergenceError(f"the energy equation's linear system is singular (LAPACK dgbtrf info {info})",
                               residual=math.nan, iterations=0)
    base = rhs.ravel().copy()
    base[0::nz] += T0
    base[nz - 1 :: nz] += T0

    def solve_with(y, b0):
        b = b0.copy()
        b[0::nz] += y[:n]
        b[nz - 1 :: nz] += y[n:]
        return band_solve_t(lu_t, kl, ku, piv, b * scale).reshape(n, nz)

    def flux_upstream(q1, q2):
        up = Moff @ np.column_stack((q1, q2))  # one product for both walls
        return np.concatenate((jae[0] * up[:, 0], jae[1] * up[:, 1]))

    def upstream(T):
        return flux_upstream(*wall_flux(T))

    if krylov:
        if linear is not None:
            # the constant part of the fluxes (sources of the wall half cells)
            q_0 = np.array(wall_flux(np.zeros((n, nz))) if constant is None else constant, dtype=float)
            fused = (lu_t, kl, ku, piv, scale, nz, linear, np.ascontiguousarray(Moff), float(jae[0]), float(jae[1]))
            return _krylov_walls_fused(fused, base, q_0, T_prev, rtol, n, nz)
        return _krylov_walls(solve_with, upstream, base, n, nz, T_prev, rtol)
    T = T_prev
    for _ in range(sweeps):
        T_new = solve_with(upstream(T), base)
        change = float(np.max(np.abs(T_new - T)))
        T = T_new
        if change < 1e-3:
            break
    return T


def _krylov_walls(solve_with, upstream, base, n: int, nz: int, T_prev, rtol: float, restart: int = 30,
                  cycles: int = 4):
    """Temperatures with the walls' upstream parts y solved exactly from y = K y + y_b, K y = up(A^-1 S y) - up(0),
    by restarted GMRES (:func:`gmres`'s algorithm) started from y = up(T_prev), y_b = up(A^-1 b).

    The temperatures are affine in y, T = T_b + A^-1 S y, so the band solves A^-1 S v of the Krylov vectors and
    their operator products are kept and combined with the GMRES coefficients: T and the true residual
    y_b - (I - K) y come out of the same combinations as y, without two more band solves and one more product.
    With compiled products the whole solve runs in one compiled call instead (:func:`_krylov_walls_fused`).
    Raises ConvergenceError when the relative residual stays above max(1e-6, 100 rtol)."""
    N = n * nz
    zero = np.zeros(N)
    T_b = solve_with(np.zeros(2 * n), base).ravel()
    y_b = upstream(T_b.reshape(n, nz))
    bnorm = float(np.linalg.norm(y_b)) or 1.0
    products = [0]

    def apply(v):
        """(A^-1 S v, (I - K) v)."""
        products[0] += 1
        z = solve_with(v, zero)
        return z.ravel(), v - (upstream(z) - y_0)

    y = upstream(T_prev)  # the starting wall parts: those of the previous temperatures
    y_0 = upstream(np.zeros((n, nz)))  # the constant part of the fluxes (sources of the wall half cells)
    z_y, a_y = apply(y)
    rel = math.inf
    for _ in range(cycles):
        r = y_b - a_y
        beta = float(np.linalg.norm(r))
        rel = beta / bnorm
        if rel <= rtol or not math.isfinite(rel):
            break
        V = np.empty((restart + 1, y_b.size))
        Zs = np.empty((restart, N))
        AV = np.empty((restart, y_b.size))
        H = np.zeros((restart + 1, restart))
        cs, sn = np.zeros(restart), np.zeros(restart)
        g = np.zeros(restart + 1)
        g[0] = beta
        V[0] = r / beta
        k = restart
        for j in range(restart):
            Zs[j], AV[j] = apply(V[j])
            w = AV[j].copy()
            for i in range(j + 1):
                H[i, j] = w @ V[i]
                w -= H[i, j] * V[i]
            h_next = float(np.linalg.norm(w))
            for i in range(j):  # earlier rotations on the new column
                H[i, j], H[i + 1, j] = cs[i] * H[i, j] + sn[i] * H[i + 1, j], -sn[i] * H[i, j] + cs[i] * H[i + 1, j]
            d = math.hypot(H[j, j], h_next)
            cs[j], sn[j] = (H[j, j] / d, h_next / d) if d > 0.0 else (1.0, 0.0)
            H[j, j] = d
            g[j + 1] = -sn[j] * g[j]
            g[j] *= cs[j]
            if abs(g[j + 1]) <= rtol * bnorm or h_next <= 1e-300:
                k = j + 1
                break
            V[j + 1] = w / h_next
        c = solve_triangular(H[:k, :k], g[:k])
        y = y + V[:k].T @ c
        z_y = z_y + Zs[:k].T @ c
        a_y = a_y + AV[:k].T @ c
    return _checked_walls(T_b, y, z_y, a_y, y_b, bnorm, rtol, products[0], n, nz)


def _krylov_walls_fused(fused, base, q_0, T_prev, rtol: float, n: int, nz: int, restart: int = 30, cycles: int = 4):
    """:func:`_krylov_walls` with compiled products (``fused``: the arguments of :func:`wall_operator` but ``v``;
    q_0: the constant part of the two wall fluxes, shape (2, n)), the whole solve in one compiled call
    (:func:`_krylov_kernel`: the same operations); ConvergenceError as there."""
    T_start = np.ascontiguousarray(T_prev, dtype=float).ravel()
    T, rel, finite, products = _krylov_kernel(*fused, base, q_0, T_start, rtol, restart, cycles)
    if not (rel <= max(1e-6, 100.0 * rtol) and finite):
        raise ConvergenceError(f"GMRES of the energy equation's wall coupling did not converge (relative "
                               f"residual {rel:.3g} after {products} operator products)", residual=float(rel),
                               iterations=products)
    return T.reshape(n, nz)


@nb.njit(cache=True, nogil=True)
def _krylov_kernel(lu_t, kl, ku, piv, scale, nz, lin, Moff, jae1, jae2, base, q_0, T_prev, rtol, restart,
                   cycles):  # pragma: no cover - numba
    """The fused path of :func:`_krylov_walls` in one call: y_0 = jae M_up q_0 (the constant part of the fluxes),
    T_b = A^-1 S b, y_b = y_0 + K-part of T_b, the start y = y_0 + K-part of ``T_prev``, :func:`_gmres_fused`,
    then T = T_b + A^-1 S y and the true relative residual. Returns ``(T, rel, finite, products)`` (T flat;
    ``finite``: whether y is)."""
    n = lin.shape[2]
    Q = np.empty((n, 2))
    Q[:, 0] = q_0[0]
    Q[:, 1] = q_0[1]
    up = np.dot(Moff, Q)  # one product for both walls (BLAS, as numpy's)
    y_0 = np.empty(2 * n)
    for i in range(n):
        y_0[i] = jae1 * up[i, 0]
        y_0[n + i] = jae2 * up[i, 1]
    b = base.copy()
    for i in range(n):  # the wall rows of solve_with(0, base)
        b[i * nz] += 0.0
        b[i * nz + nz - 1] += 0.0
    T_b = band_solve_t(lu_t, kl, ku, piv, b * scale)
    y_b = y_0 + wall_upstream(T_b, nz, lin, Moff, jae1, jae2)
    bnorm = math.sqrt(np.dot(y_b, y_b))
    if bnorm == 0.0:
        bnorm = 1.0
    y = y_0 + wall_upstream(T_prev, nz, lin, Moff, jae1, jae2)
    y, z_y, a_y, products = _gmres_fused(lu_t, kl, ku, piv, scale, nz, lin, Moff, jae1, jae2, y, y_b, bnorm, rtol,
                                         restart, cycles)
    r = y_b - a_y
    rel = math.sqrt(np.dot(r, r)) / bnorm
    finite = True
    for v in y:
        finite = finite and math.isfinite(v)
    return T_b + z_y, rel, finite, products


def _checked_walls(T_b, y, z_y, a_y, y_b, bnorm: float, rtol: float, products: int, n: int, nz: int):
    """The temperatures T_b + A^-1 S y of the GMRES solution ``y`` of the wall coupling; ConvergenceError when the
    true relative residual ||y_b - (I - K) y|| / ||y_b|| is above max(1e-6, 100 rtol)."""
    rel = float(np.linalg.norm(y_b - a_y)) / bnorm
    if not (rel <= max(1e-6, 100.0 * rtol) and np.all(np.isfinite(y))):
        raise ConvergenceError(f"GMRES of the energy equation's wall coupling did not converge (relative "
                               f"residual {rel:.3g} after {products} operator products)", residual=float(rel),
                               iterations=products)
    return (T_b + z_y).reshape(n, nz)


@nb.njit(cache=True, nogil=True)
def _gmres_fused(lu_t, kl, ku, piv, scale, nz, lin, Moff, jae1, jae2, y, y_b, bnorm, rtol, restart,
                 cycles):  # pragma: no cover - numba
    """The restarted GMRES of :func:`_krylov_walls` in one compiled call, its products by :func:`wall_operator`:
    modified Gram-Schmidt, Givens rotations, back substitution of the small Hessenberg system (Saad & Schultz
    1986), and the band solves and operator products of the Krylov vectors combined with the same coefficients as
    ``y``. Returns ``(y, z_y, a_y, products)`` with z_y = A^-1 S y and a_y = (I - K) y."""
    m = y.size
    y = y.copy()
    z_y, a_y = wall_operator(lu_t, kl, ku, piv, scale, nz, y, lin, Moff, jae1, jae2)
    N = z_y.size
    products = 1
    for _ in range(cycles):
        r = y_b - a_y
        beta = math.sqrt(np.dot(r, r))
        rel = beta / bnorm
        if rel <= rtol or not math.isfinite(rel):
            break
        V = np.empty((restart + 1, m))
        Zs = np.empty((restart, N))
        AV = np.empty((restart, m))
        H = np.zeros((restart + 1, restart))
        cs = np.zeros(restart)
        sn = np.zeros(restart)
        g = np.zeros(restart + 1)
        g[0] = beta
        V[0] = r / beta
        k = restart
        for j in range(restart):
            zj, aj = wall_operator(lu_t, kl, ku, piv, scale, nz, V[j].copy(), lin, Moff, jae1, jae2)
            products += 1
            Zs[j] = zj
            AV[j] = aj
            w = aj.copy()
            for i in range(j + 1):
                hij = np.dot(w, V[i])
                H[i, j] = hij
                w -= hij * V[i]
            h_next = math.sqrt(np.dot(w, w))
            for i in range(j):  # earlier rotations on the new column
                a, b = H[i, j], H[i + 1, j]
                H[i, j] = cs[i] * a + sn[i] * b
                H[i + 1, j] = -sn[i] * a + cs[i] * b
            d = math.hypot(H[j, j], h_next)
            if d > 0.0:
                cs[j], sn[j] = H[j, j] / d, h_next / d
            else:
                cs[j], sn[j] = 1.0, 0.0
            H[j, j] = d
            g[j + 1] = -sn[j] * g[j]
            g[j] *= cs[j]
            if abs(g[j + 1]) <= rtol * bnorm or h_next <= 1e-300:
                k = j + 1
                break
            V[j + 1] = w / h_next
        c = np.zeros(k)  # back substitution of the upper triangular H[:k, :k] c = g[:k]
        for i in range(k - 1, -1, -1):
            acc = g[i]
            for q in range(i + 1, k):
                acc -= H[i, q] * c[q]
            c[i] = acc / H[i, i]
        for q in range(k):
            y += c[q] * V[q]
            z_y += c[q] * Zs[q]
            a_y += c[q] * AV[q]
    return y, z_y, a_y, products


def gmres(matvec, b: np.ndarray, x0: np.ndarray, *, rtol: float = 1e-9, restart: int = 30, cycles: int = 4):
    """Restarted GMRES with modified Gram-Schmidt and Givens rotations (Saad & Schultz 1986) for a small
    matrix-free operator.

    Returns ``(x, relative_residual)``; the residual is the true one, ||b - A x|| / ||b||, of the last restart.
    """
    bnorm = float(np.linalg.norm(b)) or 1.0
    x = x0.copy()
    rel = math.inf
    for _ in range(cycles):
        r = b - matvec(x)
        beta = float(np.linalg.norm(r))
        rel = beta / bnorm
        if rel <= rtol or not math.isfinite(rel):
            return x, rel
        V = np.empty((restart + 1, b.size))
        H = np.zeros((restart + 1, restart))
        cs, sn = np.zeros(restart), np.zeros(restart)
        g = np.zeros(restart + 1)
        g[0] = beta
        V[0] = r / beta
        k = restart
        for j in range(restart):
            w = matvec(V[j])
            for i in range(j + 1):
                H[i, j] = w @ V[i]
                w -= H[i, j] * V[i]
            h_next = float(np.linalg.norm(w))
            for i in range(j):  # earlier rotations on the new column
                H[i, j], H[i + 1, j] = cs[i] * H[i, j] + sn[i] * H[i + 1, j], -sn[i] * H[i, j] + cs[i] * H[i + 1, j]
            d = math.hypot(H[j, j], h_next)
            cs[j], sn[j] = (H[j, j] / d, h_next / d) if d > 0.0 else (1.0, 0.0)
            H[j, j] = d
            g[j + 1] = -sn[j] * g[j]
            g[j] *= cs[j]
            if abs(g[j + 1]) <= rtol * bnorm or h_next <= 1e-300:
                k = j + 1
                break
            V[j + 1] = w / h_next
        y = solve_triangular(H[:k, :k], g[:k])
        x = x + V[:k].T @ y
    r = b - matvec(x)
    return x, float(np.linalg.norm(r)) / bnorm
