"""The adaptive design of the gear system: rounds of true dynamic runs where a Gaussian process of the responses
is least certain, until its estimated accuracy reaches a target or the budget is spent (docs/design.md).

The loop is that of the oracle's adaptive design (:mod:`surrogates.adaptive`), applied to the design level:

1. a Latin hypercube of ``n0`` points (:func:`doe.lhs.latin_hypercube`) over the design file's variables, run by
   :func:`doe.design_runs.evaluate_design` (one true dynamic run per scenario);
2. a GP (:class:`surrogates.gp.GP`) of the outputs (:func:`studies.design_study.design_outputs`) on the ok points;
   its accuracy is estimated from the acquired points only: closed-form leave-one-out
   (:meth:`surrogates.gp.GP.loo_predict`), each point's error weighted by its Voronoi share of the box
   (:func:`surrogates.adaptive.voronoi_weights`); an output that is constant on the acquired points (to
   :data:`studies.design_study.CONSTANT_SPAN` of its size) counts as met;
3. stop when every output's estimated R2 reaches ``target_r2`` at ``confirm`` consecutive rounds, or at the
   budget; else choose the next batch from a Sobol' candidate pool (:func:`doe.sequential.candidate_pool`) by
   ``sum_j std_j(x) / range_j`` with the distance penalty of :func:`doe.sequential.select_batch`, run it, go to 2.

Settings are those of :class:`surrogates.adaptive.AdaptiveSettings` (target, budget, n0, batch, confirm,
candidates; ``estimate`` is always the leave-one-out here). Every round runs with its own checkpoint journal
(``<out>.round<k>.jsonl``). The plan of a round depends only on the rows before it (the GP fit is deterministic on
one BLAS thread), so ``resume=True`` after a kill plans the same rounds again, reads the finished points from the
journals and runs only the rest; a journal whose points differ from the plan is refused (another run). The result
is an ordinary design dataset (:func:`doe.design_runs.write_design_dataset`) whose metadata hold the settings and
the history of the rounds.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

from doe.design_file import DesignSpace, load_design
from doe.design_runs import design_provenance, evaluate_design, write_design_dataset
from doe.lhs import latin_hypercube
from doe.sequential import candidate_pool, select_batch
from studies.design_study import CONSTANT_SPAN, design_lubrication, design_outputs
from surrogates.adaptive import AdaptiveSettings, voronoi_weights
from surrogates.families import make_model
from surrogates.protocol import ExtrapolationWarning

__all__ = ["DEFAULT_ADAPTIVE", "adaptive_design", "round_checkpoint", "loo_estimate"]

log = logging.getLogger(__name__)

DEFAULT_ADAPTIVE = AdaptiveSettings(target_r2=0.99, budget=60, n0=20, batch=8, n_candidates=2048)
"""A small default: 20 start points, batches of 8, at most 60 points, estimated R2 0.99 on every output."""


def round_checkpoint(out: str | Path, round_index: int) -> Path:
    """The checkpoint journal of one round of an adaptive design written to ``out``."""
    out = Path(out)
    return out.with_name(f"{out.name}.round{round_index}.jsonl")


def loo_estimate(gp, X_unit: np.ndarray, Y: np.ndarray, pool: np.ndarray, names) -> dict:
    """Estimated hold-out R2 and NRMSE per output: the GP's leave-one-out residuals weighted by Voronoi shares."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        pred = gp.loo_predict()
    w = voronoi_weights(X_unit, pool)[:, None]
    w = w / w.sum()
    mse = np.sum(w * (Y - pred) ** 2, axis=0)
    var = np.sum(w * (Y - np.sum(w * Y, axis=0)) ** 2, axis=0)
    span = np.ptp(Y, axis=0)
    varies = span > CONSTANT_SPAN * np.max(np.abs(Y), axis=0)  # else constant to round-off: no estimate (met)
    return {name: {"r2": float(1.0 - mse[j] / var[j]) if varies[j] else math.nan,
                   "nrmse": float(np.sqrt(mse[j]) / span[j]) if varies[j] else math.nan}
            for j, name in enumerate(names)}


def _ok(frame: pd.DataFrame, space: DesignSpace, outputs) -> tuple[np.ndarray, np.ndarray]:
    ok = frame[frame["status"] == "ok"]
    X = ok[list(space.names)].to_numpy(dtype=float)
    Y = ok[list(outputs)].to_numpy(dtype=float)
    good = np.all(np.isfinite(Y), axis=1)
    return X[good], Y[good]


