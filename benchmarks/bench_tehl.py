"""Benchmark of the TEHL oracle: wall time per solve before/after, on a Latin hypercube of the gear envelope.

Run: ``.venv/bin/python benchmarks/bench_tehl.py [--points 60] [--seed S] [--baseline-rev REV[,REV2...]]
[--no-baseline] [--thermal-only] [--repeats 3] [--scheme conservative|advective] [--clock cpu|wall]
[--per-point] [--reference-tol TOL]``.

Operating points: a Latin hypercube (scipy.stats.qmc) of the gear envelope, log-uniform R 2-60 mm,
u_e 0.5-25 m/s, w 1e4-6e5 N/m and uniform srr -1.5..1.5, default grid, Eyring rheology, default oil and steel.
The seed is drawn afresh for every run (printed, so that a run can be repeated with ``--seed``): the targets are
met on designs nobody tuned the solver to.

Machine unit: one LU factorisation of a random 242 x 242 matrix (``scipy.linalg.lu_factor``, one thread), timed
(median of 5) before every point with the same clock, so that the times read in LU units are comparable across
machines and days; the table gives both milliseconds and LU units, and the ratios of the current code to the
baseline measured on the same points in the same run.

Three ways are timed point by point in the same process and interleaved (each the median of ``--repeats``
solves), so that the shared machine's noise
hits them alike: the baseline (the ``tehl_solver`` package of git revision ``--baseline-rev``, exported with
``git archive`` into a temporary folder, the snapshot a git worktree of that revision would hold, and imported
as ``tehl_solver_base_<rev>``; cold starts; a comma-separated list times several baselines, the first is the
reference of the ratios), the current code
with cold starts, and the current code warm-started from the nearest solved neighbour in the order of
:func:`tehl_solver.batch.neighbour_order` (what :func:`tehl_solver.solve_many` does). The table gives median,
95th percentile and maximum time per solve (``--clock``), failures, and the largest relative change of h_c,
h_min, friction, p_max and the peak oil temperature rise against the baseline. One core: NUMBA_NUM_THREADS =
OMP_NUM_THREADS = 1 and one BLAS thread (set before numpy is imported).

``--reference-tol 1e-6`` also solves every point with the current code to that tolerance of the thermal iteration
(both of its tolerances, default and robust, set to it; from the isothermal solution, without the coarse-grid
thermal start; not timed) and gives, for every way, the largest relative
change of the outputs against that tight solution (the accuracy of each way, not only its agreement with the
baseline). ``--per-point`` prints one line per point and way: time [LU], thermal iterations, Hertz pressure, sliding
speed and the operating point, slowest first.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's packages, not an installed copy

import numpy as np  # noqa: E402
from scipy.linalg import lu_factor  # noqa: E402
from scipy.stats import qmc  # noqa: E402

import tehl_solver  # noqa: E402
from tehl_solver.batch import neighbour_order  # noqa: E402

#: the oracle of main before this round of speed work (3ef326d); 60c910b and 43bb6a8 are main before the second
#: and the first round
BASELINE_REV = "3ef326d"
ROOT = Path(__file__).resolve().parents[1]
_LO = np.log([2e-3, 0.5, 1e4])
_HI = np.log([6e-2, 25.0, 6e5])


def envelope_points(n: int, seed: int, contact_cls=tehl_solver.Contact) -> list:
    """A seeded Latin hypercube of the gear envelope (log-uniform R, u_e, w; uniform srr)."""
    u = qmc.LatinHypercube(d=4, seed=seed).random(n)
    R, u_e, w = (np.exp(_LO[j] + u[:, c] * (_HI[j] - _LO[j])) for j, c in ((0, 0), (1, 1), (2, 3)))
    srr = -1.5 + 3.0 * u[:, 2]
    return [contact_cls(R=float(R[k]), u_e=float(u_e[k]), srr=float(srr[k]), w=float(w[k])) for k in range(n)]


def import_baseline(rev: str, folder: Path):
    """Export ``tehl_solver`` of git revision ``rev`` into ``folder`` and import it as ``tehl_solver_base_<rev>``
    (its relative imports keep it apart from the current package and from other baselines)."""
    name = f"tehl_solver_base_{rev}"
    archive = folder / f"{name}.tar"
    with archive.open("wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "tehl_solver"], stdout=fh, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(folder / name, filter="data")
    (folder / name / "tehl_solver").rename(folder / name / name)
    sys.path.insert(0, str(folder / name))
    return importlib.import_module(name)


#: the clock of the timings: wall time, or the process's CPU time (the work done on one core, less sensitive
#: to a shared machine's load; the solves are single-threaded)
CLOCK = {"wall": time.perf_counter, "cpu": time.process_time}
_clock = time.process_time
_LU_MATRIX = np.random.default_rng(0).standard_normal((242, 242))


def lu_time() -> float:
    """One 242 x 242 ``scipy.linalg.lu_factor`` on the benchmark's clock (median of 5) [s]: the machine unit."""
    ts = []
    for _ in range(5):
        t = _clock()
        lu_factor(_LU_MATRIX)
        ts.append(_clock() - t)
    return float(np.median(ts))


