"""The coupling check: one short run with the surrogates in the loop against the same run with the thermal
TEHL oracle in the loop, on the same lubrication-table grid, for agreement (RMS and peak-to-peak of every
mesh force) and speed-up."""

from __future__ import annotations

import json
import time
from concurrent.futures import Future
from pathlib import Path

import numpy as np

from doe.progress import steps
from dynamics.geometry import cached_geometry
from dynamics.lubrication import OraclePredictor, TabulatedLubrication
from dynamics.oracle_predictors import BoxedPredictor
from dynamics.simulate import simulate
from studies.job_pool import Job, active_pool, run_tasks

__all__ = ["coupling_check", "oracle_row_jobs", "write_coupling_check"]

TOLERANCE = 0.02  #: largest accepted relative difference of RMS and peak-to-peak mesh force [-]


def _mesh_agreement(fs: np.ndarray, fo: np.ndarray, static: float) -> dict:
    rms_s, rms_o = float(np.sqrt(np.mean(fs**2))), float(np.sqrt(np.mean(fo**2)))
    pp_s, pp_o = float(np.ptp(fs)), float(np.ptp(fo))
    return {
        "rms_surrogate": rms_s,
        "rms_oracle": rms_o,
        "rms_rel_diff": abs(rms_s - rms_o) / rms_o,
        "pp_surrogate": pp_s,
        "pp_oracle": pp_o,
        "pp_rel_diff": abs(pp_s - pp_o) / pp_o,
        "max_abs_diff_over_static": float(np.max(np.abs(fs - fo)) / abs(static)),
    }


def solve_rows(task: dict) -> np.ndarray:
    """The oracle's (h_c, friction) at the rows of ``task["X"]`` (module-level, for worker processes)."""
    return task["oracle"].predict(task["X"])


def solve_rows_timed(task: dict) -> dict:
    """:func:`solve_rows` with its time [s] (``{"Y": rows, "s": seconds}``; module-level, for worker processes)."""
    t0 = time.perf_counter()
    Y = solve_rows(task)
    return {"Y": Y, "s": time.perf_counter() - t0}


def oracle_row_jobs(gb, boxes: dict, *, speed_rpm: float, torque_nm: float, grid: tuple[int, int] = (9, 7)
                    ) -> tuple[list[Job], dict]:
    """The oracle run's table rows, before the surrogates exist: one detached job per row
    (:class:`studies.job_pool.Job`, for the idle workers of an earlier step) and ``{pair: {row bytes: job}}`` for
    :func:`coupling_check`'s ``early``. The rows are those :func:`_prefetch` finds for the same grid and
    ``boxes`` (pair -> (2, 4) box of the surrogates' training design); a row the check asks for that is not among
    them is solved then, so the check is the same either way."""
    jobs, early = [], {}
    for pair, box in boxes.items():
        oracle, recorder = OraclePredictor.for_gearbox(gb, thermal=True), _Recorder()
        TabulatedLubrication(BoxedPredictor(recorder, box), n_x=grid[0], n_w=grid[1]).tabulate(
            gb, cached_geometry(gb), pair, speed_rpm, torque_nm)
        early[pair] = {}
        for row in np.vstack(recorder.rows):
            if row.tobytes() not in early[pair]:
                job = Job(f"coupling_check/{pair}/{len(early[pair])}", solve_rows_timed,
                          {"oracle": oracle, "X": row[None, :]}, priority=-2, detached=True)
                early[pair][row.tobytes()] = job
                jobs.append(job)
    return jobs, early


