"""Sequential (adaptive) designs: candidate pools, diverse batches and the resumable journal of the rounds.

A sequential design starts from a space-filling design and adds batches of points where a criterion (computed
by a surrogate, in :mod:`surrogates.adaptive`; this module knows no surrogate) is largest. Three pieces live
here, in the DOE layer:

- :func:`candidate_pool`: a large scrambled Sobol' set on the unit cube from which batches are chosen [1]_;
- :func:`select_batch`: a greedy choice of ``k`` candidates that trades the criterion against the distance to
  the points already chosen, so that a batch stays diverse and the parallel workers get distinct points (the
  "local penalisation" idea of [2]_, with a Gaussian penalty instead of a Lipschitz bound);
- :class:`RoundJournal` and :func:`run_round`: each round's points are recorded (atomically) before they are
  run, and each round runs on :func:`doe.runner.run_design` with its own checkpoint, so a run killed in the
  middle of a round loses at most that round's unfinished points.

References
----------
.. [1] S. Joe, F. Y. Kuo, "Constructing Sobol sequences with better two-dimensional projections", SIAM J. Sci.
   Comput. 30 (2008) 2635-2654 (the directions of scipy.stats.qmc.Sobol).
.. [2] J. Gonzalez, Z. Dai, P. Hennig, N. Lawrence, "Batch Bayesian optimization via local penalization",
   Proc. AISTATS 2016, JMLR W&CP 51, 648-657.
"""

from __future__ import annotations

import contextlib
import functools
import glob
import json
import math
import os
from pathlib import Path

import numpy as np
from scipy.spatial.distance import cdist
from scipy.stats import qmc

from doe.checkpoint import journal_points
from doe.lhs import check_int
from doe.runner import run_design

__all__ = ["JOURNAL_FORMAT", "candidate_pool", "select_batch", "snap_to_pool", "RoundJournal", "round_checkpoint",
           "run_round", "keeping_finished_points"]

JOURNAL_FORMAT = "tribodyn-adaptive-rounds-v1"