def _timed(fn, *args, **kwargs):
    t = _clock()
    r = fn(*args, **kwargs)
    return r, _clock() - t


def _repeated(repeats: int, fn, *args, **kwargs):
    """The result of ``fn`` and the median of ``repeats`` timings of it [s]."""
    ts = []
    for _ in range(repeats):
        r, t = _timed(fn, *args, **kwargs)
        ts.append(t)
    return r, float(np.median(ts))


def reference(points, thermal: bool, tol: float) -> list:
    """Every point solved with the current code, both tolerances of the thermal iteration set to ``tol`` (the tight
    reference of the accuracy columns; not timed)."""
    loop, solve_mod = (importlib.import_module(f"tehl_solver.{m}") for m in ("thermal_loop", "solve"))
    old = loop._TOL, getattr(solve_mod, "_COARSE_THERMAL_MIN", None)
    loop._TOL = (tol, tol)
    solve_mod._COARSE_THERMAL_MIN = 10**9  # from the isothermal solution: a path independent of the coarse start
    try:
        return [tehl_solver.solve(c, thermal=thermal, on_failure="nan") for c in points]
    finally:
        loop._TOL, solve_mod._COARSE_THERMAL_MIN = old


def per_point(runs: dict, lu: np.ndarray, points) -> str:
    """One line per point and way, slowest (in the current code's cold starts) first."""
    cold = runs["cold"][0] / lu
    lines = [f"{'point':>5} {'way':>14} {'LU':>8} {'its':>4} {'p_h GPa':>8} {'u_s m/s':>8}  operating point"]
    for i in np.argsort(-cold):
        c = points[i]
        for name, (t, res) in runs.items():
            r = res[i]
            lines.append(f"{i:5d} {name:>14} {t[i] / lu[i]:8.1f} {r.iterations:4d} {r.p_hertz / 1e9:8.2f} "
                         f"{abs(c.u_e * c.srr):8.2f}  R={c.R:.4g} u_e={c.u_e:.4g} srr={c.srr:+.3f} w={c.w:.4g}"
                         f"{'' if r.converged else '  FAILED'}")
    return "\n".join(lines)


def run(points, bases: dict, thermal: bool, repeats: int = 1):
    """Time the ways point by point (each the median of ``repeats`` solves, the ways interleaved): each baseline
    of ``bases`` ({name: module}), the current code cold and warm; returns ({name: (times [s], results)}, LU
    times [s])."""
    order, parent = neighbour_order(points)
    names = list(bases) + ["cold", "warm"]
    times = {k: np.zeros(len(points)) for k in names}
    res = {k: [None] * len(points) for k in names}
    lu = np.zeros(len(points))
    for j, i in enumerate(order):
        c = points[i]
        lu[i] = lu_time()
        for name, base in bases.items():
            cb = base.Contact(R=c.R, u_e=c.u_e, srr=c.srr, w=c.w, T0=c.T0)
            res[name][i], times[name][i] = _repeated(repeats, base.solve, cb, thermal=thermal, on_failure="nan")
        res["cold"][i], times["cold"][i] = _repeated(repeats, tehl_solver.solve, c, thermal=thermal,
                                                     on_failure="nan")
        p = parent[j]
        start = res["warm"][p] if p >= 0 and res["warm"][p].converged else None
        res["warm"][i], times["warm"][i] = _repeated(
            repeats, tehl_solver.solve, c, thermal=thermal, on_failure="nan", initial=start
        )
    return {k: (times[k], res[k]) for k in names}, lu


def _change(results, ref, name: str) -> float:
    a = np.array([getattr(r, name) for r in results])
    b = np.array([getattr(r, name) for r in ref])
    ok = np.isfinite(a) & np.isfinite(b)
    floor = {"dT_oil_max": 1.0, "friction": 1e-3 * np.array([r.contact.w for r in ref])[ok]}
    scale = np.abs(b[ok]) + floor.get(name, 1e-30)
    return float(np.max(np.abs(a[ok] - b[ok]) / scale)) if ok.any() else float("nan")


