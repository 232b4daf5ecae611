"""Benchmark of the whole main job (``tribodyn run``): a baseline commit against this checkout, same machine, one call.

Run on demand (the full budget takes tens of minutes; do not run it on a shared machine beside other work)::

    .venv/bin/python benchmarks/bench_main_job.py [--base 43bb6a8] [--n-train 250 --n-test 100] [--workers N]
        [--duration 0.05] [--out DIR] [--keep]

A quick check of the benchmark itself: ``--n-train 40 --n-test 20 --duration 0.01``.

The baseline commit is checked out as a git worktree in a temporary folder (removed afterwards); both trees run
``python -c "from cli import app; app()" run`` with the same options in a fresh output folder each (the seeds of
Table 1 and of the studies are fixed by the code), the baseline first, with the BLAS libraries of the child
processes limited to one thread and an empty numba cache each (both cold, as on a fresh clone). One 242 x 242
``scipy.linalg.lu_factor`` (median of 50) before and after the two runs is the machine reference printed beside
the wall times.

Reported (JSON on stdout, ``DIR/bench_main_job.json``): the wall time of each job and the ratio new / baseline,
and the CPU time of each job with its workers (the process tree's user + system time: on a machine shared with
other work the steadier comparison);
Table 1's best family and its test R2 per pair and output in both, and the difference; the coupling check's
per-mesh RMS and peak-to-peak (surrogate and oracle runs) and their relative differences; for every CSV table of
the studies and views stages present in both outputs, the largest absolute and relative difference per numeric
column (and whether the tables are identical).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parents[1]


def lu_reference(repeats: int = 50) -> float:
    """Median time of one 242 x 242 LU factorisation on one thread [s]."""
    import scipy.linalg
    from threadpoolctl import threadpool_limits

    a = np.random.default_rng(0).standard_normal((242, 242)) + 242 * np.eye(242)
    times = []
    with threadpool_limits(limits=1):
        for _ in range(repeats):
            t = time.perf_counter()
            scipy.linalg.lu_factor(a)
            times.append(time.perf_counter() - t)
    return statistics.median(times)


def run_job(tree: Path, out: Path, args, trace: Path | None = None) -> float:
    """``tribodyn run`` of the code in ``tree`` into ``out``; its wall time [s] (stderr kept in ``out``.log); with
    ``trace``, the account of its tasks and stages there (:mod:`studies.job_trace`)."""
    cmd = [sys.executable, "-c", "from cli import app; app()", "run", "--out", str(out),
           "--n-train", str(args.n_train), "--n-test", str(args.n_test), "--duration", str(args.duration)]
    if args.workers is not None:
        cmd += ["--workers", str(args.workers)]
    # both jobs start with an empty numba cache of their own (cold, like a fresh clone), so neither reuses the
    # other's or an earlier run's compiled kernels
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "NUMBA_CACHE_DIR": str(out.with_name(out.name + "-numba-cache"))}
    if trace is not None:
        trace.unlink(missing_ok=True)
        env["TRIBODYN_JOB_TRACE"] = str(trace)
    log = out.with_name(out.name + ".log")
    t, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    with open(log, "w") as fh:
        done = subprocess.run(cmd, cwd=str(tree), env=env, stdout=fh, stderr=subprocess.STDOUT, check=False)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the job and its workers (joined, so counted here)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if done.returncode != 0:
        raise RuntimeError(f"the job of {tree} failed (exit {done.returncode}); see {log}:\n"
                           + log.read_text()[-3000:])
    out.with_name(out.name + ".wall.json").write_text(json.dumps({"wall_s": wall, "cpu_s": cpu, "tree": str(tree)}))
    return wall


def recorded_cpu(out: Path) -> float | None:
    """The CPU time [s] of a finished job and its workers that :func:`run_job` recorded (None before it did)."""
    return json.loads(out.with_name(out.name + ".wall.json").read_text()).get("cpu_s")


def reused_wall(out: Path) -> float:
    """The wall time [s] that :func:`run_job` recorded beside a finished job's output."""
    return float(json.loads(out.with_name(out.name + ".wall.json").read_text())["wall_s"])


def table1_best(out: Path) -> dict:
    """Best family per pair and its test R2 per output, from ``table1/table1.json``."""
    payload = json.loads((out / "table1" / "table1.json").read_text())
    rows = pd.DataFrame(payload["rows"])
    best = {}
    for pair, family in payload["best"].items():
        sel = rows[(rows["pair"] == pair) & (rows["family"] == family)]
        best[pair] = {"family": family, "r2": dict(zip(sel["output"], sel["r2"].astype(float), strict=True))}
    all_r2 = {f"{r.pair}/{r.family}/{r.output}": float(r.r2) for r in rows.itertuples()}
    return {"best": best, "all_r2": all_r2}


def compare_table1(base: dict, new: dict) -> dict:
    out = {}
    for pair, b in base["best"].items():
        n = new["best"].get(pair)
        out[pair] = {"family_base": b["family"], "family_new": n and n["family"], "r2_base": b["r2"],
                     "r2_new": n and n["r2"],
                     "r2_new_minus_base": {o: n["r2"][o] - v for o, v in b["r2"].items()} if n else None}
    worst = min((d for p in out.values() for d in (p["r2_new_minus_base"] or {}).values()), default=np.nan)
    every = {k: new["all_r2"][k] - v for k, v in base["all_r2"].items() if k in new["all_r2"]}
    return {"pairs": out, "worst_best_r2_change": worst, "every_family_r2_new_minus_base": every}


