"""Periodic steady states of periodically forced systems: shooting, Floquet stability, continuation.

Generic in the equations of motion: every function takes a *flow*, ``flow(x0, p) -> x1``, the state after one
forcing period T(p) of a system ``x' = f(x, t; p)`` that is T-periodic in t, started at x0 at t = 0. A periodic
orbit of period T is a fixed point of the flow, ``r(x) = flow(x, p) - x = 0`` (shooting, Seydel 2010, ch. 7.1;
Nayfeh and Balachandran 1995, ch. 7.4). Its Jacobian is ``M - I`` with M the monodromy matrix, taken here by
forward (or central) differences of the flow: n (2n) extra flows per evaluation, computed as one batch when the
flow accepts a 2-D array of states (``batched=True``).

The eigenvalues of M are the Floquet multipliers: the orbit is asymptotically stable when all have modulus < 1.
Stability is lost where a multiplier leaves the unit circle: through +1 (a fold, cyclic-fold or saddle-node, where
the branch turns back in the parameter; or a pitchfork), through -1 (period doubling) or as a complex pair
(Neimark-Sacker, a torus). Nayfeh and Balachandran 1995, ch. 7.5.

Continuation in the parameter p is pseudo-arclength (Keller 1977; Seydel 2010, ch. 4.5): the unknowns are (x, p)
and the extra equation keeps the new point at an arclength ds along the branch's tangent, so the branch is
followed through its folds. :func:`sweep` emulates a slow run-up or run-down instead: each parameter starts from
the last one's orbit; where that orbit has ceased to exist or is unstable, the state is marched in time until it
settles on the attractor there (a jump).

References
----------
Dennis, J. E., Schnabel, R. B. (1996). Numerical Methods for Unconstrained Optimization and Nonlinear Equations.
SIAM.
Keller, H. B. (1977). Numerical solution of bifurcation and nonlinear eigenvalue problems. In Applications of
Bifurcation Theory, Academic Press, 359-384.
Nayfeh, A. H., Balachandran, B. (1995). Applied Nonlinear Dynamics. Wiley.
Seydel, R. (2010). Practical Bifurcation and Stability Analysis, 3rd ed. Springer.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ShootingError", "PeriodicOrbit", "Branch", "monodromy", "shoot", "floquet_multipliers",
           "stability_change", "continuation", "sweep", "BIFURCATIONS"]

log = logging.getLogger(__name__)

#: names of the ways an orbit loses (or gains) stability, by where the multiplier crosses the unit circle
BIFURCATIONS = ("fold", "period-doubling", "neimark-sacker")


class ShootingError(RuntimeError):
    """Newton's method on the periodicity condition did not converge.

    Attributes ``residual`` (the scaled max-norm of flow(x) - x at the last iterate) and ``iterations``.
    """

    def __init__(self, message: str, residual: float, iterations: int):
        super().__init__(message)
        self.residual = residual
        self.iterations = iterations


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit: a fixed point of the flow over one period, with its Floquet multipliers."""

    state: np.ndarray  #: the state on the orbit at t = 0 (the start of the period)
    parameter: float  #: the parameter it was computed at
    multipliers: np.ndarray  #: Floquet multipliers, by decreasing modulus
    residual: float  #: scaled max-norm of flow(x) - x
    iterations: int  #: Newton iterations
    flows: int  #: flow evaluations spent (one per state, batched or not)
    monodromy: np.ndarray | None = field(default=None, repr=False)  #: M at the orbit (finite differences)
    tangents: int = 0  #: monodromies from a ``jacobian`` (the variational equations) spent

    @property
    def stable(self) -> bool:
        """All multipliers strictly inside the unit circle."""
        return bool(np.abs(self.multipliers[0]) < 1.0)

    @property
    def spectral_radius(self) -> float:
        """Largest multiplier modulus [-]."""
        return float(np.abs(self.multipliers[0]))