class _MappedOracle:
    """An :class:`OraclePredictor` whose ``predict`` sends every row to :func:`studies.job_pool.run_tasks`, or
    takes it from the rows solved ahead (:meth:`prefetch`) on the job's workers."""

    def __init__(self, inner: OraclePredictor, workers, scheduler, bar):
        self.inner, self.workers, self.scheduler, self.bar = inner, workers, scheduler, bar
        self.n_solves = 0
        self.ahead: dict[bytes, object] = {}  #: row bytes -> future of its solve
        self.started: float | None = None  #: when the first row was sent ahead [s, perf_counter]
        self.finished: list[float] = []  #: when each row sent ahead was solved [s, perf_counter]
        self.waited = 0.0  #: time predict spent waiting for rows sent ahead [s]
        self.early: dict[bytes, Future] = {}  #: row bytes -> future of its solve sent by an earlier step
        self.early_s = 0.0  #: the solve times of the early rows used [s]

    def adopt(self, jobs: dict) -> None:
        """Take the rows an earlier step sent to the workers (``{row bytes: Job}`` of :func:`oracle_row_jobs`)."""
        self.early.update({key: job.future for key, job in jobs.items() if job.future is not None})

    def prefetch(self, X, pool) -> None:
        """Start the solves of the rows of ``X`` on ``pool``'s workers (one task per row, as :meth:`predict`)."""
        self.started = self.started or time.perf_counter()
        for row in np.asarray(X, dtype=float):
            if row.tobytes() not in self.ahead and row.tobytes() not in self.early:
                future = pool.submit(solve_rows, {"oracle": self.inner, "X": row[None, :]})
                future.add_done_callback(lambda f: self.finished.append(time.perf_counter()))
                self.ahead[row.tobytes()] = future

    def predict(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        futures = [self.ahead.get(row.tobytes(), self.early.get(row.tobytes())) for row in X]
        missing = [i for i, f in enumerate(futures) if f is None]
        t0 = time.perf_counter()
        rows = [None if f is None else f.result() for f in futures]
        self.waited += time.perf_counter() - t0
        for i, r in enumerate(rows):
            if isinstance(r, dict):  # an early row (solve_rows_timed)
                self.early_s += r["s"]
                rows[i] = r["Y"]
        self.bar.update(len(X) - len(missing))
        if missing:
            tasks = [{"oracle": self.inner, "X": X[i:i + 1]} for i in missing]
            solved = run_tasks(solve_rows, tasks, workers=self.workers, scheduler=self.scheduler,
                               on_done=lambda i: self.bar.update(1))
            for i, r in zip(missing, solved, strict=True):
                rows[i] = r
        self.n_solves += X.shape[0]
        return np.vstack(rows)


class _Recorder:
    """A stand-in predictor that keeps the rows it is asked for (and answers a finite film and friction)."""

    def __init__(self):
        self.rows = []

    def predict(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        self.rows.append(X.copy())
        return np.ones((X.shape[0], 2))


def _prefetch(gb, inner: dict, boxes: dict, speed_rpm: float, torque_nm: float, grid) -> None:
    """Start every table row of the oracle run on the job's workers (when a pool is active), so that they are
    solved while this process runs the surrogate's run: the rows are those the oracle run's tables will ask for
    (:meth:`TabulatedLubrication.tabulate` on the same grid and box); a row that is not among them is solved when
    asked, so the check is the same either way."""
    pool = active_pool()
    if pool is None or not pool.parallel or any(o.scheduler is not None for o in inner.values()):
        return
    geometry = cached_geometry(gb)
    for pair, mapped in inner.items():
        recorder = _Recorder()
        TabulatedLubrication(BoxedPredictor(recorder, boxes[pair]), n_x=grid[0], n_w=grid[1]).tabulate(
            gb, geometry, pair, speed_rpm, torque_nm)
        for X in recorder.rows:
            mapped.prefetch(X, pool)


def coupling_check(
    gb,
    predictors: dict,
    *,
    speed_rpm: float = 3000.0,
    torque_nm: float = 100.0,
    duration: float = 0.03,
    grid: tuple[int, int] = (9, 7),
    progress=None,
    workers: int | None = 1,
    scheduler: str | None = None,
    show_progress: bool = False,
    early: dict | None = None,
) -> dict:
    """The same short run with the surrogates and with the thermal oracle in the loop (same table grid).

    Parameters
    ----------
    gb : Gearbox
    predictors : dict
        Pair name -> fitted surrogate (anything with ``predict`` and, ideally, ``box_``).
    speed_rpm, torque_nm : float
        Operating point [rpm], [N m].
    duration : float
        Recorded window [s].
    grid : (int, int)
        Positions and loads of each mesh's lubrication table.
    progress : callable, optional
        Receives a line of text before the oracle's tables are solved.
    workers, scheduler :
        Where the oracle's table points are solved (:func:`doe.sweep_runner.run_tasks`: 1 = in this process,
        None = every core, or a Dask scheduler); each point is the same solve on one BLAS thread, so the check
        does not depend on them.
    show_progress : bool
        Show N of M oracle solves with an ETA (:func:`doe.progress.steps`).
    early : dict, optional
        Oracle rows an earlier step sent to the job's workers (:func:`oracle_row_jobs`), used where they are the
        rows asked for.
    """
    n_x, n_w = grid
    boxes = {pair: getattr(p, "box_", None) for pair, p in predictors.items()}
    # the oracle with the gearbox's own oil and inlet temperature, as the surrogates' training designs had it
    with steps(len(predictors) * n_x * n_w, "coupling_check oracle", show=show_progress, unit="solve") as bar:
        inner = {pair: _MappedOracle(OraclePredictor.for_gearbox(gb, thermal=True), workers, scheduler, bar)
                 for pair in predictors}
        for pair, jobs in (early or {}).items():
            if pair in inner:
                inner[pair].adopt(jobs)
        oracle = {pair: BoxedPredictor(inner[pair], boxes[pair]) for pair in predictors}
        _prefetch(gb, inner, boxes, speed_rpm, torque_nm, (n_x, n_w))
        return _compare_runs(gb, predictors, oracle, speed_rpm, torque_nm, duration, (n_x, n_w), progress)


def _compare_runs(gb, predictors, oracle, speed_rpm, torque_nm, duration, grid, progress) -> dict:
    """The surrogate run and the oracle run, timed, and their agreement per mesh."""
    n_x, n_w = grid
    # warm-up: the first run of a process compiles (or loads from cache) the integrator; time neither run with it
    simulate(gb, speed_rpm, torque_nm, duration=1e-3, transient=0.0)
    t0 = time.perf_counter()
    lub_s = TabulatedLubrication(predictors, n_x=n_x, n_w=n_w, name="surrogate")
    res_s = simulate(gb, speed_rpm, torque_nm, duration=duration, lubrication=lub_s)
    wall_s = time.perf_counter() - t0
    if progress is not None:
        progress(f"[coupling_check] oracle in the loop: {len(predictors) * n_x * n_w} thermal solves ...")
    t0 = time.perf_counter()
    lub_o = TabulatedLubrication(oracle, n_x=n_x, n_w=n_w, name="oracle")
    res_o = simulate(gb, speed_rpm, torque_nm, duration=duration, lubrication=lub_o)
    mapped = [o.inner for o in oracle.values()]
    wall_o = time.perf_counter() - t0 + _ahead_time(mapped) + sum(m.early_s for m in mapped) / _workers()
    meshes = {
        name: _mesh_agreement(res_s.mesh_force[:, i], res_o.mesh_force[:, i], res_s.static_mesh_force[i])
        for i, name in enumerate(res_s.mesh_names)
    }
    worst_rms = max(m["rms_rel_diff"] for m in meshes.values())
    worst_pp = max(m["pp_rel_diff"] for m in meshes.values())
    return {
        "speed_rpm": speed_rpm,
        "torque_nm": torque_nm,
        "duration_s": duration,
        "grid": [n_x, n_w],
        "oracle_solves": sum(o.inner.n_solves for o in oracle.values()),  # counted in this process
        "meshes": meshes,
        "worst_rms_rel_diff": worst_rms,
        "worst_pp_rel_diff": worst_pp,
        "within_2_percent": bool(worst_rms <= TOLERANCE and worst_pp <= TOLERANCE),
        "out_of_box": (res_s.out_of_box or {}).get("worst", {}),
        "models": {pair: getattr(p, "model_id_", None) for pair, p in predictors.items()},
        "wall_surrogate_s": wall_s,
        "wall_oracle_s": wall_o,
        "speedup": wall_o / wall_s,
    }


def _workers() -> int:
    """The worker count of the active job pool (1 without one)."""
    pool = active_pool()
    return pool.workers if pool is not None else 1


def _ahead_time(mapped: list) -> float:
    """The oracle run's time that the rows solved ahead add to its own: their wall span on the workers (first
    sent to last solved) less the time the run waited for them [s]; 0 when none were sent ahead. The run's
    wall time plus this is the time of the run solving its rows itself, as the speed-up compares."""
    starts = [m.started for m in mapped if m.started is not None]
    ends = [t for m in mapped for t in m.finished]
    if not starts or not ends:
        return 0.0
    return max(0.0, max(ends) - min(starts) - sum(m.waited for m in mapped))


def write_coupling_check(check: dict, d: Path) -> list[Path]:
    """Write ``coupling_check.json`` and a Markdown table ``coupling_check.md`` into ``d``."""
    d.mkdir(parents=True, exist_ok=True)
    (d / "coupling_check.json").write_text(json.dumps(check, indent=2))
    lines = [
        "# Surrogate in the loop against the oracle in the loop",
        "",
        f"{check['speed_rpm']:g} rpm, {check['torque_nm']:g} N m, {check['duration_s']} s recorded; "
        f"lubrication tables of {check['grid'][0]} positions x {check['grid'][1]} loads per mesh "
        f"({check['oracle_solves']} thermal TEHL solves for the oracle).",
        "",
        "| mesh | RMS surrogate [N] | RMS oracle [N] | RMS diff | pp surrogate [N] | pp oracle [N] | pp diff "
        "| max abs diff / static |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, m in check["meshes"].items():
        lines.append(
            f"| {name} | {m['rms_surrogate']:.2f} | {m['rms_oracle']:.2f} | {m['rms_rel_diff']:.3%} | "
            f"{m['pp_surrogate']:.2f} | {m['pp_oracle']:.2f} | {m['pp_rel_diff']:.3%} | "
            f"{m['max_abs_diff_over_static']:.3%} |"
        )
    lines += [
        "",
        f"Worst RMS difference {check['worst_rms_rel_diff']:.3%}, worst peak-to-peak difference "
        f"{check['worst_pp_rel_diff']:.3%} (target {TOLERANCE:.0%}): "
        f"{'met' if check['within_2_percent'] else 'NOT met'}.",
        f"Outside the surrogates' box: {check.get('out_of_box', {}).get('out_of_box', 0.0):.2%} of the pair-steps "
        f"of the worst mesh ({check.get('out_of_box', {}).get('mesh')}). Models: "
        + ", ".join(f"{pair} `{mid}`" for pair, mid in check.get("models", {}).items()) + ".",
        f"Wall time with the surrogate {check['wall_surrogate_s']:.2f} s, with the oracle "
        f"{check['wall_oracle_s']:.1f} s: the surrogate run is {check['speedup']:.0f} times faster.",
    ]
    (d / "coupling_check.md").write_text("\n".join(lines) + "\n")
    return [d / "coupling_check.md", d / "coupling_check.json"]
