"""Adaptive sampling to a target accuracy: a sequential design whose oracle budget follows from the target.

The loop (:func:`adaptive_sample`):

1. a space-filling start, a Latin hypercube of ``n0`` points (:func:`doe.lhs.latin_hypercube`), solved;
2. a Gaussian process (:class:`surrogates.gp.GP`) fitted on the solved points; the accuracy it would reach on
   new points is estimated from the acquired points only, never from a test design: leave-one-out in closed
   form (:meth:`surrogates.gp.GP.loo_predict`) or K-fold cross-validation (out-of-fold predictions of any
   family). Both outputs are scored (R2 and NRMSE = RMSE / range, as in :mod:`surrogates.scoring`);
3. stop when the estimate reaches the target on every output (R2 >= ``target_r2`` and, if given,
   NRMSE <= ``target_nrmse``) at ``confirm`` consecutive rounds, or the budget of oracle points is spent. The
   hold-out errors are weighted by each point's share of the box (its Voronoi cell on the candidate pool): the
   adaptive points crowd into the hard regions, and unweighted their errors would describe those regions, not
   the uniform test design;
4. else choose the next batch from a candidate pool (:func:`doe.sequential.candidate_pool`) by the criterion
   ``sum_j std_j(x) / range_j``, the GP's predictive standard deviation of each output over the range of that
   output in the data (so that h_c in metres and friction in N/m weigh alike), with a distance penalty among
   the batch (:func:`doe.sequential.select_batch`) so that the parallel workers get diverse points; solve the
   batch; go to 2. From the second round on the GP starts from the previous round's hyperparameters
   (``theta0``) without random restarts.

The rounds run on :func:`doe.runner.run_design` (local processes or Dask) with one checkpoint each, and the
rounds' points and histories are journalled (:class:`doe.sequential.RoundJournal`), so ``resume=True`` after a
kill loses at most the unfinished points of the round in flight. The result is an ordinary dataset
(:mod:`doe.dataset`) whose metadata ``adaptive`` entry holds the settings, the acquisition history (round,
points, criterion, estimated accuracy per output), why it stopped and the estimate at the stopping point.

The criterion is variance reduction in the sense of active learning for regression (D. J. C. MacKay,
"Information-based objective functions for active data selection", Neural Computation 4 (1992) 590-604;
Rasmussen & Williams, "Gaussian Processes for Machine Learning", MIT Press 2006, section 2.2 for the variance).
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree
from sklearn.base import clone
from sklearn.model_selection import KFold
from threadpoolctl import threadpool_limits

from doe.checkpoint import run_key
from doe.dataset import Dataset, check_writable, load_dataset, write_dataset
from doe.lhs import check_int, latin_hypercube, space_filling
from doe.oracle import materials_record, solver_settings, tehl_oracle
from doe.sequential import RoundJournal, candidate_pool, keeping_finished_points, run_round, select_batch, snap_to_pool
from doe.space import DesignSpace, as_gearbox, design_space
from tehl_solver.variables import INPUTS, OUTPUTS

from .compare import family_params, parse_family
from .families import make_model
from .protocol import ExtrapolationWarning
from .scoring import score_outputs

__all__ = ["ESTIMATES", "AdaptiveSettings", "AdaptiveResult", "adaptive_sample", "estimate_accuracy",
           "voronoi_weights"]

logger = logging.getLogger(__name__)

ESTIMATES = ("loo", "kfold")


@dataclass(frozen=True)
class AdaptiveSettings:
    """What an adaptive run aims at and how it gets there.

    Attributes
    ----------
    target_r2 : float
        Estimated R2 every output must reach, in (0, 1).
    target_nrmse : float or None
        Estimated NRMSE every output must stay under (None: R2 only).
    budget : int
        Most oracle points in all (failed solves count), ``>= n0``.
    n0 : int
        Points of the starting Latin hypercube, ``>= 10``.
    batch : int
        Points per later round, ``>= 1`` (a multiple of the worker count keeps every worker busy).
    estimate : {"loo", "kfold"}
        Closed-form GP leave-one-out, or K-fold cross-validation of ``estimator``.
    estimator : str
        Family specification scored by ``"kfold"`` (``"gp"``, ``"mlp"``, ...); the criterion is always the GP's.
    k_folds : int
        Folds of ``"kfold"``.
    confirm : int
        Consecutive rounds whose estimate must meet the target before the run stops (2 guards against the
        optimistic leave-one-out of a small start design).
    weighted : bool
        Weigh each acquired point's hold-out error by the share of the box closest to it (its Voronoi cell,
        counted on the candidate pool), so that the estimate targets the uniform distribution of a test Latin
        hypercube rather than the adaptive design's own clustering in the hard regions.
    n_candidates : int
        Size of the candidate pool (when no pool is given).
    gp_params, estimator_params : dict
        Constructor parameters of the criterion GP and of the K-fold estimator.
    """

    target_r2: float = 0.999
    target_nrmse: float | None = None
    budget: int = 400
    n0: int = 40
    batch: int = 20
    estimate: str = "loo"
    estimator: str = "gp"
    k_folds: int = 5
    confirm: int = 2
    weighted: bool = True
    n_candidates: int = 4096
    gp_params: dict = field(default_factory=dict)
    estimator_params: dict = field(default_factory=dict)

    def __post_init__(self):
        if not (isinstance(self.target_r2, float | int) and 0.0 < self.target_r2 < 1.0):
            raise ValueError(f"target_r2 must be in (0, 1), {self.target_r2!r} was given")
        if self.target_nrmse is not None and not (isinstance(self.target_nrmse, float | int)
                                                  and self.target_nrmse > 0):
            raise ValueError(f"target_nrmse must be positive or None, {self.target_nrmse!r} was given")
        check_int("n0", self.n0, 10)
        check_int("batch", self.batch, 1)
        check_int("k_folds", self.k_folds, 2)
        check_int("confirm", self.confirm, 1)
        check_int("n_candidates", self.n_candidates, 2)
        if check_int("budget", self.budget, 10) < self.n0:
            raise ValueError(f"budget must be at least n0 = {self.n0}, {self.budget} was given")
        if self.estimate not in ESTIMATES:
            raise ValueError(f"estimate must be one of {ESTIMATES}, {self.estimate!r} was given")
        parse_family(self.estimator)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class AdaptiveResult:
    """The dataset of an adaptive run and how it got there (``history``: one dict per round)."""

    dataset: Dataset
    history: list[dict]
    stopped: str  #: "target" (estimate reached it) or "budget"
    estimate: dict  #: output -> {"r2", "nrmse", "max_abs_error"} at the stopping point

    @property
    def n_points(self) -> int:
        return int(len(self.dataset.frame))


def _ok_xy(frame: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    ok = frame[frame["status"] == "ok"]
    return ok[list(INPUTS)].to_numpy(dtype=float), ok[list(OUTPUTS)].to_numpy(dtype=float)


def _quiet_predict(model, X, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        return model.predict(X, **kw)


def estimate_accuracy(X, Y, settings: AdaptiveSettings, gp, estimator_kw: dict, weights=None) -> dict:
    """Estimated accuracy per output from the acquired points only: ``{output: {"r2", "nrmse",
    "max_abs_error"}}`` of the leave-one-out (``gp``, fitted) or K-fold out-of-fold predictions.

    With ``weights`` (one per point, e.g. Voronoi shares) R2 is ``1 - sum w r^2 / sum w (y - mean_w y)^2`` and
    NRMSE the weighted RMSE over the range of ``Y``; the maximum error is unweighted.
    """
    if settings.estimate == "loo":
        pred = gp.loo_predict()
    else:
        family, kw = parse_family(settings.estimator)
        model = make_model(family, **{**kw, **estimator_kw})
        pred = np.zeros_like(Y)
        folds = KFold(n_splits=min(settings.k_folds, X.shape[0]), shuffle=True, random_state=0)
        for train, test in folds.split(X):
            pred[test] = _quiet_predict(clone(model).fit(X[train], Y[train]), X[test])
    if weights is None:
        return {s.output: {"r2": s.r2, "nrmse": s.nrmse, "max_abs_error": s.max_abs_error}
                for s in score_outputs(Y, pred, list(OUTPUTS))}
    w = np.asarray(weights, dtype=float)[:, None] / np.sum(weights)
    mse = np.sum(w * (Y - pred) ** 2, axis=0)
    var = np.sum(w * (Y - np.sum(w * Y, axis=0)) ** 2, axis=0)
    span = np.ptp(Y, axis=0)
    return {name: {"r2": float(1.0 - mse[j] / var[j]), "nrmse": float(np.sqrt(mse[j]) / span[j]),
                   "max_abs_error": float(np.max(np.abs(Y[:, j] - pred[:, j])))}
            for j, name in enumerate(OUTPUTS)}


def voronoi_weights(unit_points: np.ndarray, pool: np.ndarray) -> np.ndarray:
    """Share of the pool (a uniform sample of the unit cube) nearest to each point: its Voronoi cell volume
    estimated by Monte Carlo; a point no pool point is nearest to gets half of the smallest non-zero share."""
    _, nearest = cKDTree(unit_points).query(pool)
    counts = np.bincount(nearest, minlength=unit_points.shape[0]).astype(float)
    floor = 0.5 * counts[counts > 0].min()
    return np.maximum(counts, floor) / counts.sum()


def _met(estimate: dict, settings: AdaptiveSettings) -> bool:
    return all(e["r2"] >= settings.target_r2 and (settings.target_nrmse is None
                                                  or e["nrmse"] <= settings.target_nrmse)
               for e in estimate.values())


def _fit_gp(X, Y, gp_kw: dict, theta0):
    kw = dict(gp_kw)
    if theta0 is not None:
        kw.update(theta0=theta0, n_restarts=0)
    return make_model("gp", **kw).fit(X, Y)


def _score(frame, entry, settings, gp_kw, est_kw, theta0, space, pool, previous):
    """Fit the criterion GP on the solved rows and estimate the accuracy: (gp, history entry)."""
    X, Y = _ok_xy(frame)
    t0 = time.perf_counter()
    gp = _fit_gp(X, Y, gp_kw, theta0)
    weights = voronoi_weights(np.clip(space.to_unit(X), 0, 1), pool) if settings.weighted else None
    with threadpool_limits(limits=1, user_api="blas"):
        est = estimate_accuracy(X, Y, settings, gp, est_kw, weights)
    met = _met(est, settings)
    streak = (previous["streak"] + 1 if previous else 1) if met else 0
    history = {"round": entry["round"], "n_points": int(len(frame)), "n_new": len(entry["points"]),
               "n_ok": int(X.shape[0]), "criterion": entry.get("criterion"), "estimate": est,
               "met": met, "streak": streak, "fit_time_s": time.perf_counter() - t0, "theta": gp.theta_.tolist()}
    logger.info("round %d: %d points, %s", entry["round"], len(frame),
                ", ".join(f"{k} R2~{v['r2']:.5f}" for k, v in est.items()))
    return gp, history


def _plan_next(gp, frame, pool, used, space, settings):
    """Choose the next batch: (points [SI], pool indices, criterion summary)."""
    X, Y = _ok_xy(frame)
    with threadpool_limits(limits=1, user_api="blas"):
        return _choose(gp, frame, X, Y, pool, used, space, settings)


def _choose(gp, frame, X, Y, pool, used, space, settings):
    k = min(settings.batch, settings.budget - len(frame), int((~used).sum()))
    free = np.flatnonzero(~used)
    _, std = _quiet_predict(gp, space.from_unit(pool[free]), return_std=True)
    span = np.ptp(Y, axis=0)
    score = np.sum(std / np.where(span > 0, span, 1.0), axis=1)
    existing = np.clip(space.to_unit(frame[list(INPUTS)].to_numpy(dtype=float)), 0.0, 1.0)
    pick = select_batch(pool[free], score, existing, k)
    crit = {"max": float(score.max()), "mean": float(score.mean()), "batch_mean": float(score[pick].mean())}
    return space.from_unit(pool[free[pick]]), free[pick], crit


@keeping_finished_points  # a full disk: as a plain sample
def adaptive_sample(pair: str, out, *, settings: AdaptiveSettings | None = None, seed: int = 0, gearbox=None,
                    workers: int | None = None, scheduler: str | None = None, resume: bool = False,
                    progress: bool = False, margin=None, scales=None, solver: dict | None = None, oracle=None,
                    candidates: np.ndarray | None = None, space: DesignSpace | None = None) -> AdaptiveResult:
    """Sample a gear pair's design space adaptively until the estimated accuracy reaches the target.

    Parameters
    ----------
    pair : str
        ``sun-planet``, ``planet-planet`` (dual-star only) or ``planet-ring``.
    out : path
        Parquet dataset to write; while running, ``<out>.adaptive.json`` and one checkpoint per round.
    settings : AdaptiveSettings, optional
        Target, budget, batch sizes, estimate (default :class:`AdaptiveSettings`).
    seed : int
        Seed of the starting Latin hypercube and of the candidate pool.
    gearbox, workers, scheduler, resume, progress, margin, scales :
        As in :func:`doe.sample.sample_dataset`.
    solver : dict, optional
        Solver-setting overrides (:data:`doe.oracle.DEFAULT_SETTINGS`).
    oracle : callable, optional
        Module-level oracle (default :func:`doe.oracle.tehl_oracle`).
    candidates : array of shape (m, 4), optional
        A finite pool of candidate points [SI] to choose every point from (the start is snapped to it), e.g.
        points solved beforehand in a benchmark; default a Sobol' pool of ``settings.n_candidates``.
    space : DesignSpace, optional
        The box to sample (default :func:`doe.space.design_space` of the pair with ``margin`` and ``scales``),
        e.g. the recorded box of a pool of candidates.

    Returns
    -------
    AdaptiveResult
    """
    settings = settings or AdaptiveSettings()
    seed = check_int("seed", seed, 0)
    out = check_writable(out)
    gb = as_gearbox(gearbox)
    space = design_space(gb, pair, margin=margin, scales=scales) if space is None else space
    solver = solver_settings(solver, gearbox=gb)
    oracle = tehl_oracle if oracle is None else oracle
    pool = (candidate_pool(settings.n_candidates, len(INPUTS), seed + 1) if candidates is None
            else np.clip(space.to_unit(np.asarray(candidates, dtype=float)), 0.0, 1.0))
    key, meta = _run_record(pair, seed, space, solver, oracle, gb, pool, settings)
    if out.exists():
        return _finished(out, key, resume)
    box = space.box(INPUTS).tolist()
    gp_kw = {**family_params(["gp"], meta)["gp"], "box": box, **settings.gp_params}
    est_kw = {**family_params([settings.estimator], meta)[settings.estimator], "box": box, **settings.estimator_params}
    journal = RoundJournal(out, key, resume)
    used = np.zeros(pool.shape[0], dtype=bool)
    for entry in journal.rounds:
        used[entry.get("pool_index", [])] = True
    frames, history, gp, r = [], [], None, 0
    while True:
        if r == len(journal.rounds):  # round r is not planned yet
            if r == 0:
                _plan_start(journal, pool, used, space, settings, seed, candidates)
            else:
                frame = pd.concat(frames, ignore_index=True)
                if gp is None:  # resumed after round r-1 was scored: refit it as it was (same warm start)
                    gp = _fit_gp(*_ok_xy(frame), gp_kw, history[-2]["theta"] if len(history) > 1 else None)
                points, index, crit = _plan_next(gp, frame, pool, used, space, settings)
                used[index] = True
                journal.plan(points, len(frame), pool_index=index.tolist(), criterion=crit)
        entry = journal.rounds[r]
        frames.append(run_round(entry, out, oracle, solver, workers=workers, scheduler=scheduler, progress=progress))
        frame = pd.concat(frames, ignore_index=True)
        if "history" in entry:
            hist, gp = entry["history"], None
        else:
            gp, hist = _score(frame, entry, settings, gp_kw, est_kw, history[-1]["theta"] if history else None,
                              space, pool, history[-1] if history else None)
            journal.record(hist)
        history.append(hist)
        if hist["streak"] >= settings.confirm or len(frame) >= settings.budget or used.all():
            break
        r += 1
    result = _write_design(out, frame, meta, history, settings, space, seed)
    journal.remove(out)
    return result


def _run_record(pair: str, seed: int, space: DesignSpace, solver: dict, oracle, gb, pool: np.ndarray,
                settings: AdaptiveSettings) -> tuple[str, dict]:
    """The run's key (what a resumed run must match) and the dataset metadata that records what produced it."""
    key = run_key(space.from_unit(pool), {"adaptive": settings.to_dict(), "seed": seed, "pair": pair,
                                          "space": space.to_dict(), "solver": solver}, oracle)
    meta = {"pair": pair, "seed": seed, "design_space": space.to_dict(), "solver": solver,
            "oracle": f"{oracle.__module__}.{oracle.__qualname__}", **materials_record(solver),
            "gearbox_hash": gb.content_hash(), "gearbox_name": gb.name, "inputs": list(INPUTS), "run_key": key}
    return key, meta


