"""Fixed-step time integration of the lumped-parameter model (numba-compiled RK4).

The right-hand side is ``M q'' = f_ext - K q - C q' - sum_m F_m h_m + sum_m sum_j F_f,mj g_mj`` with the
constant bearing/gyroscopic/centripetal part as dense matrices and, for every mesh m, the force F_m summed over
the tooth pairs j in contact. Each pair knows its position x_j along the line of action (from the mesh phase
and the mesh frequency), reads its tooth stiffness, profile modification and friction from the mesh tables
(:class:`dynamics.contact.MeshLaw`), sees its own gap (half backlash minus film thickness, seed Eqs. 27-28) and
carries its own load per width w_j.

Contact law of a pair (seed Eq. 27, per pair): compression c = delta - gap - e(x) on the drive flank, or
-delta - gap - e(x) on the back flank; force ``max(k c + c_m (k / k_ref) delta', 0)`` while c > 0, zero
otherwise, so damping can never pull the teeth together ("sticking").

On a lubricated mesh the film depends on the pair's own force, and the pair's spring force solves, at every
evaluation of the right-hand side, ``F = k (c0 + h_c(x, F / b))`` with c0 = +-delta - b/2 - e(x) (tooth and film in
series at the current load: the film takes up part of the backlash, seed Eq. 28, and thins under load, which is
its compliance of seed Eq. 25). The kernel reads the solution off the film table (:func:`_film_read`): at the w
nodes the equation is explicit in c0 (c0_n = F_n / k - h_c(x, w_n)), so a walk over the nodes from the previous
step's load finds the cell, and inside it (h_c linear in log w) the scalar equation has a quadratic start and one
Halley step, exact to about 1e-14 of the force on the default grids. ``KernelArrays.contact_solve = "newton"``
selects the reference, Newton's method on the table from the previous step's force (:func:`_film_contact`,
stopped when a step is below 1e-5 of its bracket); the two agree within that tolerance. The damping acts on the
pair's series stiffness ``(1/k + (-dh_c/dF))^-1`` (seed Eq. 26). An explicit coupling, with the film of
the previous step's load, was unstable where the film is softer than the tooth (light loads: k (-dh_c/dF) >> 1,
the lagged film then oscillates from step to step) and converged only to first order in the step elsewhere
(docs/coupling.md).

Squeeze-film damping (lubricated meshes with ``prm[m, P_SQZ] > 0``): the pair's damping coefficient becomes
``c_j = c_m k/k_ref + k^2 r(x, w)/b`` (mode 1, beside the empirical damping) or ``k^2 r(x, w)/b`` (mode 2, in
place of it), with k the pair's series stiffness (tooth, Hertz and film compliance) [N/m], r = c_film/k_film^2
the film's compliance rate per unit width [m^2 s/N] (``sqtab``) and b the face width: the low-frequency damping
of a film in series with springs of total stiffness k/b per width (docs/coupling.md). It acts, like c_m, on the
mesh deflection rate and only while the pair is compressed. A pair entering contact (its load of the previous step
is w = 0) reads r at the load its contact solve gives, or gets no squeeze damping on that step if
``prm[m, P_SQE] == 0``.

The speed-controlled load acts on one DOF (the carrier rotation) as a PID: its proportional and derivative
parts are in K and C, its integral part is an extra state z' = q[load_dof] integrated with the same RK4 stages.

The step is chosen by :func:`choose_step` from the mesh period and the highest natural frequency. A state that
becomes non-finite or leaves a 10 mm bound stops the run with :class:`InstabilityError`.

Load counters: at the first RK stage of every recorded step, each tooth pair on the path of contact of a
lubricated mesh is classified by its load per width w of the previous step (columns ``L_*``): inside the
mesh's w grid, below it (0 < w < w_0), above it (w > w_0 exp((n_w - 1) dlw)) or entering (w = 0: the pair carried no
load on the previous step, e.g. it has just come into contact). The tables clamp w to the grid, so below and above
are loads the tables do not resolve. Counting reads the state only; it changes no result.

Compiled versions: numba compiles a function once per combination of its arguments' types, and None is a type of
its own. The squeeze table ``sqtab`` and the start cells ``wcell`` are therefore always arrays of a fixed dtype and
ndim, empty for none: ``sqtab`` (0, 0, 0) without squeeze damping (:func:`_squeeze_table`), ``wcell`` (0, 4) where
no pair reads a film (:func:`_no_cells`); the kernels test ``.shape[0] > 0``. The error offsets ``doff`` stay an
array or None (:func:`_offsets`): with the offsets' loop (cosines) in the mesh loop of every run, the dry and the
lubricated loops took 10-16 % more time (docs/main_job_timing.md), so the kernels compile in two versions, with and
without errors, instead of up to five (squeeze, read, errors). The skipped branches leave each run's arithmetic as it
was, bit for bit. The Python side gives every array C-contiguous and writable (:func:`_c`): a read-only or strided
array is another numba type, so another version.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

__all__ = ["KernelArrays", "InstabilityError", "choose_step", "kernel_force", "run_kernel", "advance_kernel",
           "prepare_kernel", "PreparedKernel", "MAX_PAIRS",
           "N_PARAM", "P_XS", "P_LEN", "P_PITCH", "P_PHASE", "P_HB", "P_CM", "P_KREF", "P_KCONST", "P_WIDTH",
           "P_NPAIR", "P_X0", "P_DX", "P_LUB", "P_SQZ", "P_SQE", "SQUEEZE_MODES", "squeeze_damping_rate",
           "LOAD_COLUMNS", "L_INSIDE", "L_BELOW", "L_ABOVE", "L_ENTERING", "CONTACT_SOLVES"]

# columns of the per-mesh parameter array
(P_XS, P_LEN, P_PITCH, P_PHASE, P_HB, P_CM, P_KREF, P_KCONST, P_WIDTH, P_NPAIR, P_X0, P_DX, P_LUB, P_SQZ,
 P_SQE) = range(15)
N_PARAM = 15
#: squeeze-film damping of a lubricated mesh (column ``P_SQZ``): 0 none, 1 beside the empirical mesh damping,
#: 2 in place of it; ``P_SQE`` > 0: also for a pair entering contact (load of the previous step w = 0)
SQUEEZE_MODES = ("none", "add", "replace")
MAX_PAIRS = 4
# columns of the per-mesh load counters of the lubricated tables (pair-steps of the recorded window)
L_INSIDE, L_BELOW, L_ABOVE, L_ENTERING = range(4)
LOAD_COLUMNS = ("inside", "below", "above", "entering")
# rows of the float scratch of the lubricated passes (_Compiled.sf): the cell roots' inputs and results, packed
# (S_A, S_P, S_DH, S_Y, S_EH, S_R by root), and each pair's values by slot m * MAX_PAIRS + j (S_T, S_K, ..., S_PF)
S_A, S_P, S_DH, S_Y, S_EH, S_T, S_R, S_K, S_CF, S_X, S_MU, S_DD, S_PF = range(13)
N_SCRATCH = 13
BOUND = 1e-2  # [m] any displacement beyond this is taken as numerical instability
# fast-math without the no-NaN / no-Inf assumptions, so that the instability check stays valid
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}


class KernelArrays(NamedTuple):
    """What the compiled right-hand side integrates: model matrices and mesh tables (SI units).

    ``nd`` degrees of freedom, ``nm`` meshes, ``nx`` table points along the line of action, ``nw`` loads.
    """

    minv: np.ndarray  #: inverse of the diagonal mass, (nd,) [1/kg]
    K: np.ndarray  #: constant stiffness (bearings, centripetal, load control), (nd, nd) [N/m]
    C: np.ndarray  #: constant damping and gyroscopic matrix, (nd, nd) [N s/m]
    H: np.ndarray  #: mesh deflection rows, (nm, nd) [-]
    GF0: np.ndarray  #: friction force vector at x = 0, (nm, nd) [-]
    GF1: np.ndarray  #: its change with x, (nm, nd) [1/m]
    prm: np.ndarray  #: per-mesh scalars, columns ``P_*``, (nm, N_PARAM)
    fm: float  #: mesh frequency [Hz]
    ktab: np.ndarray  #: tooth stiffness k_t(x), (nm, nx) [N/m]
    rtab: np.ndarray  #: profile modification e(x), (nm, nx) [m]
    mutab: np.ndarray  #: signed boundary friction coefficient, (nm, nx) [-]
    wgrid: np.ndarray  #: first load w0 [N/m], log step dlw [-] and size n_w of each mesh's geometric w grid, (nm, 3)
    hctab: np.ndarray  #: film thickness, (nm, nx, nw) [m]
    fwtab: np.ndarray  #: signed friction per width, (nm, nx, nw) [N/m]
    cotab: np.ndarray  #: film compliance, (nm, nx, nw) [m/N]
    fext: np.ndarray  #: external force, (nd,) [N]
    load_dof: int = -1  #: DOF of the speed-controlled load (-1: none)
    load_integral: float = 0.0  #: integral gain of the load's speed control [N/(m s)]
    load_integral_state: float = 0.0  #: the control's integral state z at the start [m s]
    #: film compliance rate c_film/k_film^2 per unit width, (nm, nx, nw) [m^2 s/N]; None: zeros (read only
    #: where ``prm[m, P_SQZ] > 0``; the kernel gets an empty table without it, :func:`_squeeze_table`)
    sqtab: np.ndarray | None = None
    #: error offsets of the mesh deflections, harmonic terms (amplitude [m], frequency [Hz], phase [rad]) per mesh,
    #: ``e_m(t) = sum_k a cos(2 pi f t + phase)`` (frequency 0: a constant offset), (nm, n_terms, 3); None: none
    doff: np.ndarray | None = None
    #: how a lubricated pair's contact equation is solved: ``"read"`` (default) reads it off the film table's
    #: nodes, ``"newton"`` iterates on it (the reference of the read; see the module docstring), ``"series"`` is the
    #: read with the cell's root by its inverse series (:func:`_cell_series`, no exponential)
    contact_solve: str = "read"


#: the lubricated pairs' contact solves (:class:`KernelArrays` ``contact_solve``)
CONTACT_SOLVES = ("read", "newton", "series")


class _Compiled(NamedTuple):
    """The sparse form of :class:`KernelArrays` that the compiled kernel reads."""

    minv: np.ndarray
    ptr: np.ndarray
    idx: np.ndarray
    kval: np.ndarray
    cval: np.ndarray
    fext: np.ndarray
    hidx: np.ndarray
    hval: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    prm: np.ndarray
    fm: float
    ktab: np.ndarray
    rtab: np.ndarray
    mutab: np.ndarray
    wgrid: np.ndarray
    hctab: np.ndarray
    fwtab: np.ndarray
    cotab: np.ndarray
    load_dof: int
    film: np.ndarray  #: the distinct film tables, h_c, compliance, friction per node (nt, nx, nw, 3)
    fh0: np.ndarray  #: their h_c at the lightest load, (nt, nx) [m]
    fmap: np.ndarray  #: each mesh's film table, (nm,)
    fnode: np.ndarray  #: a lubricated mesh's pair force at the w grid's nodes, b w0 exp(n dlw), (nm, nw) [N]
    fexp: np.ndarray  #: per mesh exp(dlw / 2), 1 / w0 [m/N], 1 / dlw, c_m / k_ref [s], last load [N/m] (_node_forces)
    newton: bool  #: the lubricated pairs' reference Newton solve (:func:`_lubricated_pair`) instead of the read
    series: bool = False  #: the read with the cell's root by its series (:func:`_cell_series`, ``"series"``)
    #: scratch of the lubricated pairs' three passes in :func:`_rhs` (:func:`_walk_pair`), rows ``S_*`` by slot
    #: m * MAX_PAIRS + j or by root, (N_SCRATCH, nm * MAX_PAIRS); and their cells, rows x node, load cell, kind
    #: (0 no contact, 1 load position fixed, 2 + r the cell's root r), flank, (4, nm * MAX_PAIRS)
    sf: np.ndarray | None = None
    si: np.ndarray | None = None


class InstabilityError(RuntimeError):
    """The time integration diverged (non-finite or unbounded state)."""


def choose_step(mesh_frequency: float, highest_frequency: float, *, steps_per_mesh: int = 48,
                steps_per_mode: int = 10) -> float:
    """Time step [s]: at most 1/steps_per_mesh of the mesh period and 1/steps_per_mode of the shortest period.

    RK4 is stable for omega dt < 2.8; 10 steps per period of the highest mode gives omega dt = 0.63.
    """
    if not (mesh_frequency > 0 and math.isfinite(mesh_frequency)):
        raise ValueError(f"mesh_frequency must be positive and finite, {mesh_frequency!r} was given")
    return min(1.0 / (steps_per_mesh * mesh_frequency), 1.0 / (steps_per_mode * highest_frequency))


@nb.njit(cache=True, fastmath=_FAST)
def _interp(table, m, x, x0, dx, nx):
    r = (x - x0) / dx
    if r <= 0.0:
        return table[m, 0]
    if r >= nx - 1:
        return table[m, nx - 1]
    i = int(r)
    f = r - i
    return table[m, i] * (1.0 - f) + table[m, i + 1] * f


@nb.njit(cache=True, fastmath=_FAST)
def _load_position(w, w0, dlw, nw):
    """Fractional index of load ``w`` on a geometric grid w0 exp(k dlw), k = 0..nw-1, clamped to the grid (a load
    w <= w0, an entering pair's w = 0 included, reads the first node)."""
    if w <= w0 or dlw <= 0.0:
        return 0.0
    s = math.log(w / w0) / dlw
    return s if s < nw - 1 else nw - 1.0


@nb.njit(cache=True, fastmath=_FAST)
def _cell(x, x0, dx, nx):
    """Lower node i, upper node i1 and weight f of position x on the uniform x grid x0 + i dx (clamped)."""
    r = (x - x0) / dx
    if r < 0.0:
        r = 0.0
    if r > nx - 1:
        r = nx - 1.0
    if nx < 2:
        return 0, 0, 0.0
    i = min(int(r), nx - 2)
    return i, i + 1, r - i


@nb.njit(cache=True, fastmath=_FAST)
def _at(table, m, i, i1, f, s, nw):
    """Bilinear interpolation of ``table[m]`` between x nodes i, i1 (weight f) at load index s."""
    return _at_slope(table, m, i, i1, f, s, nw)[0]


@nb.njit(cache=True, fastmath=_FAST)
def _at_slope(table, m, i, i1, f, s, nw):
    """:func:`_at` and its derivative along the load index s (the table is linear in s between nodes; 0 where s
    is clamped to the grid's ends)."""
    if nw < 2:
        return table[m, i, 0] * (1 - f) + table[m, i1, 0] * f, 0.0
    k = min(int(s), nw - 2)
    g = s - k
    lo = table[m, i, k] * (1 - f) + table[m, i1, k] * f
    up = table[m, i, k + 1] * (1 - f) + table[m, i1, k + 1] * f
    return lo * (1 - g) + up * g, (up - lo) if 0.0 < s < nw - 1.0 else 0.0


@nb.njit(cache=True, fastmath=_FAST)
def _film_contact(hctab, m, i, i1, f, w0, dlw, nw, k, c_drive, c_back, guess, width):
    """Spring force of a lubricated tooth pair: F = k (c0 + h_c(F / b)) on the first flank that closes.

    Tooth (stiffness k [N/m], Hertz included) and film in series, at the pair's current load: the film of
    thickness h_c(x, w) [m] takes up part of the half backlash (seed Eq. 28) and thins as the pair's force grows
    (its compliance -dh_c/dF, seed Eq. 25). c0 = +-delta - b/2 - e [m] is the flank's compression without film.
    Newton's method on g(F) = F - k (c0 + h_c(F / b)) with the exact slope of the table (linear in log w between
    its nodes), inside the bracket [0, k (c0 + h_c(w_0))] (h_c(w_0), the film of the lightest tabulated load, is
    the thickest), from the pair's force of the previous step (``guess`` [N]); bisection when a step leaves the
    bracket; stopped when a step is below 1e-5 of the bracket's upper end (the returned load position is that of
    the last evaluation, within that step of F).

    Returns
    -------
    (F [N] >= 0, load position of F / b on the w grid, flank: +1 drive, -1 back, 0 no contact)
    """
    h_max = hctab[m, i, 0] * (1 - f) + hctab[m, i1, 0] * f
    flank = 1
    c0 = c_drive
    if c0 + h_max <= 0.0:
        flank = -1
        c0 = c_back
        if c0 + h_max <= 0.0:
            return 0.0, 0.0, 0
    hi = k * (c0 + h_max)
    lo = 0.0
    tol = 1e-5 * hi
    F = min(max(guess, 0.0), hi)
    s = 0.0
    for _ in range(40):
        s = _load_position(F / width, w0, dlw, nw)
        h, h_s = _at_slope(hctab, m, i, i1, f, s, nw)
        g = F - k * (c0 + h)
        if g > 0.0:
            hi = F
        else:
            lo = F
        slope = 1.0 - k * h_s / (F * dlw) if (h_s != 0.0 and F > 0.0) else 1.0
        F_new = F - g / slope
        if not (lo <= F_new <= hi):
            F_new = 0.5 * (lo + hi)
        step = abs(F_new - F)
        F = F_new
        if step <= tol:
            break
    return F, s, flank


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy")
def _film_read(film, fh0, fnode, fexp, tm, m, i, i1, f, w0, dlw, nw, k, c_drive, c_back, w, series=False):
    """:func:`_film_contact` read off the w grid's nodes: the same equation F = k (c0 + h_c(F / b)), solved
    without iterating on the table.

    At a w node n the equation is explicit in c0: c0_n = F_n / k - h_c(x, w_n), F_n = b w_n (``fnode``); it
    increases with n where the film thins under load. A walk over the nodes from the cell of the previous step's
    load ``w`` [N/m] finds the cell with c0_n <= c0 < c0_(n+1) (lighter than the first node or heavier than the
    last: the clamped film, F linear in c0). Inside it the film is linear in t = s - n and F = F_n exp(dlw t),
    so the equation is the scalar F_n exp(dlw t) / k = c0 + h_n + (h_(n+1) - h_n) t of :func:`_cell_root`.
    ``film[tm]`` holds mesh m's table of h_c (column 0), ``fh0[tm]`` its first load's h_c. ``series``: the
    cell's root by :func:`_cell_series` (``contact_solve="series"``).

    Returns
    -------
    (F [N] >= 0, cell n and weight t of the load position s = n + t on the w grid, flank as
    :func:`_film_contact`)
    """
    return _film_solve(film, fh0, fnode, fexp, tm, m, i, i1, f, dlw, nw, k, c_drive, c_back,
                       _start_cell(w, w0, fexp, m, nw - 1), series)


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _start_cell(w, w0, fexp, m, top):
    """The cell floor(log(w / w0) / dlw) of load w [N/m] on mesh m's w grid, clamped to [0, top]: where the walk
    of :func:`_film_read` starts (0 for w <= w0, an entering pair's w = 0 included)."""
    if w > w0 and top > 0:
        return min(int(math.log(w * fexp[m, 1]) * fexp[m, 2]), top)
    return 0


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _closing_flank(fh0, tm, i, i1, f, c_drive, c_back):
    """The film of the lightest tabulated load at the pair's x cell, h_n [m], the flank that closes (1 drive, -1
    back, 0 neither: no contact) and its approach c0 [m] (c_back where neither closes): the first test of
    :func:`_film_solve` and :func:`_walk_pair`."""
    h_n = fh0[tm, i] * (1 - f) + fh0[tm, i1] * f
    if c_drive + h_n <= 0.0:
        return h_n, (0 if c_back + h_n <= 0.0 else -1), c_back
    return h_n, 1, c_drive


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _film_solve(film, fh0, fnode, fexp, tm, m, i, i1, f, dlw, nw, k, c_drive, c_back, n, series=False):
    """:func:`_film_read` with the walk starting at cell ``n`` (:func:`_start_cell` of the previous step's load,
    which the kernel computes once per step for its four stages); returns what it returns. ``series``: the cell's
    root by :func:`_cell_series` (no exponential, no square root) instead of :func:`_cell_root`."""
    h_n, flank, c0 = _closing_flank(fh0, tm, i, i1, f, c_drive, c_back)
    if flank == 0:
        return 0.0, 0, 0.0, 0
    kinv = 1.0 / k
    top = nw - 1
    if n > 0:
        h_n = film[tm, i, n, 0] * (1 - f) + film[tm, i1, n, 0] * f
    while n > 0 and fnode[m, n] * kinv - h_n > c0:
        n -= 1
        h_n = film[tm, i, n, 0] * (1 - f) + film[tm, i1, n, 0] * f
    if fnode[m, n] * kinv - h_n > c0:  # lighter than the first node: the film of w_0
        return k * (c0 + h_n), 0, 0.0, flank
    h_up = h_n
    while n < top:
        h_up = film[tm, i, n + 1, 0] * (1 - f) + film[tm, i1, n + 1, 0] * f
        if fnode[m, n + 1] * kinv - h_up > c0:
            break
        n += 1
        h_n = h_up
    if n == top:  # heavier than the last node: the film of the heaviest load
        return k * (c0 + h_n), max(top - 1, 0), 1.0 if top > 0 else 0.0, flank
    p = c0 + h_n
    dh = h_up - h_n
    if series:
        t = _cell_series(fnode[m, n] * kinv, p, dh, dlw)
    else:
        t = _cell_root(fnode[m, n] * kinv, p, dh, dlw, fexp[m, 0])
    return k * (p + dh * t), n, t, flank


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _film_at(film, tm, i, i1, f, n, g, nw, col):
    """Column ``col`` of the film table ``film[tm]`` read bilinearly at x nodes i, i1 (weight f) and load cell n,
    weight g (as :func:`_at` at s = n + g)."""
    n1 = n + 1 if n + 1 < nw else n
    lo = film[tm, i, n, col] * (1 - f) + film[tm, i1, n, col] * f
    up = film[tm, i, n1, col] * (1 - f) + film[tm, i1, n1, col] * f
    return lo * (1 - g) + up * g


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _exp_near(u):
    """exp(u) [-] without a library call (so that a loop of them vectorises): the Taylor polynomial of degree 13 of
    exp(u / 4), squared twice; within 7e-16 of exp(u) for |u| <= 0.2, 5e-15 for |u| <= 2 (against 40-digit values,
    mpmath)."""
    v = 0.25 * u
    r = 1.0 + v * (1.0 + v * (1.0 / 2 + v * (1.0 / 6 + v * (1.0 / 24 + v * (1.0 / 120 + v * (1.0 / 720 + v * (
        1.0 / 5040 + v * (1.0 / 40320 + v * (1.0 / 362880 + v * (1.0 / 3628800 + v * (1.0 / 39916800 + v * (
            1.0 / 479001600 + v * (1.0 / 6227020800)))))))))))))
    r = r * r
    return r * r


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _cell_root(a, p, dh, y, e_half):
    """Root t in [0, 1] of phi(t) = a exp(y t) - p - dh t, given phi(0) <= 0 < phi(1) [-].

    Start: the root of the quadratic through exp(y t) at t = 0, 1/2, 1 (``e_half`` = exp(y / 2)), whose error in
    exp(y t) is below y^3 / 125, so that t is within y^2 / 125 of the root where the film thins under load
    (dh <= 0); then one Halley step (cubic convergence): t within about y^8 / 8e6, the force within about
    y^9 / 8e6 (1e-14 for the default grids, y ~ 0.16; 2e-11 at y = 0.4). The step's exponential is exp(y / 2)
    times :func:`_exp_near` (no library call, so that :func:`_cell_roots` vectorises over the pairs).
    """
    u = e_half - 1.0
    qa = a * 2.0 * u * u
    qb = a * (2.0 * u - u * u) - dh
    qc = a - p
    den = qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))
    t = -2.0 * qc / den if den > 0.0 else 0.0
    ex = a * e_half * _exp_near(y * t - 0.5 * y)
    g = ex - p - dh * t
    g1 = y * ex - dh
    den = 2.0 * g1 * g1 - g * y * y * ex
    if den > 0.0:
        t -= 2.0 * g * g1 / den
    return min(max(t, 0.0), 1.0)


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _cell_series(a, p, dh, y):
    """:func:`_cell_root`'s root t in [0, 1] of a exp(y t) = p + dh t by the reversion of its series (degree 6),
    without an exponential, a square root or a second division [-].

    With z = (p - a) / L, L = a y - dh > 0 and eps = a y^2 / (2 L) <= y / 2, the equation is
    z = t + eps sum_(n>=2) 2 y^(n-2) t^n / n!, whose inverse series is t = z - eps z^2 + eps (6 eps - y) z^3 / 3
    - eps (60 eps^2 - 20 eps y + y^2) z^4 / 12 + ... (Lagrange inversion; the terms to z^6 are taken). Its error
    is about 0.14 eps y^5 in t at most; the force k (p + dh t) moves by k |dh| times that.
    """
    inv = 1.0 / (a * y - dh)
    z = (p - a) * inv
    e = 0.5 * a * y * y * inv
    e2 = e * e
    y2 = y * y
    c3 = e * (6.0 * e - y) / 3.0
    c4 = -e * (60.0 * e2 - 20.0 * e * y + y2) / 12.0
    c5 = -e * (-840.0 * e2 * e + 420.0 * e2 * y - 50.0 * e * y2 + y2 * y) / 60.0
    c6 = -e * (15120.0 * e2 * e2 - 10080.0 * e2 * e * y + 1960.0 * e2 * y2 - 112.0 * e * y2 * y + y2 * y2) / 360.0
    t = z * (1.0 + z * (-e + z * (c3 + z * (c4 + z * (c5 + z * c6)))))
    return min(max(t, 0.0), 1.0)


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _walk_pair(sf, si, slot, film, fh0, fnode, tm, m, i, i1, f, nw, k, c_drive, c_back, n, r, y, eh):
    """The first pass of a lubricated pair in :func:`_rhs`: :func:`_film_solve`'s flank and walk from cell ``n``,
    its cell's equation times k, F_n exp(y t) = k (c0 + h_n) + k (h_(n+1) - h_n) t (load step y = dlw, ``eh`` =
    exp(y / 2); the root t is that of :func:`_film_solve`'s equation, whose terms it scales by k) left in the scratch
    for the roots of all pairs in one loop, packed: root ``r`` in column r of ``sf`` rows ``S_A, S_P, S_DH, S_Y,
    S_EH`` (a = F_n, p, dh); ``si`` rows x node, load cell, kind, flank at ``slot``; kind 0: no contact, 1: the load
    position is fixed (lighter than the first node: t = 0, heavier than the last: t = 1 in the last cell; c0 + h_n
    in ``S_PF``, t in ``S_T`` at ``slot``), 2 + r: the cell's root r. Returns the next root's column (r + 1 after a
    root, else r). The walk of :func:`_film_solve` with its tests F_n / k - h_n <= c0 multiplied by k (no division),
    so the same cell except where a node's test is within rounding of equality (where both cells give the same
    force)."""
    si[0, slot] = i
    h_n, flank, c0 = _closing_flank(fh0, tm, i, i1, f, c_drive, c_back)
    if flank == 0:
        si[2, slot] = 0
        return r
    si[3, slot] = flank
    top = nw - 1
    if 0 < n < top - 1:  # the walk's usual end, a cell below, this one or one above, without branches
        hm = film[tm, i, n - 1, 0] * (1 - f) + film[tm, i1, n - 1, 0] * f
        h0 = film[tm, i, n, 0] * (1 - f) + film[tm, i1, n, 0] * f
        h1 = film[tm, i, n + 1, 0] * (1 - f) + film[tm, i1, n + 1, 0] * f
        h2 = film[tm, i, n + 2, 0] * (1 - f) + film[tm, i1, n + 2, 0] * f
        bm = int(fnode[m, n - 1] <= k * (c0 + hm))
        b0 = int(fnode[m, n] <= k * (c0 + h0))
        b1 = int(fnode[m, n + 1] <= k * (c0 + h1))
        b2 = int(fnode[m, n + 2] <= k * (c0 + h2))
        if ((b0 & (1 - (b1 & b2))) | (bm & (1 - b0))) != 0:
            step = b0 + (b0 & b1) - 1  # the cell n - 1, n or n + 1; its nodes' films without reading them again
            h_n = hm if step < 0 else (h0 if step == 0 else h1)
            h_up = h0 if step < 0 else (h1 if step == 0 else h2)
            return _root_inputs(sf, si, slot, r, n + step, fnode[m, n + step], k * (c0 + h_n), k * (h_up - h_n),
                                y, eh)
    if n > 0:
        h_n = film[tm, i, n, 0] * (1 - f) + film[tm, i1, n, 0] * f
    while n > 0 and fnode[m, n] > k * (c0 + h_n):
        n -= 1
        h_n = film[tm, i, n, 0] * (1 - f) + film[tm, i1, n, 0] * f
    if fnode[m, n] > k * (c0 + h_n):  # lighter than the first node: the film of w_0
        si[1, slot], si[2, slot] = 0, 1
        sf[S_PF, slot], sf[S_T, slot] = c0 + h_n, 0.0
        return r
    h_up = h_n
    while n < top:
        h_up = film[tm, i, n + 1, 0] * (1 - f) + film[tm, i1, n + 1, 0] * f
        if fnode[m, n + 1] > k * (c0 + h_up):
            break
        n += 1
        h_n = h_up
    if n == top:  # heavier than the last node: the film of the heaviest load
        si[1, slot], si[2, slot] = max(top - 1, 0), 1
        sf[S_PF, slot], sf[S_T, slot] = c0 + h_n, 1.0 if top > 0 else 0.0
        return r
    return _root_inputs(sf, si, slot, r, n, fnode[m, n], k * (c0 + h_n), k * (h_up - h_n), y, eh)


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _root_inputs(sf, si, slot, r, n, a, p, dh, y, eh):
    """Root r's equation a exp(y t) = p + dh t of the pair at ``slot`` (load cell n) into the packed scratch
    (:func:`_walk_pair`); returns r + 1."""
    si[1, slot], si[2, slot] = n, 2 + r
    sf[S_A, r], sf[S_P, r], sf[S_DH, r], sf[S_Y, r], sf[S_EH, r] = a, p, dh, y, eh
    return r + 1


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def _cell_roots(sf, count, series):
    """The second pass: the cell roots 0..count-1 of the packed scratch (:func:`_walk_pair`) in one loop without
    branches, so that the roots of different pairs overlap (each alone waits on its square root, exponential and
    divisions) and the compiler vectorises it (4 roots per AVX2 instruction; ``count`` a multiple of 4: the columns
    past the pairs' roots hold finite inputs of earlier evaluations or of :func:`_scratch` and are not read)."""
    if series:
        for r in range(count):
            sf[S_R, r] = _cell_series(sf[S_A, r], sf[S_P, r], sf[S_DH, r], sf[S_Y, r])
    else:
        for r in range(count):
            sf[S_R, r] = _cell_root(sf[S_A, r], sf[S_P, r], sf[S_DH, r], sf[S_Y, r], sf[S_EH, r])