def candidate_pool(n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points of a scrambled Sobol' sequence on ``[0, 1)^d`` (the first ``n`` of ``2^ceil(log2 n)``).

    Parameters
    ----------
    n : int
        Number of candidates, ``n >= 2``.
    d : int
        Dimension, ``d >= 1``.
    seed : int
        Seed of the scrambling (``>= 0``).
    """
    n, d, seed = check_int("n", n, 2), check_int("d", d, 1), check_int("seed", seed, 0)
    m = math.ceil(math.log2(n))
    return qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed)).random_base2(m)[:n]


def select_batch(candidates: np.ndarray, scores: np.ndarray, existing: np.ndarray, k: int,
                 radius: float | None = None) -> np.ndarray:
    """Greedy batch of ``k`` distinct candidates: high criterion, far from each other and from ``existing``.

    Each pick maximises ``score * (1 - exp(-(d / radius)^2))``, ``d`` the distance to the nearest point already
    in the design or in the batch, among the candidates at least ``radius / 2`` away from every point already in
    the batch (a hard exclusion, so that a sharp peak of the criterion cannot take the whole batch; when no
    candidate is left outside the exclusion, the soft penalty alone decides).

    Parameters
    ----------
    candidates : array of shape (m, d)
        Candidate points on the unit cube [-].
    scores : array of shape (m,)
        Criterion per candidate (>= 0; larger is more wanted).
    existing : array of shape (n, d)
        Points already in the design (unit cube); may be empty.
    k : int
        Batch size, ``1 <= k <= m``.
    radius : float, optional
        Penalty radius [-]; default the mean spacing of the enlarged design, ``(n + k)^(-1/d)``.

    Returns
    -------
    ndarray of int
        Indices into ``candidates``, in the order chosen.
    """
    candidates = np.asarray(candidates, dtype=float)
    scores = np.asarray(scores, dtype=float)
    m, d = candidates.shape
    k = check_int("k", k, 1)
    if k > m:
        raise ValueError(f"k must be at most the {m} candidates, {k} was given")
    if scores.shape != (m,) or not np.all(np.isfinite(scores)) or np.any(scores < 0):
        raise ValueError(f"scores must be {m} finite non-negative numbers, shape {scores.shape} was given")
    existing = np.asarray(existing, dtype=float).reshape(-1, d)
    r = (existing.shape[0] + k) ** (-1.0 / d) if radius is None else float(radius)
    if not r > 0:
        raise ValueError(f"radius must be positive, {radius!r} was given")
    dmin = cdist(candidates, existing).min(axis=1) if existing.shape[0] else np.full(m, np.inf)
    dbatch = np.full(m, np.inf)
    chosen: list[int] = []
    # ties (e.g. all scores zero) go to the candidate farthest from the design: a maximin fill
    for _ in range(k):
        value = scores * (1.0 - np.exp(-((dmin / r) ** 2)))
        value[chosen] = -1.0
        excluded = dbatch < 0.5 * r
        excluded[chosen] = True
        if not excluded.all():
            value[excluded] = -1.0
        best = np.flatnonzero(value == value.max())
        i = int(best[np.argmax(dmin[best])])
        chosen.append(i)
        step = np.linalg.norm(candidates - candidates[i], axis=1)
        dmin, dbatch = np.minimum(dmin, step), np.minimum(dbatch, step)
    return np.array(chosen, dtype=int)


def snap_to_pool(unit: np.ndarray, pool: np.ndarray, taken: np.ndarray | None = None) -> np.ndarray:
    """Indices of distinct pool points nearest to the rows of ``unit`` (greedy, row by row).

    Used to draw a design from a finite pool of points solved beforehand (a benchmark's candidate pool):
    the snapped design follows ``unit`` to within the pool's spacing. ``taken`` marks pool points not to use.
    """
    unit, pool = np.asarray(unit, dtype=float), np.asarray(pool, dtype=float)
    free = np.ones(pool.shape[0], dtype=bool) if taken is None else ~np.asarray(taken, dtype=bool).copy()
    if unit.shape[0] > free.sum():
        raise ValueError(f"the pool has {int(free.sum())} free points, {unit.shape[0]} were asked for")
    out = []
    dist = cdist(unit, pool)
    for row in dist:
        row = np.where(free, row, np.inf)
        i = int(np.argmin(row))
        free[i] = False
        out.append(i)
    return np.array(out, dtype=int)


def round_checkpoint(out: str | os.PathLike, round_index: int) -> Path:
    """The runner's checkpoint of one round, next to ``out`` (``<out>.round<k>.checkpoint.jsonl``)."""
    out = Path(out)
    return out.with_name(f"{out.name}.round{int(round_index)}.checkpoint.jsonl")


class RoundJournal:
    """The record of a sequential design while it runs: ``<out>.adaptive.json``, rewritten atomically.

    It holds the run's key (the settings that define it) and one entry per round: the round's points (in
    physical units, so that a resumed run solves exactly the same points), their first index and, once the
    round is solved and scored, its history entry.
    """

    def __init__(self, out: str | os.PathLike, key: str, resume: bool):
        out = Path(out)
        self.path = out.with_name(out.name + ".adaptive.json")
        self.key = key
        self.rounds: list[dict] = []
        if self.path.exists():
            if not resume:
                raise ValueError(f"a journal of an interrupted adaptive run exists at {str(self.path)!r}: resume "
                                 "it (--resume) or delete it to start over")
            data = json.loads(self.path.read_text())
            if data.get("format") != JOURNAL_FORMAT or data.get("key") != key:
                raise ValueError(f"{str(self.path)!r} belongs to another adaptive run (other pair, seed, target, "
                                 "budget or settings): delete it, or resume with the arguments of that run")
            self.rounds = list(data["rounds"])

    def _write(self) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            tmp.write_text(json.dumps({"format": JOURNAL_FORMAT, "key": self.key, "rounds": self.rounds}))
            os.replace(tmp, self.path)
        except BaseException:  # a full disk: no torn temporary file is left
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            raise

    def plan(self, points: np.ndarray, first_index: int, **info) -> dict:
        """Record the next round's points before they run; returns the entry."""
        entry = {"round": len(self.rounds), "first_index": int(first_index),
                 "points": np.asarray(points, dtype=float).tolist(), **info}
        self.rounds.append(entry)
        self._write()
        return entry

    def record(self, history: dict) -> None:
        """Attach the scored history entry to the last round."""
        self.rounds[-1]["history"] = history
        self._write()

    def remove(self, out: str | os.PathLike) -> None:
        """Delete the journal and the rounds' checkpoints (after the dataset is written)."""
        for entry in self.rounds:
            with contextlib.suppress(FileNotFoundError):
                round_checkpoint(out, entry["round"]).unlink()
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


def keeping_finished_points(run):
    """Decorate a sequential design ``run(pair, out, ...)``: a file system error (a full disk) that stops it is
    treated as :func:`doe.sample.sample_dataset` treats it. Without a finished point the run's journal and its
    rounds' checkpoints are removed (the folder is as it was); with some, the error's note (``add_note``; the
    command line appends it to its one line) says how many are kept and to resume."""

    @functools.wraps(run)
    def wrapper(pair, out, *args, **kwargs):
        try:
            return run(pair, out, *args, **kwargs)
        except OSError as exc:
            out = Path(out)
            journal = out.with_name(out.name + ".adaptive.json")
            rounds = sorted(out.parent.glob(glob.escape(out.name) + ".round*.checkpoint.jsonl"))
            n = sum(journal_points(path) for path in rounds)
            if n:
                exc.add_note(f"the {n} finished points are kept in {journal} and its rounds' checkpoints: run "
                             "again with --resume once it is fixed")
            else:
                for path in [*rounds, journal]:
                    with contextlib.suppress(OSError):  # never hides the error that stopped the run
                        path.unlink()
            raise

    return wrapper


def run_round(entry: dict, out, oracle, solver: dict, *, workers=None, scheduler=None, progress=False):
    """Solve one recorded round on :func:`doe.runner.run_design`, resuming its checkpoint; the round's frame."""
    points = np.asarray(entry["points"], dtype=float)
    return run_design(points, oracle, solver, checkpoint=round_checkpoint(out, entry["round"]), workers=workers,
                      scheduler=scheduler, resume=True, progress=progress, first_index=int(entry["first_index"]))
