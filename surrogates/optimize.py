"""Constrained optimisation of an expensive function on Gaussian-process surrogates (Bayesian optimisation).

The problem: minimise f(x) over a box, subject to bounds on constraint functions, ``lower_i <= g_i(x) <= upper_i``,
where one evaluation of (f, g) is expensive (a dynamic run of a gearbox). Every function is modelled by a
Gaussian process on the inputs scaled to the unit cube (scikit-learn's ``GaussianProcessRegressor``: a constant
times an anisotropic Matern 5/2 kernel plus a fitted white-noise term, hyperparameters by maximum likelihood with
restarts; outputs standardised). Each iteration adds a batch of q true evaluations:

* one *exploitation* point: the minimum of the objective's posterior mean subject to the constraints' posterior
  means, by SLSQP from the best candidates, inside a trust region around the best feasible evaluation (its
  half-width doubles after a successful step and halves after a failed one, as in the trust-region management of
  D. Eriksson et al., "Scalable global optimization via local Bayesian optimization", NeurIPS 2019);
* q - 1 *exploration* points maximising the constrained expected improvement, EI(x) times the probability of
  feasibility prod_i P(lower_i <= g_i(x) <= upper_i) (M. Schonlau, W. J. Welch, D. R. Jones, "Global versus local
  search in constrained optimization of computer models", IMS Lecture Notes 34 (1998) 11-25; J. R. Gardner et al.,
  "Bayesian optimization with inequality constraints", ICML 2014, Eq. 4), with the expected improvement of
  D. R. Jones, M. Schonlau, W. J. Welch, "Efficient global optimization of expensive black-box functions",
  J. Global Optim. 13 (1998) 455-492, Eq. 15. The batch is built by the "kriging believer" heuristic (D. Ginsbourger,
  R. Le Riche, L. Carraro, "Kriging is well-suited to parallelize optimization", 2010): each chosen point is added
  to the models with its posterior mean as a fantasy value before the next is chosen. While no evaluation is
  feasible, the acquisition is the probability of feasibility alone (Gardner et al. 2014, section 3).

Options: a composite objective f = max (min, mean) of k parts, each modelled by its own GP, its mean prediction the
max of the parts' means (sharp where two parts cross) and its expected improvement a Monte Carlo estimate over the
parts' predictions; the logarithm of a positive objective as the modelled value; a smallest distance of an
exploration point from the evaluated points; a local phase at the end of the budget in which the second and
later points of a batch are exploitation points of the other basins (multi-start: from each of the best feasible
evaluations that lie apart from the best one and from each other, the constrained posterior-mean minimum in a box
about it, the lowest predicted first; one point per basin and batch), and, where fewer basins are left than the
batch has points, the exploration points are sought inside the trust region. A surface with several narrow valleys
of nearly equal depth thus keeps its second- and third-best valleys refined to the end instead of only the first
one found.

Stopping: the evaluation budget; or, for ``patience`` iterations in a row, a largest constrained EI below
``ei_tol`` times the range of the observed objective with the trust region at its smallest (or the exploitation
point already evaluated). An iteration in which the surrogates propose no new point (the exploitation point is an
evaluated one and no point has a constrained EI above ``0.01 ei_tol`` of the range) evaluates the random candidate
farthest from all evaluated points instead, a guard against a false stop on an over-confident model. At the end
the constrained minimum of the final posterior mean is evaluated by a true run (one evaluation is reserved for
it) unless it is already one of the evaluated points. The reported optimum is always the best *feasible true
evaluation*, never a surrogate prediction: the surrogate's prediction at that point is recorded beside it.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import scipy.optimize
import scipy.stats
import sklearn
from scipy.stats import qmc
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel
from threadpoolctl import threadpool_limits

__all__ = ["Constraint", "OptimizationResult", "constrained_minimize", "expected_improvement",
           "probability_of_feasibility", "fit_process"]

_STD_FLOOR = 1e-12
DUPLICATE_DISTANCE = 1e-6
"""Distance in the unit cube below which a proposed point counts as an already evaluated one [-]."""
BASIN_DISTANCE = 0.1
"""Smallest distance in the unit cube between the seeds of two basins of the local phase's multi-start [-]."""
BASIN_RADIUS = 0.1
"""Half-width in the unit cube of the box in which a secondary basin's posterior-mean minimum is sought [-]."""