def _write_design(out, frame: pd.DataFrame, meta: dict, history: list[dict], settings: AdaptiveSettings,
                  space: DesignSpace, seed: int) -> AdaptiveResult:
    """Write the finished design with its sampler record (space filling, rounds, why it stopped) and read it back."""
    stopped = "target" if history[-1]["streak"] >= settings.confirm else "budget"
    unit = np.clip(space.to_unit(frame[list(INPUTS)].to_numpy(dtype=float)), 0.0, 1.0)
    disc, dmin = space_filling(unit)
    meta.update(n_points=int(len(frame)), sampler={
        "method": "adaptive", "optimization": "gp-variance", "seed": seed, "n": int(len(frame)), "d": len(INPUTS),
        "discrepancy": disc, "discrepancy_method": "CD", "min_distance": dmin,
        "history": [{"kind": "lhs" if h["round"] == 0 else "adaptive", "n": h["n_new"]} for h in history]},
        adaptive={"settings": settings.to_dict(), "history": [{k: v for k, v in h.items() if k != "theta"}
                                                             for h in history],
                  "stopped": stopped, "estimate": history[-1]["estimate"]})
    write_dataset(out, frame.sort_values("index").reset_index(drop=True), meta)
    return AdaptiveResult(load_dataset(out), meta["adaptive"]["history"], stopped, history[-1]["estimate"])


def _plan_start(journal, pool, used, space, settings, seed, candidates) -> dict:
    """Record round 0: the starting Latin hypercube (snapped to the pool when a finite pool is given)."""
    unit = latin_hypercube(settings.n0, len(INPUTS), seed).unit
    if candidates is None:
        return journal.plan(space.from_unit(unit), 0)
    index = snap_to_pool(unit, pool, used)
    used[index] = True
    return journal.plan(space.from_unit(pool[index]), 0, pool_index=index.tolist())


def _finished(out, key: str, resume: bool) -> AdaptiveResult:
    if not resume:
        raise ValueError(f"out {str(out)!r} exists: delete it or choose another path")
    ds = load_dataset(out)
    if ds.metadata.get("run_key") != key or "adaptive" not in ds.metadata:
        raise ValueError(f"out {str(out)!r} holds another run (other pair, seed, target, budget or settings)")
    a = ds.metadata["adaptive"]
    return AdaptiveResult(ds, list(a["history"]), str(a["stopped"]), dict(a["estimate"]))
