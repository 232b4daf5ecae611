"""The main job: the whole pipeline of the seed on one gearbox, stage by stage, reusing finished stages.

Stages (each writes into its own folder of ``out_dir`` and a ``stage.json`` with its settings; a second run
with the same settings and gearbox skips a stage whose ``stage.json`` matches, see :mod:`studies.stages`):

1. ``gearbox``: derived geometry and kinematics plots of the three pairs;
2. ``table1``: Latin hypercube designs of the three pairs run on the TEHL oracle, the three surrogate families
   fitted and scored on independent test designs, the Parquet registry, Table 1 and parity plots;
3. ``lubrication_map``: the oracle over the gearbox's own envelope, and for the seed's gearbox also the seed's
   section 4.1 study beside the paper's numbers;
4. ``modes``: natural frequencies and mode types of the gearbox;
5. ``coupling_check``: a short run with the best surrogates in the loop against the same run with the oracle in
   the loop (agreement and speed-up);
6. ``studies``: the seed's speed, torque, modification and vibration studies, dry against lubricated;
7. ``views``, ``load_sharing``: the engineer's views; planet load sharing under a pin position error;
8. ``efficiency_map``: the gearbox's tooth-friction efficiency over its speed and torque ranges, dry and with the
   surrogates (:mod:`studies.efficiency_map`);
9. ``report.md`` linking every table and plot.

The dynamics takes any object with ``predict``; the surrogates are loaded from the registry by id.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from doe.progress import is_quiet
from doe.space import design_space
from dynamics.gearbox import Gearbox, load_gearbox
from dynamics.kinematics import pairs_of
from dynamics.kinematics_plots import plot_gearbox_kinematics
from dynamics.lubrication import OUT_OF_BOX_POLICIES, TabulatedLubrication
from dynamics.modes import gearbox_modes
from dynamics.simulate import simulate
from studies.cases import STUDIES, StudyCases, cases_from_operating, load_study_cases
from studies.coupling_check import coupling_check, oracle_row_jobs, write_coupling_check
from studies.efficiency_map import efficiency_map_report, shipped_counterpart
from studies.gearbox_map import gearbox_lubrication_map
from studies.geometry_summary import format_geometry, geometry_summary
from studies.html_report import write_html_report
from studies.job_pool import Job, JobPool, job_pool
from studies.job_trace import stage_timer
from studies.load_sharing import error_case_markdown, gearbox_error_case
from studies.lubrication_map import lubrication_map
from studies.report import STAGES, main_job_report
from studies.seed_studies import run_studies
from studies.stages import StageFolder
from studies.study_report import worst_out_of_box, write_study
from studies.surrogate_models import check_models, load_best_surrogates
from studies.table1 import build_table1
from studies.validation import MAX_DURATION_S
from studies.views import ViewsSettings, run_views
from surrogates.adaptive import AdaptiveSettings
from tehl_solver.provenance import json_default
from tehl_solver.variables import INPUTS

__all__ = ["MainJobSettings", "MainJobResult", "run_main_job", "run_named_study"]



@dataclass(frozen=True)
class MainJobSettings:
    """Settings of the main job (defaults sized for a 2-core machine: about 10 minutes from scratch)."""

    n_train: int = 250  #: training design points per pair
    n_test: int = 100  #: independent test design points per pair (an independent Latin hypercube)
    workers: int | None = None  #: oracle worker processes (default: all cores)
    study_duration: float = 0.05  #: recorded window of each study run [s]
    check_duration: float = 0.03  #: recorded window of the surrogate-vs-oracle check [s]
    check_grid: tuple[int, int] = (9, 7)  #: (positions, loads) of the lubrication tables in the check
    studies: tuple[str, ...] = ("speed", "torque", "modification", "vibration")
    cases_file: str | None = None  #: study cases TOML (default: the seed's pattern on the gearbox's envelope)
    allow_foreign_models: bool = False  #: use surrogates whose training identity does not match the gearbox
    out_of_box: str = "warn"  #: policy for queries outside a surrogate's box: warn, raise or clip
    adaptive: bool = False  #: train on adaptive designs sized by target_r2 (surrogates.adaptive), not n_train
    target_r2: float = 0.999  #: estimated R2 on both outputs at which an adaptive design stops
    budget: int = 400  #: most oracle points of an adaptive design per pair

    def __post_init__(self):
        """Every setting is checked here, before any stage starts."""
        for name in ("n_train", "n_test"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive whole number, {value!r} was given")
        if self.workers is not None and (isinstance(self.workers, bool) or not isinstance(self.workers, int)
                                         or self.workers < 1):
            raise ValueError(f"workers must be a whole number >= 1, {self.workers!r} was given")
        for name in ("study_duration", "check_duration"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value <= MAX_DURATION_S):
                raise ValueError(f"{name} must be in (0, {MAX_DURATION_S:g}] s, {value!r} was given")
        unknown = [s for s in self.studies if s not in STUDIES]
        if unknown:
            raise ValueError(f"studies must be among {', '.join(STUDIES)}, {', '.join(map(str, unknown))} was given")
        if self.adaptive:
            self.adaptive_settings()  # checks target_r2 and budget
        if self.out_of_box not in OUT_OF_BOX_POLICIES:
            raise ValueError(f"out_of_box must be one of {', '.join(OUT_OF_BOX_POLICIES)}, {self.out_of_box!r} "
                             "was given")


    def adaptive_settings(self) -> AdaptiveSettings | None:
        """The adaptive-sampling settings of the Table 1 stage (None: Latin hypercubes of n_train points)."""
        return AdaptiveSettings(target_r2=self.target_r2, budget=self.budget) if self.adaptive else None

    def table1_stage(self) -> dict:
        """The settings that identify a finished Table 1 stage."""
        extra = {"adaptive": self.adaptive_settings().to_dict()} if self.adaptive else {}
        return {"n_train": self.n_train, "n_test": self.n_test, **extra, "settings": ["dynamic", "paper"]}


@dataclass
class MainJobResult:
    out_dir: Path
    report: Path
    stages: dict = field(default_factory=dict)  #: stage -> {"reused": bool, "wall_time_s": float, "files": ...}


def run_main_job(
    out_dir, gearbox=None, settings: MainJobSettings | None = None, progress: Callable[[str], None] | None = None
) -> MainJobResult:
    """Run (or resume) the whole pipeline on a gearbox.

    Parameters
    ----------
    out_dir : path
        Output folder; finished stages found there are reused.
    gearbox : Gearbox, path or None
        The gear set (None = the embedded default).
    settings : MainJobSettings, optional
    progress : callable, optional
        Receives one line of text per step (the CLI prints them).
    """
    settings = settings or MainJobSettings()
    gb = gearbox if isinstance(gearbox, Gearbox) else load_gearbox(gearbox)
    study_cases = _study_cases(gb, settings)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = _quiet_aware(progress)
    t_job = time.perf_counter()
    with job_pool(settings.workers) as pool:  # one set of workers for every stage (studies.job_pool)
        stages = _run_stages(gb, out, settings, study_cases, say, pool)
    stages["models"] = {"ids": stages["table1"]["best_model_ids"], "foreign": stages.pop("_foreign")}
    report = out / "report.md"
    with stage_timer("report"):
        report.write_text(main_job_report(gb, out, stages, time.perf_counter() - t_job))
        say(f"report written to {report}; one self-contained page: {write_html_report(report)}")
    return MainJobResult(out, report, stages)


SIDE_STAGES = ("gearbox", "lubrication_map", "modes", "load_sharing")
"""The stages that need no other stage's result: run on the job's workers beside the others (:func:`_run_stages`)."""
WORKER_STAGES = (*SIDE_STAGES, "views")
"""The stages that run whole on one of the job's workers (the views once Table 1 is done, beside the studies)."""