@nb.njit(cache=True, fastmath=_FAST)
def _lubricated_pair_newton(hctab, cotab, fwtab, fexp, sqtab, prm, wgrid, m, x, k, e, d, dd, w):
    """The reference path of a lubricated tooth pair (``contact_solve="newton"``): its spring force by
    :func:`_film_contact` on the separate (nm, nx, nw) tables, then its force by :func:`_pair_force`.

    Returns the contact force [N], the spring force [N] (the load its film carries) and the signed friction per
    width [N/m] of the pair at position x [m] (tooth stiffness k [N/m], profile modification e [m], mesh
    deflection d [m] and rate dd [m/s], the load per width of the previous step w [N/m]); the kernel's own path,
    the read, does the same with :func:`_film_read` in :func:`_rhs`'s pair loop.
    """
    hb, width, nw = prm[m, P_HB], prm[m, P_WIDTH], int(wgrid[m, 2])
    ci, ci1, cf = _cell(x, prm[m, P_X0], prm[m, P_DX], hctab.shape[1])
    spring, sw, flank = _film_contact(hctab, m, ci, ci1, cf, wgrid[m, 0], wgrid[m, 1], nw, k, d - hb - e,
                                      -d - hb - e, w * width, width)
    return _pair_force(spring, flank, _at(cotab, m, ci, ci1, cf, sw, nw), k, dd, w, fexp, sqtab, prm, m, ci, ci1,
                       cf, sw, nw), spring, _at(fwtab, m, ci, ci1, cf, sw, nw)