def compare_coupling(base_out: Path, new_out: Path) -> dict:
    path = Path("coupling_check") / "coupling_check.json"
    b, n = (json.loads((o / path).read_text()) for o in (base_out, new_out))
    meshes = {}
    for name, mb in b["meshes"].items():
        mn = n["meshes"][name]
        meshes[name] = {k: (mn[k] - mb[k]) / abs(mb[k]) if mb[k] else mn[k] - mb[k]
                        for k in ("rms_surrogate", "rms_oracle", "pp_surrogate", "pp_oracle")}
    worst = max(abs(v) for m in meshes.values() for v in m.values())
    return {"relative_differences": meshes, "worst_relative_difference": worst,
            "oracle_solves": [b["oracle_solves"], n["oracle_solves"]],
            "wall_oracle_s": [b["wall_oracle_s"], n["wall_oracle_s"]]}


def compare_csv(a: Path, b: Path) -> dict:
    """Largest absolute and relative difference per numeric column of two CSV tables of the same shape."""
    x, y = pd.read_csv(a), pd.read_csv(b)
    if x.shape != y.shape or list(x.columns) != list(y.columns):
        return {"comparable": False, "shape": [list(x.shape), list(y.shape)]}
    cols = {}
    for c in x.columns:
        if not (pd.api.types.is_numeric_dtype(x[c]) and pd.api.types.is_numeric_dtype(y[c])):
            same = bool((x[c].astype(str) == y[c].astype(str)).all())
            if not same:
                cols[c] = {"text_differs": True}
            continue
        u, v = x[c].to_numpy(dtype=float), y[c].to_numpy(dtype=float)
        d = np.abs(u - v)
        d = np.where(np.isnan(u) & np.isnan(v), 0.0, d)
        if np.nanmax(d, initial=0.0) > 0:
            rel = d / np.maximum(np.abs(u), 1e-300)
            cols[c] = {"max_abs": float(np.nanmax(d)), "max_rel": float(np.nanmax(rel))}
    return {"comparable": True, "identical": not cols, "columns": cols}


def compare_tables(base_out: Path, new_out: Path, stages=("studies", "views")) -> dict:
    out = {}
    for stage in stages:
        for a in sorted((base_out / stage).rglob("*.csv")):
            rel = a.relative_to(base_out)
            b = new_out / rel
            out[str(rel)] = compare_csv(a, b) if b.exists() else {"missing_in_new": True}
    return out


def worktree(base: str, where: Path) -> Path:
    tree = where / "base"
    subprocess.run(["git", "-C", str(HERE), "worktree", "add", "--detach", str(tree), base], check=True,
                   capture_output=True, text=True)
    return tree


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="43bb6a8", help="baseline commit (default: 43bb6a8)")
    ap.add_argument("--n-train", type=int, default=250)
    ap.add_argument("--n-test", type=int, default=100)
    ap.add_argument("--duration", type=float, default=0.05, help="recorded window of each study run [s]")
    ap.add_argument("--workers", type=int, default=None, help="worker processes of both jobs (default: all cores)")
    ap.add_argument("--out", type=Path, default=None, help="folder of the two job outputs (default: a temp dir)")
    ap.add_argument("--keep", action="store_true", help="keep the job outputs")
    ap.add_argument("--trace", action="store_true",
                    help="trace the new job's tasks and stages into DIR/new-trace.jsonl (studies.job_trace; "
                         "benchmarks/profile_main_job.py --trace sums it up)")
    ap.add_argument("--reuse-base", action="store_true",
                    help="take the baseline job finished earlier in --out (its output and recorded wall time) "
                         "instead of running it again; the same machine and settings are then the user's care")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench-main-job-"))
    out = (a.out or tmp).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if a.reuse_base and a.out is None:
        ap.error("--reuse-base needs --out (the folder of the earlier run)")
    tree = worktree(a.base, tmp)
    try:
        lu0 = lu_reference()
        wall_base = reused_wall(out / "base") if a.reuse_base else run_job(tree, out / "base", a)
        wall_new = run_job(HERE, out / "new", a, trace=out / "new-trace.jsonl" if a.trace else None)
        lu1 = lu_reference()
        t1b, t1n = table1_best(out / "base"), table1_best(out / "new")
        result = {
            "base_commit": a.base,
            "new_tree": str(HERE),
            "settings": {"n_train": a.n_train, "n_test": a.n_test, "duration": a.duration, "workers": a.workers,
                         "base_reused": a.reuse_base},
            "lu_242_ms_before_after": [1e3 * lu0, 1e3 * lu1],
            "wall_s": {"base": wall_base, "new": wall_new},
            "ratio_new_over_base": wall_new / wall_base,
            "cpu_s": {"base": recorded_cpu(out / "base"), "new": recorded_cpu(out / "new")},
            "table1": compare_table1(t1b, t1n),
            "coupling_check": compare_coupling(out / "base", out / "new"),
            "tables": compare_tables(out / "base", out / "new"),
        }
        (out / "bench_main_job.json").write_text(json.dumps(result, indent=2))
        print(json.dumps(result, indent=2))
        return result
    finally:
        subprocess.run(["git", "-C", str(HERE), "worktree", "remove", "--force", str(tree)], check=False,
                       capture_output=True)
        if not a.keep and a.out is None:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
