"""Non-uniform dimensionless grids (X = x/b) with their influence matrices, built once and cached per process.

The inlet length needed for a fully flooded solution grows with the dimensionless film H = h R / b^2 (from
about 2.5 b at heavy loads to a hundred b and more in the rigid-hydrodynamic regime of light loads and high
speeds), and heavy loads need fine spacing at the inlet and outlet edges of the Hertz zone, so the grid is
picked from a ladder of domains indexed by an estimate of H and clusters nodes at X = -1 and X = +1.
Each grid carries the exact influence coefficients of piecewise-constant pressure (and heat flux) over its cells:

- elastic (seed Eq. 8), H = H0 + X^2/2 + K P with K_ij = -(1/pi) int_{cell j} ln|X_i - s| ds;
- moving heat source (seed Eq. 13), int_{X_in}^{X_i} q(s) ds / sqrt(X_i - s) = (M q)_i.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .influence import elastic_matrix, heat_source_matrix

#: node counts of the named grid presets
GRID_PRESETS = {"coarse": 161, "default": 241, "fine": 481}

_INLET_BASE = 2.5
_LADDER = 1.25
#: highest rung: an inlet 2.5 * 1.25^36 = 7.7e3 b upstream, enough for H up to 4e4 (the rigid-isoviscous films of
#: 200-600 N/m at 7 m/s on a 26 mm radius, which the light-load end of the gear design spaces reaches; Martin's
#: film is met within 1 % there, where a cap of 26 (826 b) cut it by up to 27 %)
_MAX_RUNG = 36
#: node clustering at X = -1 and X = +1: peak density (relative) and width
_AMP = 8.0
_SW = 0.12


@dataclass(frozen=True, eq=False)
class Grid:
    """A dimensionless grid and its cached matrices (arrays are read-only).

    Attributes
    ----------
    X : ndarray of shape (n,)
        Node positions [-].
    faces : ndarray of shape (n + 1,)
        Cell faces [-] (the end cells are half cells).
    width : ndarray of shape (n,)
        Cell widths [-].
    spacing : ndarray of shape (n - 1,)
        Node spacings [-].
    K : ndarray of shape (n, n)
        Elastic influence matrix [-].
    M : ndarray of shape (n, n)
        Moving-heat-source matrix [sqrt of X units].
    M_upstream : ndarray of shape (n, n)
        Its strictly lower (upstream) part.
    w0, w1, w2 : ndarray of shape (n - 2,)
        Second-order upwind weights of the Couette divergence at the interior nodes.
    rung : int
        Index of the domain on the ladder.
    """

    X: np.ndarray
    faces: np.ndarray
    width: np.ndarray
    spacing: np.ndarray
    K: np.ndarray
    M: np.ndarray
    M_upstream: np.ndarray
    w0: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    rung: int

    @property
    def n(self) -> int:
        return self.X.size


def domain_for(rung: int) -> tuple[float, float, float]:
    """Inlet X_in (< 0), outlet X_out and the film estimate H of ladder rung ``rung``."""
    x_in = -_INLET_BASE * _LADDER**rung
    H = max(((-x_in - 1.5) / 12.0), 1e-6) ** (1.0 / 0.6)
    x_out = max(1.3, 1.0 + 0.8 * math.sqrt(2.0 * H))
    return x_in, x_out, H


def rung_for(H_estimate: float) -> int:
    """Ladder rung whose inlet length 1.5 + 12 H^0.6 covers a film estimate ``H_estimate`` [-]."""
    need = 1.5 + 12.0 * max(H_estimate, 0.0) ** 0.6
    rung = math.ceil(math.log(max(need, _INLET_BASE) / _INLET_BASE) / math.log(_LADDER) - 1e-9)
    return int(min(max(rung, 0), _MAX_RUNG))


@lru_cache(maxsize=96)
def build_grid(n: int, rung: int) -> Grid:
    """Build (once per process) the grid with ``n`` nodes on ladder rung ``rung``."""
    if n < 21:
        raise ValueError(f"grid must have at least 21 nodes, {n} was given")
    x_in, x_out, H = domain_for(rung)
    ell = max(1.0, math.sqrt(2.0 * H))
    amp = _AMP / (1.0 + 2.0 * H)
    s = _SW
    xs = np.linspace(x_in, x_out, 20001)
    base = 1.0 / (1.0 + np.maximum(-xs - 1.5, 0.0) / ell)
    dens = base + amp * (np.exp(-(((xs + 1.0) / s) ** 2)) + np.exp(-(((xs - 1.0) / s) ** 2)))
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(xs))))
    X = np.interp(np.linspace(0.0, cum[-1], n), cum, xs)
    X[0], X[-1] = x_in, x_out
    faces = np.concatenate(([X[0]], 0.5 * (X[1:] + X[:-1]), [X[-1]]))
    width = np.diff(faces)
    spacing = np.diff(X)
    # second-order upwind face value C_{i+1/2} = (1 + r_i) C_i - r_i C_{i-1}, r_i = (f_{i+1/2} - X_i)/(X_i - X_{i-1})
    r = (faces[2:-1] - X[1:-1]) / spacing[:-1]  # interior nodes 1..n-2
    r_prev = np.concatenate(([0.0], r[:-1]))
    w0 = 1.0 + r
    w1 = -(1.0 + r + r_prev)
    w2 = r_prev.copy()
    # first interior node: its inlet face takes the first-order value C_0 (r_prev = 0), which keeps the
    # scheme conservative (every face has one flux, shared by its two cells)
    K = elastic_matrix(X, faces)
    M = heat_source_matrix(X, faces)
    M_up = np.tril(M, -1)
    for a in (X, faces, width, spacing, K, M, M_up, w0, w1, w2):
        a.setflags(write=False)
    return Grid(X=X, faces=faces, width=width, spacing=spacing, K=K, M=M, M_upstream=M_up, w0=w0, w1=w1, w2=w2,
                rung=rung)


@lru_cache(maxsize=16)
def elastic_transposed(grid: Grid) -> np.ndarray:
    """K^T of ``grid``'s elastic matrix in C order (read-only; built once per grid and process): the Newton matrix
    of :func:`tehl_solver.isothermal.newton_reynolds` is filled column by column from it."""
    KT = np.ascontiguousarray(grid.K.T)
    KT.setflags(write=False)
    return KT


def resolve_nodes(grid) -> int:
    """Node count of a grid specification: None / preset name / int."""
    if grid is None:
        return GRID_PRESETS["default"]
    if isinstance(grid, str):
        if grid not in GRID_PRESETS:
            raise ValueError(f"grid must be one of {sorted(GRID_PRESETS)} or a node count, {grid!r} was given")
        return GRID_PRESETS[grid]
    if isinstance(grid, (int, np.integer)) and not isinstance(grid, bool) and 21 <= int(grid) <= 4001:
        return int(grid)
    raise ValueError(f"grid must be one of {sorted(GRID_PRESETS)} or a node count in [21, 4001], {grid!r} was given")