@nb.njit(cache=True, fastmath=_FAST, inline="always")
def _dry_pair_force(k, cj, c_drive, c_back, dd):
    """A dry tooth pair's force [N]: spring k [N/m] on the closure of the drive flank ``c_drive`` or, if that is
    open, of the back flank ``c_back`` [m], with the damping cj [N s/m] on the deflection rate dd [m/s]; the
    contact only pushes (no tension), and zero inside the backlash."""
    if c_drive > 0.0:
        return max(k * c_drive + cj * dd, 0.0)
    if c_back > 0.0:
        return -max(k * c_back - cj * dd, 0.0)
    return 0.0


@nb.njit(cache=True, fastmath=_FAST, inline="always")
def _pair_force(spring, flank, co, k, dd, w, fexp, sqtab, prm, m, ci, ci1, cf, sw, nw):
    """Contact force [N] of a lubricated pair from its spring force [N], flank and film compliance co [m/N], at
    tooth stiffness k [N/m], deflection rate dd [m/s] and previous load w [N/m]: the damping acts on the series
    stiffness of tooth and film (``fexp[m, 3]`` = c_m / k_ref [s]), with the squeeze term of ``sqtab`` read at
    the pair's x cell (ci, ci1, cf) and load position sw where the mesh has one (module docstring)."""
    # tooth and film in series: the pair's stiffness k / (1 + k co) for the damping. sqtab empty (no squeeze
    # anywhere, :func:`_squeeze_table`): c_m/k_ref times it as (c_m/k_ref k) / (1 + k co), the operations that the
    # compiler made of it when the kernel was compiled without the squeeze term, so that the force stays the same
    # bit for bit (the series stiffness has one use there, no rounded quotient of its own)
    if sqtab.shape[0] == 0:
        cj = k * fexp[m, 3] / (1.0 + k * co)
    else:
        k = k / (1.0 + k * co)
        cj = k * fexp[m, 3]
        sq = prm[m, P_SQZ]
        if sq > 0.0 and (w > 0.0 or prm[m, P_SQE] > 0.0):
            # the film in series with the pair's springs: k_total^2 (c/k^2) per width times width
            cs = k * k * _at(sqtab, m, ci, ci1, cf, sw, nw) / prm[m, P_WIDTH]
            cj = cs if sq > 1.5 else cj + cs
    if flank > 0:
        return max(spring + cj * dd, 0.0)
    if flank < 0:
        return -max(spring - cj * dd, 0.0)
    return 0.0