def _fit(space: DesignSpace, X, Y, outputs, settings: AdaptiveSettings):
    params = {"box": space.bounds.tolist(), "input_names": list(space.names), "output_names": list(outputs),
              **settings.gp_params}
    with threadpool_limits(limits=1, user_api="blas"):
        return make_model("gp", **params).fit(X, Y)


def _next_batch(gp, space: DesignSpace, frame, Y, pool, used, k: int):
    free = np.flatnonzero(~used)
    with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
        warnings.simplefilter("ignore", ExtrapolationWarning)
        _, std = gp.predict(space.from_unit(pool[free]), return_std=True)
    std = np.asarray(std, dtype=float).reshape(free.size, -1)
    span = np.ptp(Y, axis=0)
    score = np.sum(std / np.where(span > 0, span, 1.0), axis=1)
    score = np.where(np.isfinite(score), np.maximum(score, 0.0), 0.0)
    existing = np.clip(space.to_unit(frame[list(space.names)].to_numpy(dtype=float)), 0.0, 1.0)
    chosen = select_batch(pool[free], score, existing, k)
    criterion = {"max": float(score.max()), "mean": float(score.mean()), "batch_mean": float(score[chosen].mean())}
    return free[chosen], criterion


def adaptive_design(design, out: str | Path, *, settings: AdaptiveSettings | None = None, seed: int = 0,
                    workers: int | None = 1, scheduler: str | None = None, resume: bool = False,
                    outputs=None, allow_foreign: bool = False) -> dict:
    """Sample a design file's space adaptively (see the module docstring) into the design dataset ``out``.

    Returns
    -------
    dict
        ``out``, ``content_hash``, ``n_points``, ``stopped`` (``target`` or ``budget``), ``history`` (one entry per
        round: points, estimate per output, criterion) and the wall time [s].
    """
    space = design if isinstance(design, DesignSpace) else load_design(design)
    settings = settings or DEFAULT_ADAPTIVE
    outputs = list(outputs) if outputs is not None else design_outputs(space)
    law = design_lubrication(space, allow_foreign=allow_foreign)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    pool = candidate_pool(settings.n_candidates, space.d, seed + 1)
    used = np.zeros(pool.shape[0], dtype=bool)
    lhs = latin_hypercube(settings.n0, space.d, seed)
    X_new, frame, history, streak, stopped = space.from_unit(lhs.unit), None, [], 0, "budget"
    t0 = time.perf_counter()
    for round_index in range(settings.budget):
        part = evaluate_design(space, X_new, lubrication=law, workers=workers, scheduler=scheduler,
                               checkpoint=round_checkpoint(out, round_index), resume=resume,
                               first_index=0 if frame is None else len(frame))
        frame = part if frame is None else pd.concat([frame, part], ignore_index=True)
        X, Y = _ok(frame, space, outputs)
        gp = _fit(space, X, Y, outputs, settings)
        estimate = loo_estimate(gp, np.clip(space.to_unit(X), 0, 1), Y, pool, outputs)
        met = all(not (e["r2"] < settings.target_r2) for e in estimate.values())  # NaN (constant): met
        streak = streak + 1 if met else 0
        entry = {"round": round_index, "n_points": int(len(frame)), "n_new": int(len(part)), "n_ok": int(len(X)),
                 "estimate": estimate, "met": met, "streak": streak}
        k = min(settings.batch, settings.budget - len(frame), int((~used).sum()))
        if streak >= settings.confirm or k < 1:
            history.append(entry)
            stopped = "target" if streak >= settings.confirm else "budget"
            break
        pick, entry["criterion"] = _next_batch(gp, space, frame, Y, pool, used, k)
        used[pick] = True
        X_new = space.from_unit(pool[pick])
        history.append(entry)
        log.info("round %d: %d points, worst estimated R2 %.4f", round_index, len(frame),
                 min((e["r2"] for e in estimate.values() if math.isfinite(e["r2"])), default=math.nan))
    meta = {**design_provenance(space, law), "kind": "adaptive", "seed": int(seed), "n_points": int(len(frame)),
            "sampler": {"start": lhs.to_dict(), "settings": settings.to_dict(), "outputs": outputs},
            "adaptive": {"history": history, "stopped": stopped}}
    digest = write_design_dataset(out, frame, meta)
    for k in range(len(history)):
        round_checkpoint(out, k).unlink(missing_ok=True)
    return {"out": str(out), "content_hash": digest, "n_points": int(len(frame)), "stopped": stopped,
            "rounds": len(history), "history": history, "wall_time_s": time.perf_counter() - t0}