def run_stage_task(task: dict) -> dict:
    """A stage that needs no other stage's result, in a worker of the job's pool (module-level): it runs
    ``task["func"](*task["args"])`` and writes the stage's ``stage.json`` (``task["stage"]``, a
    :class:`StageFolder`) with the payload and its wall time; returns the marker's content."""
    t0 = time.perf_counter()
    payload = task["func"](*task["args"])
    payload["wall_time_s"] = time.perf_counter() - t0
    return task["stage"].finish(payload)


def _run_stages(gb, out: Path, settings: MainJobSettings, study_cases: StudyCases, say, pool: JobPool) -> dict:
    """Every stage; the independent ones (lubrication map, modes, load sharing) as detached jobs on the pool's
    workers (:class:`studies.job_pool.Job`): started by Table 1's graph where a worker would wait for the last
    fits, else beside the coupling check, whose first run is serial in this process."""
    stages: dict[str, dict] = {}

    def folder(name: str, stage_settings: dict) -> StageFolder | None:
        stage = StageFolder(out, name, gb, stage_settings)
        previous = stage.done()
        if previous is None:
            return stage
        say(f"[{name}] reused (finished earlier with the same settings)")
        stages[name] = {**previous, "reused": True}
        return None

    def run_stage(name: str, stage_settings: dict, work: Callable[[Path], dict]) -> None:
        stage = folder(name, stage_settings)
        if stage is not None:
            say(f"[{name}] running ...")
            t0 = time.perf_counter()
            with stage_timer(name):
                payload = work(stage.dir)
            payload["wall_time_s"] = time.perf_counter() - t0
            stages[name] = {**stage.finish(payload), "reused": False}
            say(f"[{name}] done in {payload['wall_time_s']:.1f} s")

    side = {}
    for name, settings_, func in zip(SIDE_STAGES, ({}, {}, {}, {"pin_errors_m": list(LOAD_SHARING_PIN_ERRORS)}),
                                     (_stage_gearbox, _stage_lubrication_map, _stage_modes, _stage_load_sharing),
                                     strict=True):
        stage = folder(name, settings_)
        if stage is not None:
            side[name] = Job(f"stage {name}", run_stage_task, {"stage": stage, "func": func, "args": (gb, stage.dir)},
                             priority=-2, detached=True)
    # the coupling check's oracle rows on the box of the training designs, for Table 1's idle workers
    boxes = {pair: design_space(gb, pair).box(INPUTS) for pair in pairs_of(gb)}
    row_jobs, early = oracle_row_jobs(gb, boxes, speed_rpm=gb.operating.speed_rpm,
                                      torque_nm=gb.operating.torque_nm, grid=settings.check_grid)
    run_stage("table1", settings.table1_stage(),
              lambda d: _stage_table1(gb, d, settings, say, [*row_jobs, *side.values()]))
    t1 = stages["table1"]
    for job in side.values():  # started by Table 1's graph where a worker had nothing else to do, else now
        job.future = job.future or pool.submit(job.func, job.task, job.key)
    predictors = load_best_surrogates(t1, out / "table1")
    stages["_foreign"] = check_models(predictors, gb, allow_foreign=settings.allow_foreign_models)
    run_stage(
        "coupling_check",
        {"duration": settings.check_duration, "grid": list(settings.check_grid), "models": t1["best_model_ids"],
         "speed_rpm": gb.operating.speed_rpm, "torque_nm": gb.operating.torque_nm},
        lambda d: _stage_coupling_check(gb, d, predictors, settings, say, early),
    )
    views = folder("views", {"models": t1["best_model_ids"], **ViewsSettings().to_dict()})
    if views is not None:  # on a worker, beside the studies' runs and this process's writing of their plots
        side["views"] = Job("stage views", run_stage_task, {"stage": views, "func": _stage_views, "args": (
            gb, views.dir, out / "table1", predictors)})
        side["views"].future = pool.submit(run_stage_task, side["views"].task, side["views"].key)
    run_stage(
        "studies",
        {"duration": settings.study_duration, "studies": list(settings.studies), "models": t1["best_model_ids"],
         "cases": study_cases.to_dict()},
        lambda d: _stage_studies(gb, d, predictors, settings, study_cases, say),
    )
    run_stage("efficiency_map", {"models": t1["best_model_ids"], **EFFICIENCY_MAP_GRID,
                                 "other": EFFICIENCY_MAP_OTHER_GRID},
              lambda d: _stage_efficiency_map(gb, d, predictors, settings))
    for name, job in side.items():
        data = job.future.result()
        stages[name] = {**data, "reused": False}
        say(f"[{name}] done on a worker in {data['wall_time_s']:.1f} s")
    return {name: stages[name] for name in (*STAGES, "_foreign") if name in stages}  # the report's order


