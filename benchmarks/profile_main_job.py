"""Where the main job's CPU goes: by stage, by task kind and by worker, from one traced run of this checkout.

Run on demand (the reduced budget takes a few minutes on two cores)::

    .venv/bin/python benchmarks/profile_main_job.py --out DIR [--n-train 60 --n-test 30 --duration 0.02]
        [--workers N] [--trace FILE]

The job (``tribodyn run``) runs cold (an empty numba cache of its own unless ``--numba-cache`` names one, one
BLAS thread) with the trace of
:mod:`studies.job_trace` on; ``--trace FILE`` sums up the trace of a run made earlier instead (the job's output
folder ``--out`` is then only read). Reported (JSON on stdout and ``DIR/profile.json``):

- ``stages``: wall time and the main process's CPU time of each stage of the main job;
- ``kinds``: per task function, the count, wall and CPU time summed over the tasks (a worker's first task of a
  kind includes its numba cache loads or compilations: ``first_cpu`` beside ``median_cpu``);
- ``table1_jobs``: each design and fit job of Table 1 with its worker, start and end (seconds from the job's
  start) and CPU time;
- ``workers``: per worker process, its tasks' wall time (busy), the job's span less that (idle) and its whole
  CPU time as the system counts it;
- ``oracle``: per dataset of Table 1, the points and the sum of their ``wall_time`` (one thread: CPU);
- ``fits``: Table 1's fit time per setting, family and pair (``fit_time_s``), and the learning curves' per size;
- ``machine``: one 242 x 242 ``scipy.linalg.lu_factor`` (median of 50), the reference beside the seconds;
- ``compilations`` (with ``--compile-log``): every numba compilation of the job's processes
  (``benchmarks/compile_log/sitecustomize.py``), summed per process and per kernel: versions (distinct argument
  types), CPU time, and the kernels compiled in more than one process (the same version twice: work a shared
  cache would have saved, e.g. two workers compiling a kernel at the same time).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE / "benchmarks"))

from bench_main_job import lu_reference  # noqa: E402


def run_traced(out: Path, trace: Path, args) -> float:
    """The job of this checkout into ``out`` with the trace into ``trace``; its wall time [s]."""
    cmd = [sys.executable, "-c", "from cli import app; app()", "run", "--out", str(out), "--n-train",
           str(args.n_train), "--n-test", str(args.n_test), "--duration", str(args.duration)]
    if args.workers is not None:
        cmd += ["--workers", str(args.workers)]
    env = {**os.environ, "PYTHONPATH": str(HERE), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1",
           "NUMBA_CACHE_DIR": str(args.numba_cache or out.with_name(out.name + "-numba-cache")),
           "TRIBODYN_JOB_TRACE": str(trace)}
    if getattr(args, "compile_log", False):
        log = trace.with_name("compile.jsonl")
        log.unlink(missing_ok=True)
        env |= {"PYTHONPATH": f"{HERE}{os.pathsep}{HERE / 'benchmarks' / 'compile_log'}",
                "TRIBODYN_COMPILE_LOG": str(log)}
    trace.unlink(missing_ok=True)
    t = time.perf_counter()
    with open(out.with_name(out.name + ".log"), "w") as fh:
        subprocess.run(cmd, cwd=str(HERE), env=env, stdout=fh, stderr=subprocess.STDOUT, check=True)
    return time.perf_counter() - t


def read_trace(trace: Path) -> list[dict]:
    return [json.loads(line) for line in trace.read_text().splitlines() if line.strip()]


def summarise_trace(entries: list[dict]) -> dict:
    """Stages, task kinds, Table 1's jobs and workers from the trace's lines."""
    stages = [e for e in entries if e["what"] == "stage"]
    tasks = [e for e in entries if e["what"] == "task"]
    t_start = min(e["t0"] for e in stages + tasks)
    t_end = max(e["t1"] for e in entries)
    main_pid = stages[0]["pid"] if stages else None
    kinds = defaultdict(list)
    for e in tasks:
        kinds[e["kind"].split(".")[-1]].append(e)
    kind_rows = {}
    for kind, es in sorted(kinds.items(), key=lambda kv: -sum(e["cpu"] for e in kv[1])):
        firsts = {}
        for e in sorted(es, key=lambda e: e["t0"]):
            firsts.setdefault(e["pid"], e)
        rest = [e["cpu"] for e in es if firsts.get(e["pid"]) is not e]
        kind_rows[kind] = {"n": len(es), "wall_s": sum(e["t1"] - e["t0"] for e in es),
                           "cpu_s": sum(e["cpu"] for e in es),
                           "first_cpu_s": [round(e["cpu"], 2) for e in firsts.values()],
                           "median_cpu_s": statistics.median(rest) if rest else None}
    workers = {}
    for pid in sorted({e["pid"] for e in tasks} | {e["pid"] for e in entries if e["what"] == "worker"}):
        mine = [e for e in tasks if e["pid"] == pid]
        busy = sum(e["t1"] - e["t0"] for e in mine)
        whole = [e["cpu"] for e in entries if e["what"] in ("worker", "main") and e["pid"] == pid]
        workers[str(pid)] = {"main": pid == main_pid, "tasks": len(mine), "busy_s": busy,
                             "idle_s": (t_end - t_start) - busy, "task_cpu_s": sum(e["cpu"] for e in mine),
                             "whole_cpu_s": whole[-1] if whole else None}
    table1 = [{"key": e["label"], "pid": e["pid"], "start_s": e["t0"] - t_start, "end_s": e["t1"] - t_start,
               "cpu_s": e["cpu"]} for e in sorted(tasks, key=lambda e: e["t0"])
              if "/" in e["label"] or e["label"].startswith(("stage ", "compile"))]
    return {"span_s": t_end - t_start,
            "stages": {e["kind"]: {"start_s": e["t0"] - t_start, "wall_s": e["t1"] - e["t0"],
                                   "main_cpu_s": e["cpu"]} for e in stages},
            "kinds": kind_rows, "workers": workers, "table1_jobs": table1}


def compile_account(log: Path) -> dict | None:
    """Per process and per kernel the compilations of a ``--compile-log`` run (None without its log)."""
    if not log.exists():
        return None
    rows = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    per_pid, per_kernel = defaultdict(float), defaultdict(lambda: defaultdict(list))
    for r in rows:
        per_pid[str(r["pid"])] += r["cpu_s"]
        per_kernel[r["kernel"]][r["args"]].append(r)
    kernels = {k: {"versions": len(v), "compilations": sum(map(len, v.values())),
                   "cpu_s": round(sum(r["cpu_s"] for rs in v.values() for r in rs), 3),
                   "processes": len({r["pid"] for rs in v.values() for r in rs})}
               for k, v in sorted(per_kernel.items(), key=lambda kv: -sum(r["cpu_s"] for rs in kv[1].values()
                                                                          for r in rs))}
    twice = sum(sum(r["cpu_s"] for r in sorted(rs, key=lambda r: r["t0"])[1:])
                for v in per_kernel.values() for rs in v.values())
    return {"cpu_s": sum(per_pid.values()), "per_process_cpu_s": dict(per_pid),
            "compiled_again_cpu_s": twice, "several_versions": {k: v for k, v in kernels.items() if v["versions"] > 1},
            "kernels": kernels}


def oracle_account(out: Path) -> dict:
    """Points and summed point wall time of every dataset of Table 1."""
    rows = {}
    for path in sorted((out / "table1" / "datasets").rglob("*.parquet")):
        frame = pd.read_parquet(path, columns=["status", "wall_time"])
        rows[str(path.relative_to(out / "table1" / "datasets"))] = {
            "points": len(frame), "ok": int((frame["status"] == "ok").sum()),
            "cpu_s": float(frame["wall_time"].sum()), "median_s": float(frame["wall_time"].median())}
    return rows


def fit_account(out: Path) -> dict:
    """Table 1's fit times per setting, family and pair, and the learning curves' per size and family."""
    res = {}
    for name, csv in (("dynamic", "table1.csv"), ("paper", "table1_paper.csv")):
        path = out / "table1" / csv
        if path.exists():
            t = pd.read_csv(path).drop_duplicates(["pair", "family"])
            res[name] = {f"{r.family}/{r.pair}": float(r.fit_time_s) for r in t.itertuples()}
    path = out / "table1" / "learning_curves.csv"
    if path.exists():
        t = pd.read_csv(path).drop_duplicates(["pair", "n", "family"])
        res["curves"] = {f"{r.family}/{r.pair}/n{r.n}": float(r.fit_time_s) for r in t.itertuples()}
    return res


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="folder of the job's output (DIR/job)")
    ap.add_argument("--n-train", type=int, default=60)
    ap.add_argument("--n-test", type=int, default=30)
    ap.add_argument("--duration", type=float, default=0.02)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--numba-cache", type=Path, default=None,
                    help="numba cache folder (default: an empty one beside the job's output: a cold run)")
    ap.add_argument("--trace", type=Path, default=None, help="sum up this trace of an earlier run instead")
    ap.add_argument("--compile-log", action="store_true",
                    help="log every numba compilation of the job's processes (benchmarks/compile_log)")
    ap.add_argument("--job", type=Path, default=None,
                    help="the output folder of that earlier run (default: DIR/job), e.g. bench_main_job's DIR/new")
    a = ap.parse_args(argv)
    a.out = a.out.resolve()
    a.out.mkdir(parents=True, exist_ok=True)
    job = (a.job or a.out / "job").resolve()
    lu0 = lu_reference()
    trace, wall = a.trace, None
    if trace is None:
        trace = a.out / "trace.jsonl"
        wall = run_traced(job, trace, a)
    result = {"settings": {k: str(v) for k, v in vars(a).items()} | {"trace": str(trace)}, "wall_s": wall,
              "machine": {"lu_242_ms_before_after": [1e3 * lu0, 1e3 * lu_reference()]},
              **summarise_trace(read_trace(trace)), "oracle": oracle_account(job), "fits": fit_account(job),
              "compilations": compile_account(trace.with_name("compile.jsonl"))}
    (a.out / "profile.json").write_text(json.dumps(result, indent=2, default=str))
    print(json.dumps(result, indent=2, default=str))
    return result


if __name__ == "__main__":
    main()
