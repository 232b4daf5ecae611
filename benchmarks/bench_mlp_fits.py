"""Benchmark of Table 1's MLP fits: every MLP fit of the main job's Table 1, a baseline code tree against this one.

Run on demand::

    .venv/bin/python benchmarks/bench_mlp_fits.py --data DIR --base BASE_TREE [--repeats 3] [--sizes 250,135,20]

``DIR`` is a Table 1 output folder of the main job (``<out>/table1``): ``DIR/datasets`` holds the dynamic box's
datasets, ``DIR/datasets/paper`` the paper's setting's (``<pair>-train-n250-seed20250.parquet``,
``<pair>-test-n100-seed90417.parquet``). ``BASE_TREE`` is a copy of the baseline code (``git archive 17df2de |
tar -x -C /tmp/base``). The fits are the jobs of :func:`studies.table1.fit_jobs`: the MLP at the full size of
both settings (:func:`studies.table1.fit_part`) and the MLP's learning-curve sizes of the dynamic box
(:func:`studies.learning_curves.table1_curve_part`), with Table 1's family parameters.

Each repeat runs one child process per tree (alternating which goes first) that fits them all one after the
other on one thread and times each fit's CPU time (``time.process_time``), beside one 242 x 242
``scipy.linalg.lu_factor`` (median of 20) as the machine reference. Prints a JSON summary: per fit the median CPU
time of both trees and their ratio, the test R2 of each output (new - base), whether the fitted weights are the
same to the last bit (a digest of the model's arrays), and the totals.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from bench_main_job import lu_reference  # benchmarks/, the script's folder

HERE = Path(__file__).resolve().parents[1]
PAIRS = ("sun-planet", "planet-planet", "planet-ring")


def _digest(model) -> str:
    h = hashlib.sha256()
    for a in [*model.weights_, *model.biases_]:
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def _tasks(sizes: list[int]) -> list[tuple[str, str, int]]:
    out = [(setting, pair, 250) for setting in ("dynamic", "paper") for pair in PAIRS if 250 in sizes]
    return out + [("dynamic", pair, n) for n in sizes if n != 250 for pair in PAIRS]


def _child(data: Path, sizes: list[int]) -> dict:
    """Every MLP fit of the tasks in this process (the tree on sys.path)."""
    import warnings

    import torch  # noqa: F401  (imported before the first fit: its import is not a fit's time)
    from threadpoolctl import threadpool_limits

    import surrogates.mlp
    from doe.dataset import load_dataset
    from studies.table1 import fit_part

    out = {"lu_s": lu_reference(20), "fits": {}, "code": str(Path(surrogates.mlp.__file__).resolve().parents[1])}
    for setting, pair, n in _tasks(sizes):
        folder = data / "datasets" / ("paper" if setting == "paper" else "")
        train = load_dataset(folder / f"{pair}-train-n250-seed20250.parquet")
        test = load_dataset(folder / f"{pair}-test-n100-seed90417.parquet")
        task = {"pair": pair, "train": train, "test": test, "families": ["rsm", "rsm:cubic+log", "gp", "mlp"],
                "part_families": ["mlp"], "params": None, "curves": False,
                "part": "fit" if n == 250 else "curve", "sizes": [n]}
        with threadpool_limits(limits=1), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cpu = time.process_time()
            res = fit_part(task)
            cpu = time.process_time() - cpu
        if n == 250:
            cmp = res["comparison"]
            model = cmp.models["mlp"]
            r2 = {s.output: s.r2 for s in cmp.evaluations["mlp"].scores}
            extra = {"digest": _digest(model), "epochs": int(model.n_epochs_), "lbfgs": int(model.lbfgs_steps_)}
        else:
            rows = res["rows"]
            r2 = {str(r.output): float(r.r2) for r in rows.itertuples()}
            extra = {"digest": hashlib.sha256(rows["r2"].to_numpy().tobytes()).hexdigest()[:16]}
        out["fits"][f"{setting}/{pair}/{n}"] = {"cpu_s": cpu, "r2": r2, **extra}
    out["lu_s_after"] = lu_reference(20)
    return out


def _run_child(tree: Path, data: Path, sizes: list[int]) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1"}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "--data", str(data),
           "--sizes", ",".join(map(str, sizes))]
    res = subprocess.run(cmd, env=env, cwd=str(tree), capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"child ({tree}) failed:\n{res.stderr[-3000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _summary(runs: dict) -> dict:
    base, new = runs["base"], runs["new"]
    out = {"lu_ms_median": 1e3 * statistics.median(r[k] for r in base + new for k in ("lu_s", "lu_s_after")),
           "code": {"base": base[0].get("code"), "new": new[0].get("code")}, "fits": {}}
    tot_b = tot_n = 0.0
    for key in base[0]["fits"]:
        cb = statistics.median(r["fits"][key]["cpu_s"] for r in base)
        cn = statistics.median(r["fits"][key]["cpu_s"] for r in new)
        tot_b, tot_n = tot_b + cb, tot_n + cn
        fb, fn = base[0]["fits"][key], new[0]["fits"][key]
        out["fits"][key] = {"cpu_s_base": round(cb, 3), "cpu_s_new": round(cn, 3), "ratio": round(cn / cb, 3),
                            "same_bits": fb["digest"] == fn["digest"],
                            "r2_new": fn["r2"], "r2_new_minus_base": {o: fn["r2"][o] - fb["r2"][o] for o in fb["r2"]},
                            "epochs_base_new": [fb.get("epochs"), fn.get("epochs")],
                            "repeatable_new": len({r["fits"][key]["digest"] for r in new}) == 1}
    out["total_cpu_s_base"], out["total_cpu_s_new"] = round(tot_b, 2), round(tot_n, 2)
    out["total_ratio"] = round(tot_n / tot_b, 3)
    out["worst_r2_change"] = min(d for f in out["fits"].values() for d in f["r2_new_minus_base"].values())
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="Table 1 output folder (with datasets/)")
    ap.add_argument("--base", type=Path, help="baseline code tree")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", default="250,135,20", help="training sizes: 250 (both settings), curve sizes")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    a.data = a.data.resolve()
    sizes = [int(s) for s in a.sizes.split(",")]
    if a.child:
        print(json.dumps(_child(a.data, sizes)))
        return
    if a.base is None:
        ap.error("--base is required (a copy of the baseline code)")
    runs = {"base": [], "new": []}
    for rep in range(a.repeats):
        order = [("base", a.base), ("new", HERE)]
        for label, tree in (order if rep % 2 == 0 else order[::-1]):
            runs[label].append(_run_child(tree, a.data, sizes))
            tot = sum(f["cpu_s"] for f in runs[label][-1]["fits"].values())
            print(f"repeat {rep + 1} {label}: {tot:.1f} s CPU, LU {1e3 * runs[label][-1]['lu_s']:.2f} ms",
                  file=sys.stderr, flush=True)
    print(json.dumps(_summary(runs), indent=2))


if __name__ == "__main__":
    main()