@nb.njit(cache=True, fastmath=_FAST)
def _constant_mesh(d, dd, hb, cm, kconst):
    """Force [N] of a mesh that is one constant spring kconst [N/m] with damping cm [N s/m] and half backlash
    hb [m], at deflection d [m] and rate dd [m/s] (either flank; no pull)."""
    c = d - hb
    f = 0.0
    if c > 0.0:
        f = max(kconst * c + cm * dd, 0.0)
    elif -d - hb > 0.0:
        f = -max(kconst * (-d - hb) - cm * dd, 0.0)
    return f


@nb.njit(cache=True, fastmath=_FAST, inline="always")
def _mesh_deflection(m, t, q, v, hidx, hval, nh, doff):
    """Deflection d [m] of mesh m along its line of action and its rate dd [m/s]: ``d = h_m q + e_m(t)``.

    ``e_m(t) = sum_k a_mk cos(2 pi f_mk t + phi_mk)`` is the mesh's error offset (``KernelArrays.doff``: pin
    position errors, run-out; :mod:`dynamics.errors`), ``dd = h_m v + e_m'(t)``. ``doff`` None: d = h_m q (numba
    prunes the branch; the kernel without errors is the same bit for bit; an empty (nm, 0, 3) array gives the same
    numbers with the loop compiled in, 10-16 % slower: module docstring). Inlined into its callers
    (``inline="always"``), as the compiler inlines the version without the loop by itself.
    """
    d = 0.0
    dd = 0.0
    for p in range(nh):
        d += hval[m, p] * q[hidx[m, p]]
        dd += hval[m, p] * v[hidx[m, p]]
    if doff is not None:
        for k in range(doff.shape[1]):
            a = doff[m, k, 0]
            if a == 0.0:  # most terms touch few meshes (a run-out only its member's): no trigonometry for them
                continue
            w = 2.0 * math.pi * doff[m, k, 1]
            arg = w * t + doff[m, k, 2]
            d += a * math.cos(arg)
            dd -= a * w * math.sin(arg)
    return d, dd


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _read_walks(s_, m, ph, d, dd, wstate, wnew, wcell, r):
    """The first pass of :func:`_rhs` over the pairs of lubricated mesh m (the read) at mesh phase ph, deflection
    d [m] and rate dd [m/s]: each pair's tooth stiffness, profile modification and x cell, and its walk
    (:func:`_walk_pair`) into the scratch ``s_.sf``, ``s_.si``, its root (if any) at column ``r`` and on; a pair
    past the path of contact gets no load. Returns the next root's column."""
    prm, ktab, rtab, mutab, wgrid, fexp = s_.prm, s_.ktab, s_.rtab, s_.mutab, s_.wgrid, s_.fexp
    sf, si = s_.sf, s_.si
    nx = ktab.shape[1]
    hb, x0, dx = prm[m, P_HB], prm[m, P_X0], prm[m, P_DX]
    tm, nw = max(s_.fmap[m], 0), int(wgrid[m, 2])  # indices known >= 0: no wrap-around code for negative ones
    for j in range(int(prm[m, P_NPAIR])):
        slot = m * MAX_PAIRS + j
        s = (ph + j) * prm[m, P_PITCH]
        if s > prm[m, P_LEN]:
            wnew[m, j] = 0.0
            si[2, slot] = 0
            continue
        x = prm[m, P_XS] + s
        ci, ci1, cf = _cell(x, x0, dx, nx)
        ci, ci1 = max(ci, 0), max(ci1, 0)  # (they are)
        k = ktab[m, ci] * (1 - cf) + ktab[m, ci1] * cf  # the values of _interp
        e = rtab[m, ci] * (1 - cf) + rtab[m, ci1] * cf
        if wcell.shape[0] > 0:
            n0 = wcell[m, j]
        else:
            n0 = _start_cell(wstate[m, j], wgrid[m, 0], fexp, m, nw - 1)
        r = _walk_pair(sf, si, slot, s_.film, s_.fh0, s_.fnode, tm, m, ci, ci1, cf, nw, k, d - hb - e, -d - hb - e,
                       n0, r, wgrid[m, 1], fexp[m, 0])
        sf[S_K, slot], sf[S_CF, slot], sf[S_X, slot] = k, cf, x
        sf[S_MU, slot], sf[S_DD, slot] = mutab[m, ci] * (1 - cf) + mutab[m, ci1] * cf, dd
    return r


