"""The TEHL oracles behind ``predict`` methods, for checking a surrogate in the tribo-dynamic loop.

:class:`OraclePredictor` is the steady oracle (:func:`tehl_solver.solve`: h_c and friction per width),
:class:`SqueezeOraclePredictor` the transient one (:func:`tehl_solver.squeeze.film_damping`: the film's compliance
rate c_film/k_film^2). Both take rows of X in the surrogate variables (:data:`tehl_solver.variables.INPUTS`, SI
units), and ``for_gearbox`` gives them the gearbox's lubricant and oil inlet temperature.
"""

from __future__ import annotations

import math

import numpy as np

from tehl_solver import Contact, solve
from tehl_solver.squeeze import film_damping
from tehl_solver.variables import INPUTS, OUTPUTS

__all__ = ["OraclePredictor", "SqueezeOraclePredictor", "BoxedPredictor"]

_COLUMN = {name: i for i, name in enumerate(INPUTS)}
_H_C, _FRICTION = OUTPUTS.index("h_c"), OUTPUTS.index("friction")


class OraclePredictor:
    """The TEHL oracle behind a ``predict`` method (for checking a surrogate in the loop).

    Parameters
    ----------
    thermal : bool
        Thermal (default) or isothermal solves.
    lubricant, solids : optional
        Passed to :func:`tehl_solver.solve` (defaults: its presets).
    T0 : float
        Inlet temperature [K].
    """

    def __init__(self, *, thermal: bool = True, lubricant=None, solids=None, T0: float = 313.15, **solve_options):
        self.thermal = thermal
        self.lubricant, self.solids, self.T0 = lubricant, solids, T0
        self.solve_options = solve_options
        self.n_solves = 0

    @classmethod
    def for_gearbox(cls, gearbox, *, thermal: bool = True, **solve_options) -> OraclePredictor:
        """The oracle with the gearbox's ``lubricant`` and ``oil_inlet_temperature`` [K] as T0; the solids stay
        the solver's "steel" preset, as in the DOE."""
        return cls(thermal=thermal, lubricant=gearbox.lubricant, T0=float(gearbox.oil_inlet_temperature),
                   **solve_options)

    def predict(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        out = np.empty((X.shape[0], 2))
        for i, row in enumerate(X):
            R, srr, u_e, w = (row[_COLUMN[name]] for name in ("R", "srr", "u_e", "w"))
            result = solve(
                Contact(R=float(R), u_e=float(u_e), srr=float(srr), w=float(w), T0=self.T0),
                self.lubricant,
                self.solids,
                thermal=self.thermal,
                **self.solve_options,
            )
            out[i, _H_C], out[i, _FRICTION] = result.h_c, result.friction
            self.n_solves += 1
        return out


class SqueezeOraclePredictor:
    """The transient oracle (:func:`tehl_solver.squeeze.film_damping`) behind a ``predict`` method: the film's
    compliance rate c_film/k_film^2 [m^2 s/N] per row of X (R, srr, u_e, w).

    Each point is an isothermal steady solve (:func:`tehl_solver.solve`, ``thermal=False``) and the linearised
    squeeze problem warm-started from it (about 0.03 s per point); a point whose warm start fails is solved cold.

    Parameters
    ----------
    lubricant, solids : optional
        As for :func:`tehl_solver.solve` (defaults: its presets).
    T0 : float
        Inlet temperature [K].
    grid : optional
        Node count of the solves (as for :func:`tehl_solver.solve`).
    """

    def __init__(self, *, lubricant=None, solids=None, T0: float = 313.15, grid=None):
        if not (isinstance(T0, (int, float)) and math.isfinite(T0) and T0 > 0):
            raise ValueError(f"T0 must be a positive temperature [K], {T0!r} was given")
        self.lubricant, self.solids, self.T0, self.grid = lubricant, solids, float(T0), grid
        self.n_solves = 0

    @classmethod
    def for_gearbox(cls, gearbox, **options) -> SqueezeOraclePredictor:
        """The oracle with the gearbox's ``lubricant`` and ``oil_inlet_temperature`` [K] as T0."""
        return cls(lubricant=gearbox.lubricant, T0=float(gearbox.oil_inlet_temperature), **options)

    def predict(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        out = np.empty(X.shape[0])
        for i, row in enumerate(X):
            R, srr, u_e, w = (float(row[_COLUMN[name]]) for name in ("R", "srr", "u_e", "w"))
            steady = solve(Contact(R=R, u_e=u_e, srr=srr, w=w, T0=self.T0), self.lubricant, self.solids,
                           thermal=False, grid=self.grid)
            fd = film_damping(R, srr, u_e, w, self.lubricant, self.solids, T0=self.T0, grid=self.grid,
                              initial=steady)
            out[i] = fd.compliance_rate
            self.n_solves += 1
        return out


class BoxedPredictor:
    """A predictor seen through a box: ``box_`` [SI, (2, 4) in INPUTS order] makes the lubrication tables clip their
    queries to it and span its load range, as they do for a surrogate trained on that box (``inner`` is the wrapped
    predictor; None leaves the tables' own defaults)."""

    def __init__(self, inner, box):
        self.inner = inner
        if box is not None:
            self.box_ = box

    def predict(self, X):
        return self.inner.predict(X)