@dataclass(frozen=True)
class Constraint:
    """A constraint ``lower <= g(x) <= upper`` on one output of the evaluated function (either end may be None).

    ``slack`` widens the bounds the *surrogates* see (probability of feasibility, exploitation) by that much on
    each side; the feasibility of a true evaluation is always judged on the strict bounds. It serves a constraint
    whose feasible side is flat, e.g. a share of time with contact loss that must be 0: a GP of a function that
    is 0 over the feasible region predicts a mean about 0 there, so that the strict bound would give a
    probability of feasibility of about one half at every feasible point.
    """

    name: str
    lower: float | None = None
    upper: float | None = None
    slack: float = 0.0

    def __post_init__(self):
        if self.lower is None and self.upper is None:
            raise ValueError(f"constraint {self.name!r}: give lower, upper or both")
        if self.lower is not None and self.upper is not None and not self.lower <= self.upper:
            raise ValueError(f"constraint {self.name!r}: lower ({self.lower}) must not exceed upper ({self.upper})")
        if not (math.isfinite(self.slack) and self.slack >= 0):
            raise ValueError(f"constraint {self.name!r}: slack must be finite and non-negative, {self.slack!r} "
                             f"was given")

    @property
    def model_bounds(self) -> tuple[float | None, float | None]:
        """The bounds the surrogates see: the strict ones widened by ``slack``."""
        return (None if self.lower is None else self.lower - self.slack,
                None if self.upper is None else self.upper + self.slack)

    def satisfied(self, g: np.ndarray) -> np.ndarray:
        """Whether each value meets the constraint (a NaN never does)."""
        g = np.asarray(g, dtype=float)
        ok = np.isfinite(g)
        if self.lower is not None:
            ok &= g >= self.lower
        if self.upper is not None:
            ok &= g <= self.upper
        return ok

    def violation(self, g: np.ndarray, model: bool = False) -> np.ndarray:
        """How far each value lies outside the bounds (0 inside) [units of g]; the surrogates' bounds with
        ``model``."""
        g = np.asarray(g, dtype=float)
        lower, upper = self.model_bounds if model else (self.lower, self.upper)
        low = np.maximum(lower - g, 0.0) if lower is not None else np.zeros_like(g)
        high = np.maximum(g - upper, 0.0) if upper is not None else np.zeros_like(g)
        return low + high


