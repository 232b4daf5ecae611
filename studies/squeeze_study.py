"""The seed's studies with and without the squeeze-film damping of the lubricant (the transient Reynolds term).

The seed (Zheng et al., Sensors 2025, 25, 4709) explains the spikes of its lubricated mesh force by "lubricant
squeeze", yet its Reynolds equation (Eq. 5) is steady, as was this coupling: film = stiffness, gap, traction. Here
each tooth pair of a lubricated mesh also gets the film's squeeze damping k_pair^2 (c/k^2)/b
(:mod:`dynamics.squeeze_film`), in three variants of the same lubrication model:

* ``no squeeze``: the coupling as before (empirical mesh damping ratio only);
* ``squeeze + c_m``: the squeeze damping beside the empirical mesh damping (the film adds to what c_m stands for);
* ``squeeze only``: in place of it (the film is the only mesh damping);
* ``squeeze + c_m, not entering``: as the second, but a pair entering contact (its load of the previous step is
  zero, so it reads the tables at their lightest load) gets no squeeze damping: the sensitivity of the result to
  the entering pair, where the squeeze force acts first and the tables know least;
* ``squeeze + c_m, w floor`` and ``squeeze only, w floor``: loads lighter than a quarter of the static single-pair
  load at the nominal torque read the compliance rate there (``squeeze_w_floor``): the rate grows steeply as the load
  falls, where the linear damper is least valid (docs/coupling.md), so this is the sensitivity to the light-load end.

:func:`run_squeeze_study` reruns the seed's ``speed`` and ``torque`` studies (:func:`studies.seed_studies.run_study`)
for every variant, compares their findings, and sweeps the speed across the resonances, where the mesh orders
k f_mesh(n) cross the natural frequencies of :func:`dynamics.modes.gearbox_modes`. :func:`steady_surrogates` fits
the h_c/friction surrogates the studies need on small designs of the thermal oracle when no Table 1 run is at
hand. The library writes nothing; :func:`squeeze_study_markdown` formats the result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from doe.sample import sample_dataset
from doe.squeeze_oracle import SQUEEZE_MARGINS, squeeze_design_space
from dynamics.kinematics import cached_geometry, pairs_of, static_load_per_width
from dynamics.lubrication import TabulatedLubrication
from dynamics.modes import gearbox_modes
from dynamics.oracle_predictors import BoxedPredictor, SqueezeOraclePredictor
from dynamics.simulate import simulate
from dynamics.system import build_system
from studies.seed_studies import FIGURE_PAIRS, run_study
from studies.squeeze_report import write_squeeze_study
from studies.squeeze_surrogate import squeeze_surrogates
from surrogates.compare import box_from_metadata, family_params
from surrogates.families import make_model
from surrogates.scoring import evaluate
from tehl_solver.variables import INPUTS, OUTPUTS

__all__ = ["VARIANTS", "SqueezeStudy", "squeeze_variants", "resonance_crossings", "damping_share",
           "run_squeeze_study", "steady_surrogates", "run_squeeze_job"]

VARIANTS = ("no squeeze", "squeeze + c_m", "squeeze only", "squeeze + c_m, not entering", "squeeze + c_m, w floor",
            "squeeze only, w floor")


@dataclass
class SqueezeStudy:
    """Per seed study and variant the rows and findings; the resonance sweep; the crossings; the timings."""

    studies: dict = field(default_factory=dict)  #: study -> variant -> {"rows": [...], "findings": [...]}
    sweep: list = field(default_factory=list)  #: rows of the speed sweep across the resonances
    crossings: list = field(default_factory=list)  #: mesh orders crossing natural frequencies in the speed range
    settings: dict = field(default_factory=dict)


def squeeze_variants(lubrication, damping, w_floor: float = 0.0) -> dict:
    """The variants (:data:`VARIANTS`) of a :class:`dynamics.lubrication.TabulatedLubrication`; ``w_floor`` [N/m]
    is the load floor of the two floor variants."""
    return {"no squeeze": lubrication.variant(squeeze=False),
            "squeeze + c_m": lubrication.variant(damping=damping, squeeze=True, squeeze_mode="add"),
            "squeeze only": lubrication.variant(damping=damping, squeeze=True, squeeze_mode="replace"),
            "squeeze + c_m, not entering": lubrication.variant(damping=damping, squeeze=True, squeeze_mode="add",
                                                               squeeze_entering=False),
            "squeeze + c_m, w floor": lubrication.variant(damping=damping, squeeze=True, squeeze_mode="add",
                                                          squeeze_w_floor=w_floor),
            "squeeze only, w floor": lubrication.variant(damping=damping, squeeze=True, squeeze_mode="replace",
                                                         squeeze_w_floor=w_floor)}


def resonance_crossings(gearbox, speed_range=None, orders=(1, 2, 3), speed_rpm=None) -> list[dict]:
    """Speeds n [rpm] at which a mesh order k f_mesh(n) equals a natural frequency f of the model at the nominal
    speed, inside ``speed_range`` (default the gearbox's operating range): n = f / (k f_mesh(1 rpm))."""
    op = gearbox.operating
    lo, hi = speed_range or (float(op.speed_range_rpm[0]), float(op.speed_range_rpm[1]))
    nominal = float(op.speed_rpm) if speed_rpm is None else float(speed_rpm)
    modes = gearbox_modes(gearbox, nominal)
    per_rpm = cached_geometry(gearbox).mesh_frequency(1.0)
    out = []
    for f, kind in zip(modes.frequencies, modes.types, strict=True):
        if f <= 1.0:
            continue
        for k in orders:
            n = f / (k * per_rpm)
            if lo <= n <= hi:
                out.append({"order": int(k), "frequency_hz": float(f), "mode": str(kind), "speed_rpm": float(n)})
    return sorted(out, key=lambda r: r["speed_rpm"])


def damping_share(gearbox, lubrication, damping, speed_rpm: float, torque_nm: float) -> dict:
    """Per pair, the squeeze damping of a tooth pair k^2 r / b against its empirical damping c_m k / k_ref along
    the path of contact, at the load per width of a pair carrying the whole static mesh force: min, median,
    max of the ratio [-] and the median of each [N s/m]; the same with the suffix ``_lightest`` at the lightest load
    of the tables (where an entering pair reads them)."""
    lub = lubrication.variant(damping=damping, squeeze=True, squeeze_mode="add")
    system = build_system(gearbox, speed_rpm, torque_nm, lubrication=lub)
    w_static = static_load_per_width(gearbox, torque_nm, system.geometry)
    out = {}
    for m, line in enumerate(system.model.meshes):
        law = system.laws[line.pair]
        if line.pair in out or law.compliance_rate is None:
            continue
        ratios = {}
        for tag, j in (("", int(np.argmin(np.abs(law.w - w_static)))), ("_lightest", 0)):
            k = 1.0 / (1.0 / law.tooth_stiffness + law.film_compliance[:, j])
            c_s = k**2 * law.compliance_rate[:, j] / law.face_width
            c_m = system.model.mesh_damping[m] * k / system.model.mesh_stiffness[m]
            ratio = c_s / c_m
            ratios.update({f"w{tag}_n_m": float(law.w[j]), f"ratio_min{tag}": float(ratio.min()),
                           f"ratio_median{tag}": float(np.median(ratio)), f"ratio_max{tag}": float(ratio.max()),
                           f"squeeze{tag}_n_s_m": float(np.median(c_s)),
                           f"empirical{tag}_n_s_m": float(np.median(c_m))})
        out[line.pair] = ratios
    return out


def _stats(result, pair: str) -> dict:
    i = result.mesh_names.index(f"{pair}/1")
    f = result.mesh_force[:, i]
    return {"peak_to_peak_n": float(np.ptp(f)), "dynamic_factor": float(np.max(np.abs(f))
                                                                        / abs(result.static_mesh_force[i]))}


def _sweep(gearbox, variants: dict, speeds, torque_nm: float, duration: float, transient: float, progress) -> list:
    rows = []
    for n in speeds:
        results = {}
        for label, lub in (("dry", None), *variants.items()):
            if progress is not None:
                progress(f"resonance sweep: {n:.0f} rpm, {label}")
            t0 = time.perf_counter()
            results[label] = (simulate(gearbox, float(n), torque_nm, duration=duration, transient=transient,
                                       lubrication=lub), time.perf_counter() - t0)
        for pair in FIGURE_PAIRS:
            row = {"speed_rpm": float(n), "torque_nm": torque_nm, "mesh": f"{pair}/1",
                   "mesh_frequency_hz": results["dry"][0].mesh_frequency}
            for label, (res, wall) in results.items():
                s = _stats(res, pair)
                row[f"{label}: peak_to_peak_n"] = s["peak_to_peak_n"]
                row[f"{label}: dynamic_factor"] = s["dynamic_factor"]
                row[f"{label}: wall_s"] = wall
            rows.append(row)
    return rows


def run_squeeze_study(gearbox, lubrication, damping, *, studies=("speed", "torque"), duration: float = 0.05,
                      transient: float = 0.08, sweep_speeds=None, sweep_torque_nm=None, progress=None,
                      variants=VARIANTS, cases: dict | None = None) -> SqueezeStudy:
    """Run the seed's studies and the resonance sweep for each squeeze variant.

    Parameters
    ----------
    gearbox : dynamics.gearbox.Gearbox
    lubrication : dynamics.lubrication.TabulatedLubrication
        The steady lubrication model (surrogates or oracle); its squeeze switch is set per variant.
    damping : object
        Predictor of the film's compliance rate c/k^2 [m^2 s/N] (a fitted surrogate or
        :class:`dynamics.squeeze_film.SqueezeOraclePredictor`).
    studies : sequence of str
        Seed studies to rerun (:data:`studies.cases.STUDIES`).
    duration, transient : float
        Recorded window and discarded start-up of each run [s].
    sweep_speeds : sequence of float, optional
        Speeds of the resonance sweep [rpm] (None: none).
    sweep_torque_nm : float, optional
        Torque of the sweep [N m] (default the gearbox's nominal torque).
    variants : sequence of str
        Which of :data:`VARIANTS` to run.
    cases : dict, optional
        Study name -> list of :class:`studies.cases.Case` replacing the study's operating points (tests).
    """
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        raise ValueError(f"unknown squeeze variants {unknown}; valid: {', '.join(VARIANTS)}")
    w_floor = 0.25 * static_load_per_width(gearbox, float(gearbox.operating.torque_nm))
    chosen = {k: v for k, v in squeeze_variants(lubrication, damping, w_floor).items() if k in variants}
    out = SqueezeStudy(settings={"duration_s": duration, "transient_s": transient, "variants": list(chosen),
                                 "lubrication": getattr(lubrication, "name", type(lubrication).__name__),
                                 "damping": type(damping).__name__, "w_floor_n_m": w_floor})
    for name in studies:
        out.studies[name] = {}
        for label, lub in chosen.items():
            t0 = time.perf_counter()
            res = run_study(name, gearbox, lub, duration=duration, transient=transient,
                            cases=None if cases is None else cases.get(name),
                            progress=None if progress is None else (lambda t, label=label: progress(f"{t} [{label}]")))
            out.studies[name][label] = {"rows": res.rows, "findings": res.findings,
                                        "wall_s": time.perf_counter() - t0}
    out.crossings = resonance_crossings(gearbox)
    op = gearbox.operating
    out.settings["damping_share_nominal"] = damping_share(gearbox, lubrication, damping, float(op.speed_rpm),
                                                          float(op.torque_nm))
    if sweep_speeds is not None:
        torque = float(gearbox.operating.torque_nm if sweep_torque_nm is None else sweep_torque_nm)
        out.sweep = _sweep(gearbox, chosen, sweep_speeds, torque, duration, transient, progress)
        out.settings["sweep_torque_nm"] = torque
    return out


def steady_surrogates(gearbox, folder, *, n_train: int = 200, n_test: int = 80, seed: int = 21, workers=1,
                      pairs=None) -> tuple[dict, dict]:
    """GP surrogates of (h_c, friction) per pair on small designs of the thermal oracle (datasets cached in
    ``folder``); returns (pair -> model, pair -> test scores)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    models, scores = {}, {}
    for pair in pairs or pairs_of(gearbox):
        sets = {}
        for tag, n, s in (("train", n_train, seed), ("test", n_test, seed + 1)):
            # the squeeze designs' w floor: the film tables then start where the damping tables do
            sets[tag] = sample_dataset(pair, n, s, folder / f"steady-{pair}-{tag}-n{n}-s{s}.parquet",
                                       gearbox=gearbox, workers=workers, resume=True, margin=SQUEEZE_MARGINS)
        meta = sets["train"].metadata
        params = family_params(["gp"], meta)["gp"]
        model = make_model("gp", box=box_from_metadata(meta), **params).fit(*sets["train"].xy(INPUTS, OUTPUTS))
        models[pair] = model
        scores[pair] = evaluate(model, *sets["test"].xy(INPUTS, OUTPUTS)).as_dict()
    return models, scores


def run_squeeze_job(out, gearbox, *, n_train: int = 200, n_test: int = 80, n_squeeze: int = 200,
                    n_squeeze_test: int = 100, damping: str = "surrogate", studies=("speed", "torque"),
                    duration: float = 0.05, transient: float = 0.08, sweep_speeds=None, workers=1,
                    progress=None) -> dict:
    """The whole squeeze study into the folder ``out``: steady GP surrogates on small thermal designs
    (:func:`steady_surrogates`), the compliance-rate surrogates (:func:`studies.squeeze_surrogate.squeeze_surrogates`;
    ``damping="oracle"``: the squeeze oracle itself, :class:`dynamics.squeeze_film.SqueezeOraclePredictor`), the
    studies and the sweep (:func:`run_squeeze_study`), and the report (``squeeze_study.md`` and ``.json``).
    Returns the paths and the timings."""
    if damping not in ("surrogate", "oracle"):
        raise ValueError(f"damping must be 'surrogate' or 'oracle', {damping!r} was given")
    out = Path(out)
    t0 = time.perf_counter()
    if progress is not None:
        progress("steady designs and surrogates (thermal oracle)")
    models, steady_scores = steady_surrogates(gearbox, out / "data", n_train=n_train, n_test=n_test, workers=workers)
    extra = {"steady": steady_scores}
    if damping == "oracle":
        # seen through the squeeze designs' boxes, as the surrogates are: the same damping tables' load range
        oracle = SqueezeOraclePredictor.for_gearbox(gearbox)
        predictor = {pair: BoxedPredictor(oracle, squeeze_design_space(gearbox, pair).box(INPUTS))
                     for pair in pairs_of(gearbox)}
    else:
        sq = squeeze_surrogates(gearbox, n_train=n_squeeze, n_test=n_squeeze_test, folder=out / "data",
                                progress=progress)
        predictor = sq.models
        extra["squeeze"] = {"scores": sq.scores, "designs": sq.designs, "settings": sq.settings}
    t_models = time.perf_counter() - t0
    lubrication = TabulatedLubrication(models, name="GP surrogates (squeeze study)", out_of_box="warn")
    study = run_squeeze_study(gearbox, lubrication, predictor, studies=studies, duration=duration,
                              transient=transient, sweep_speeds=sweep_speeds, progress=progress)
    study.settings.update(damping_source=damping, models_wall_s=t_models,
                          studies_wall_s=time.perf_counter() - t0 - t_models)
    return {"paths": write_squeeze_study(study, out, extra), "study": study, "extra": extra}

