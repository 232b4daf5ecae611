"""The monodromy matrix of the integrator's one-period flow from its variational (tangent-linear) equations.

For the RK4 map of :mod:`dynamics.integrate`, ``y_{k+1} = Phi(t_k, y_k)`` with y = (q, v, z), the derivative of the
map over n steps is the product of the step derivatives, ``dy_n/dy_0 = prod_k dPhi/dy (t_k, y_k)``: the tangent
linear of the same stages (Hairer, Norsett and Wanner 1993, ch. II.6: the RK method applied to the variational
equation ``Y' = J(t, y) Y`` along the step's own stage states is the derivative of the discrete map). Applied to
the n_dof x ... columns of the identity, it gives the monodromy M = d flow / d x0 of
:class:`dynamics.steady_state.GearFlow` in one pass over the period, exact (to rounding) wherever the map is
differentiable, instead of the n extra flows and the O(sqrt(eps)) error of forward differences.

The Jacobian J of the right-hand side (:func:`dynamics.integrate._rhs`) of a dry mesh: a pair in contact on either
flank carries ``F = k c + c_j delta'`` with c linear in the deflection delta (seed Eq. 27), so
``dF = k d(delta) + c_j d(delta')``, with ``d(delta) = h_m dq`` and ``d(delta') = h_m dv`` (the error offsets
e_m(t) do not depend on the state); a pair out of contact (or one whose damping would pull) contributes nothing;
its friction ``mu(x) |F|`` adds ``mu sign(F) dF`` along the friction vector g0 + x g1. The kinks where a pair
enters or leaves contact are a set of measure zero of the start states: there the map has one-sided derivatives
and this is one of them (the forward-difference monodromy has the same ambiguity). Lubricated meshes (a contact
solve through the film tables) are not covered: :func:`dry_only` says so and the caller falls back to differences.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from dynamics.integrate import (
    _FAST,
    BOUND,
    MAX_PAIRS,
    P_CM,
    P_DX,
    P_HB,
    P_KCONST,
    P_KREF,
    P_LEN,
    P_LUB,
    P_NPAIR,
    P_PHASE,
    P_PITCH,
    P_X0,
    P_XS,
    InstabilityError,
    PreparedKernel,
    _carry_loads,
    _interp,
    _loads_at,
    _mesh_deflection,
    _no_cells,
    _rhs,
    _start_phases,
)

__all__ = ["dry_only", "advance_tangent"]


def dry_only(kernel: PreparedKernel) -> bool:
    """True when no mesh is lubricated: the tangent-linear flow covers the kernel's right-hand side."""
    return bool(np.all(kernel.compiled.prm[:, P_LUB] <= 0.0))


@nb.njit(cache=True, fastmath=_FAST)
def _rhs_tangent(t, q, v, s_, doff, dq, dv, dload, da, work):
    """da = J(t, q, v) (dq, dv) for the columns of dq, dv (nd, nc): the dry right-hand side's derivative; ``dload``
    (nc,) the load force's derivative on the load DOF; ``work`` (hd, hdd (nc,), alpha, beta (nh,))."""
    hd, hdd, alpha, beta = work
    minv, ptr, idx, kval, cval = s_.minv, s_.ptr, s_.idx, s_.kval, s_.cval
    hidx, hval, g0, g1, prm, fm = s_.hidx, s_.hval, s_.g0, s_.g1, s_.prm, s_.fm
    ktab, rtab, mutab = s_.ktab, s_.rtab, s_.mutab
    nd, nc = dq.shape
    nm, nh, nx = hidx.shape[0], hidx.shape[1], ktab.shape[1]
    for i in range(nd):
        for c in range(nc):
            da[i, c] = 0.0
        for p in range(ptr[i], ptr[i + 1]):
            j, kv, cv = idx[p], kval[p], cval[p]
            for c in range(nc):
                da[i, c] -= kv * dq[j, c] + cv * dv[j, c]
    if s_.load_dof >= 0:
        for c in range(nc):
            da[s_.load_dof, c] += dload[c]
    for m in range(nm):
        d, dd = _mesh_deflection(m, t, q, v, hidx, hval, nh, doff)
        hb, cm, kconst = prm[m, P_HB], prm[m, P_CM], prm[m, P_KCONST]
        ksum = 0.0  # d F_m / d delta
        csum = 0.0  # d F_m / d delta'
        for p in range(nh):
            alpha[p] = 0.0
            beta[p] = 0.0
        if kconst > 0.0:
            if (d - hb > 0.0 and kconst * (d - hb) + cm * dd > 0.0) or (
                    -d - hb > 0.0 and kconst * (-d - hb) - cm * dd > 0.0):
                ksum, csum = kconst, cm
        else:
            ph = fm * t + prm[m, P_PHASE]
            ph = ph - math.floor(ph)
            x0, dx = prm[m, P_X0], prm[m, P_DX]
            for j in range(int(prm[m, P_NPAIR])):
                s = (ph + j) * prm[m, P_PITCH]
                if s > prm[m, P_LEN]:
                    continue
                x = prm[m, P_XS] + s
                k = _interp(ktab, m, x, x0, dx, nx)
                e = _interp(rtab, m, x, x0, dx, nx)
                cj = cm * k / prm[m, P_KREF]
                sign = 0.0
                if d - hb - e > 0.0:
                    if k * (d - hb - e) + cj * dd > 0.0:
                        sign = 1.0
                elif -d - hb - e > 0.0 and k * (-d - hb - e) - cj * dd > 0.0:
                    sign = -1.0
                if sign == 0.0:
                    continue
                ksum += k
                csum += cj
                mu = _interp(mutab, m, x, x0, dx, nx) * sign  # d(mu |F|) = mu sign(F) dF
                for p in range(nh):
                    g = g0[m, p] + x * g1[m, p]
                    alpha[p] += mu * k * g
                    beta[p] += mu * cj * g
        if ksum == 0.0:
            continue
        for c in range(nc):
            hd[c] = 0.0
            hdd[c] = 0.0
        for p in range(nh):
            ip, hp = hidx[m, p], hval[m, p]
            for c in range(nc):
                hd[c] += hp * dq[ip, c]
                hdd[c] += hp * dv[ip, c]
        for p in range(nh):
            ip = hidx[m, p]
            a = alpha[p] - ksum * hval[m, p]
            b = beta[p] - csum * hval[m, p]
            for c in range(nc):
                da[ip, c] += a * hd[c] + b * hdd[c]
    for i in range(nd):
        for c in range(nc):
            da[i, c] *= minv[i]


