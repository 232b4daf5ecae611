"""``solve``: the thermal EHL line-contact oracle (seed Eqs. 5-13).

Isothermal core: a full-system Newton-Raphson solve of the Reynolds equation with cavitation, film shape,
elastic deformation and load balance (:mod:`tehl_solver.isothermal`). Thermal solve: fixed-point iterations
between that Newton solve, with the generalised Reynolds coefficients of the current temperature field and
shear-rate dependent (Eyring) viscosity, and the energy equation on layers across the film with moving-heat-
source walls (:mod:`tehl_solver.thermal`).

Performance: grids and their influence matrices are cached per process (:func:`tehl_solver.grid.build_grid`),
so the first call in a worker builds them (a few ms each) and later calls reuse them. ``solve`` is a module-level
pure function of its arguments (deterministic, picklable arguments and result), safe to call from worker
processes.

Robustness: a point whose default solve fails (or whose thermal iteration stagnates) is retried automatically
with the robust settings, and a point that these leave unconverged once more with heavier mixing (0.2); a cold
start above a Hertz pressure of 1.8 GPa (``thermal_loop._ROBUST_PH``), where most default passes end that way,
takes the robust settings from the first iteration. A caller may retry with ``grid="fine"`` (481 nodes) and/or
``robust=True``.

Thermal iteration: Newton pressure solve (a few chord steps) -> flow across the film (Eyring wall stress,
velocity, effective viscosity) -> energy equation -> Anderson mixing of the temperatures and Eyring factors,
until h_c, the peak temperature rise and the traction change by less than 1e-4 (relative) per iteration and the
temperatures by less than 2 K. A cold thermal solve on 241 or more nodes starts from the thermal solution on the
grid of half its intervals, solved to 3e-3 (``_coarse_thermal``), as from a warm start.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import thermal_loop
from .contact import Contact
from .errors import ConvergenceError
from .film_formulas import gupta_thermal_factor
from .grid import resolve_nodes
from .hertz import hertz_half_width, hertz_pressure
from .isothermal import NewtonOutcome
from .problem import _coarse_start, _film_estimate, _isothermal, _physical, _Setup, _setup
from .properties import load_lubricant, load_solid, reduced_modulus
from .rheology import RHEOLOGIES, roelands
from .thermal import (
    flow_field,
    gradient,
    layer_properties,
    layer_weights,
)
from .thermal_loop import _LAST_MIXING, _thermal
from .warm import check_initial, warm_approach, warm_pressure, warm_temperature

logger = logging.getLogger(__name__)

try:  # dense LU of ~240 unknowns is ~10x faster on one BLAS thread than on several competing ones
    from threadpoolctl import ThreadpoolController
except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
    ThreadpoolController = None

ON_FAILURE = ("raise", "warn", "nan")
#: layers across the film (nodes, both surfaces included)
N_LAYERS = 9
#: tolerance of the isothermal Newton solve that starts a thermal solve (only a starting point)
_PRESOLVE_TOL = 1e-3
#: start that solve from the isothermal solution on a coarse grid (:func:`tehl_solver.problem._coarse_start`)
_COARSE = True
#: a cold thermal solve on a grid of at least this many nodes starts from the thermal solution on the grid of half
#: its intervals, solved to the tolerance _COARSE_THERMAL_TOL (:func:`_coarse_thermal`)
_COARSE_THERMAL_MIN = 241
_COARSE_THERMAL_TOL = 3e-3


@dataclass(frozen=True)
class TEHLResult:
    """Result of one TEHL solve (SI units).

    Attributes
    ----------
    h_c : float
        Central film thickness at x = 0, the centre of the Hertz zone [m].
    h_min : float
        Minimum film thickness [m].
    p_max : float
        Maximum pressure [Pa].
    p_c : float
        Pressure at x = 0 [Pa].
    approach : float
        Rigid-body term h0 of the film equation (seed Eq. 7) for the logarithmic kernel with datum
        ln(|x - s| / b) [m] (a line contact's approach is defined only up to such a datum).
    friction : float
        Traction per unit width [N/m]: the mean of the shear stresses on the two surfaces integrated over
        the pressurised film; positive when body 2 is faster (srr > 0), odd in srr.
    mu : float
        Friction coefficient friction / w [-].
    dT_oil_max : float
        Largest oil temperature rise over T0 in the pressurised film [K].
    dT_surface_max : float
        Largest surface temperature rise over T0 of the two solids [K].
    converged : bool
        Whether the solve met its tolerances.
    iterations : int
        Newton iterations (isothermal) or outer thermal iterations (of all passes, those of the coarse-grid start
        included).
    residual : float
        Final relative residual / change [-].
    wall_time : float
        Wall time of the solve [s].
    x : ndarray of shape (n,)
        Node positions [m].
    p : ndarray of shape (n,)
        Pressure [Pa].
    h : ndarray of shape (n,)
        Film thickness [m].
    T : ndarray of shape (n, n_layers)
        Temperature on the layers across the film [K]; column 0 on body 1 (z = 0), the last on body 2.
    contact : Contact
        The operating point.
    thermal : bool
        Thermal or isothermal solve.
    rheology : str
        ``"newtonian"`` or ``"eyring"``.
    b : float
        Hertz half-width [m].
    p_hertz : float
        Hertz pressure [Pa].
    """

    h_c: float
    h_min: float
    p_max: float
    p_c: float
    approach: float
    friction: float
    mu: float
    dT_oil_max: float
    dT_surface_max: float
    converged: bool
    iterations: int
    residual: float
    wall_time: float
    x: np.ndarray = field(repr=False)
    p: np.ndarray = field(repr=False)
    h: np.ndarray = field(repr=False)
    T: np.ndarray = field(repr=False)
    contact: Contact | None = None
    thermal: bool = True
    rheology: str = "eyring"
    b: float = math.nan
    p_hertz: float = math.nan

    PHYSICAL = ("h_c", "h_min", "p_max", "p_c", "approach", "friction", "mu", "dT_oil_max", "dT_surface_max")
    """The physical results, which a failed solve reports as NaN."""
    SCALARS = PHYSICAL + ("converged", "iterations", "residual", "wall_time")

    def scalars(self) -> dict:
        """The scalar results as a plain dict (SI units)."""
        return {name: getattr(self, name) for name in self.SCALARS}


def _warm_start(s: _Setup, initial, thermal: bool):
    """Starting pressure, approach and temperatures from the solution ``initial`` of a neighbouring point
    (:mod:`tehl_solver.warm`); the central film is scaled by the ratio of the two points' film estimates."""
    c0 = initial.contact
    e_red = s.e_red
    b0 = hertz_half_width(c0.w, c0.R, e_red)
    H_c_prev = initial.h_c * c0.R / b0**2
    H_c_new = H_c_prev * s.H_est / _film_estimate(c0, s.lub, e_red)
    P = warm_pressure(s.grid.X, s.grid.width, initial)
    i0 = int(np.argmin(np.abs(s.grid.X)))
    H0 = warm_approach(H_c_new, s.grid.K[i0], P)
    T = warm_temperature(s.grid.X, s.contact.T0, s.layers, initial) if thermal else None
    H = H0 + 0.5 * s.grid.X**2 + s.grid.K @ P
    if H.min() <= 0.0:
        return None
    return NewtonOutcome(P, H0, H, 0, math.inf, False), T


def _friction(s: _Setup, x, p, h, T, rheology: str):
    """Traction per unit width [N/m] and the flow field at temperature ``T``."""
    lub, c = s.lub, s.contact
    nz = T.shape[1]
    Z, wz = layer_weights(nz)
    dpdx = gradient(p, x)
    eta, _, _, _ = layer_properties(p, T, lub)
    flow = flow_field(dpdx, h, eta, c.u1, c.u2, lub.eyring_stress, rheology, Z, wz)
    tau_mean = 0.5 * (flow.tau[:, 0] + flow.tau[:, -1])
    wet = p > 0.0
    wet[1:] |= wet[:-1].copy()
    width = s.grid.width * s.b
    return float(np.sum(tau_mean * width * wet)), flow


def _result(s, out, T, rheology, thermal, converged, iterations, residual, t_start):
    c = s.contact
    x, p, h = _physical(s, out.P, out.H)
    i0 = int(np.argmin(np.abs(s.grid.X)))
    friction, _ = _friction(s, x, p, h, T, rheology)
    wet = p > 0.0
    dT_oil = float(np.max(T[wet][:, 1:-1]) - c.T0) if wet.any() else 0.0
    dT_surf = float(max(np.max(T[:, 0]), np.max(T[:, -1])) - c.T0)
    return TEHLResult(
        h_c=float(np.interp(0.0, x, h)) if x[0] < 0 < x[-1] else float(h[i0]),
        h_min=float(np.min(h[wet])) if wet.any() else float(np.min(h)),
        p_max=float(np.max(p)),
        p_c=float(np.interp(0.0, x, p)),
        approach=float(out.H0 * s.b**2 / c.R),
        friction=friction,
        mu=friction / c.w,
        dT_oil_max=dT_oil,
        dT_surface_max=dT_surf,
        converged=bool(converged),
        iterations=int(iterations),
        residual=float(residual),
        wall_time=time.perf_counter() - t_start,
        x=x,
        p=p,
        h=h,
        T=T,
        contact=c,
        thermal=thermal,
        rheology=rheology,
        b=s.b,
        p_hertz=s.ph,
    )


def _nan_result(result: TEHLResult) -> TEHLResult:
    values = {name: math.nan for name in TEHLResult.PHYSICAL}
    return TEHLResult(**{**result.__dict__, **values})


def solve(
    contact: Contact,
    lubricant=None,
    solids=None,
    *,
    thermal: bool = True,
    rheology: str = "eyring",
    grid=None,
    on_failure: str = "raise",
    robust: bool = False,
    initial: TEHLResult | None = None,
    layers: int = N_LAYERS,
) -> TEHLResult:
    """Solve the (thermal) EHL line contact of ``contact``.

    Parameters
    ----------
    contact : Contact
        Operating point: R [m], u_e [m/s], srr [-], w [N/m], T0 [K].
    lubricant : Lubricant or str or None
        Lubricant, preset name or TOML path; None = ``"iso-vg-32"``.
    solids : Solid or str or tuple of two or None
        Solid of both bodies, or a pair (body 1 at z = 0, body 2 at z = h); None = ``"steel"``.
    thermal : bool
        True: energy equation and generalised Reynolds equation; False: isothermal at T0 (Newtonian
        Reynolds equation; ``rheology`` then only sets the traction law).
    rheology : {"eyring", "newtonian"}
        Shear law for traction (and, when thermal, for the flow and shear heating).
    grid : None, {"coarse", "default", "fine"} or int
        Node count along x (None = "default", 241 nodes; "fine" = 481).
    on_failure : {"raise", "warn", "nan"}
        Non-convergence: raise :class:`ConvergenceError`; or return the result marked ``converged=False``
        (logging a warning for "warn"); or return it with NaN scalars ("nan").
    robust : bool
        Retry settings from the start (slower): small Newton steps, more damped Anderson mixing, more thermal
        iterations and the exact (dense) moving-heat-source coupling of the walls. A default solve that fails
        or stagnates already retries this way by itself (and then with mixing 0.2) before it reports failure, and
        the thermal iteration of a cold start above 1.8 GPa Hertz pressure takes these settings from the start.
    initial : TEHLResult, optional
        Converged solution of a neighbouring operating point (same lubricant and solids) to start from (warm
        start, :mod:`tehl_solver.warm`): its pressure, film and temperatures in Hertz units replace the dry
        Hertz start and the isothermal pre-solve. The result is the same within the solver's tolerances; a warm
        start that does not converge falls back to the cold start by itself. See also
        :func:`tehl_solver.batch.solve_many`.
    layers : int
        Nodes across the film of the energy equation, both surfaces included (default 9; odd, 5-65). The thermal
        film reduction converges like layers^-2: at R = 10 mm, u_e = 10 m/s, w = 1e5 N/m, 9 layers give
        h_c 1.9 % above the 33-layer value, 17 layers 0.4 % (docs/tehl.md).

    Returns
    -------
    TEHLResult

    Raises
    ------
    ValueError
        Bad arguments (the message names the parameter, the value and the rule).
    ConvergenceError
        ``on_failure="raise"`` and the solve did not converge.
    """
    if ThreadpoolController is None:  # pragma: no cover
        return _solve(contact, lubricant, solids, thermal, rheology, grid, on_failure, robust, initial, layers)
    with _blas_controller().limit(limits=1, user_api="blas"):
        return _solve(contact, lubricant, solids, thermal, rheology, grid, on_failure, robust, initial, layers)


@lru_cache(maxsize=1)
def _blas_controller():
    """The thread-pool controller of this process, built once (building one scans the loaded libraries, which
    costs a few LU factorisations' time when done per solve)."""
    return ThreadpoolController()


def _solve(
    contact, lubricant, solids, thermal, rheology, grid, on_failure, robust, initial=None, layers=N_LAYERS,
    tol=None, coarse=True,
) -> TEHLResult:
    """``solve``; ``tol`` replaces the thermal iteration's tolerances (the coarse-grid pass's looser one), and
    ``coarse`` allows the coarse-grid thermal start (:func:`_coarse_thermal`) of a cold thermal solve."""
    t_start = time.perf_counter()
    nodes, lub, solid1, solid2 = _arguments(contact, lubricant, solids, thermal, rheology, grid, on_failure, layers)
    if initial is not None:
        check_initial(initial)
    s = _setup(contact, lub, solid1, solid2, nodes, int(layers))
    warm = None if initial is None else _warm_start(s, initial, bool(thermal))
    warm_failed, warm_its = False, 0
    if initial is None and thermal and coarse and nodes >= _COARSE_THERMAL_MIN:
        start = _coarse_thermal(contact, lub, (solid1, solid2), rheology, nodes, robust, layers)
        warm = None if start is None else _warm_start(s, start, True)
        warm_its = 0 if start is None else start.iterations  # the coarse grid's thermal iterations count too
    n = s.grid.n
    T = np.full((n, s.layers), contact.T0)
    iso = None
    if warm is not None and not thermal:
        iso = _isothermal(s, robust, tol=1e-8, start=(warm[0].P, warm[0].H0))
        if not iso.converged:
            iso = None
    elif warm is not None:
        # a heavily loaded point takes the robust settings from a warm start too (thermal_loop._ROBUST_PH)
        robust_warm = robust or s.ph > thermal_loop._ROBUST_PH
        out, T, _, iterations, residual, converged = _thermal(s, rheology, robust_warm, warm[0], T_start=warm[1],
                                                              tol=tol)
        iterations += warm_its
        if converged:
            return _finish(s, out, T, rheology, True, converged, iterations, residual, t_start, on_failure, nodes)
        T = np.full((n, s.layers), contact.T0)
        warm_its = iterations
        warm_failed = True  # a point whose warm start stagnates goes straight to the robust settings
    # the isothermal solution is only the starting point of a thermal solve: a looser tolerance will do
    if iso is None:
        start = _coarse_start(s, robust) if thermal and _COARSE else None
        iso = _isothermal(s, robust, tol=_PRESOLVE_TOL if thermal else 1e-8, start=start)
        if not iso.converged and start is not None:
            iso = _isothermal(s, robust, tol=_PRESOLVE_TOL)
    if not iso.converged:
        converged, iterations, residual, out = False, iso.iterations, iso.residual, iso
    elif not thermal:
        converged, iterations, residual, out = True, iso.iterations, iso.residual, iso
    else:
        # a heavily loaded point takes the robust settings from the start (thermal_loop._ROBUST_PH)
        robust_start = robust or warm_failed or s.ph > thermal_loop._ROBUST_PH
        out, T, iterations, residual, converged = _thermal_passes(s, rheology, robust_start, iso, tol)
        iterations += warm_its
    return _finish(s, out, T, rheology, bool(thermal), converged, iterations, residual, t_start, on_failure, nodes)


def _arguments(contact, lubricant, solids, thermal, rheology, grid, on_failure, layers):
    """The checked arguments of :func:`solve`: node count, lubricant and the two solids (ValueError naming the
    parameter, the value and the rule)."""
    if not isinstance(contact, Contact):
        raise ValueError(f"contact must be a tehl_solver.Contact, {type(contact).__name__} was given")
    if rheology not in RHEOLOGIES:
        raise ValueError(f"rheology must be one of {list(RHEOLOGIES)}, {rheology!r} was given")
    if on_failure not in ON_FAILURE:
        raise ValueError(f"on_failure must be one of {list(ON_FAILURE)}, {on_failure!r} was given")
    if not isinstance(thermal, (bool, np.bool_)):
        raise ValueError(f"thermal must be True or False, {thermal!r} was given")
    nodes = resolve_nodes(grid)
    lub = load_lubricant("iso-vg-32" if lubricant is None else lubricant)
    if solids is None:
        solids = "steel"
    if isinstance(solids, (tuple, list)):
        if len(solids) != 2:
            raise ValueError(f"solids must be one solid or a pair, {len(solids)} were given")
        solid1, solid2 = load_solid(solids[0]), load_solid(solids[1])
    else:
        solid1 = solid2 = load_solid(solids)
    integer = isinstance(layers, (int, np.integer)) and not isinstance(layers, bool)
    if not (integer and 5 <= layers <= 65 and layers % 2 == 1):
        raise ValueError(f"layers must be an odd integer in [5, 65], {layers!r} was given")
    return nodes, lub, solid1, solid2


def _thermal_passes(s: _Setup, rheology: str, robust: bool, iso, tol):
    """The thermal passes of a cold start from the isothermal solution ``iso``: the default settings (unless
    ``robust``), the robust retry if they fail, and a last one with heavier mixing (0.2). Returns (outcome,
    temperatures, thermal iterations of all passes, residual, converged)."""
    out, T, _, iterations, residual, converged = _thermal(s, rheology, robust, iso, tol=tol)
    if not converged and not robust:
        out, T, _, it2, residual, converged = _thermal(s, rheology, True, iso, tol=tol)
        iterations += it2
    if not converged:  # an extreme point on which the robust mixing flip-flops: heavier damping, once more
        out, T, _, it3, residual, converged = _thermal(s, rheology, True, iso, beta=_LAST_MIXING, tol=tol)
        iterations += it3
    return out, T, iterations, residual, converged


def _coarse_thermal(contact, lub, solids, rheology: str, nodes: int, robust: bool, layers: int):
    """The thermal solution of ``contact`` on the grid of (nodes - 1)/2 + 1 nodes over the same domain, solved to the
    looser tolerance _COARSE_THERMAL_TOL (the start of the fine-grid thermal iteration, :func:`_warm_start`), or
    None if that solve fails.

    The cold start's first energy solve, at the inlet viscosities, overestimates the shear heating several times,
    and a fast-sliding point spends 10-15 of its 20-40 thermal iterations approaching the fixed point from there:
    on the coarse grid these iterations cost about half as much, and the fine grid starts near its fixed point
    (the same fixed point: the fine-grid iteration decides convergence with its own tolerances)."""
    coarse_nodes = (nodes - 1) // 2 + 1
    r = _solve(contact, lub, solids, True, rheology, coarse_nodes, "nan", robust, None, layers,
               tol=(_COARSE_THERMAL_TOL, _COARSE_THERMAL_TOL), coarse=False)
    return r if r.converged else None


def _finish(s, out, T, rheology, thermal, converged, iterations, residual, t_start, on_failure, nodes):
    contact = s.contact
    result = _result(s, out, T, rheology, thermal, converged, iterations, residual, t_start)
    if converged:
        return result
    message = (
        f"TEHL solve did not converge for {contact} ({'thermal' if thermal else 'isothermal'}, "
        f"{rheology}, {nodes} nodes): residual {residual:.3g} after {iterations} iterations; "
        "retry with grid='fine' and/or robust=True"
    )
    if on_failure == "raise":
        raise ConvergenceError(message, residual, iterations)
    if on_failure == "warn":
        logger.warning(message)
        return result
    return _nan_result(result)


def thermal_reduction_estimate(contact: Contact, lubricant=None, solids=None) -> float:
    """Gupta et al. (1992) thermal reduction factor of h_c for ``contact`` (see
    :func:`tehl_solver.film_formulas.gupta_thermal_factor`) [-]."""
    lub = load_lubricant("iso-vg-32" if lubricant is None else lubricant)
    solid = load_solid("steel" if solids is None else solids)
    e_red = reduced_modulus(solid, solid)
    eta_in, _ = roelands(0.0, contact.T0, lub)
    beta = lub.roelands_a * lub.roelands_s0 / (contact.T0 - 138.0) * float(
        ((contact.T0 - 138.0) / (lub.reference_temperature - 138.0)) ** (-lub.roelands_s0)
    )
    ph = hertz_pressure(contact.w, contact.R, e_red)
    return gupta_thermal_factor(contact.u_e, contact.srr, float(eta_in), beta, lub.thermal_conductivity, ph, e_red)


__all__ = ["TEHLResult", "solve", "thermal_reduction_estimate"]
