"""The tooth pairs of every mesh at recorded states: contact force, friction force, film and sliding speed.

The compiled right-hand side (:mod:`dynamics.integrate`) sums the pairs of a mesh into its force and keeps no
pair quantity. This module re-evaluates each pair at given states (t, q, v) with the kernel's own helpers
(:func:`~dynamics.integrate._mesh_deflection`, the table reads, :func:`~dynamics.integrate._film_read`,
:func:`~dynamics.integrate._pair_force`), in the order and arithmetic of the kernel's pair loop, without changing
the kernel: a run's mesh forces stay bit for bit as they were.

The pairs' loads of the previous step, which the run carries from step to step and which start a lubricated
pair's contact solve, are not recorded: each lubricated pair starts from its tooth's load without film,
k max(c_drive, c_back, 0). For the table read this changes nothing (it solves the same equation from any
start), for the Newton reference it moves the force within its stopping tolerance (1e-5 of the bracket), and a
pair that has just entered contact is not seen as entering (with ``squeeze_entering = False`` its squeeze
damping is then counted on that one step).

The sliding speed of a pair is the tangential speed of the driver's flank over the driven one at the contact
point, along t = z x e (the friction direction of the kernel): the nominal part ``u_s(x) = w_A x - w_B (x - L)``
(external) or ``w_A x - w_B (x + L)`` (internal) with the carrier-frame angular speeds
(:func:`dynamics.contact.sliding_sign`), plus the vibration's part ``-(g0 + x g1) . v`` (the friction vector of
the kernel, +t on B, -t on A, dotted with the velocities). The friction power the pair dissipates is the kernel's
friction force times that speed, ``F_f u_s >= 0`` where F_f has the sign of u_s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from dynamics.integrate import (
    _FAST,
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
    P_WIDTH,
    P_X0,
    P_XS,
    KernelArrays,
    _at,
    _c,
    _cell,
    _compile,
    _constant_mesh,
    _dry_pair_force,
    _film_at,
    _film_read,
    _interp,
    _load_position,
    _lubricated_pair_newton,
    _mesh_deflection,
    _offsets,
    _pair_force,
    _squeeze_table,
)

__all__ = ["PairStates", "pair_states"]


class PairStates(NamedTuple):
    """Per record, mesh and tooth-pair slot (n, nm, MAX_PAIRS); a slot off the path of contact holds x = NaN and
    zeros (a constant-spring mesh: its force in slot 0, x NaN)."""

    x: np.ndarray  #: position along the line of action, from T_A [m]
    force: np.ndarray  #: contact force, signed (negative on the back flank) [N]
    friction: np.ndarray  #: friction force along t = z x e on the driven gear, as the kernel applies it [N]
    film: np.ndarray  #: central film thickness h_c at the pair's load (NaN on a dry mesh or without contact) [m]
    vibration_sliding: np.ndarray  #: the vibration's part of the sliding speed, -(g0 + x g1) . v [m/s]


@nb.njit(cache=True, fastmath=_FAST, inline="always")  # inlined: the compiled arrays are not copied per pair
def _lub_pair(s_, sqtab, m, x, k, e, d, dd, w):
    """Contact force, spring force, friction per width and film h_c of a lubricated pair (the kernel's branch)."""
    prm, wgrid, fexp = s_.prm, s_.wgrid, s_.fexp
    x0, dx, nx = prm[m, P_X0], prm[m, P_DX], s_.ktab.shape[1]
    hb = prm[m, P_HB]
    nw = int(wgrid[m, 2])
    ci, ci1, cf = _cell(x, x0, dx, nx)
    if s_.newton:
        f, spring, fw = _lubricated_pair_newton(s_.hctab, s_.cotab, s_.fwtab, fexp, sqtab, prm, wgrid, m, x, k, e,
                                                d, dd, w)
        sw = _load_position(spring / prm[m, P_WIDTH], wgrid[m, 0], wgrid[m, 1], nw)
        return f, spring, fw, _at(s_.hctab, m, ci, ci1, cf, sw, nw)
    tm = s_.fmap[m]
    spring, n, g, flank = _film_read(s_.film, s_.fh0, s_.fnode, fexp, tm, m, ci, ci1, cf, wgrid[m, 0], wgrid[m, 1],
                                     nw, k, d - hb - e, -d - hb - e, w, s_.series)
    fw = _film_at(s_.film, tm, ci, ci1, cf, n, g, nw, 2)
    f = _pair_force(spring, flank, _film_at(s_.film, tm, ci, ci1, cf, n, g, nw, 1), k, dd, w, fexp, sqtab, prm, m,
                    ci, ci1, cf, n + g, nw)
    return f, spring, fw, _film_at(s_.film, tm, ci, ci1, cf, n, g, nw, 0)


@nb.njit(cache=True, fastmath=_FAST)
def _pairs_at(b, t, q, v, s_, sqtab, doff, X, F, FF, HC, UV):
    """The pairs of every mesh at record b's state (t, q, v), as :func:`dynamics.integrate._rhs`'s pair loop
    computes them (one call per record: the compiled arrays are passed once)."""
    prm, hidx, hval = s_.prm, s_.hidx, s_.hval
    nh, nx = hidx.shape[1], s_.ktab.shape[1]
    for m in range(hidx.shape[0]):
        d, dd = _mesh_deflection(m, t, q, v, hidx, hval, nh, doff)
        hb, kref = prm[m, P_HB], prm[m, P_KREF]
        for j in range(MAX_PAIRS):
            X[b, m, j] = math.nan
            F[b, m, j] = 0.0
            FF[b, m, j] = 0.0
            HC[b, m, j] = math.nan
            UV[b, m, j] = 0.0
        if prm[m, P_KCONST] > 0.0:
            F[b, m, 0] = _constant_mesh(d, dd, hb, prm[m, P_CM], prm[m, P_KCONST])
            continue
        ph = s_.fm * t + prm[m, P_PHASE]
        ph = ph - math.floor(ph)
        width, x0, dx = prm[m, P_WIDTH], prm[m, P_X0], prm[m, P_DX]
        for j in range(int(prm[m, P_NPAIR])):
            s = (ph + j) * prm[m, P_PITCH]
            if s > prm[m, P_LEN]:
                continue
            x = prm[m, P_XS] + s
            k = _interp(s_.ktab, m, x, x0, dx, nx)
            e = _interp(s_.rtab, m, x, x0, dx, nx)
            fw = 0.0
            f = 0.0
            if prm[m, P_LUB] > 0.0:
                # the previous step's load starts the contact solve: the tooth's own load without film, near the
                # solution (the read's result does not depend on it; see the module docstring)
                w = max(k * (d - hb - e), k * (-d - hb - e), 0.0) / width
                f, spring, fw, hc = _lub_pair(s_, sqtab, m, x, k, e, d, dd, w)
                if spring > 0.0:
                    HC[b, m, j] = hc
            else:
                f = _dry_pair_force(k, prm[m, P_CM] * k / kref, d - hb - e, -d - hb - e, dd)
            X[b, m, j] = x
            F[b, m, j] = f
            if f != 0.0:
                FF[b, m, j] = _interp(s_.mutab, m, x, x0, dx, nx) * abs(f) + fw * width
            gv = 0.0
            for p in range(nh):
                gv += (s_.g0[m, p] + x * s_.g1[m, p]) * v[hidx[m, p]]
            UV[b, m, j] = -gv


@nb.njit(cache=True, fastmath=_FAST)
def _evaluate(T, Q, V, s_, sqtab, doff, X, F, FF, HC, UV):
    """:func:`_pairs_at` at every record."""
    for b in range(T.size):
        _pairs_at(b, T[b], Q[b], V[b], s_, sqtab, doff, X, F, FF, HC, UV)


def pair_states(arrays: KernelArrays, time, Q, V) -> PairStates:
    """Re-evaluate every tooth pair of every mesh at recorded states with the kernel's helpers.

    Parameters
    ----------
    arrays : KernelArrays
        The run's kernel input.
    time : ndarray, shape (n,)
        Times of the states [s] (the mesh phases and error offsets are evaluated there).
    Q, V : ndarray, shape (n, nd)
        Displacements [m] and velocities [m/s].

    Returns
    -------
    PairStates
        Arrays (n, nm, MAX_PAIRS); the sum of ``force`` over the pairs of a mesh is the mesh force the kernel
        computes at that state (to rounding, 1e-12; see the module docstring for the lubricated ones).
    """
    T, Q, V = _c(time), _c(Q), _c(V)  # C-contiguous and writable: the kernels' one compiled version
    if Q.ndim != 2 or Q.shape != V.shape or Q.shape[0] != T.size:
        raise ValueError(f"Q and V must have the shape (n, nd) with n = time.size = {T.size}, {Q.shape} and "
                         f"{V.shape} were given")
    nm = arrays.H.shape[0]
    out = [np.zeros((T.size, nm, MAX_PAIRS)) for _ in range(5)]
    _evaluate(T, Q, V, _compile(arrays), _squeeze_table(arrays), _offsets(arrays), *out)
    return PairStates(*out)
