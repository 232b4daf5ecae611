"""Benchmark of the design optimiser against a brute-force grid of true dynamic runs (tip relief, two torques).

Run on demand: ``.venv/bin/python benchmarks/bench_design_optimizer.py --out DIR [--n-grid 15] [--budget 45]``.

The problem is ``benchmarks/tip_relief_benchmark.toml``: depth (0-40 um) and length (0-5 mm) of a linear tip
relief of every mesh of the embedded default gearbox, each design point run dry at 3000 rpm and 50 and 150 N m;
objective the worst (max over the torques) planet-ring mesh-force peak-to-peak, constraint no contact loss on any
mesh at either torque. The grid is ``n_grid x n_grid`` design points (x 2 torques) through
:func:`doe.design_runs.evaluate_design` on one worker; it is cached in ``DIR/grid.parquet`` (a design dataset
with the design's content hash: a changed design file or grid size recomputes it, ``--fresh`` forces it). The
optimiser is :func:`studies.design_optimize.optimize_design` with ``--budget`` design points in all (initial Latin
hypercube, batches, verification; the baseline, no relief, is the first of them) on the same worker, once per
``--seeds`` seed, each written to ``DIR/optimizer-seed<S>``. The target: the optimiser's
verified optimum within 2 % of the grid's best feasible objective with at most 1/5 of the grid's dynamic runs.
Wall times are given beside a machine reference, one 242 x 242 ``scipy.linalg.lu_factor`` timed in the same run
(median of 20). Writes ``DIR/bench_design_optimizer.json`` and ``DIR/grid_vs_optimizer_seed<S>.png`` (the grid's
true objective with the optimiser's runs) and prints the summary as JSON.

Measured 2026-12-19 on the shared 2-core machine, one worker, the defaults (15 x 15 grid, 20 ms windows after a
22 ms transient; optimiser budget 45 design points with the baseline, 12 initial, batches of 3, seeds 0-5); one
242 x 242 LU took 0.68 ms in the same run:

- grid: 225 points = 450 dynamic runs in 203 s (0.45 s a run, about 300 000 LU); best feasible objective 240.0 N
  at 28.6 um, 2.86 mm (no relief: 2148.9 N); contact loss (5 points) only at 37-40 um with 2.5 mm or 3.9-4.6 mm;
- optimiser: 84-90 dynamic runs (0.19-0.20 of the grid's), 46-70 s each (median 59 s, about 86 000 LU; of it
  about 40 s dynamic runs, the rest the GP fits and the acquisition); verified optima 256.2 / 232.7 / 234.8 /
  239.3 / 237.7 / 234.8 N for seeds 0-5, i.e. -3.1 % to +6.7 % of the grid's best; the target met for 5 of 6 seeds
  (median -1.6 %: the optimiser's points are off the grid's nodes, and five of the six lie below the grid's best).
  Seed 0 misses by 6.7 %: it refined a fourth valley (13.5 um, 4.40 mm; 256.2 N, both torques balanced at
  252-256 N) and did not visit the deeper two. The surface has several narrow valleys of nearly equal depth,
  each where the two torques' peak-to-peak cross (a kink of the max), about 0.2 mm wide in the length and a few um
  in the amount, e.g. (13.9 um, 3.65 mm) at 235 N and (28 um, 2.87 mm) at 238 N; a 45-point budget finds one of
  the deepest two in most, not all, starts.

Rerun from the cached grid (recomputed once with the final design runner: the same 225 rows, best 240.03 N, 159 s)
the optimiser gave the same six optima to all digits (the runs are deterministic), median 49 s per seed (LU 1.03
ms then: the load of the shared machine moves both). ``--n-initial 16`` instead of 12 met the target for 3 of 6.

Measured 2026-12-20 with the local phase that polishes the other basins too (``surrogates.optimize``, module
docstring), seeds 0-9, the same grid (recomputed: the same 225 values), 45 design points = 90 dynamic runs each:
verified optima 241.9 / 232.9 / 238.9 / 233.1 / 242.6 / 235.0 / 232.5 / 237.6 / 233.3 / 236.3 N, i.e. -3.1 % to
+1.1 % of the grid's best, the target met for 10 of 10 (median -1.8 %). The previous local phase (all of a batch in
the best run's trust region), run beside it: 256.2 / 232.7 / 234.8 / 239.3 / 237.7 / 234.8 / 235.3 / 236.6 /
233.1 / 235.9 N, met for 9 of 10 (median -1.8 %, seed 0 +6.7 %). Wall times 23-73 s per seed with two benchmarks
sharing the 2 cores (not a comparison of the versions).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.linalg

from doe.design_file import load_design
from doe.design_runs import design_provenance, evaluate_design, load_design_dataset, write_design_dataset
from studies.design_optimize import optimize_design

DESIGN = Path(__file__).with_name("tip_relief_benchmark.toml")
TARGET = 0.02  #: the optimiser's optimum within this fraction of the grid's best
RUN_SHARE = 0.2  #: at most this share of the grid's dynamic runs


def lu_reference(n: int = 242, repeats: int = 20) -> float:
    """Median wall time of one n x n ``scipy.linalg.lu_factor`` [s] (the machine reference)."""
    A = np.random.default_rng(0).standard_normal((n, n))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        scipy.linalg.lu_factor(A)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def grid(space, n_grid: int, path: Path, fresh: bool):
    """The grid's design frame: from the cache when it is this design's and this size's, else computed."""
    if path.is_file() and not fresh:
        frame, meta = load_design_dataset(path)
        if meta.get("design_hash") == space.content_hash() and meta.get("n_grid") == n_grid:
            return frame, meta["wall_time_s"], True
    lo, hi = space.bounds
    axes = [np.linspace(lo[j], hi[j], n_grid) for j in range(space.d)]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, space.d)
    t0 = time.perf_counter()
    frame = evaluate_design(space, X, workers=1, checkpoint=path.with_name(path.name + ".checkpoint.jsonl"),
                            resume=True)
    wall = time.perf_counter() - t0
    write_design_dataset(path, frame, {**design_provenance(space), "kind": "grid", "n_grid": n_grid,
                                       "wall_time_s": wall})
    path.with_name(path.name + ".checkpoint.jsonl").unlink(missing_ok=True)
    return frame, wall, False