class _Counter:
    """The flow, called one state at a time or batched, with a count of the states it advanced."""

    def __init__(self, flow: Callable, batched: bool):
        self.flow, self.batched, self.count, self.tangents = flow, batched, 0, 0

    def __call__(self, x: np.ndarray, p: float) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            self.count += 1
            return np.asarray(self.flow(x, p) if not self.batched else self.flow(x[None, :], p)[0], dtype=float)
        self.count += x.shape[0]
        if self.batched:
            return np.asarray(self.flow(x, p), dtype=float)
        return np.array([self.flow(xi, p) for xi in x], dtype=float)


def _check_scale(scale, n: int) -> np.ndarray:
    s = np.broadcast_to(np.asarray(scale, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(s) & (s > 0)):
        raise ValueError(f"scale must be positive and finite for every state component, {scale!r} was given")
    return s


def monodromy(flow: Callable, x: np.ndarray, p: float, scale, *, x1: np.ndarray | None = None,
              central: bool = False, rel_step: float | None = None, batched: bool = False) -> np.ndarray:
    """Monodromy matrix M = d flow / d x0 at x by finite differences, column j with a step rel_step scale_j.

    Parameters
    ----------
    flow : callable
        ``flow(x0, p) -> x1`` (``batched``: x0 of shape (k, n) -> (k, n)).
    x : ndarray, shape (n,)
        Start state.
    p : float
        Parameter.
    scale : float or ndarray
        Typical size of each state component (the steps and the norms use it) [state units].
    x1 : ndarray, optional
        flow(x, p) if already known (saves one flow for forward differences).
    central : bool
        Central differences (2n flows, error O(h^2)) instead of forward (n flows, O(h)).
    rel_step : float, optional
        Step over scale; default eps^(1/2) (forward) or eps^(1/3) (central).
    """
    fl = flow if isinstance(flow, _Counter) else _Counter(flow, batched)
    return _monodromy(fl, np.asarray(x, float), p, _check_scale(scale, len(x)), x1, central, rel_step)


def _monodromy(fl: _Counter, x, p, scale, x1=None, central=False, rel_step=None):
    n = x.size
    h = (rel_step or (np.finfo(float).eps ** (1 / 3 if central else 1 / 2))) * scale
    E = np.diag(h)
    if central:
        up, down = fl(x + E, p), fl(x - E, p)
        return ((up - down) / (2 * h[:, None])).T
    x1 = fl(x, p) if x1 is None else x1
    cols = fl(x + E, p)
    return ((cols - x1) / h[:, None]).T if n else np.zeros((0, 0))


def floquet_multipliers(M: np.ndarray) -> np.ndarray:
    """Eigenvalues of the monodromy matrix, by decreasing modulus (Nayfeh and Balachandran 1995, Eq. 7.4.17)."""
    mu = np.linalg.eigvals(np.asarray(M, dtype=float))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def shoot(flow: Callable, x0, p: float, scale, *, tol: float = 1e-9, max_iter: int = 25, batched: bool = False,
          central: bool = False, with_monodromy: bool = True, monodromy_guess=None, jacobian: Callable | None = None,
          reuse_distance: float = 0.0, contraction: float = 0.3) -> PeriodicOrbit:
    """Periodic orbit near x0 by damped Newton shooting on r(x) = flow(x, p) - x.

    Each iteration solves ``(M - I) dx = -r`` with M by finite differences (:func:`monodromy`) and halves the step
    until the scaled residual decreases (at most 12 halvings). Converged when ``max |r_i / scale_i| <= tol``.

    Parameters
    ----------
    flow, p, scale, batched, central :
        See :func:`monodromy`.
    x0 : ndarray, shape (n,)
        Start guess (e.g. a state after a short time march).
    tol : float
        Scaled residual at convergence [-].
    max_iter : int
        Newton iterations allowed.
    with_monodromy : bool
        Compute M at the converged orbit (n more flows) for its multipliers; else they are those of the last
        iteration's M.
    monodromy_guess : ndarray, optional
        An M to start from (e.g. the last orbit's in a sweep): Newton then runs on it with Broyden's updates and
        takes a finite-difference M only where a step reduces the residual by less than 0.3.
    jacobian : callable, optional
        ``jacobian(x, p) -> (flow(x, p), M)``: the monodromy from another source (e.g. the variational equations,
        :mod:`dynamics.variational`), used wherever a finite-difference M would be taken.
    reuse_distance : float
        The last M computed (and its Broyden updates) is kept as the orbit's monodromy when it was computed at a
        state within this scaled max-norm distance of the orbit (0: only at the orbit itself, as before).
    contraction : float
        A step with a guessed or updated M must reduce the scaled residual below this fraction of the last, else
        a fresh M is taken there (lower it where a fresh M is cheap, as from ``jacobian``).

    Raises
    ------
    ShootingError
        No convergence within ``max_iter`` iterations, or a singular M - I (names the residual and iterations).
    """
    fl = flow if isinstance(flow, _Counter) else _Counter(flow, batched)
    start, start_tangents = fl.count, fl.tangents
    x = np.array(x0, dtype=float)
    s = _check_scale(scale, x.size)
    if not (tol > 0 and max_iter >= 1):
        raise ValueError(f"tol must be > 0 and max_iter >= 1, {tol!r} and {max_iter!r} were given")
    x1 = fl(x, p)
    r = x1 - x
    res = float(np.max(np.abs(r / s)))
    M = None if monodromy_guess is None else np.array(monodromy_guess, dtype=float)
    fresh = False  # M is a finite-difference monodromy at the current x (not a guess or a Broyden update)
    x_m = None  # where M was last computed here (a guess was not)
    for it in range(max_iter + 1):
        if res <= tol:
            near = fresh or (x_m is not None and float(np.max(np.abs((x - x_m) / s))) <= reuse_distance)
            if (with_monodromy and not near) or M is None:
                M = _fresh_monodromy(fl, x, p, s, x1, central, jacobian)
            return PeriodicOrbit(x, float(p), floquet_multipliers(M), res, it, fl.count - start, M,
                                 fl.tangents - start_tangents)
        if it == max_iter:
            break
        if M is None:
            M, fresh, x_m = _fresh_monodromy(fl, x, p, s, x1, central, jacobian), True, x.copy()
        xn, x1n, rn, resn = _line_search(fl, p, s, x, _newton_direction(M, r, res, it), res)
        if not fresh and not resn < contraction * res:
            # the guessed (or updated) M did not contract well enough: a fresh M here, and retry
            M, fresh, x_m = _fresh_monodromy(fl, x, p, s, x1, central, jacobian), True, x.copy()
            continue
        if not fresh:  # Broyden's rank-one update of M - I with the step taken (Dennis and Schnabel 1996, 8.1)
            step = xn - x
            M = M + np.outer((rn - r) - (M - np.eye(x.size)) @ step, step) / (step @ step)
        else:
            fresh = False
        x, x1, r, res = xn, x1n, rn, resn
    raise ShootingError(f"shooting did not converge in {max_iter} Newton iterations: scaled residual {res:.3g} > "
                        f"tol {tol:.3g}; start nearer the orbit (march longer) or raise max_iter", res, max_iter)


def _fresh_monodromy(fl, x, p, s, x1, central, jacobian):
    """M at x: from ``jacobian`` where given (counted as a tangent), else by differences of the flow."""
    if jacobian is None:
        return _monodromy(fl, x, p, s, x1, central)
    fl.tangents += 1
    return np.asarray(jacobian(x, p)[1], dtype=float)


def _newton_direction(M, r, res, it):
    """The Newton step of (M - I) dx = -r; a singular M - I is a multiplier at +1."""
    try:
        return np.linalg.solve(M - np.eye(r.size), -r)
    except np.linalg.LinAlgError as exc:
        raise ShootingError(f"shooting: M - I is singular at iteration {it} (residual {res:.3g}); a multiplier "
                            f"is at +1 (a fold): use continuation", res, it) from exc


def _line_search(fl, p, s, x, dx, res):
    """Halve the Newton step until the scaled residual decreases (the last try is kept if none does)."""
    lam = 1.0
    for _ in range(12):
        xn = x + lam * dx
        try:
            x1 = fl(xn, p)
        except (ArithmeticError, RuntimeError):  # the flow diverged from this trial point (e.g. InstabilityError)
            x1 = np.full_like(xn, np.nan)
        rn = x1 - xn
        resn = float(np.max(np.abs(rn / s)))
        if np.isfinite(resn) and resn < res:
            return xn, x1, rn, resn
        lam *= 0.5
    return xn, x1, rn, resn if np.isfinite(resn) else math.inf


def stability_change(mu_before: np.ndarray, mu_after: np.ndarray) -> str | None:
    """How stability changed between two orbits of a branch, from their multipliers; None if it did not.

    The number of multipliers outside the unit circle changed: the kind is read from the multiplier that crossed
    (the one of the pair with the largest modulus on the unstable side): real positive -> ``fold``, real negative
    -> ``period-doubling``, complex -> ``neimark-sacker`` (Nayfeh and Balachandran 1995, ch. 7.5).
    """
    a, b = np.asarray(mu_before), np.asarray(mu_after)
    na, nb = int(np.sum(np.abs(a) > 1.0)), int(np.sum(np.abs(b) > 1.0))
    if na == nb:
        return None
    outside = a if na > nb else b
    # the crossing multiplier: of those outside, the one nearest the unit circle
    cand = outside[np.abs(outside) > 1.0]
    mu = cand[np.argmin(np.abs(cand))]
    if abs(mu.imag) > 1e-6 * max(abs(mu), 1.0):
        return "neimark-sacker"
    return "fold" if mu.real > 0 else "period-doubling"


@dataclass(frozen=True)
class Branch:
    """Orbits along a parameter, in the order they were computed, with where stability changes."""

    orbits: tuple[PeriodicOrbit, ...]
    #: (index after the change, kind (:data:`BIFURCATIONS`), parameter estimate) of each change of stability
    events: tuple[tuple[int, str, float], ...]
    #: ``sweep`` only: indices where the followed orbit was lost and the state jumped to another attractor
    jumps: tuple[int, ...] = ()
    flows: int = 0  #: flow evaluations spent in all
    tangents: int = 0  #: monodromies from a ``jacobian`` spent in all
    #: ``sweep`` only: indices where the state marched to an attractor that is not a period-one orbit (shooting
    #: from it found an unstable one, which is recorded; the next parameter starts from the marched state)
    other_attractor: tuple[int, ...] = ()

    @property
    def parameters(self) -> np.ndarray:
        return np.array([o.parameter for o in self.orbits])

    @property
    def stable(self) -> np.ndarray:
        return np.array([o.stable for o in self.orbits])

    def folds(self) -> np.ndarray:
        """Parameters where the branch turns back (dp changes sign along it)."""
        p = self.parameters
        dp = np.diff(p)
        turn = np.flatnonzero(np.sign(dp[1:]) * np.sign(dp[:-1]) < 0) + 1
        return p[turn]


def _events(orbits, band: float) -> tuple:
    """Changes of stability along a branch; orbits with a multiplier within ``band`` of the unit circle (at a
    bifurcation, where finite-difference noise decides the side) are skipped, each change is between the last
    unambiguous orbit before it and the first after it."""
    out = []
    prev = None
    for i, o in enumerate(orbits):
        if abs(o.spectral_radius - 1.0) <= band:
            continue
        if prev is not None:
            a = orbits[prev]
            kind = stability_change(a.multipliers, o.multipliers)
            if kind is not None:
                ra, rb = a.spectral_radius, o.spectral_radius
                w = min(max((1.0 - ra) / (rb - ra), 0.0), 1.0) if rb != ra else 0.5
                out.append((i, kind, float(a.parameter + w * (o.parameter - a.parameter))))
        prev = i
    return tuple(out)


def _scaled_jacobian(fl, u, s, sw, ps, x1=None, jacobian=None):
    """G(u) and its Jacobian [S^-1 (M - I) Sw, S^-1 dflow/dp ps] in the unknowns u = (x / sw, p / ps); the
    residual G = (flow(x) - x) / s."""
    n = s.size
    x, p = u[:n] * sw, u[n] * ps
    if jacobian is not None:
        fl.tangents += 1
        x1, M = jacobian(x, p)
        x1, M = np.asarray(x1, dtype=float), np.asarray(M, dtype=float)
    else:
        x1 = fl(x, p) if x1 is None else x1
        M = _monodromy(fl, x, p, s, x1)
    h = np.finfo(float).eps ** 0.5 * max(abs(p), ps)
    dfdp = (fl(x, p + h) - x1) / h
    J = np.empty((n, n + 1))
    J[:, :n] = (M - np.eye(n)) * sw[None, :] / s[:, None]
    J[:, n] = dfdp * ps / s
    return (x1 - x) / s, J, M


def _tangent(J, t_prev):
    """Unit tangent of the branch: the null vector of J, oriented along t_prev (Seydel 2010, Eq. 4.14)."""
    A = np.vstack([J, t_prev])
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    t = np.linalg.solve(A, rhs)
    return t / np.linalg.norm(t)


def _correct(fl, u_pred, t, J, s, sw, ps, tol, max_iter):
    """Newton (chord: the Jacobian J of the last point) on [G(u); t.(u - u_pred)] = 0; (u, x1, iters) or None."""
    n = s.size
    A = np.vstack([J, t])
    u = u_pred.copy()
    for it in range(1, max_iter + 1):
        x, p = u[:n] * sw, u[n] * ps
        x1 = fl(x, p)
        g = (x1 - x) / s
        res = float(np.max(np.abs(g)))
        if not np.isfinite(res):
            return None
        if res <= tol and it > 1:
            return u, x1, it
        du = np.linalg.solve(A, -np.append(g, t @ (u - u_pred)))
        u = u + du
        if res <= tol:
            return u, fl(u[:n] * sw, u[n] * ps), it
    return None


def continuation(flow: Callable, orbit: PeriodicOrbit, scale, *, p_min: float, p_max: float, ds: float = 0.02,
                 ds_min: float = 1e-5, ds_max: float = 0.2, direction: int = 1, max_points: int = 400,
                 parameter_scale: float = 1.0, state_weight: float = 1.0, tol: float = 1e-9, max_iter: int = 8,
                 batched: bool = False, band: float = 1e-3, jacobian: Callable | None = None) -> Branch:
    """Follow a branch of periodic orbits in p by pseudo-arclength continuation, through its folds.

    Predictor: a step ds along the unit tangent of the branch in the scaled unknowns (x / scale, p /
    parameter_scale); corrector: Newton (chord) on the periodicity condition and the arclength condition
    ``t . (u - u_pred) = 0`` (Keller 1977). The step grows by 1.5 after a (chord) corrector of at most 5
    iterations and is halved after a failed one. Stops where p leaves [p_min, p_max], after ``max_points`` orbits,
    or when the step falls below ``ds_min`` (logged).

    Parameters
    ----------
    flow, scale, batched :
        See :func:`monodromy`; ``flow(x0, p)``.
    orbit : PeriodicOrbit
        A converged start orbit (:func:`shoot`).
    p_min, p_max : float
        Parameter range to stay in.
    ds, ds_min, ds_max : float
        Arclength step: first, smallest, largest [scaled units].
    direction : int
        +1: start towards increasing p, -1: decreasing.
    parameter_scale : float
        Typical size of a parameter change (the weight of p in the arclength).
    state_weight : float
        Weight of the scaled state in the arclength (below 1 where the state moves much faster than p: the step
        then covers more of p).
    tol, max_iter :
        Corrector tolerance (scaled residual) and iterations.
    band : float
        Orbits with a multiplier modulus within ``band`` of 1 are not used to place changes of stability: a
        fixed-step flow across contact kinks has multipliers accurate to O(step) only, and near a bifurcation
        that error decides the side (1e-3 for the gear pair at 1000 steps per period).
    jacobian : callable, optional
        ``jacobian(x, p) -> (flow(x, p), M)`` for the monodromy at each orbit (see :func:`shoot`).
    """
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, {direction!r} was given")
    if not (p_min < p_max) or not (0 < ds_min <= ds <= ds_max):
        raise ValueError(f"need p_min < p_max and 0 < ds_min <= ds <= ds_max; got p_min={p_min}, p_max={p_max}, "
                         f"ds_min={ds_min}, ds={ds}, ds_max={ds_max}")
    fl = _Counter(flow, batched)
    s = _check_scale(scale, orbit.state.size)
    ps = float(parameter_scale)
    n = s.size
    if not (state_weight > 0 and math.isfinite(state_weight)):
        raise ValueError(f"state_weight must be positive and finite, {state_weight!r} was given")
    sw = s / state_weight
    u = np.append(orbit.state / sw, orbit.parameter / ps)
    _, J, _ = _scaled_jacobian(fl, u, s, sw, ps, jacobian=jacobian)
    t0 = np.zeros(n + 1)
    t0[n] = direction
    t = _tangent(J, t0)
    orbits = [orbit]
    while len(orbits) < max_points:
        got = _correct(fl, u + ds * t, t, J, s, sw, ps, tol, max_iter)
        if got is None:
            ds *= 0.5
            if ds < ds_min:
                log.warning("continuation stopped at p = %.6g: the arclength step fell below %.3g", u[n] * ps, ds_min)
                break
            continue
        u, x1, iters = got
        _, J, M = _scaled_jacobian(fl, u, s, sw, ps, x1, jacobian)
        p = u[n] * ps
        orbits.append(PeriodicOrbit(u[:n] * sw, float(p), floquet_multipliers(M), 0.0, iters, fl.count, M))
        t = _tangent(J, t)
        if not (p_min <= p <= p_max):
            break
        ds = min(ds * 1.5, ds_max) if iters <= 5 else ds
    orbits_t = tuple(orbits)
    return Branch(orbits_t, _events(orbits_t, band), (), fl.count, fl.tangents)


def _settle(fl, x, p, s, tol, max_periods):
    """March the flow from x until one period changes the state by at most tol (scaled), or max_periods."""
    for k in range(max_periods):
        x1 = fl(x, p)
        if float(np.max(np.abs((x1 - x) / s))) <= tol:
            return x1, k + 1
        x = x1
    return x, max_periods


def _from_last(fl, start, p, s, guess, options):
    """Shooting from ``start`` with the last orbit's M; with a ``jacobian``, once more from a fresh M if that
    fails; None if it does not converge."""
    guesses = [guess] if guess is not None else []
    if options["jacobian"] is not None and guesses:
        guesses.append(None)
    for g in guesses or [None]:
        try:
            return shoot(fl, start, p, s, monodromy_guess=g, **options)
        except ShootingError:
            pass
    return None


def sweep(flow: Callable, x0, parameters, scale, *, settle_tol: float = 1e-3, max_settle: int = 2000,
          tol: float = 1e-9, batched: bool = False, jump_ratio: float | None = None, band: float = 1e-3,
          jacobian: Callable | None = None, secant: bool = False, reuse_distance: float = 0.0,
          contraction: float = 0.3, max_iter: int = 25, settle_start: bool = True) -> Branch:
    """Emulate a slow run-up or run-down: at each parameter, the steady state reached from the last one's orbit.

    At each parameter, Newton shooting starts from the previous orbit. If it fails or lands on an unstable orbit
    (the followed orbit has ceased to exist past a fold, or lost stability), the state is marched in time from
    the previous orbit until one period changes it by at most ``settle_tol`` (scaled; at most ``max_settle``
    periods) and shooting restarts from there: a jump. With ``jump_ratio``, a stable orbit found directly is also a
    jump when it is more than ``jump_ratio`` times farther (scaled max-norm) from the previous orbit than that one
    was from its predecessor (Newton can land on the other stable branch directly; on a coarse grid a steep
    resonance flank also trips it, so it is off by default). Newton starts from the last orbit's monodromy
    (Broyden's updates, :func:`shoot`); with a ``jacobian``, a failed start is retried once from a fresh monodromy
    before the state is marched.

    Parameters
    ----------
    flow, scale, batched, tol, jacobian, reuse_distance, contraction :
        See :func:`shoot`; ``band`` see :func:`continuation`.
    max_iter : int
        Newton iterations allowed from the last orbit before the state is marched instead (a lost orbit).
    settle_start : bool
        March x0 until settled before the first shooting (else shoot from x0 directly and march only if that
        fails or finds an unstable orbit).
    secant : bool
        Start Newton from the secant extrapolation of the last two orbits (not across a jump) instead of the last
        orbit (Seydel 2010, ch. 4.4: the secant predictor).
    x0 : ndarray
        Start state at the first parameter (marched until settled first).
    parameters : sequence of float
        The parameters in sweep order (increasing: run-up; decreasing: run-down).
    """
    fl = _Counter(flow, batched)
    ps = [float(p) for p in parameters]
    if len(ps) < 1:
        raise ValueError("parameters must hold at least one value")
    s = _check_scale(scale, len(np.asarray(x0)))
    x = np.asarray(x0, dtype=float)
    if settle_start:
        x, _ = _settle(fl, x, ps[0], s, settle_tol, max_settle)
    orbits, jumps, other, last_step = [], [], [], None
    for i, p in enumerate(ps):
        orbit, jumped = None, False
        start = x
        if secant and len(orbits) >= 2 and (not jumps or jumps[-1] < i - 1) and ps[i - 1] != ps[i - 2]:
            start = x + (p - ps[i - 1]) / (ps[i - 1] - ps[i - 2]) * (x - orbits[-2].state)
        orbit = _from_last(fl, start, p, s, orbits[-1].monodromy if orbits else None,
                           {"tol": tol, "jacobian": jacobian, "reuse_distance": reuse_distance,
                            "contraction": contraction, "max_iter": max_iter})
        settled = None
        if orbit is None or not orbit.stable:
            lost = orbit is None
            settled, _ = _settle(fl, x, p, s, settle_tol, max_settle)
            try:
                orbit = shoot(fl, settled, p, s, tol=tol, jacobian=jacobian, reuse_distance=reuse_distance,
                              contraction=contraction)
            except ShootingError as exc:  # the attractor reached is not a period-one orbit (or not settled)
                raise ShootingError(f"sweep at parameter {p:.6g}: no period-one orbit after the march ({exc})",
                                    exc.residual, exc.iterations) from exc
            step = float(np.max(np.abs((orbit.state - x) / s)))
            # Newton from the last orbit may stop short of a branch that goes on (max_iter): the march then
            # returns to that branch, within a few of the last steps of it, and there was no jump
            jumped = i > 0 and not (lost and last_step is not None and step <= 3.0 * max(last_step, tol))
            if not orbit.stable:
                other.append(i)
        step = float(np.max(np.abs((orbit.state - x) / s))) if i > 0 else None
        if (jump_ratio is not None and not jumped and step is not None and last_step is not None
                and step > jump_ratio * max(last_step, tol)):
            jumped = True
        if jumped:
            jumps.append(i)
        last_step = step
        orbits.append(orbit)
        # from an attractor that is not a period-one orbit the next parameter starts from the marched state
        x = orbit.state if orbit.stable or settled is None else settled
    orbits_t = tuple(orbits)
    return Branch(orbits_t, _events(orbits_t, band), tuple(jumps), fl.count, fl.tangents, tuple(other))