@nb.njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _lubricated_forces(s_, wstate, acc, force, wnew, sqtab):
    """The third pass of :func:`_rhs` over the lubricated meshes (the read): each pair's spring force at its cell's
    root (:func:`_walk_pair`, :func:`_cell_roots`), its film reads, contact force and friction; the mesh forces
    and their generalised forces. The equations of :func:`_film_solve` and the pair loop, except that a
    mesh's friction forces are summed over its pairs (their sum and their moment in x) before they are spread
    over the DOFs, with its contact force, in one loop."""
    hidx, hval, g0, g1, prm = s_.hidx, s_.hval, s_.g0, s_.g1, s_.prm
    film, fmap, fexp, wgrid, sf, si = s_.film, s_.fmap, s_.fexp, s_.wgrid, s_.sf, s_.si
    nh = hidx.shape[1]
    for m in range(hidx.shape[0]):
        if prm[m, P_KCONST] > 0.0 or prm[m, P_LUB] <= 0.0:
            continue
        width = prm[m, P_WIDTH]
        inv_width = 1.0 / width
        tm, nw = max(fmap[m], 0), int(wgrid[m, 2])  # indices known >= 0: no wrap-around code for negative ones
        total = 0.0
        fs = 0.0  # the friction forces' sum [N] and moment in x [N m]
        fx = 0.0
        for j in range(int(prm[m, P_NPAIR])):
            slot = m * MAX_PAIRS + j
            kind = si[2, slot]
            if kind == 0:  # past the path of contact or not in contact
                wnew[m, j] = 0.0
                continue
            ci, n, flank = max(si[0, slot], 0), max(si[1, slot], 0), si[3, slot]
            ci1 = ci + 1 if ci + 1 < film.shape[1] else ci
            cf, k = sf[S_CF, slot], sf[S_K, slot]
            if kind >= 2:  # root kind - 2 of the packed scratch (its p and dh are times k: the spring force at t)
                g = sf[S_R, kind - 2]
                spring = sf[S_P, kind - 2] + sf[S_DH, kind - 2] * g
            else:  # a fixed load position: the clamped film, dh = 0
                g = sf[S_T, slot]
                spring = k * sf[S_PF, slot]
            fw = _film_at(film, tm, ci, ci1, cf, n, g, nw, 2)
            w = wstate[m, j]
            f = _pair_force(spring, flank, _film_at(film, tm, ci, ci1, cf, n, g, nw, 1), k, sf[S_DD, slot], w, fexp,
                            sqtab, prm, m, ci, ci1, cf, n + g, nw)
            wnew[m, j] = spring * inv_width
            total += f
            if f != 0.0:
                ff = sf[S_MU, slot] * abs(f) + fw * width
                fs += ff
                fx += ff * sf[S_X, slot]
        force[m] = total
        for p in range(nh):
            acc[hidx[m, p]] += fs * g0[m, p] + fx * g1[m, p] - total * hval[m, p]



@nb.njit(cache=True, fastmath=_FAST, _nrt=False)
def _rhs(t, q, v, s_, wstate, acc, force, wnew, load_force, sqtab, doff, wcell):
    """The accelerations ``acc`` [m/s^2] at (t, q, v), the mesh forces ``force`` [N] and the pairs' loads per width
    ``wnew`` [N/m]; ``wcell``: the cells :func:`_start_cell` of the loads ``wstate`` (:func:`_start_cells`, the same
    in the four stages of a step), or empty (0, 4): computed here. ``sqtab`` and ``wcell`` are always arrays, empty
    for none, ``doff`` an array or None (module docstring, compiled versions). Compiled without reference counting
    (``_nrt=False``: it allocates nothing, and the counting of its many array reads cost 14 % of the dry loop, 20 %
    of the lubricated one); the film helpers are inlined into it (``inline="always"``). The lubricated meshes' read goes
    in three passes: the walks of all their pairs (:func:`_read_walks`), the cell roots of all pairs in one loop
    without branches (:func:`_cell_roots`, which vectorises) and the forces (:func:`_lubricated_forces`)."""
    minv, ptr, idx, kval, cval, fext = s_.minv, s_.ptr, s_.idx, s_.kval, s_.cval, s_.fext
    hidx, hval, g0, g1, prm, fm = s_.hidx, s_.hval, s_.g0, s_.g1, s_.prm, s_.fm
    ktab, rtab, mutab, wgrid = s_.ktab, s_.rtab, s_.mutab, s_.wgrid
    fexp, sf = s_.fexp, s_.sf
    load_dof = s_.load_dof
    count = nb.int64(-1)  # the pairs' cell roots in the scratch (_read_walks); -1: no mesh read; int64: one version
    nd = q.size
    nm = hidx.shape[0]
    nh = hidx.shape[1]
    nx = ktab.shape[1]
    for i in range(nd):
        s = fext[i]
        for p in range(ptr[i], ptr[i + 1]):
            j = idx[p]
            s -= kval[p] * q[j] + cval[p] * v[j]
        acc[i] = s
    if load_dof >= 0:
        acc[load_dof] += load_force
    for m in range(nm):
        d, dd = _mesh_deflection(m, t, q, v, hidx, hval, nh, doff)
        hb = prm[m, P_HB]
        cm = prm[m, P_CM]
        kconst = prm[m, P_KCONST]
        total = 0.0
        if kconst > 0.0:
            total = _constant_mesh(d, dd, hb, cm, kconst)
        else:
            ph = fm * t + prm[m, P_PHASE]
            ph = ph - math.floor(ph)
            pitch = prm[m, P_PITCH]
            length = prm[m, P_LEN]
            kref = prm[m, P_KREF]
            width = prm[m, P_WIDTH]
            lub = prm[m, P_LUB] > 0.0
            x0 = prm[m, P_X0]
            dx = prm[m, P_DX]
            if lub and not s_.newton:  # the read's first pass; the roots and forces follow (_lubricated_forces)
                count = _read_walks(s_, m, ph, d, dd, wstate, wnew, wcell, max(count, 0))
                continue
            for j in range(int(prm[m, P_NPAIR])):
                s = (ph + j) * pitch
                if s > length:
                    wnew[m, j] = 0.0
                    continue
                x = prm[m, P_XS] + s
                k = _interp(ktab, m, x, x0, dx, nx)
                e = _interp(rtab, m, x, x0, dx, nx)
                fw = 0.0
                f = 0.0
                if lub:  # the reference: Newton's method on the tables
                    f, spring, fw = _lubricated_pair_newton(s_.hctab, s_.cotab, s_.fwtab, fexp, sqtab, prm, wgrid, m,
                                                            x, k, e, d, dd, wstate[m, j])
                    wnew[m, j] = spring / width  # the load the film carries: the spring force it was solved with
                else:
                    f = _dry_pair_force(k, cm * k / kref, d - hb - e, -d - hb - e, dd)
                    wnew[m, j] = abs(f) / width
                total += f
                if f != 0.0:
                    ff = _interp(mutab, m, x, x0, dx, nx) * abs(f) + fw * width
                    if ff != 0.0:
                        for p in range(nh):
                            acc[hidx[m, p]] += ff * (g0[m, p] + x * g1[m, p])
        force[m] = total
        for p in range(nh):
            acc[hidx[m, p]] -= total * hval[m, p]
    if count >= 0:
        _cell_roots(sf, (count + 3) & -4, s_.series)  # whole vectors: count rounded up to a multiple of 4
        _lubricated_forces(s_, wstate, acc, force, wnew, sqtab)
    for i in range(nd):
        acc[i] *= minv[i]