def _stage_views(gb, d: Path, table1_dir: Path, predictors: dict) -> dict:
    """The views (:func:`studies.views.run_views`) in one worker of the job's pool, its speed sweep serial there:
    every run and oracle solve is the same function of its inputs on one BLAS thread wherever it runs."""
    return run_views(gb, d, table1_dir, predictors, workers=1)


def _quiet_aware(progress: Callable[[str], None] | None) -> Callable[[str], None]:
    """The step lines' receiver, silent while :func:`doe.progress.set_quiet` is on (the CLI's ``--quiet``)."""
    return lambda text: None if progress is None or is_quiet() else progress(text)


def _stage_gearbox(gb, d: Path) -> dict:
    d.mkdir(parents=True, exist_ok=True)
    (d / "geometry.txt").write_text(format_geometry(gb) + "\n")
    (d / "geometry.json").write_text(json.dumps(geometry_summary(gb), indent=2))
    plots = plot_gearbox_kinematics(gb, d)
    return {"files": [str(p) for p in [d / "geometry.txt", d / "geometry.json", *plots]]}


def _stage_table1(gb, d: Path, settings: MainJobSettings, say, side_jobs=()) -> dict:
    """Table 1 (:func:`studies.table1.build_table1`); ``side_jobs`` run on its workers where they would wait,
    beside a job that compiles the dynamics kernels on one worker while the other compiles the oracle's."""
    warm_up = Job("compile the dynamics kernels", compile_loop, {"gearbox": gb}, priority=2)
    result = build_table1(
        d, n_train=settings.n_train, n_test=settings.n_test, gearbox=gb, workers=settings.workers, progress=True,
        adaptive=settings.adaptive_settings(), extra_jobs=[warm_up, *side_jobs],
    )
    say(f"[table1] best families: {result.best}; R2 >= 0.999 for the best of every pair: {result.meets_target}")
    for pair, a in result.adaptive.items():
        est = ", ".join(f"{k} {v['r2']:.5f}" for k, v in a["estimate"].items())
        test = ", ".join(f"{k} {v:.5f}" for k, v in a["test_r2"].get("gp", {}).items())
        say(f"[table1] {pair}: adaptive design of {a['n_points']} points (stopped by {a['stopped']}); "
            f"estimated R2 {est}; test R2 of the GP {test}")
    return {
        "registry": os.path.relpath(result.registry.resolve(), d.resolve()),  # relative to stage.json
        "best": result.best,
        "best_model_ids": result.best_model_ids,
        "meets_target": result.meets_target,
        "best_r2": _best_r2(result.table, result.best),
        "paper": None if result.paper is None else {
            "best": result.paper.best, "best_r2": _best_r2(result.paper.table, result.paper.best),
            "rsm_r2": _rsm_r2(result.paper.table)},
        "rsm_r2": _rsm_r2(result.table),
        "summary": result.summary,
        "files": {k: str(v) for k, v in result.files.items()},
        "adaptive": {pair: {k: a[k] for k in ("n_points", "stopped", "estimate", "test_r2")}
                     for pair, a in result.adaptive.items()},
    }