def table(label: str, runs: dict, lu: np.ndarray, tight: list | None = None) -> str:
    """Median, p95 and max per solve in ms and LU units, their ratios to the baseline, failures, and the largest
    relative output changes against the baseline (and against the tight solutions ``tight``, if given)."""
    ref_name = next(iter(runs))  # the first baseline, or the current code's cold starts without one
    ref = runs[ref_name][1]
    unit = float(np.median(lu))
    t_ref = runs[ref_name][0]
    stats_ref = np.array([np.median(t_ref), np.percentile(t_ref, 95), t_ref.max()])
    lines = [
        f"{label}: {len(ref)} points; machine unit 1 LU = {unit * 1e3:.3f} ms (median of {lu.size} x 5, "
        f"242 x 242 lu_factor, range {lu.min() * 1e3:.3f}-{lu.max() * 1e3:.3f} ms)",
        f"{'':>14} {'median':>16} {'p95':>16} {'max':>16} {'p95/med':>8} {'max/med':>8} {'vs ' + ref_name:>17} "
        f"{'fails':>5} {'d h_c':>8} {'d h_min':>8} {'d fric':>8} {'d p_max':>8} {'d dT_oil':>8}",
        f"{'':>14} {'ms':>7} {'LU':>8} {'ms':>7} {'LU':>8} {'ms':>7} {'LU':>8} {'':>8} {'':>8} "
        f"{'med/p95/max':>17}",
    ]
    for name, (t, res) in runs.items():
        st = np.array([np.median(t), np.percentile(t, 95), t.max()])
        ratio = "/".join(f"{v:.2f}" for v in st / stats_ref)
        fails = sum(not r.converged for r in res)
        cells = " ".join(f"{v * 1e3:7.1f} {v / unit:8.1f}" for v in st)
        lines.append(
            f"{name:>14} {cells} {st[1] / st[0]:8.2f} {st[2] / st[0]:8.2f} {ratio:>17} {fails:5d} "
            f"{_change(res, ref, 'h_c'):8.1e} {_change(res, ref, 'h_min'):8.1e} {_change(res, ref, 'friction'):8.1e} "
            f"{_change(res, ref, 'p_max'):8.1e} "
            f"{_change(res, ref, 'dT_oil_max'):8.1e}"
        )
    if tight is not None:
        lines.append(f"{'':>14} largest change against the tight solutions: h_c, h_min, friction, p_max, dT_oil")
        for name, (_, res) in runs.items():
            cells = " ".join(f"{_change(res, tight, k):8.1e}" for k in ("h_c", "h_min", "friction", "p_max",
                                                                          "dT_oil_max"))
            lines.append(f"{name:>14} {cells}")
    lines.append(f"(d: largest change against {ref_name}, relative; dT_oil relative to (rise + 1 K), friction to "
                 "(|friction| + 1e-3 w), i.e. a traction coefficient floor of 0.001 where srr ~ 0)")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=60)
    parser.add_argument("--seed", type=int, default=None, help="design seed (default: drawn afresh and printed)")
    parser.add_argument("--baseline-rev", default=BASELINE_REV,
                        help="git revision(s) of the baseline, comma-separated (the first is the ratios' reference)")
    parser.add_argument("--no-baseline", action="store_true", help="time only the current code (cold, warm)")
    parser.add_argument("--isothermal-only", action="store_true")
    parser.add_argument("--thermal-only", action="store_true")
    parser.add_argument("--repeats", type=int, default=3, help="solves per point and way (median timed)")
    parser.add_argument(
        "--scheme", choices=("conservative", "advective"), default="conservative",
        help="energy rows of the current code (advective: the baseline's discretisation, isolates the speed work)",
    )
    parser.add_argument("--per-point", action="store_true",
                        help="one line per point and way: time [LU], thermal iterations, p_h, sliding speed")
    parser.add_argument("--reference-tol", type=float, default=None,
                        help="also solve every point to this tolerance (not timed) and give each way's largest "
                             "change against it")
    parser.add_argument("--clock", choices=sorted(CLOCK), default="cpu",
                        help="CPU time of this process (default; less disturbed by other jobs) or wall time")
    args = parser.parse_args(argv)
    global _clock
    _clock = CLOCK[args.clock]
    importlib.import_module("tehl_solver.thermal_loop")._SCHEME = args.scheme
    seed = args.seed if args.seed is not None else int(np.random.SeedSequence().entropy % 2**31)
    print(f"design seed {seed} ({args.points} points), clock {args.clock}, baseline "
          f"{'none' if args.no_baseline else args.baseline_rev}")
    points = envelope_points(args.points, seed)
    with tempfile.TemporaryDirectory() as tmp:
        revs = [] if args.no_baseline else [r.strip() for r in args.baseline_rev.split(",") if r.strip()]
        bases = {f"base {rev}": import_baseline(rev, Path(tmp)) for rev in revs}
        for mod in [*bases.values(), tehl_solver]:  # grids, compilation, caches
            mod.solve(mod.Contact(R=0.01, u_e=5.0, srr=0.5, w=1e5))
        for label, thermal in (("isothermal", False), ("thermal (Eyring)", True)):
            if (args.thermal_only and not thermal) or (args.isothermal_only and thermal):
                continue
            runs, lu = run(points, bases, thermal=thermal, repeats=args.repeats)
            tight = None if args.reference_tol is None else reference(points, thermal, args.reference_tol)
            print(table(label, runs, lu, tight), flush=True)
            if args.per_point:
                print(per_point(runs, lu, points), flush=True)


if __name__ == "__main__":
    main()