@nb.njit(cache=True, fastmath=_FAST)
def _count_loads(t, s_, wstate, counts, extremes):
    """Classify the table load w of every pair on the path of contact of a lubricated mesh (see module doc)."""
    prm, wgrid = s_.prm, s_.wgrid
    for m in range(prm.shape[0]):
        if prm[m, P_KCONST] > 0.0 or prm[m, P_LUB] <= 0.0:
            continue
        ph = s_.fm * t + prm[m, P_PHASE]
        ph = ph - math.floor(ph)
        w0 = wgrid[m, 0]
        w_top = s_.fexp[m, 4]  # the last node of the geometric grid, w0 exp(dlw (n_w - 1))
        for j in range(int(prm[m, P_NPAIR])):
            if (ph + j) * prm[m, P_PITCH] > prm[m, P_LEN]:
                continue
            w = wstate[m, j]
            if w == 0.0:
                counts[m, L_ENTERING] += 1
                continue
            extremes[m, 0] = min(extremes[m, 0], w)
            extremes[m, 1] = max(extremes[m, 1], w)
            if w < w0:
                counts[m, L_BELOW] += 1
            elif w > w_top * (1.0 + 1e-12):
                counts[m, L_ABOVE] += 1
            else:
                counts[m, L_INSIDE] += 1


@nb.njit(cache=True, fastmath=_FAST)
def _stages(t, dt, q, v, z, k1v, s_, wstate, load_integral, sqtab, w, doff, wcell):
    """Stages 2-4 of the classical RK4 step from (q, v, z) at t, given the first stage's acceleration k1v, and the
    update of q and v in place; ``w`` holds the work arrays. Returns (bad, z after the step): bad when a
    displacement left the 10 mm bound or a velocity became non-finite (z not advanced then)."""
    k1q, k2q, k2v, k3q, k3v, k4v, qt, vt, ftmp, wtmp = w
    nd = q.size
    lc = s_.load_dof if s_.load_dof >= 0 else 0
    z1 = q[lc]
    for i in range(nd):
        k1q[i] = v[i]
        qt[i] = q[i] + 0.5 * dt * v[i]
        vt[i] = v[i] + 0.5 * dt * k1v[i]
    z2 = qt[lc]
    _rhs(t + 0.5 * dt, qt, vt, s_, wstate, k2v, ftmp, wtmp, -load_integral * (z + 0.5 * dt * z1), sqtab, doff, wcell)
    for i in range(nd):
        k2q[i] = vt[i]
        qt[i] = q[i] + 0.5 * dt * vt[i]
        vt[i] = v[i] + 0.5 * dt * k2v[i]
    z3 = qt[lc]
    _rhs(t + 0.5 * dt, qt, vt, s_, wstate, k3v, ftmp, wtmp, -load_integral * (z + 0.5 * dt * z2), sqtab, doff, wcell)
    for i in range(nd):
        k3q[i] = vt[i]
        qt[i] = q[i] + dt * vt[i]
        vt[i] = v[i] + dt * k3v[i]
    z4 = qt[lc]
    _rhs(t + dt, qt, vt, s_, wstate, k4v, ftmp, wtmp, -load_integral * (z + dt * z3), sqtab, doff, wcell)
    bad = False
    for i in range(nd):
        q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + vt[i])
        v[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        if not (abs(q[i]) < BOUND) or not math.isfinite(v[i]):
            bad = True
    if bad:
        return True, z
    return False, z + dt / 6.0 * (z1 + 2.0 * z2 + 2.0 * z3 + z4)


@nb.njit(cache=True, fastmath=_FAST)
def _carry_loads(tn, s_, wstate, wnew, phase_prev):
    """The pairs' loads per width for the next step, one step late; re-indexed when a new pair enters (the mesh
    phase wraps)."""
    prm, fm = s_.prm, s_.fm
    for m in range(prm.shape[0]):
        ph = fm * tn + prm[m, P_PHASE]
        ph = ph - math.floor(ph)
        if ph < phase_prev[m]:
            for j in range(MAX_PAIRS - 1, 0, -1):
                wstate[m, j] = wnew[m, j - 1]
            wstate[m, 0] = 0.0
        else:
            for j in range(MAX_PAIRS):
                wstate[m, j] = wnew[m, j]
        phase_prev[m] = ph


@nb.njit(cache=True, fastmath=_FAST)
def _start_cells(s_, wstate, wcell):
    """:func:`_start_cell` of every pair's load of the previous step on a lubricated mesh, into ``wcell``
    (nm, 4): computed once per step, read by the four stages (their loads ``wstate`` are the same)."""
    prm, wgrid, fexp = s_.prm, s_.wgrid, s_.fexp
    for m in range(prm.shape[0]):
        if prm[m, P_LUB] > 0.0:
            top = int(wgrid[m, 2]) - 1
            for j in range(MAX_PAIRS):
                wcell[m, j] = _start_cell(wstate[m, j], wgrid[m, 0], fexp, m, top)


@nb.njit(cache=True)
def _no_cells():
    """The empty start cells ``wcell`` (0, 4) int64 of a kernel call without the film read's cells."""
    return np.zeros((0, MAX_PAIRS), dtype=np.int64)


@nb.njit(cache=True)
def _work(nd, nm):
    """Work arrays of :func:`_stages`: k1q, k2q, k2v, k3q, k3v, k4v, qt, vt (nd,), ftmp (nm,), wtmp (nm, 4)."""
    return (np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd), np.empty(nd),
            np.empty(nd), np.empty(nm), np.zeros((nm, MAX_PAIRS)))


@nb.njit(cache=True, fastmath=_FAST)
def _start_phases(prm):
    nm = prm.shape[0]
    phase_prev = np.empty(nm)
    for m in range(nm):
        phase_prev[m] = prm[m, P_PHASE] - math.floor(prm[m, P_PHASE])
    return phase_prev


@nb.njit(cache=True, fastmath=_FAST)
def _run(q0, v0, dt, n_steps, n_skip, stride, s_, Q, V, A, F, load_integral, z0, counts, extremes, count, sqtab,
         doff, wcell):
    """The steps of :func:`run_kernel`; ``wcell`` (nm, 4) int64 receives the lubricated pairs' start cells
    (:func:`_start_cells`), empty (0, 4) where no pair reads a film."""
    nd = q0.size
    nm = s_.hidx.shape[0]
    q = q0.copy()
    v = v0.copy()
    wstate = np.zeros((nm, MAX_PAIRS))
    wnew = np.zeros((nm, MAX_PAIRS))
    k1v = np.empty(nd)
    force = np.empty(nm)
    work = _work(nd, nm)
    phase_prev = _start_phases(s_.prm)
    if wcell.shape[0] > 0:
        _start_cells(s_, wstate, wcell)
    out = 0
    inv_stride = 1.0 / stride
    # integral state of the speed-controlled load: z' = u_load, force -load_integral z on the load DOF
    z = z0
    for step in range(n_steps):
        t = step * dt
        _rhs(t, q, v, s_, wstate, k1v, force, wnew, -load_integral * z, sqtab, doff, wcell)
        if count and step >= n_skip:
            _count_loads(t, s_, wstate, counts, extremes)
        if step >= n_skip and out < Q.shape[0]:
            # each record is the average over its `stride` steps (box-car anti-aliasing of the decimation)
            for i in range(nd):
                Q[out, i] += q[i] * inv_stride
                V[out, i] += v[i] * inv_stride
                A[out, i] += k1v[i] * inv_stride
            for m in range(nm):
                F[out, m] += force[m] * inv_stride
            if (step - n_skip) % stride == stride - 1:
                out += 1
        bad, z = _stages(t, dt, q, v, z, k1v, s_, wstate, load_integral, sqtab, work, doff, wcell)
        if bad:
            return step, out, z
        _carry_loads((step + 1) * dt, s_, wstate, wnew, phase_prev)
        if wcell.shape[0] > 0:
            _start_cells(s_, wstate, wcell)
    return -1, out, z