class _FlatFilm:
    """A stand-in film model for :func:`compile_loop`: h_c 1 um, friction 3 % of the load per width."""

    def predict(self, X) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return np.column_stack([np.full(len(X), 1e-6), 0.03 * X[:, 3]])


def compile_loop(task: dict) -> None:
    """Compile the dynamics kernels (or load them from numba's cache) in a worker: a 1 ms run dry and one
    lubricated, results dropped. Run on one worker while the other compiles the oracle's kernels on its first
    design point, the later stages find both in the cache (``cache=True``) instead of compiling them serially."""
    gb = task["gearbox"]
    speed, torque = gb.operating.speed_rpm, gb.operating.torque_nm
    simulate(gb, speed, torque, duration=1e-3, transient=0.0)
    lubrication = TabulatedLubrication({p: _FlatFilm() for p in pairs_of(gb)}, name="warm-up", out_of_box="clip")
    simulate(gb, speed, torque, duration=1e-3, transient=0.0, lubrication=lubrication)


def _best_r2(table, best: dict) -> dict:
    """The worst-output test R2 of each pair's best family."""
    return {pair: float(table[(table["pair"] == pair) & (table["family"] == fam)]["r2"].min())
            for pair, fam in best.items()}


def _rsm_r2(table) -> dict:
    """The test R2 per output of the seed's polynomial, per pair."""
    rows = table[table["family"] == "rsm"]
    return {pair: dict(zip(g["output"], map(float, g["r2"]), strict=True))
            for pair, g in rows.groupby("pair", sort=False)}