@dataclass
class OptimizationResult:
    """The verified optimum and the record of the search.

    ``x``, ``f`` and ``constraints`` are the values of a true evaluation (the history row ``index``); the
    surrogates' prediction at that point when it was chosen is ``predicted_f`` +- ``predicted_f_std`` (NaN for a
    point of the initial design). ``history`` has one row per true evaluation: ``evaluation`` (1, 2, ...),
    ``iteration`` (0: initial design), ``kind`` (``initial``, ``given``, ``exploit``, ``basin`` (exploitation
    of another basin in the local phase), ``explore``, ``space-filling``, ``verify``),
    the inputs, ``f``, the constraint outputs, ``feasible``, ``failed`` (non-finite output), ``best_so_far`` (best
    feasible f up to that row), ``predicted_f``, ``predicted_f_std``, ``acquisition`` and ``trust_radius``.
    """

    x: np.ndarray
    f: float
    constraints: dict
    feasible: bool
    index: int
    predicted_f: float
    predicted_f_std: float
    history: pd.DataFrame
    n_evaluations: int
    stop_reason: str
    settings: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-ready optimum, counts, stop reason and settings."""
        return {"x": self.x.tolist(), "f": self.f, "constraints": self.constraints, "feasible": self.feasible,
                "evaluation": int(self.history["evaluation"].iloc[self.index]), "predicted_f": self.predicted_f,
                "predicted_f_std": self.predicted_f_std, "n_evaluations": self.n_evaluations,
                "stop_reason": self.stop_reason, "settings": self.settings}


def expected_improvement(mean, std, best: float) -> np.ndarray:
    """Expected improvement below ``best`` of a normal prediction (Jones, Schonlau & Welch 1998, Eq. 15).

    ``EI = (best - mu) Phi(z) + s phi(z)`` with ``z = (best - mu) / s``; ``max(best - mu, 0)`` where s = 0.
    """
    mean, std = np.asarray(mean, dtype=float), np.asarray(std, dtype=float)
    s = np.maximum(std, _STD_FLOOR)
    z = (best - mean) / s
    ei = (best - mean) * scipy.stats.norm.cdf(z) + s * scipy.stats.norm.pdf(z)
    return np.where(std > _STD_FLOOR, np.maximum(ei, 0.0), np.maximum(best - mean, 0.0))


def probability_of_feasibility(mean, std, lower: float | None, upper: float | None) -> np.ndarray:
    """P(lower <= g <= upper) for a normal prediction of g (Gardner et al. 2014, Eq. 3); an indicator where s = 0."""
    mean, std = np.asarray(mean, dtype=float), np.asarray(std, dtype=float)
    s = np.maximum(std, _STD_FLOOR)
    hi = scipy.stats.norm.cdf((upper - mean) / s) if upper is not None else 1.0
    lo = scipy.stats.norm.cdf((lower - mean) / s) if lower is not None else 0.0
    return np.clip(hi - lo, 0.0, 1.0)


def fit_process(U: np.ndarray, y: np.ndarray, *, seed: int = 0, n_restarts: int = 3,
                kernel=None) -> GaussianProcessRegressor:
    """A GP of y on unit-cube inputs U: constant x anisotropic Matern 5/2 + white noise, standardised outputs.

    With ``kernel`` given (a fitted kernel) its hyperparameters are kept (no likelihood optimisation): the
    fantasy refits of a batch. Length scales are bounded to [1e-2, 1e2] of the unit cube, the noise variance to
    [1e-10, 1e-1] of the standardised output.
    """
    d = U.shape[1]
    if kernel is None:
        kernel = (ConstantKernel(1.0, (1e-3, 1e3)) * Matern(np.full(d, 0.3), (1e-2, 1e2), nu=2.5)
                  + WhiteKernel(1e-6, (1e-10, 1e-1)))
        gp = GaussianProcessRegressor(kernel, alpha=1e-10, normalize_y=True, n_restarts_optimizer=n_restarts,
                                      random_state=seed)
    else:
        gp = GaussianProcessRegressor(kernel, alpha=1e-10, normalize_y=True, optimizer=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(U, y)
    return gp


_COMBINE = {"max": np.max, "min": np.min, "mean": np.mean}
_N_SAMPLES = 128  #: Monte Carlo samples of the composite objective's expected improvement


class _Models:
    """The GPs of the objective (or of its parts) and of each constraint on the finite rows of the history.

    With parts (P of shape (n, k) and ``combine`` in max / min / mean) the objective is ``combine`` of k
    independently modelled parts: its mean prediction is ``combine`` of the parts' means (sharp where two parts
    cross, as the max of two responses does), its expected improvement a Monte Carlo estimate over the parts'
    normal predictions with fixed standard-normal draws (common random numbers, so that it is smooth in x).
    """

    def __init__(self, U, F, G, constraints, seed, n_restarts, kernels=None, P=None, combine="max"):
        kernels = kernels or {}
        self.constraints, self.combine = constraints, combine
        self.P = np.zeros((U.shape[0], 0)) if P is None else P
        fit = lambda y, key, s: fit_process(U, y, seed=s, n_restarts=n_restarts, kernel=kernels.get(key))  # noqa
        self.f = fit(F, "f", seed) if self.P.shape[1] == 0 else None
        self.parts = [fit(self.P[:, j], f"p{j}", seed + 101 + j) for j in range(self.P.shape[1])]
        self.g = [fit(G[:, i], f"g{i}", seed + 1 + i) for i in range(G.shape[1])]
        self.U, self.F, self.G = U, F, G
        self.Z = np.random.default_rng(12345).standard_normal((_N_SAMPLES, self.P.shape[1]))

    def kernels(self) -> dict:
        out = {} if self.f is None else {"f": self.f.kernel_}
        out.update({f"p{j}": m.kernel_ for j, m in enumerate(self.parts)})
        out.update({f"g{i}": m.kernel_ for i, m in enumerate(self.g)})
        return out

    def believe(self, u: np.ndarray, seed: int) -> _Models:
        """The models with the posterior mean at u added as an observation, hyperparameters fixed."""
        u = np.atleast_2d(u)
        g_new = np.array([[m.predict(u)[0] for m in self.g]]) if self.g else np.zeros((1, 0))
        p_new = np.array([[m.predict(u)[0] for m in self.parts]]) if self.parts else np.zeros((1, 0))
        return _Models(np.vstack([self.U, u]), np.concatenate([self.F, self.mean(u)]), np.vstack([self.G, g_new]),
                       self.constraints, seed, 0, self.kernels(), np.vstack([self.P, p_new]), self.combine)

    def _parts(self, U):
        pred = [m.predict(np.atleast_2d(U), return_std=True) for m in self.parts]
        return np.column_stack([p[0] for p in pred]), np.column_stack([p[1] for p in pred])

    def mean(self, U) -> np.ndarray:
        """Mean prediction of the objective (of the parts: ``combine`` of their means)."""
        if self.f is not None:
            return self.f.predict(np.atleast_2d(U))
        return _COMBINE[self.combine](self._parts(U)[0], axis=1)

    def predict(self, U) -> tuple[np.ndarray, np.ndarray]:
        """(mean, std) of the objective; with parts the std is that of the part that sets the mean (max / min) or
        of their mean (independent parts)."""
        if self.f is not None:
            return self.f.predict(np.atleast_2d(U), return_std=True)
        mu, sd = self._parts(U)
        if self.combine == "mean":
            return mu.mean(axis=1), np.sqrt((sd**2).sum(axis=1)) / mu.shape[1]
        j = np.argmax(mu, axis=1) if self.combine == "max" else np.argmin(mu, axis=1)
        rows = np.arange(mu.shape[0])
        return mu[rows, j], sd[rows, j]

    def improvement(self, U, best: float) -> np.ndarray:
        """Expected improvement of the objective below ``best``."""
        if self.f is not None:
            return expected_improvement(*self.predict(U), best)
        mu, sd = self._parts(U)
        Y = _COMBINE[self.combine](mu[:, None, :] + sd[:, None, :] * self.Z[None, :, :], axis=2)
        return np.mean(np.maximum(best - Y, 0.0), axis=1)

    def feasibility(self, U) -> np.ndarray:
        pof = np.ones(np.atleast_2d(U).shape[0])
        for c, m in zip(self.constraints, self.g, strict=True):
            mu, sd = m.predict(np.atleast_2d(U), return_std=True)
            pof *= probability_of_feasibility(mu, sd, *c.model_bounds)
        return pof

    def mean_constraints(self, U) -> list[np.ndarray]:
        return [m.predict(np.atleast_2d(U)) for m in self.g]


def _best_feasible(F, feasible) -> float:
    return float(np.min(F[feasible])) if np.any(feasible) else math.nan


def _acquisition(models: _Models, best: float, avoid: np.ndarray, spacing: float):
    """Constrained EI (or the probability of feasibility while nothing is feasible) of unit-cube points; zero
    closer than ``spacing`` to a point of ``avoid`` (the evaluated points and the batch so far)."""
    def acq(U):
        U = np.atleast_2d(U)
        pof = models.feasibility(U)
        value = pof
        if math.isfinite(best):
            value = models.improvement(U, best) * pof
        if spacing > 0 and avoid.size:
            near = np.min(np.linalg.norm(U[:, None, :] - avoid[None, :, :], axis=2), axis=1) < spacing
            value = np.where(near, 0.0, value)
        return value
    return acq


def _maximise(acq, d: int, rng, anchors: np.ndarray, n_candidates: int, box=None, n_top: int = 5
              ) -> tuple[np.ndarray, float]:
    """Largest value of acq over the unit cube, or over ``box`` = (lower, upper) in it: random candidates and
    perturbations of the anchors, then three rounds of Gaussian perturbations (standard deviation 0.05, 0.01,
    0.002 of the cube) of the best ``n_top`` (all evaluations vectorised)."""
    lo, hi = (np.zeros(d), np.ones(d)) if box is None else box
    cand = [lo + (hi - lo) * rng.random((n_candidates, d))]
    for a in anchors:
        cand.append(np.clip(a + 0.05 * rng.standard_normal((64, d)), lo, hi))
    C = np.vstack(cand)
    vals = acq(C)
    for sd in (0.05, 0.01, 0.002):
        top = C[np.argsort(vals)[::-1][:n_top]]
        new = np.clip(np.repeat(top, 64, axis=0) + sd * rng.standard_normal((64 * len(top), d)), lo, hi)
        C, vals = np.vstack([C, new]), np.concatenate([vals, acq(new)])
    i = int(np.argmax(vals))
    return C[i], float(vals[i])


def _mean_minimum(models: _Models, centre: np.ndarray, radius: float, rng, n_candidates: int) -> np.ndarray:
    """Minimum of the objective's posterior mean subject to the constraints' posterior means, in the box of
    half-width ``radius`` about ``centre`` (unit cube): SLSQP from the best candidates by a penalised mean. A max
    of parts is minimised in its epigraph form (min t s.t. t >= each part's mean), which keeps its kink sharp."""
    d = centre.size
    lo, hi = np.clip(centre - radius, 0.0, 1.0), np.clip(centre + radius, 0.0, 1.0)
    C = np.vstack([centre, lo + (hi - lo) * rng.random((n_candidates, d))])
    scale = max(float(np.std(models.F)), _STD_FLOOR)

    def penalty(U):
        out = np.zeros(np.atleast_2d(U).shape[0])
        for c, g, col in zip(models.constraints, models.mean_constraints(U), models.G.T, strict=True):
            out += c.violation(g, model=True) / max(float(np.std(col)), _STD_FLOOR)
        return out

    scores = models.mean(C) / scale + 1e3 * penalty(C)
    epigraph = bool(models.parts) and models.combine == "max"
    cons = []
    for i, c in enumerate(models.constraints):
        lower, upper = c.model_bounds
        if lower is not None:
            cons.append({"type": "ineq", "fun": lambda v, i=i, b=lower: models.mean_constraints(v[:d])[i][0] - b})
        if upper is not None:
            cons.append({"type": "ineq", "fun": lambda v, i=i, b=upper: b - models.mean_constraints(v[:d])[i][0]})
    for part in models.parts if epigraph else ():
        cons.append({"type": "ineq", "fun": lambda v, m=part: v[d] - float(m.predict(v[None, :d])[0]) / scale})
    best_u, best_s = C[int(np.argmin(scores))], float(np.min(scores))
    for i in np.argsort(scores)[:3]:
        start = np.append(C[i], models.mean(C[i])[0] / scale) if epigraph else C[i]
        box = list(zip(lo, hi, strict=True)) + ([(None, None)] if epigraph else [])
        res = scipy.optimize.minimize((lambda v: v[d]) if epigraph else
                                      (lambda v: float(models.mean(v[None, :])[0]) / scale), start,
                                      method="SLSQP", bounds=box, constraints=cons, options={"maxiter": 100})
        u = np.clip(res.x[:d], lo, hi)
        s_u = float(models.mean(u[None, :])[0]) / scale + 1e3 * float(penalty(u)[0])
        if s_u < best_s:
            best_u, best_s = u, s_u
    return best_u


@dataclass
class _Search:
    """State of a search: the evaluated rows (unit-cube inputs) and the trust region."""

    U: np.ndarray
    F: np.ndarray
    G: np.ndarray
    rows: list
    radius: float
    P: np.ndarray
    quiet: int = 0

    def ok(self) -> np.ndarray:
        return np.isfinite(self.F) & np.all(np.isfinite(self.G), axis=1) & np.all(np.isfinite(self.P), axis=1)

    def feasible(self, constraints) -> np.ndarray:
        ok = self.ok()
        for i, c in enumerate(constraints):
            ok &= c.satisfied(self.G[:, i])
        return ok

    def is_new(self, u, others=()) -> bool:
        pts = np.vstack([self.U, *[np.atleast_2d(o) for o in others]]) if len(others) else self.U
        return bool(pts.shape[0] == 0 or np.min(np.linalg.norm(pts - u, axis=1)) > DUPLICATE_DISTANCE)


def _as_outputs(out, n: int, m: int, k: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f, G, P) from what ``evaluate`` returned: f alone (no constraints, no parts), (f, G), or (f, G, P) with
    parts (G may then be None without constraints)."""
    if k:
        f, g, p = out
    elif isinstance(out, tuple):
        (f, g), p = out, None
    else:
        f, g, p = out, None, None
    f = np.asarray(f, dtype=float).reshape(-1)
    g = np.asarray(g, dtype=float).reshape(n, -1) if m else np.zeros((n, 0))
    p = np.asarray(p, dtype=float).reshape(n, -1) if k else np.zeros((n, 0))
    if f.shape != (n,) or g.shape != (n, m) or p.shape != (n, k):
        raise ValueError(f"evaluate must return f of shape ({n},), constraints of shape ({n}, {m}) and parts of "
                         f"shape ({n}, {k}); shapes {f.shape}, {g.shape} and {p.shape} were returned")
    return f, g, p


def _evaluate(search: _Search, evaluate, U_new, lo, hi, m, info: list[dict]) -> None:
    """Run the true function on a batch (unit-cube rows) and append the rows to the search."""
    U_new = np.atleast_2d(U_new)
    f, g, p = _as_outputs(evaluate(lo + U_new * (hi - lo)), U_new.shape[0], m, search.P.shape[1])
    search.U = np.vstack([search.U, U_new])
    search.F = np.concatenate([search.F, f])
    search.G = np.vstack([search.G, g])
    search.P = np.vstack([search.P, p])
    search.rows.extend(info)


def _check_problem(bounds, constraints, max_evaluations, batch_size, n_initial, n_given):
    bounds = np.asarray(bounds, dtype=float)
    if bounds.ndim != 2 or bounds.shape[0] != 2 or bounds.shape[1] < 1:
        raise ValueError(f"bounds must have shape (2, d) (lower row, upper row), shape {bounds.shape} was given")
    if not np.all(np.isfinite(bounds)) or np.any(bounds[1] <= bounds[0]):
        raise ValueError(f"bounds must be finite with upper > lower in every column, {bounds.tolist()} was given")
    for c in constraints:
        if not isinstance(c, Constraint):
            raise ValueError(f"constraints must be Constraint objects, {c!r} was given")
    if int(batch_size) < 1:
        raise ValueError(f"batch_size must be at least 1, {batch_size!r} was given")
    if int(n_initial) < 2:
        raise ValueError(f"n_initial must be at least 2, {n_initial!r} was given")
    if int(max_evaluations) < max(int(n_initial) - n_given, 0) + 1:
        raise ValueError(f"max_evaluations ({max_evaluations}) must exceed the new points of the initial design "
                         f"({n_initial} less {n_given} given): one evaluation at least is left for the search and the "
                         f"verification")
    return bounds


def _row(kind, it, pred=(math.nan, math.nan), acq=math.nan, radius=math.nan) -> dict:
    return {"iteration": it, "kind": kind, "predicted_f": float(pred[0]), "predicted_f_std": float(pred[1]),
            "acquisition": float(acq), "trust_radius": float(radius)}


@dataclass(frozen=True)
class _Options:
    """Settings of the search that the proposal steps need."""

    n_candidates: int
    ei_tol: float
    min_spacing: float
    log_objective: bool
    local_share: float
    n_parts: int = 0
    combine: str = "max"

    def model_values(self, F: np.ndarray) -> np.ndarray:
        """The objective (or its parts) as the GPs see it (the log with ``log_objective``)."""
        if not self.log_objective or F.size == 0:
            return F
        if np.any(F[np.isfinite(F)] <= 0):
            raise ValueError("log_objective needs a positive objective; a value <= 0 was evaluated")
        return np.log(F)

    def models(self, search: _Search, constraints, seed: int, n_restarts: int) -> _Models:
        """The GPs of the finite rows of a search."""
        ok = search.ok()
        return _Models(search.U[ok], self.model_values(search.F[ok]), search.G[ok], constraints, seed, n_restarts,
                       P=self.model_values(search.P[ok]), combine=self.combine)

    def true_prediction(self, models: _Models, u) -> tuple[float, float]:
        """Objective prediction (mean; with the log: the median exp(mu) and the first-order std exp(mu) s)."""
        mu, sd = (float(v[0]) for v in models.predict(u))
        return (math.exp(mu), math.exp(mu) * sd) if self.log_objective else (mu, sd)


def _propose(search: _Search, models: _Models, q: int, rng, it: int, opts: _Options, seed: int, ei_scale: float,
             local: bool) -> tuple[list, list, float, bool]:
    """A batch of at most q new unit-cube points, their history rows, the largest constrained EI relative to
    ``ei_scale`` and whether the exploitation point was an evaluated one (the local search has converged).

    With q = 1 the iterations alternate: exploitation on odd ones, expected improvement on even ones. An
    exploration point whose acquisition is below ``0.01 ei_tol ei_scale`` (nothing left to expect there) is not
    evaluated; one closer than ``min_spacing`` to an evaluated or chosen point is not proposed. With ``local``
    (the last ``local_share`` of the budget) and q > 1 the points after the exploitation point are first those of
    the other basins (:func:`_basin_minima`), then exploration points sought inside the trust region.
    """
    feas = search.feasible(models.constraints)
    Fm = opts.model_values(search.F)
    best = _best_feasible(Fm, feas)
    picks, info, converged = [], [], False
    centre = search.U[np.flatnonzero(feas)[np.argmin(Fm[feas])]] if math.isfinite(best) else None
    if centre is not None and (q > 1 or it % 2 == 1):
        u = _mean_minimum(models, centre, search.radius, rng, opts.n_candidates)
        if search.is_new(u):
            picks.append(u)
            info.append(_row("exploit", it, opts.true_prediction(models, u), math.nan, search.radius))
        else:
            converged = True
    if local and centre is not None and q > 1:
        for u, pred in _basin_minima(search, models, feas, Fm, centre, q - 1, rng, opts, picks):
            picks.append(u)
            info.append(_row("basin", it, pred, math.nan, BASIN_RADIUS))
    anchors = search.U[np.argsort(np.where(feas, Fm, np.inf))[:3]]
    box = (np.clip(centre - search.radius, 0, 1), np.clip(centre + search.radius, 0, 1)) \
        if local and centre is not None else None
    believed, top = models, math.inf
    for k in range(max(q - len(picks), 1)):
        if picks:
            believed = believed.believe(picks[-1], seed)
        avoid = np.vstack([search.U, *[p[None, :] for p in picks]])
        u, a = _maximise(_acquisition(believed, best, avoid, opts.min_spacing), search.U.shape[1], rng, anchors,
                         opts.n_candidates, box)
        if k == 0:
            top = a / ei_scale if math.isfinite(best) else math.inf
        if len(picks) >= q or (math.isfinite(best) and a < 0.01 * opts.ei_tol * ei_scale) or a <= 0:
            break
        if search.is_new(u, picks):
            picks.append(u)
            info.append(_row("explore", it, opts.true_prediction(models, u), a, search.radius))
    return picks, info, top, converged


def _basin_minima(search: _Search, models: _Models, feas, Fm, centre, k: int, rng, opts: _Options, picks
                  ) -> list[tuple[np.ndarray, tuple[float, float]]]:
    """Exploitation points of up to k other basins than the best one (the local phase's multi-start).

    The basins' seeds are the best feasible evaluations that lie at least :data:`BASIN_DISTANCE` from the best
    evaluation and from each other (at most 2 k of them); from each, the constrained minimum of the posterior
    mean in the box of half-width :data:`BASIN_RADIUS` about it (:func:`_mean_minimum`). The minima that are new
    points, at least ``BASIN_DISTANCE / 2`` from the best evaluation, from the batch and from each other, are
    ranked by their predicted objective and the best k returned with their predictions. A surface with several
    narrow valleys of nearly equal depth (e.g. the kinks of a worst case over two operating points) keeps the
    second- and third-best valleys refined to the end of the budget instead of only the first one found.
    """
    order = np.flatnonzero(feas)[np.argsort(Fm[feas])]
    seeds = [centre]
    for i in order:
        if len(seeds) > 2 * k:
            break
        if min(np.linalg.norm(search.U[i] - c) for c in seeds) >= BASIN_DISTANCE:
            seeds.append(search.U[i])
    found = []
    for c in seeds[1:]:
        u = _mean_minimum(models, c, BASIN_RADIUS, rng, max(opts.n_candidates // 4, 100))
        found.append((float(models.mean(u[None, :])[0]), u))
    out, taken = [], [centre, *picks]
    for _, u in sorted(found, key=lambda t: t[0]):
        if len(out) >= k:
            break
        if min(np.linalg.norm(u - c) for c in taken) >= BASIN_DISTANCE / 2 and search.is_new(u):
            out.append((u, opts.true_prediction(models, u)))
            taken.append(u)
    return out


def _space_filling(search: _Search, rng, n_candidates: int) -> np.ndarray:
    """The random candidate farthest from every evaluated point (unit cube; maximin)."""
    C = rng.random((n_candidates, search.U.shape[1]))
    dist = np.min(np.linalg.norm(C[:, None, :] - search.U[None, :, :], axis=2), axis=1)
    return C[int(np.argmax(dist))]


def _update_radius(search: _Search, best_before: float, constraints, r_min: float, r_max: float) -> None:
    best_after = _best_feasible(search.F, search.feasible(constraints))
    scale = max(float(np.ptp(search.F[search.ok()])), _STD_FLOOR)
    improved = math.isfinite(best_after) and (not math.isfinite(best_before)
                                              or best_before - best_after > 1e-3 * scale)
    search.radius = min(2.0 * search.radius, r_max) if improved else max(0.5 * search.radius, r_min)


def _initial(search, evaluate, lo, hi, m, n_initial, initial, seed):
    """The given rows (``initial``: (X, f[, G[, P]]) already evaluated) and a Latin hypercube of the rest."""
    if initial is not None:
        X0 = np.atleast_2d(np.asarray(initial[0], dtype=float))
        k = search.P.shape[1]
        out = tuple(initial[1:]) if (m or k) else initial[1]
        search.U = (X0 - lo) / (hi - lo)
        search.F, search.G, search.P = _as_outputs(out, X0.shape[0], m, k)
        search.rows.extend(_row("given", 0) for _ in range(X0.shape[0]))
    n_new = max(int(n_initial) - search.U.shape[0], 0)
    if n_new:
        U = qmc.LatinHypercube(d=lo.size, seed=seed).random(n_new)
        _evaluate(search, evaluate, U, lo, hi, m, [_row("initial", 0) for _ in range(n_new)])


def _finish(search, models, evaluate, lo, hi, m, rng, it, opts: _Options, budget_left) -> str:
    """Evaluate the constrained minimum of the final posterior mean unless it is an evaluated point."""
    feas = search.feasible(models.constraints)
    if not np.any(feas) or budget_left < 1:
        return "" if np.any(feas) else "; no feasible evaluation found"
    centre = search.U[np.flatnonzero(feas)[np.argmin(search.F[feas])]]
    u = _mean_minimum(models, centre, 0.5, rng, opts.n_candidates)
    if not search.is_new(u):
        return "; the surrogates' optimum is an evaluated point"
    _evaluate(search, evaluate, u[None, :], lo, hi, m, [_row("verify", it, opts.true_prediction(models, u))])
    return "; the surrogates' final optimum verified by a true evaluation"


def _history(search: _Search, names, constraints, lo, hi) -> pd.DataFrame:
    feas = search.feasible(constraints)
    best, running = [], math.inf
    for f, ok in zip(search.F, feas, strict=True):
        running = min(running, f) if ok else running
        best.append(running if math.isfinite(running) else math.nan)
    frame = pd.DataFrame(search.rows)
    frame.insert(0, "evaluation", np.arange(1, len(search.rows) + 1))
    X = lo + search.U * (hi - lo)
    cols = {**{n: X[:, i] for i, n in enumerate(names)}, "f": search.F,
            **{c.name: search.G[:, i] for i, c in enumerate(constraints)},
            "feasible": feas, "failed": ~search.ok(), "best_so_far": best}
    for k, v in cols.items():
        frame[k] = v
    return frame


def constrained_minimize(evaluate, bounds, constraints=(), *, names=None, n_initial: int | None = None,
                         initial=None, batch_size: int = 1, max_evaluations: int = 40, ei_tol: float = 1e-3,
                         patience: int = 2, trust_radius: float = 0.2, min_radius: float = 1e-3,
                         n_candidates: int = 2000, n_restarts: int = 3, min_spacing: float = 0.01,
                         log_objective: bool = False, local_share: float = 0.25, n_parts: int = 0,
                         combine: str = "max", seed: int = 0, callback=None) -> OptimizationResult:
    """Minimise an expensive function over a box under constraints, on GP surrogates (module docstring).

    Parameters
    ----------
    evaluate : callable
        ``evaluate(X)`` with X of shape (n, d) in the units of ``bounds`` returns f of shape (n,), or, with
        constraints, ``(f, G)`` with G of shape (n, len(constraints)). It gets a whole batch at once (so that it
        can run the batch in parallel). A non-finite value marks a failed evaluation: recorded, never feasible,
        left out of the fits.
    bounds : array-like of shape (2, d)
        Lower and upper end of each input.
    constraints : sequence of Constraint
        Bounds on the columns of G, in order.
    names : sequence of str, optional
        Names of the inputs in the history (default ``x0, x1, ...``).
    n_initial : int, optional
        Size of the initial design, the given rows included (default max(5, 2 d + 1)); the rest is a Latin
        hypercube seeded by ``seed``.
    initial : tuple, optional
        Evaluations already made: ``(X, f)`` or ``(X, f, G)``; they count as the initial design and not
        against ``max_evaluations``.
    batch_size : int
        Points per iteration (q): one exploitation point and q - 1 expected-improvement points.
    max_evaluations : int
        Budget of true evaluations made by this call, the initial design and the final verification included.
    ei_tol : float
        Convergence threshold of the largest constrained EI, relative to the observed objective's range [-].
    patience : int
        Converged iterations in a row that stop the search.
    trust_radius, min_radius : float
        Initial and smallest half-width of the exploitation box in the unit cube [-] (largest: 0.5).
    n_candidates : int
        Random candidates of each acquisition maximisation.
    n_restarts : int
        Restarts of the GP likelihood optimiser.
    min_spacing : float
        Smallest distance in the unit cube of an exploration point from the evaluated points and the batch [-]
        (refinement closer than that is the exploitation point's task); 0 disables it.
    log_objective : bool
        Model log f instead of f (a positive objective spanning orders of magnitude, or with a steep plateau);
        the predictions in the history are then the median exp(mu) and the first-order std exp(mu) s.
    local_share : float
        Share of the budget at its end (the local phase) during which the second and later points of a batch
        are exploitation points of the other basins found (:func:`_basin_minima`), the rest sought inside the
        trust region (a local phase that refines the best two or three basins found).
    n_parts, combine : int, {"max", "min", "mean"}
        A composite objective f = combine(p_1, ..., p_k) of ``n_parts`` parts (e.g. a response at each of several
        operating points, f their worst): ``evaluate`` then returns ``(f, G, P)`` with P of shape (n, k) (G may be
        None without constraints), each part gets its own GP and f is predicted as ``combine`` of them (class
        ``_Models``): the kink where two parts cross, often the optimum of a worst case, stays sharp.
    seed : int
        Seed of the initial design, the candidates and the GP restarts.
    callback : callable, optional
        Called with the history DataFrame after each iteration.

    The initial ``(X, f[, G[, P]])`` follows the shape of ``evaluate``'s return.

    Returns
    -------
    OptimizationResult
        The best feasible true evaluation (or, if none is feasible, the least infeasible one), the history and
        the reason the search stopped.
    """
    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: one thread is fastest on a shared machine
        return _minimize(evaluate, bounds, tuple(constraints), names, n_initial, initial, batch_size,
                         max_evaluations, patience, trust_radius, min_radius, n_restarts, seed, callback,
                         _Options(int(n_candidates), float(ei_tol), float(min_spacing), bool(log_objective),
                                  float(local_share), int(n_parts), _check_combine(combine)))


def _minimize(evaluate, bounds, constraints, names, n_initial, initial, batch_size, max_evaluations, patience,
              trust_radius, min_radius, n_restarts, seed, callback, opts: _Options) -> OptimizationResult:
    """The search of :func:`constrained_minimize` (its parameters)."""
    m = len(constraints)
    bounds = np.asarray(bounds, dtype=float)
    n_initial = max(5, 2 * bounds.shape[-1] + 1) if n_initial is None else int(n_initial)
    n_given = 0 if initial is None else np.atleast_2d(np.asarray(initial[0], dtype=float)).shape[0]
    lo, hi = _check_problem(bounds, constraints, max_evaluations, batch_size, n_initial, n_given)
    names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(lo.size))
    if len(names) != lo.size:
        raise ValueError(f"names must give one name per input ({lo.size}), {len(names)} were given")
    rng = np.random.default_rng(seed)
    search = _Search(np.zeros((0, lo.size)), np.zeros(0), np.zeros((0, m)), [], float(trust_radius),
                     np.zeros((0, opts.n_parts)))
    _initial(search, evaluate, lo, hi, m, n_initial, initial, seed)
    used = lambda: len(search.rows) - n_given  # noqa: E731
    it, reason, models = 0, "", None
    while not reason:
        it += 1
        ok = search.ok()
        models = opts.models(search, constraints, seed + it, n_restarts)
        room = max_evaluations - used() - 1  # one reserved for the verification
        if room < 1:
            reason = f"budget of {max_evaluations} evaluations reached"
            break
        best_before = _best_feasible(search.F, search.feasible(constraints))
        scale = max(float(np.ptp(opts.model_values(search.F[ok]))), _STD_FLOOR)
        local = max_evaluations - used() <= opts.local_share * max_evaluations
        picks, info, top, converged = _propose(search, models, min(int(batch_size), room), rng, it, opts, seed + it,
                                               scale, local)
        if not picks:  # nothing the surrogates expect to gain: a space-filling point guards against a false stop
            picks, info = [_space_filling(search, rng, opts.n_candidates)], [_row("space-filling", it)]
        _evaluate(search, evaluate, np.array(picks), lo, hi, m, info)
        _update_radius(search, best_before, constraints, min_radius, 0.5)
        local_done = converged or search.radius <= min_radius
        search.quiet = search.quiet + 1 if (top < opts.ei_tol and local_done) else 0
        if search.quiet >= patience:
            reason = f"converged: largest constrained EI below {opts.ei_tol:g} of the objective's range and the " \
                     f"local search at its smallest step, {patience} iterations in a row"
        if callback is not None:
            callback(_history(search, names, constraints, lo, hi))
    models = opts.models(search, constraints, seed + it + 1, n_restarts)
    reason += _finish(search, models, evaluate, lo, hi, m, rng, it, opts, max_evaluations - used())
    return _result(search, names, constraints, lo, hi, reason, used(), _settings(locals()))


def _check_combine(combine: str) -> str:
    if combine not in _COMBINE:
        raise ValueError(f"combine must be one of {sorted(_COMBINE)}, {combine!r} was given")
    return combine


def _settings(params: dict) -> dict:
    """The call's settings (provenance of the result)."""
    keys = ("batch_size", "max_evaluations", "n_initial", "patience", "trust_radius", "min_radius", "n_restarts",
            "seed")
    out = {k: params[k] for k in keys}
    out.update(dataclasses.asdict(params["opts"]))
    out.update(bounds=params["bounds"].tolist(), names=list(params["names"]),
               constraints=[{"name": c.name, "lower": c.lower, "upper": c.upper, "slack": c.slack}
                            for c in params["constraints"]],
               model="sklearn GaussianProcessRegressor, constant x Matern 5/2 (ARD) + white noise, "
                     f"scikit-learn {sklearn.__version__}",
               final_kernels=[str(k) for k in params["models"].kernels()] if params["models"] is not None else [])
    return out


def _result(search: _Search, names, constraints, lo, hi, reason: str, n_used: int, settings: dict
            ) -> OptimizationResult:
    history = _history(search, names, constraints, lo, hi)
    feas = history["feasible"].to_numpy()
    if np.any(feas):
        i = int(np.flatnonzero(feas)[np.argmin(search.F[feas])])
    else:
        viol = np.zeros(len(history))
        for k, c in enumerate(constraints):
            viol += np.nan_to_num(c.violation(search.G[:, k]), nan=np.inf)
        viol[~search.ok()] = np.inf
        i = int(np.argmin(viol))
    row = history.iloc[i]
    return OptimizationResult(x=lo + search.U[i] * (hi - lo), f=float(search.F[i]),
                              constraints={c.name: float(search.G[i, k]) for k, c in enumerate(constraints)},
                              feasible=bool(feas[i]), index=i, predicted_f=float(row["predicted_f"]),
                              predicted_f_std=float(row["predicted_f_std"]), history=history, n_evaluations=n_used,
                              stop_reason=reason, settings=settings)