@nb.njit(cache=True, fastmath=_FAST)
def _advance(q, v, z, wstate, dt, n_steps, s_, load_integral, sqtab, doff):
    """Advance (q, v, z, wstate) in place over n_steps RK4 steps from t = 0 (the same steps as :func:`_run`);
    returns the step that failed, or -1, and z."""
    nd = q.size
    nm = s_.hidx.shape[0]
    wnew = np.zeros((nm, MAX_PAIRS))
    k1v = np.empty(nd)
    force = np.empty(nm)
    work = _work(nd, nm)
    phase_prev = _start_phases(s_.prm)
    cells = _no_cells()
    for step in range(n_steps):
        t = step * dt
        _rhs(t, q, v, s_, wstate, k1v, force, wnew, -load_integral * z, sqtab, doff, cells)
        bad, z = _stages(t, dt, q, v, z, k1v, s_, wstate, load_integral, sqtab, work, doff, cells)
        if bad:
            return step, z
        _carry_loads((step + 1) * dt, s_, wstate, wnew, phase_prev)
    return -1, z


@nb.njit(cache=True, fastmath=_FAST)
def _advance_batch(Q, V, Z, W, dt, n_steps, s_, load_integral, sqtab, failed, doff):
    """:func:`_advance` of each row of a batch of states (Q, V (k, nd), Z (k,), W (k, nm, 4)), in place."""
    for b in range(Q.shape[0]):
        q = Q[b].copy()
        v = V[b].copy()
        w = W[b].copy()
        failed[b], Z[b] = _advance(q, v, Z[b], w, dt, n_steps, s_, load_integral, sqtab, doff)
        Q[b], V[b], W[b] = q, v, w


def kernel_force(arrays: KernelArrays, q, v, t: float, wstate=None, load_integral_state: float = 0.0):
    """The generalised force of the right-hand side at one state, ``M q''`` [N] (all terms, as the integrator
    sees them), with the mesh forces [N] and the pairs' loads per width [N/m] it produced.

    ``wstate`` are the pairs' loads per width of the previous step (the start of the lubricated contact solve;
    zero: a pair entering contact), default zero.
    """
    compiled = _compile(arrays)
    nd, nm = arrays.minv.size, arrays.H.shape[0]
    w = np.zeros((nm, MAX_PAIRS)) if wstate is None else np.asarray(wstate, dtype=float)
    acc, force, wnew = np.zeros(nd), np.zeros(nm), np.zeros((nm, MAX_PAIRS))
    # writable copies and the empty start cells: the signature of the kernel's own calls (no extra compilation)
    _rhs(float(t), np.array(q, float), np.array(v, float), compiled, _c(w), acc, force, wnew,
         -float(arrays.load_integral) * load_integral_state, _squeeze_table(arrays), _offsets(arrays), _no_cells())
    return acc / arrays.minv, force, wnew