LOAD_SHARING_PIN_ERRORS = (10e-6, 25e-6, 50e-6)
"""The load-sharing stage's tangential pin position errors on set 1's planet [m] (the stated case: 25 um)."""


def _stage_load_sharing(gb, d: Path) -> dict:
    """K_gamma against torque under a pin position error, held and floating sun, and the nominal point's
    quasi-static and dynamic sharing with 25 um (:func:`studies.load_sharing.gearbox_error_case`)."""
    d.mkdir(parents=True, exist_ok=True)
    entry = gearbox_error_case(gb, d, pin_errors=LOAD_SHARING_PIN_ERRORS, key="gearbox")
    (d / "load_sharing.md").write_text(error_case_markdown(entry))
    (d / "load_sharing.json").write_text(json.dumps(entry, indent=2, default=json_default))
    return {"files": [str(d / "load_sharing.md"), str(d / "load_sharing.json"), *entry["files"]],
            "k_gamma_25um": entry["quasi_static_25um"]["k_gamma"],
            "dynamic_k_gamma_25um": entry["dynamic_25um"]["k_gamma"],
            "dynamic_k_gamma_peak_25um": entry["dynamic_25um"]["k_gamma_peak"],
            "floating_sun_k_gamma_25um": entry["floating_sun_k_gamma_25um"]}


EFFICIENCY_MAP_GRID = {"n_speed": 4, "n_torque": 4, "cycles": 10, "transient_cycles": 20}
"""The efficiency-map stage's grid over the operating ranges and its mesh periods recorded and discarded per run."""
EFFICIENCY_MAP_OTHER_GRID = {"n_speed": 3, "n_torque": 3, "cycles": 10, "transient_cycles": 20}
"""The grid of the other shipped gearbox's dry map (made when the job's gearbox is one of the two shipped ones)."""


def _stage_efficiency_map(gb, d: Path, predictors: dict, settings: MainJobSettings) -> dict:
    """Gearbox efficiency over the speed and torque ranges, dry and with the job's film surrogates, and the other
    shipped gearbox's dry map (:func:`studies.efficiency_map.efficiency_map_report`)."""
    lubrication = TabulatedLubrication(predictors, name="best surrogate per pair", out_of_box=settings.out_of_box)
    report = efficiency_map_report(gb, {"dry": None, "tehl": lubrication}, **EFFICIENCY_MAP_GRID,
                                   workers=settings.workers, out_dir=d, show_progress=True)
    payload = {"files": report["files"], "maps": report["maps"], "speeds_rpm": report["speeds_rpm"],
               "torques_nm": report["torques_nm"]}
    other = shipped_counterpart(gb)
    if other is not None:
        extra = efficiency_map_report(other, {"dry": None}, **EFFICIENCY_MAP_OTHER_GRID, workers=settings.workers,
                                      out_dir=d / "other", show_progress=True)
        payload["other"] = {"gearbox": extra["gearbox"], "maps": extra["maps"]}
        payload["files"] += extra["files"]
    return payload


def _stage_lubrication_map(gb, d: Path) -> dict:
    own = gearbox_lubrication_map(d / "gearbox", gb)
    files = [str(own.table_md), str(own.table_csv), str(own.plot)]
    if gb.content_hash() == load_gearbox().content_hash():  # the seed's bench: its section 4.1 numbers apply
        seed = lubrication_map(d)
        files += [str(seed.table_md), str(seed.table_csv), *(str(p) for p in seed.plots)]
    return {"files": files}