@nb.njit(cache=True, fastmath=_FAST)
def _tangent_stage(q, x, dt_c, dq, dx, out, tout):
    """out = q + dt_c x and tout = dq + dt_c dx (a stage state and its tangent)."""
    for i in range(q.size):
        out[i] = q[i] + dt_c * x[i]
        for c in range(dq.shape[1]):
            tout[i, c] = dq[i, c] + dt_c * dx[i, c]


@nb.njit(cache=True, fastmath=_FAST)
def _step_tangent(t, dt, q, v, z, dq, dv, dz, s_, wstate, li, sqtab, doff, b, tw):
    """One RK4 step of (q, v, z) as :func:`dynamics.integrate._stages` takes it, with its tangent (dq, dv, dz) in
    place; b: the base work arrays (and the empty start cells of the right-hand side, ``wcell``), tw: the tangent
    ones. Returns (bad, z)."""
    k1v, k2v, k3v, k4v, k2q, k3q, qt, vt, force, wnew, cells = b
    t1v, t2v, t3v, t4v, t2q, t3q, tqt, tvt, dload, dzs, work = tw
    nd, nc = dq.shape
    lc = s_.load_dof if s_.load_dof >= 0 else 0
    _rhs(t, q, v, s_, wstate, k1v, force, wnew, -li * z, sqtab, doff, cells)
    for c in range(nc):
        dload[c] = -li * dz[c]
        dzs[0, c] = dq[lc, c]
    _rhs_tangent(t, q, v, s_, doff, dq, dv, dload, t1v, work)
    z1 = q[lc]
    _tangent_stage(q, v, 0.5 * dt, dq, dv, qt, tqt)
    _tangent_stage(v, k1v, 0.5 * dt, dv, t1v, vt, tvt)
    z2 = qt[lc]
    _rhs(t + 0.5 * dt, qt, vt, s_, wstate, k2v, force, wnew, -li * (z + 0.5 * dt * z1), sqtab, doff, cells)
    for c in range(nc):
        dload[c] = -li * (dz[c] + 0.5 * dt * dzs[0, c])
        dzs[1, c] = tqt[lc, c]
    _rhs_tangent(t + 0.5 * dt, qt, vt, s_, doff, tqt, tvt, dload, t2v, work)
    k2q[:] = vt
    t2q[:, :] = tvt
    _tangent_stage(q, k2q, 0.5 * dt, dq, t2q, qt, tqt)
    _tangent_stage(v, k2v, 0.5 * dt, dv, t2v, vt, tvt)
    z3 = qt[lc]
    _rhs(t + 0.5 * dt, qt, vt, s_, wstate, k3v, force, wnew, -li * (z + 0.5 * dt * z2), sqtab, doff, cells)
    for c in range(nc):
        dload[c] = -li * (dz[c] + 0.5 * dt * dzs[1, c])
        dzs[2, c] = tqt[lc, c]
    _rhs_tangent(t + 0.5 * dt, qt, vt, s_, doff, tqt, tvt, dload, t3v, work)
    k3q[:] = vt
    t3q[:, :] = tvt
    _tangent_stage(q, k3q, dt, dq, t3q, qt, tqt)
    _tangent_stage(v, k3v, dt, dv, t3v, vt, tvt)
    z4 = qt[lc]
    _rhs(t + dt, qt, vt, s_, wstate, k4v, force, wnew, -li * (z + dt * z3), sqtab, doff, cells)
    for c in range(nc):
        dload[c] = -li * (dz[c] + dt * dzs[2, c])
        dzs[3, c] = tqt[lc, c]
    _rhs_tangent(t + dt, qt, vt, s_, doff, tqt, tvt, dload, t4v, work)
    bad = False
    for i in range(nd):
        q[i] += dt / 6.0 * (v[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + vt[i])
        v[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        for c in range(nc):
            dq[i, c] += dt / 6.0 * (dv[i, c] + 2.0 * t2q[i, c] + 2.0 * t3q[i, c] + tvt[i, c])
            dv[i, c] += dt / 6.0 * (t1v[i, c] + 2.0 * t2v[i, c] + 2.0 * t3v[i, c] + t4v[i, c])
        if not (abs(q[i]) < BOUND) or not math.isfinite(v[i]):
            bad = True
    for c in range(nc):
        dz[c] += dt / 6.0 * (dzs[0, c] + 2.0 * dzs[1, c] + 2.0 * dzs[2, c] + dzs[3, c])
    if bad:
        return True, z
    return False, z + dt / 6.0 * (z1 + 2.0 * z2 + 2.0 * z3 + z4)


@nb.njit(cache=True, fastmath=_FAST)
def _advance_tangent(q, v, z, wstate, dt, n_steps, s_, li, sqtab, doff, dq, dv, dz):
    """:func:`dynamics.integrate._advance` with the tangent columns (dq, dv (nd, nc), dz (nc,)) carried along, in
    place; returns the step that failed, or -1, and z."""
    nd, nc = dq.shape
    nm, nh = s_.hidx.shape
    b = (np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd),
         np.empty(nd), np.empty(nm), np.zeros((nm, MAX_PAIRS)), _no_cells())
    tw = (np.empty((nd, nc)), np.empty((nd, nc)), np.empty((nd, nc)), np.empty((nd, nc)), np.empty((nd, nc)),
          np.empty((nd, nc)), np.empty((nd, nc)), np.empty((nd, nc)), np.empty(nc), np.empty((4, nc)),
          (np.empty(nc), np.empty(nc), np.empty(nh), np.empty(nh)))
    phase_prev = _start_phases(s_.prm)
    for step in range(n_steps):
        bad, z = _step_tangent(step * dt, dt, q, v, z, dq, dv, dz, s_, wstate, li, sqtab, doff, b, tw)
        if bad:
            return step, z
        _carry_loads((step + 1) * dt, s_, wstate, b[9], phase_prev)
    return -1, z


def advance_tangent(kernel: PreparedKernel, q0, v0, z0: float, dt: float, n_steps: int, directions=None):
    """The state after ``n_steps`` RK4 steps from t = 0 (as :func:`dynamics.integrate.advance_kernel`) and the
    derivative of that state by the start state x0 = (q0, v0, z0) along ``directions``.

    Parameters
    ----------
    kernel : PreparedKernel
        A dry model (:func:`dry_only`).
    q0, v0 : ndarray, shape (nd,)
        Start displacements [m] and velocities [m/s].
    z0 : float
        Start integral state of the speed-controlled load [m s].
    dt, n_steps :
        Step [s] and number of steps.
    directions : ndarray, shape (2 nd + 1, k), optional
        Start perturbations (columns); default the identity: the whole monodromy matrix.

    Returns
    -------
    x1 : ndarray, shape (2 nd + 1,)
        (q, v, z) after the steps.
    D : ndarray, shape (2 nd + 1, k)
        d x1 / d x0 times ``directions``.

    Raises
    ------
    ValueError
        If a mesh is lubricated.
    InstabilityError
        If the state leaves the 10 mm bound or becomes non-finite.
    """
    if not dry_only(kernel):
        raise ValueError("advance_tangent covers dry meshes only: the model has a lubricated mesh (use the "
                         "finite-difference monodromy of dynamics.periodic)")
    q = np.array(q0, dtype=float)
    v = np.array(v0, dtype=float)
    nd = q.size
    n = 2 * nd + 1
    D = np.eye(n) if directions is None else np.array(directions, dtype=float).reshape(n, -1)
    dq, dv, dz = np.ascontiguousarray(D[:nd]), np.ascontiguousarray(D[nd: 2 * nd]), np.ascontiguousarray(D[2 * nd])
    W = np.zeros((1, kernel.n_meshes, MAX_PAIRS))
    _loads_at(q[None, :], v[None, :], np.array([float(z0)]), W, kernel.compiled, kernel.load_integral, kernel.sqtab,
              kernel.doff)
    failed, z = _advance_tangent(q, v, float(z0), W[0], float(dt), int(n_steps), kernel.compiled,
                                 kernel.load_integral, kernel.sqtab, kernel.doff, dq, dv, dz)
    if failed >= 0:
        raise InstabilityError(f"the time integration became numerically unstable at step {failed} (dt = {dt:.3g} "
                               f"s): a displacement left the 10 mm bound or became non-finite")
    return np.concatenate([q, v, [z]]), np.vstack([dq, dv, dz[None, :]])