def run_kernel(arrays: KernelArrays, q0, v0, dt: float, n_steps: int, n_skip: int, stride: int, *,
               load_counts: np.ndarray | None = None, load_extremes: np.ndarray | None = None):
    """Integrate and return (Q, V, A, F) recorded every ``stride`` steps after ``n_skip`` steps.

    ``load_counts``, an int64 array (n_meshes, 4), receives (added to it) the pair-steps of the steps
    ``>= n_skip`` per mesh and column ``L_INSIDE, L_BELOW, L_ABOVE, L_ENTERING`` (see the module docstring);
    None: no counting. ``load_extremes``, a float array (n_meshes, 2), then receives the lightest non-zero and
    the heaviest load per width queried [N/m] (start it at (inf, 0)). Counting changes no result bit.

    The speed-controlled load acts on ``arrays.load_dof`` (-1 for none) with the integral gain
    ``arrays.load_integral`` [N/(m s)]: a force ``-load_integral z`` with ``z' = q[load_dof]``, z starting at
    ``arrays.load_integral_state`` [m s].

    Each record is the mean over its ``stride`` steps (a box-car filter against aliasing of the step-like
    tooth-pair entries into the recorded band); its time is the window centre,
    ``(n_skip + k stride + (stride - 1) / 2) dt``.

    Raises
    ------
    InstabilityError
        If the state becomes non-finite or exceeds 10 mm.
    """
    n_out = max((n_steps - n_skip) // stride, 1)
    nd, nm = q0.size, arrays.H.shape[0]
    Q = np.zeros((n_out, nd))
    V = np.zeros((n_out, nd))
    A = np.zeros((n_out, nd))
    F = np.zeros((n_out, nm))
    count = load_counts is not None
    counts = np.zeros((nm, len(LOAD_COLUMNS)), dtype=np.int64) if load_counts is None else load_counts
    if counts.shape != (nm, len(LOAD_COLUMNS)) or counts.dtype != np.int64:
        raise ValueError(f"load_counts must be an int64 array of shape {(nm, len(LOAD_COLUMNS))}, "
                         f"{counts.dtype} {counts.shape} was given")
    extremes = np.tile([np.inf, 0.0], (nm, 1)) if load_extremes is None else load_extremes
    compiled = _compile(arrays)
    read = not compiled.newton and bool(np.any((compiled.prm[:, P_LUB] > 0) & (compiled.prm[:, P_KCONST] <= 0)))
    failed, n, _ = _run(_c(q0), _c(v0), float(dt), int(n_steps), int(n_skip),
                        int(stride), compiled, Q, V, A, F, float(arrays.load_integral),
                        float(arrays.load_integral_state), counts, extremes, bool(count), _squeeze_table(arrays),
                        _offsets(arrays), np.zeros((nm, MAX_PAIRS), dtype=np.int64) if read else _no_cells())
    if failed >= 0:
        raise InstabilityError(
            f"the time integration became numerically unstable at t = {failed * dt:.6g} s (step {failed}, "
            f"dt = {dt:.3g} s): a displacement left the 10 mm bound or became non-finite; reduce the time step "
            f"(steps_per_mode) or check the stiffness and damping values"
        )
    return Q[:n], V[:n], A[:n], F[:n]


def _compile(arrays: KernelArrays) -> _Compiled:
    """CSR form of K and C (common pattern) and the non-zeros of the mesh and friction vectors."""
    K, C = arrays.K, arrays.C
    pattern = (K != 0) | (C != 0)
    ptr = np.zeros(K.shape[0] + 1, dtype=np.int64)
    cols = []
    for i in range(K.shape[0]):
        nz = np.nonzero(pattern[i])[0]
        cols.append(nz)
        ptr[i + 1] = ptr[i] + nz.size
    idx = np.concatenate(cols).astype(np.int64) if cols else np.zeros(0, dtype=np.int64)
    rows = np.repeat(np.arange(K.shape[0]), np.diff(ptr))
    kval, cval = K[rows, idx].copy(), C[rows, idx].copy()
    H, G0, G1 = arrays.H, arrays.GF0, arrays.GF1
    support = (H != 0) | (G0 != 0) | (G1 != 0)
    width = max(int(support.sum(axis=1).max()), 1)
    hidx = np.zeros((H.shape[0], width), dtype=np.int64)
    hval, g0, g1 = (np.zeros((H.shape[0], width)) for _ in range(3))
    for m in range(H.shape[0]):
        nz = np.nonzero(support[m])[0]
        hidx[m, : nz.size] = nz
        hval[m, : nz.size], g0[m, : nz.size], g1[m, : nz.size] = H[m, nz], G0[m, nz], G1[m, nz]
    a = arrays
    if a.contact_solve not in CONTACT_SOLVES:
        raise ValueError(f"contact_solve must be one of {', '.join(CONTACT_SOLVES)}, {a.contact_solve!r} was given")
    film, fmap = _film_tables(a)
    fnode, fexp = _node_forces(np.asarray(a.wgrid, float), np.asarray(a.prm, float), a.hctab.shape[2])
    # C-contiguous, writable arrays: one numba type of the compiled arrays whatever the caller's layout (_c)
    return _Compiled(_c(a.minv), ptr, idx, kval, cval, _c(a.fext), hidx, hval, g0, g1,
                     _c(a.prm), float(a.fm), _c(a.ktab), _c(a.rtab),
                     _c(a.mutab), _c(a.wgrid), _c(a.hctab),
                     _c(a.fwtab), _c(a.cotab), int(a.load_dof), film,
                     np.ascontiguousarray(film[:, :, 0, 0]), fmap, fnode, fexp,
                     a.contact_solve == "newton", a.contact_solve == "series",
                     _scratch(a.H.shape[0]), np.zeros((4, a.H.shape[0] * MAX_PAIRS), dtype=np.int64))


def _scratch(nm: int) -> np.ndarray:
    """The float scratch of :func:`_rhs`'s lubricated passes, with the root's inputs of an empty column (a = p = 1,
    dh = 0, y = 0.1: t = 0, finite); its nm * MAX_PAIRS columns are a multiple of 4 (:func:`_cell_roots`)."""
    sf = np.zeros((N_SCRATCH, nm * MAX_PAIRS))
    sf[S_A], sf[S_P], sf[S_Y], sf[S_EH] = 1.0, 1.0, 0.1, math.exp(0.05)
    return sf


def _film_tables(a: KernelArrays) -> tuple[np.ndarray, np.ndarray]:
    """The meshes' distinct film tables (the meshes of one gear pair share theirs), each node's h_c, compliance and
    friction side by side, (nt, nx, nw, 3), so that a pair's reads fall on a few cache lines; and each mesh's
    table index, (nm,)."""
    packed = np.stack([np.asarray(a.hctab, float), np.asarray(a.cotab, float), np.asarray(a.fwtab, float)], axis=-1)
    index = np.zeros(packed.shape[0], dtype=np.int64)
    first: list[int] = []
    for m in range(packed.shape[0]):
        same = [t for t, j in enumerate(first) if np.array_equal(packed[m], packed[j])]
        index[m] = same[0] if same else len(first)
        if not same:
            first.append(m)
    return np.ascontiguousarray(packed[first]), index


def _node_forces(wgrid: np.ndarray, prm: np.ndarray, nw: int) -> tuple[np.ndarray, np.ndarray]:
    """What the lubricated pairs read per mesh: the pair force b w0 exp(n dlw) [N] at each node n of the mesh's w
    grid (zero past its n_w), and exp(dlw / 2), 1 / w0, 1 / dlw, c_m / k_ref (no divisions in the kernel) and the
    last node's load w0 exp(dlw (n_w - 1)) [N/m] (the load counters' bound, no exponential per step)."""
    fnode = np.zeros((wgrid.shape[0], nw))
    fexp = np.zeros((wgrid.shape[0], 5))
    for m, (w0, dlw, n_w) in enumerate(wgrid):
        fnode[m, : int(n_w)] = prm[m, P_WIDTH] * w0 * np.exp(np.arange(int(n_w)) * dlw)
        fexp[m] = (math.exp(0.5 * dlw), 1.0 / w0 if w0 > 0 else 0.0, 1.0 / dlw if dlw > 0 else 0.0,
                   prm[m, P_CM] / prm[m, P_KREF] if prm[m, P_KREF] > 0 else 0.0, w0 * math.exp(dlw * (n_w - 1.0)))
    return fnode, fexp


def squeeze_damping_rate(arrays: KernelArrays) -> float:
    """Largest decay rate c/m [1/s] of the meshes' dampers where some mesh has squeeze damping, else 0.

    Per mesh with a squeeze mode: the largest pair damping of the tables (``c_m k/k_ref + k^2 r/b`` or ``k^2 r/b``,
    k the series stiffness over all x and w) times the pairs that can be in contact at once, over the mesh's
    effective mass 1 / (h M^-1 h). The explicit RK4 step must keep (c/m) dt well inside its real-axis stability
    bound 2.79 (Butcher, Numerical Methods for Ordinary Differential Equations, 2008): the squeeze rate of a lightly
    loaded film can make a pair's damping large (docs/coupling.md).
    """
    table = _squeeze_table(arrays)
    if table.shape[0] == 0:
        return 0.0
    prm = np.asarray(arrays.prm)
    inv_mass = (np.asarray(arrays.H) ** 2) @ np.asarray(arrays.minv)
    rate = 0.0
    for m in np.flatnonzero(prm[:, P_SQZ] > 0):
        k = 1.0 / (1.0 / arrays.ktab[m][:, None] + arrays.cotab[m])
        c = k * k * table[m] / prm[m, P_WIDTH]
        if prm[m, P_SQZ] < 1.5:
            c = c + prm[m, P_CM] * k / prm[m, P_KREF]
        rate = max(rate, float(c.max()) * prm[m, P_NPAIR] * float(inv_mass[m]))
    return rate


def _c(a, dtype=float) -> np.ndarray:
    """``a`` as a C-contiguous, writable array of ``dtype`` (copied only where it is not one): the one numba type
    of a kernel's array argument (module docstring, "One compiled version")."""
    out = np.ascontiguousarray(a, dtype=dtype)
    return out if out.flags.writeable else out.copy()


def _squeeze_table(arrays: KernelArrays) -> np.ndarray:
    """The compliance-rate table when some mesh has squeeze damping, else an empty (0, 0, 0) table (the kernel
    skips the term)."""
    if arrays.sqtab is None or not np.any(np.asarray(arrays.prm)[:, P_SQZ] > 0):
        return np.zeros((0, 0, 0))
    return _c(arrays.sqtab)


def _offsets(arrays: KernelArrays) -> np.ndarray | None:
    """The error offsets of the mesh deflections (``doff``) as a contiguous float array, or None without any (the
    kernels' version without the offsets' loop: module docstring)."""
    if arrays.doff is None:
        return None
    doff = _c(arrays.doff)
    if doff.ndim != 3 or doff.shape[0] != np.asarray(arrays.H).shape[0] or doff.shape[2] != 3:
        raise ValueError(f"doff must have the shape (n_meshes, n_terms, 3) = ({np.asarray(arrays.H).shape[0]}, "
                         f"n_terms, 3), {doff.shape} was given")
    return doff


@nb.njit(cache=True, fastmath=_FAST)
def _loads_at(Q, V, Z, W, s_, load_integral, sqtab, doff):
    """The pairs' loads per width at each state of a batch at t = 0 (two passes of the right-hand side, the second
    from the first's loads), into W (k, nm, 4): the start of the lubricated contact solve of :func:`_advance`."""
    nd = Q.shape[1]
    nm = s_.hidx.shape[0]
    acc = np.empty(nd)
    force = np.empty(nm)
    cells = _no_cells()
    for b in range(Q.shape[0]):
        w0 = np.zeros((nm, MAX_PAIRS))
        w1 = np.zeros((nm, MAX_PAIRS))
        q = Q[b].copy()
        v = V[b].copy()
        _rhs(0.0, q, v, s_, w0, acc, force, w1, -load_integral * Z[b], sqtab, doff, cells)
        _rhs(0.0, q, v, s_, w1, acc, force, w0, -load_integral * Z[b], sqtab, doff, cells)
        W[b] = w0


class PreparedKernel(NamedTuple):
    """:class:`KernelArrays` compiled once for repeated :func:`advance_kernel` calls."""

    compiled: _Compiled
    sqtab: np.ndarray  #: the squeeze table, empty without squeeze damping (:func:`_squeeze_table`)
    load_integral: float
    n_meshes: int
    doff: np.ndarray | None = None  #: the error offsets of the mesh deflections (:func:`_offsets`)


def prepare_kernel(arrays: KernelArrays) -> PreparedKernel:
    """Compile the arrays once (the sparse form the kernel reads) for many :func:`advance_kernel` calls."""
    return PreparedKernel(_compile(arrays), _squeeze_table(arrays), float(arrays.load_integral), arrays.H.shape[0],
                          _offsets(arrays))


def advance_kernel(kernel: KernelArrays | PreparedKernel, q0, v0, z0, dt: float, n_steps: int, *, wstate0=None):
    """The state after ``n_steps`` RK4 steps of ``dt`` [s] from t = 0: the same steps as :func:`run_kernel`.

    Parameters
    ----------
    kernel : KernelArrays or PreparedKernel
        The model (:func:`prepare_kernel` once for repeated calls).
    q0, v0 : ndarray, shape (nd,) or (k, nd)
        Displacements [m] and velocities [m/s] at t = 0; a 2-D array advances a batch of k states.
    z0 : float or ndarray, shape (k,)
        Integral state of the speed-controlled load [m s].
    wstate0 : ndarray, shape (nm, 4) or (k, nm, 4), optional
        The pairs' loads per width [N/m] that start the lubricated contact solve (and decide whether a pair is
        entering contact); default: the loads of the start state itself (two passes of the right-hand side at
        t = 0), a function of (q0, v0, z0) only.

    Returns
    -------
    (q, v, z, wstate) after the steps, shaped as the input.

    Raises
    ------
    InstabilityError
        If the state becomes non-finite or exceeds 10 mm.
    """
    pk = kernel if isinstance(kernel, PreparedKernel) else prepare_kernel(kernel)
    single = np.ndim(q0) == 1
    Q = np.array(np.atleast_2d(q0), dtype=float)
    V = np.array(np.atleast_2d(v0), dtype=float)
    Z = np.array(np.broadcast_to(np.asarray(z0, dtype=float), (Q.shape[0],)), dtype=float)
    if V.shape != Q.shape:
        raise ValueError(f"v0 must have the shape of q0 {Q.shape}, {V.shape} was given")
    if not (dt > 0 and math.isfinite(dt)) or int(n_steps) < 0:
        raise ValueError(f"dt must be positive and n_steps >= 0, dt={dt!r} and n_steps={n_steps!r} were given")
    W = np.zeros((Q.shape[0], pk.n_meshes, MAX_PAIRS))
    if wstate0 is None:
        _loads_at(Q, V, Z, W, pk.compiled, pk.load_integral, pk.sqtab, pk.doff)
    else:
        W[:] = np.asarray(wstate0, dtype=float)
    failed = np.full(Q.shape[0], -1, dtype=np.int64)
    _advance_batch(Q, V, Z, W, float(dt), int(n_steps), pk.compiled, pk.load_integral, pk.sqtab, failed,
                   pk.doff)
    if np.any(failed >= 0):
        step = int(failed[failed >= 0].min())
        raise InstabilityError(f"the time integration became numerically unstable at t = {step * dt:.6g} s (step "
                               f"{step}, dt = {dt:.3g} s): a displacement left the 10 mm bound or became non-finite")
    if single:
        return Q[0], V[0], float(Z[0]), W[0]
    return Q, V, Z, W