def _stage_modes(gb, d: Path) -> dict:
    d.mkdir(parents=True, exist_ok=True)
    rows = []
    for speed in (0.0, gb.operating.speed_rpm):
        modal = gearbox_modes(gb, speed)
        for f, kind in zip(modal.frequencies, modal.types, strict=True):
            rows.append({"speed_rpm": speed, "frequency_hz": float(f), "type": kind})
    lines = [
        "# Natural frequencies",
        "",
        "| # | at rest [Hz] | type | at nominal speed [Hz] | type |",
        "|---|---|---|---|---|",
    ]
    rest = [r for r in rows if r["speed_rpm"] == 0.0]
    run = [r for r in rows if r["speed_rpm"] != 0.0]
    for i, (a, b) in enumerate(zip(rest, run, strict=False), start=1):
        lines.append(f"| {i} | {a['frequency_hz']:.1f} | {a['type']} | {b['frequency_hz']:.1f} | {b['type']} |")
    (d / "modes.md").write_text("\n".join(lines) + "\n")
    (d / "modes.json").write_text(json.dumps(rows, indent=2))
    return {"files": [str(d / "modes.md"), str(d / "modes.json")], "n_modes": len(rest)}


def _stage_coupling_check(gb, d: Path, predictors: dict, settings: MainJobSettings, say, early=None) -> dict:
    check = coupling_check(gb, predictors, speed_rpm=gb.operating.speed_rpm, torque_nm=gb.operating.torque_nm,
                           duration=settings.check_duration, grid=settings.check_grid, progress=say,
                           workers=settings.workers, show_progress=True, early=early)
    files = write_coupling_check(check, d)
    say(f"[coupling_check] worst RMS diff {check['worst_rms_rel_diff']:.2%}, speed-up {check['speedup']:.0f}x")
    return {"files": [str(f) for f in files], "within_2_percent": check["within_2_percent"],
            **{k: check[k] for k in ("worst_rms_rel_diff", "worst_pp_rel_diff", "speedup")}}


def _study_cases(gb, settings: MainJobSettings) -> StudyCases:
    if settings.cases_file is None:
        return cases_from_operating(gb)
    return load_study_cases(settings.cases_file, gb)


def _stage_studies(gb, d: Path, predictors: dict, settings: MainJobSettings, study_cases: StudyCases, say) -> dict:
    lubrication = TabulatedLubrication(predictors, name="best surrogate per pair", out_of_box=settings.out_of_box)
    files, findings, out_of_box = {}, {}, {}
    studies = run_studies(settings.studies, gb, lubrication, duration=settings.study_duration,
                          study_cases=study_cases, workers=settings.workers, show_progress=True)
    for name, study in studies.items():
        paths = write_study(study, d / name)
        files[name] = {k: str(v) for k, v in paths.items()}
        findings[name] = study.findings
        out_of_box[name] = worst_out_of_box(study)
    return {"files": files, "findings": findings, "out_of_box": out_of_box}


def run_named_study(
    name: str,
    out_dir,
    gearbox=None,
    settings: MainJobSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """One study of the seed (``tribodyn study NAME``): reuses or builds the surrogates (the ``table1`` stage
    in ``out_dir``), then runs the study dry and lubricated and writes its table and plots."""
    if name not in STUDIES:
        raise ValueError(f"study must be one of {', '.join(STUDIES)}, {name!r} was given")
    base = settings or MainJobSettings()
    settings = MainJobSettings(**{**base.__dict__, "studies": (name,)})
    gb = gearbox if isinstance(gearbox, Gearbox) else load_gearbox(gearbox)
    study_cases = _study_cases(gb, settings)
    out = Path(out_dir)
    say = _quiet_aware(progress)
    stage = StageFolder(out, "table1", gb, settings.table1_stage())
    t1 = stage.done()
    if t1 is None:
        say("[table1] no surrogates in this folder yet: building them ...")
        t1 = stage.finish(_stage_table1(gb, stage.dir, settings, say))
    else:
        say("[table1] reusing the surrogates found in this folder")
    predictors = load_best_surrogates(t1, stage.dir)
    check_models(predictors, gb, allow_foreign=settings.allow_foreign_models)
    payload = _stage_studies(gb, out / "studies", predictors, settings, study_cases, say)
    return {"files": payload["files"][name], "findings": payload["findings"][name]}