def grid_best(space, frame) -> dict:
    ok = frame[frame["status"] == "ok"]
    feasible = np.ones(len(ok), dtype=bool)
    for c in space.constraints:
        feasible &= np.array([c.margin(v) >= 0 for v in ok[c.name].to_numpy(dtype=float)])
    best = ok[feasible].sort_values("objective").iloc[0]
    return {"x": {k: float(best[k]) for k in space.names}, "objective": float(best["objective"]),
            "n_feasible": int(feasible.sum()), "n_points": int(len(frame)),
            "n_dynamic_runs": int(len(frame) * len(space.scenarios))}


def plot(space, frame, history, path: Path, n_grid: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = (frame[k].to_numpy(dtype=float) for k in space.names)
    z = frame["objective"].to_numpy(dtype=float).reshape(n_grid, n_grid)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    cs = ax.contourf(a.reshape(n_grid, n_grid) * 1e6, b.reshape(n_grid, n_grid) * 1e3, z, levels=30,
                     cmap="viridis")
    fig.colorbar(cs, label="grid: worst planet-ring peak-to-peak [N]")
    ax.plot(history[space.names[0]] * 1e6, history[space.names[1]] * 1e3, "w.", ms=6, label="optimiser runs")
    best = history.loc[history["f"][history["feasible"]].idxmin()]
    ax.plot(best[space.names[0]] * 1e6, best[space.names[1]] * 1e3, "r*", ms=14, label="optimiser optimum")
    g = frame[frame["status"] == "ok"].sort_values("objective").iloc[0]
    ax.plot(g[space.names[0]] * 1e6, g[space.names[1]] * 1e3, "ks", mfc="none", ms=10, label="grid best")
    ax.set_xlabel("tip relief amount [um]")
    ax.set_ylabel("tip relief length [mm]")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def optimizer_run(space, out: Path, seed: int, args, grid_summary: dict, frame) -> dict:
    """One optimiser run (its own seed) against the grid's best."""
    t0 = time.perf_counter()
    report = optimize_design(space, out / f"optimizer-seed{seed}", budget=args.budget, n_initial=args.n_initial,
                             batch_size=args.batch, seed=seed, workers=1)
    wall = time.perf_counter() - t0
    gap = report["optimum"]["objective"] / grid_summary["objective"] - 1.0
    share = report["n_dynamic_runs"] / grid_summary["n_dynamic_runs"]
    history = pd.read_csv(out / f"optimizer-seed{seed}" / "optimize_history.csv")
    plot(space, frame, history, out / f"grid_vs_optimizer_seed{seed}.png", args.n_grid)
    return {"seed": seed, "wall_time_s": wall, "gap_to_grid_best": gap, "run_share": share,
            "met": bool(gap <= TARGET and share <= RUN_SHARE and report["optimum"]["feasible"]),
            **{k: report[k] for k in ("optimum", "baseline", "n_true_points", "n_dynamic_runs", "stop_reason",
                                      "improvement")}}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--n-grid", type=int, default=15)
    ap.add_argument("--budget", type=int, default=45, help="design points of the optimiser, baseline included")
    ap.add_argument("--n-initial", type=int, default=12)
    ap.add_argument("--batch", type=int, default=3)
    ap.add_argument("--seeds", default="0,1,2,3,4,5", help="optimiser seeds, comma-separated (one run each)")
    ap.add_argument("--fresh", action="store_true", help="recompute the grid even if it is cached")
    ap.add_argument("--grid-only", action="store_true", help="only compute (or load) the grid")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    space = load_design(DESIGN)
    lu_before = lu_reference()
    frame, grid_wall, cached = grid(space, args.n_grid, args.out / "grid.parquet", args.fresh)
    summary = {"design": str(DESIGN), "design_hash": space.content_hash(), "grid": grid_best(space, frame),
               "grid_wall_time_s": grid_wall, "grid_cached": cached, "target": TARGET, "run_share_limit": RUN_SHARE}
    if not args.grid_only:
        runs = [optimizer_run(space, args.out, int(s), args, summary["grid"], frame) for s in args.seeds.split(",")]
        summary["optimizer_runs"] = runs
        summary["met_share"] = sum(r["met"] for r in runs) / len(runs)
        summary["median_gap_to_grid_best"] = statistics.median(r["gap_to_grid_best"] for r in runs)
        summary["median_optimizer_wall_time_s"] = statistics.median(r["wall_time_s"] for r in runs)
    summary["lu_242_s"] = statistics.median([lu_before, lu_reference()])
    (args.out / "bench_design_optimizer.json").write_text(json.dumps(summary, indent=2, default=str))
    print(json.dumps(summary, indent=2, default=str))
    return summary


if __name__ == "__main__":
    main()
