"""The Table 1 report: every family scored on held-out designs of every gear pair, beside the seed's figures.

For each pair of the gearbox (three for a dual-star set) a training design and an independent test design
(another Latin hypercube, another seed) are sampled with :func:`doe.sample.sample_dataset`, or reused when the
files already exist in ``<out>/datasets``. Every family is fitted on the training set, scored on the test set
(R2, RMSE in physical units, NRMSE = RMSE / range of the test outputs, MAE, maximum error, times) and
registered in ``<out>/registry.parquet``. Written files: ``table1.md``, ``table1.csv``, ``table1.json`` and
``parity_<pair>_<output>.png`` (prediction against oracle).

Two settings are scored, side by side in ``table1.md`` and ``table1.json``:

* the loop's dynamic box (:func:`doe.space.design_space`: the operating envelope, w widened for the dynamic
  load swing and sampled in log w); its best models are the ones the dynamics use;
* the paper's own setting (:func:`paper_spaces`): the seed's section 2.3 extracts "the parameter variation
  ranges ... from the planetary gear dynamics model" and lays a Latin hypercube over them; here the ranges of
  the quasi-static kinematics at the operating points of the seed's studies, no margin, sampled linearly, on
  designs of their own (``<out>/datasets/paper``, ``table1_paper.csv``, ``<out>/registry_paper.parquet``,
  ``parity_paper_<pair>_<output>.png`` and the seed polynomial's ``residuals_paper_rsm.png``).

The seed's Table 1 (Zheng et al. 2025) gives one R2 and one RMSE per pair for its Eq. (14) polynomial,
without units and without saying which output; the RMSE values (~0.015) are most plausibly on normalised
outputs, which is why NRMSE is reported beside the physical RMSE.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from doe.identity import dataset_identity
from doe.progress import steps
from doe.sample import sample_dataset
from doe.space import operating_points_space
from dynamics.gearbox import load_gearbox
from dynamics.kinematics import pairs_of
from studies.cases import cases_from_operating
from studies.job_pool import Job, active_pool, job_pool, run_jobs
from studies.learning_curves import (
    COLD_FAMILIES,
    merge_curve_parts,
    table1_curve_part,
    table1_curve_parts,
    table1_curves,
    write_learning_curves,
)
from studies.parity import parity_plot, residual_plot
from surrogates.adaptive import AdaptiveSettings, adaptive_sample
from surrogates.compare import (
    Comparison,
    box_from_metadata,
    compare_families,
    family_params,
    feasible_families,
    parse_family,
)
from surrogates.protocol import ExtrapolationWarning, NonPhysicalWarning
from surrogates.registry import save_model
from tehl_solver.provenance import json_default, short_hash
from tehl_solver.variables import INPUTS, OUTPUTS

__all__ = ["PAPER_TABLE1", "TABLE1_FAMILIES", "R2_TARGET", "Table1Result", "Table1Setting", "build_table1",
           "paper_operating_points", "paper_spaces", "residual_files", "setting_sentences"]

logger = logging.getLogger(__name__)

PAPER_TABLE1 = {
    "sun-planet": {"r2": 0.9415, "rmse": 0.01634},
    "planet-ring": {"r2": 0.9523, "rmse": 0.01556},
    "planet-planet": {"r2": 0.9554, "rmse": 0.01509},
}
"""Table 1 of Zheng et al., Sensors 25 (2025) 4709: R2 and RMSE ("RSME" in the paper) of the Eq. (14)
surrogate per gear pair; units and output not stated."""

TABLE1_FAMILIES = ("rsm", "rsm:cubic+log", "gp", "mlp")
"""Families of the report: the seed's polynomial as published, a cubic polynomial in log space, GP, MLP."""

TRAIN_SEED, TEST_SEED = 20250, 90417
R2_TARGET = 0.999


@dataclass(frozen=True)
class Table1Result:
    """What :func:`build_table1` wrote and found.

    ``table`` has one row per pair x family x output; ``best`` maps each pair to the family with the highest
    worst-output R2 and ``best_model_ids`` to its registry id; ``meets_target`` says whether that family
    reaches R2 >= 0.999 on every output of every pair. These are the loop's dynamic box; ``paper`` holds the
    same for the paper's own setting.
    """

    out_dir: Path
    table: pd.DataFrame
    files: dict[str, Path]
    best: dict[str, str]
    best_model_ids: dict[str, str]
    registry: Path
    meets_target: bool
    wall_time: float
    adaptive: dict = field(default_factory=dict)  #: pair -> points, stop reason, estimated and test R2
    paper: Table1Setting | None = None  #: the seed's own setting (None when not scored)
    summary: dict = field(default_factory=dict)  #: setting -> one sentence saying what its comparison shows


def _pairs(gearbox):
    gb = gearbox if hasattr(gearbox, "kind") else load_gearbox(gearbox)
    return gb, tuple(pairs_of(gb))


def _dataset(pair: str, n: int, seed: int, path: Path, gearbox, workers, progress, oracle, space=None):
    """Sample a design, or reuse the finished file of this very run (same design, gearbox and settings), or
    resume its checkpoint; a file of another run at the path is an error from the DOE sampler."""
    reused = path.exists()
    path.parent.mkdir(parents=True, exist_ok=True)
    kw = {} if oracle is None else {"oracle": oracle}
    if space is not None:
        kw["space"] = space
    ds = sample_dataset(pair, n, seed, path, gearbox=gearbox, workers=workers, resume=True, progress=progress,
                        **kw)
    logger.info("%s %s (%d rows, %d ok)", "reused" if reused else "sampled", path, len(ds.frame), ds.n_ok)
    return ds, reused


def _adaptive_dataset(pair: str, settings: AdaptiveSettings, out: Path, gearbox, workers, progress, oracle):
    """The adaptive training design of a pair (:func:`surrogates.adaptive.adaptive_sample`), resumed or reused;
    the file name carries a hash of the settings, so other settings never reuse it."""
    tag = short_hash(settings.to_dict())
    path = out / "datasets" / f"{pair}-train-adaptive-{tag}-seed{TRAIN_SEED}.parquet"
    reused = path.exists()
    path.parent.mkdir(parents=True, exist_ok=True)
    kw = {} if oracle is None else {"oracle": oracle}
    res = adaptive_sample(pair, path, settings=settings, seed=TRAIN_SEED, gearbox=gearbox, workers=workers,
                          resume=True, progress=progress, **kw)
    logger.info("%s %s (%d points, stopped by %s)", "reused" if reused else "sampled", path, res.n_points,
                res.stopped)
    return res, reused


def _adaptive_summary(res, table: pd.DataFrame) -> dict:
    """Points, stop reason and the stopping estimate beside the test R2 of every family."""
    test = {f: dict(zip(g["output"], g["r2"], strict=True)) for f, g in table.groupby("family", sort=False)}
    return {"n_points": res.n_points, "rounds": len(res.history), "stopped": res.stopped,
            "estimate": res.estimate, "test_r2": test, "history": res.history}


def _adaptive_markdown(adaptive: dict, settings: dict) -> list[str]:
    if not adaptive:
        return []
    a = settings["adaptive"]
    lines = ["", "## Adaptive training designs", "",
             f"Sequential designs (surrogates.adaptive): a {a['n0']}-point Latin hypercube, then batches of "
             f"{a['batch']} points of largest GP predictive standard deviation (per output over its range), until "
             f"the {a['estimate']} estimate on the acquired points reaches R2 >= {a['target_r2']} on both outputs "
             f"or {a['budget']} points are spent. Estimate at the stopping point beside the R2 measured on the "
             "independent test design:", "",
             "| pair | points | rounds | stopped by | estimated R2 h_c | estimated R2 friction | test R2 gp h_c | "
             "test R2 gp friction | test R2 best family (worst output) |", "|---|---|---|---|---|---|---|---|---|"]
    for pair, d in adaptive.items():
        est, gp = d["estimate"], d["test_r2"].get("gp", {})
        best = max(d["test_r2"].items(), key=lambda kv: min(kv[1].values()))
        lines.append(f"| {pair} | {d['n_points']} | {d['rounds']} | {d['stopped']} | {est['h_c']['r2']:.6f} | "
                     f"{est['friction']['r2']:.6f} | {_fmt(gp.get('h_c'), '.6f')} | "
                     f"{_fmt(gp.get('friction'), '.6f')} | {best[0]} {min(best[1].values()):.6f} |")
    return lines


def _fmt(x: float, spec: str) -> str:
    return "n/a" if x is None or not np.isfinite(x) else format(x, spec)


def _rows_table(table: pd.DataFrame) -> list[str]:
    """The score rows of one setting as a Markdown table."""
    lines = ["| pair | paper R2 | paper RMSE | family | output | R2 | RMSE | NRMSE | MAE | max abs err | fit [s] | "
             "predict [ms] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        scale = 1e6 if r["output"] == "h_c" else 1.0
        unit = "um" if r["output"] == "h_c" else "N/m"
        lines.append(
            f"| {r['pair']} | {_fmt(r['paper_r2'], '.4f')} | {_fmt(r['paper_rmse'], '.5f')} | {r['family']} | "
            f"{r['output']} | {_fmt(r['r2'], '.6f')} | {_fmt(r['rmse'] * scale, '.4g')} {unit} | "
            f"{_fmt(r['nrmse'], '.2e')} | {_fmt(r['mae'] * scale, '.3g')} {unit} | "
            f"{_fmt(r['max_abs_error'] * scale, '.3g')} {unit} | {r['fit_time_s']:.2f} | "
            f"{1e3 * r['predict_time_s']:.2f} |")
    clipped = table[table["n_test_clipped"] > 0]
    lines += [""] if len(clipped) else []
    for _, r in clipped.iterrows():
        lines.append(f"- {r['pair']}, {r['family']}: {int(r['n_test_clipped'])} of {int(r['n'])} test predictions of "
                     f"h_c were negative (not physical) and are scored as 0.")
    return lines


def _best_table(table: pd.DataFrame, best: dict) -> list[str]:
    lines = ["| pair | best family | worst-output R2 | R2 >= 0.999 on both outputs |", "|---|---|---|---|"]
    for pair, fam in best.items():
        worst = _worst_r2(table, pair, fam)
        lines.append(f"| {pair} | {fam} | {worst:.6f} | {'yes' if worst >= R2_TARGET else 'no'} |")
    return lines


def _worst_r2(table: pd.DataFrame, pair: str, family: str) -> float:
    return float(table[(table["pair"] == pair) & (table["family"] == family)]["r2"].min())


def _dataset_lines(datasets: dict) -> list[str]:
    return [f"- `{name}`: {d['path']} ({d['n_rows']} rows, {d['n_ok']} ok, content hash "
            f"`{d['content_hash'][:16]}`, {'reused' if d['reused'] else 'sampled in this run'})"
            for name, d in datasets.items()]


def _score(table: pd.DataFrame, pair: str, family: str, output: str, column: str = "r2") -> float:
    rows = table[(table["pair"] == pair) & (table["family"] == family) & (table["output"] == output)]
    return float(rows[column].iloc[0]) if len(rows) else float("nan")


def _side_by_side(dynamic: Table1Setting, paper: Table1Setting | None, sentences: dict) -> list[str]:
    """Both settings per pair: the paper's figures, the seed's polynomial and the best family."""
    lines = ["## Both settings side by side", "",
             "| pair | paper R2 | paper RMSE | setting | rsm R2 h_c | rsm R2 friction | rsm NRMSE h_c | "
             "rsm NRMSE friction | best family | its worst-output R2 |", "|---|---|---|---|---|---|---|---|---|---|"]
    for pair in dynamic.best:
        ref = PAPER_TABLE1.get(pair, {})
        for label, st in (("paper's", paper), ("dynamic box", dynamic)):
            if st is None:
                continue
            t = st.table
            lines.append(
                f"| {pair} | {_fmt(ref.get('r2'), '.4f')} | {_fmt(ref.get('rmse'), '.5f')} | {label} | "
                + " | ".join(_fmt(_score(t, pair, "rsm", o), ".4f") for o in OUTPUTS) + " | "
                + " | ".join(_fmt(_score(t, pair, "rsm", o, "nrmse"), ".4f") for o in OUTPUTS)
                + f" | {st.best[pair]} | {_worst_r2(t, pair, st.best[pair]):.6f} |")
    lines += ["", "NRMSE = RMSE / range of the test outputs: the reading of the paper's RMSE on normalised "
              "outputs. `rsm` is the seed's 23-term polynomial (Eq. 14) on raw inputs and outputs.", ""]
    lines += [f"- {sentences[k]}" for k in ("paper", "dynamic") if k in sentences]
    return lines + [""]


def _paper_markdown(paper: Table1Setting) -> list[str]:
    """The section of the paper's own setting."""
    ops = ", ".join(f"{n:g} rpm / {t:g} N m" for n, t in paper.settings["operating_points"])
    lines = ["## The paper's own setting", "",
             "The seed's section 2.3: the ranges of R, SR, V, W extracted from the dynamics model, then a Latin "
             "hypercube over them. Here: the quasi-static kinematics (seed Eqs. 1-4) along the path of contact "
             f"at every operating point of the seed's studies ({ops}), no margin, every variable sampled "
             f"linearly; {paper.settings['n_train']} training and {paper.settings['n_test']} test points per pair "
             f"(seeds {TRAIN_SEED} / {TEST_SEED}).", "",
             "| pair | R [mm] | srr [-] | u_e [m/s] | w [kN/m] |", "|---|---|---|---|---|"]
    for pair, sp in paper.settings["spaces"].items():
        b = {v["name"]: (v["low"], v["high"]) for v in sp["variables"]}
        cell = {"R": 1e3, "srr": 1.0, "u_e": 1.0, "w": 1e-3}
        lines.append(f"| {pair} | " + " | ".join(f"{b[k][0] * f:.4g} - {b[k][1] * f:.4g}" for k, f in cell.items())
                     + " |")
    lines += ["", *(f"Note: {note}." for note in paper.settings.get("skipped_families", {}).values()), ""]
    lines += _rows_table(paper.table)
    lines += ["", "### Best family per pair (paper's setting)", "", *_best_table(paper.table, paper.best)]
    if "residuals_paper_rsm" in paper.files:
        lines += ["", "Residuals of the seed's polynomial on the test designs, per pair and output: "
                  "[residuals_paper_rsm.png](residuals_paper_rsm.png)."]
        lines += _load_trend(paper)
    lines += ["", "### Datasets (paper's setting)", "", *_dataset_lines(paper.datasets)]
    return lines


def _markdown(table: pd.DataFrame, best: dict, meets: bool, settings: dict, datasets: dict,
              adaptive: dict | None = None, curves: bool = False, paper: Table1Setting | None = None,
              sentences: dict | None = None) -> str:
    lines = ["# Table 1: accuracy of the TEHL surrogates on held-out test designs", ""]
    if sentences:
        dynamic = Table1Setting("dynamic", table, best, {}, meets, datasets, {}, settings)
        lines += _side_by_side(dynamic, paper, sentences)
        lines += ["## The loop's dynamic box", ""]
    size = ("adaptive training designs (sizes below)" if settings.get("adaptive")
            else f"Training designs of {settings['n_train']} points")
    lines += [
        f"{size[0].upper()}{size[1:]} and independent test Latin hypercubes of "
        f"{settings['n_test']} points per pair (seeds {TRAIN_SEED} / {TEST_SEED}); scores on the test rows whose "
        "oracle solve succeeded. RMSE and max |err| are in physical units (h_c in um, friction in N/m); "
        "NRMSE = RMSE / range of the test outputs.",
        "",
        "The paper's figures (Zheng et al. 2025, Table 1) are for its Eq. (14) polynomial, one R2 and one RMSE "
        "per pair without units or output; they are repeated on every row of their pair. `rsm` is the same "
        "23-term basis fitted here on raw inputs and outputs, reported as it comes out.",
        *(f"Note: {note}." for note in settings.get("skipped_families", {}).values()),
        "",
    ]
    lines += _rows_table(table)
    lines += ["", "## Best family per pair", "", *_best_table(table, best)]
    lines += ["", f"Target R2 >= {R2_TARGET} for h_c and friction on every pair: "
              f"**{'met' if meets else 'NOT met'}**."]
    lines += _adaptive_markdown(adaptive or {}, settings)
    if curves:
        lines += ["", "## Learning curves", "", "Test scores against the number of training points: "
                  "[learning_curves.csv](learning_curves.csv), "
                  + ", ".join(f"[{p}](learning_curves_{p}.png)" for p in settings["pairs"]) + "."]
    lines += ["", "## Datasets", "", *_dataset_lines(datasets)]
    if paper is not None:
        lines += ["", *_paper_markdown(paper)]
    lines.append("")
    return "\n".join(lines)


def _versus_paper(table: pd.DataFrame, output: str, pairs: list) -> str:
    """Whether the seed polynomial's R2 of one output reaches the paper's figure of each pair."""
    below = [p for p in pairs if _score(table, p, "rsm", output) < PAPER_TABLE1.get(p, {}).get("r2", -np.inf)]
    if not below:
        return "at or above the paper's R2 on every pair"
    return ("below the paper's R2 on every pair" if len(below) == len(pairs)
            else f"below the paper's R2 on {', '.join(below)}")


def _load_trend(paper: Table1Setting, family: str = "rsm") -> list[str]:
    """Per pair and output, the RMS residual of ``family`` on the heaviest third of the test loads over that on
    the lightest third: above 1, the error grows with the load."""
    lines = []
    for pair, (Xt, Yt, predictions) in paper.tests.items():
        if family not in predictions:
            return []
        w = Xt[:, INPUTS.index("w")]
        light, heavy = w <= np.quantile(w, 1 / 3), w >= np.quantile(w, 2 / 3)
        res = predictions[family] - Yt
        ratio = [np.sqrt(np.mean(res[heavy, j] ** 2) / np.mean(res[light, j] ** 2)) for j in range(len(OUTPUTS))]
        lines.append(f"| {pair} | " + " | ".join(f"{r:.2f}" for r in ratio) + " |")
    return ["", "RMS residual of the seed's polynomial on the heaviest third of the test loads over that on the "
            "lightest third (above 1: the error grows with the load w). Eq. (14) holds one product of SR and W "
            "(c21): a traction force that is w times a coefficient changing sign with srr needs higher products "
            "of the two, which the basis does not have.", "",
            "| pair | " + " | ".join(OUTPUTS) + " |", "|---|" + "---|" * len(OUTPUTS), *lines]


def setting_sentences(dynamic: Table1Setting, paper: Table1Setting | None) -> dict[str, str]:
    """One sentence per setting saying what its comparison shows, from its numbers."""
    out, ref = {}, [r["r2"] for r in PAPER_TABLE1.values()]
    for key, st in (("paper", paper), ("dynamic", dynamic)):
        if st is None or "rsm" not in set(st.table["family"]):
            continue
        rsm = {o: [_score(st.table, p, "rsm", o) for p in st.best] for o in OUTPUTS}
        verdict = "; ".join(f"{o} {_versus_paper(st.table, o, list(st.best))}" for o in OUTPUTS)
        worst = {p: _worst_r2(st.table, p, f) for p, f in st.best.items()}
        where = "In the paper's own setting" if key == "paper" else "On the loop's dynamic box"
        out[key] = (f"{where} the seed's polynomial scores R2 "
                    + ", ".join(f"{o} {min(v):.4f}-{max(v):.4f}" for o, v in rsm.items())
                    + f" over the pairs ({verdict}; the paper gives "
                    f"{min(ref):.4f}-{max(ref):.4f}),"
                    f" and the best family per pair ({', '.join(sorted(set(st.best.values())))}) reaches a "
                    f"worst-output R2 of {min(worst.values()):.5f}-{max(worst.values()):.5f}.")
    return out


def residual_files(paper: Table1Setting, out: Path, family: str = "rsm") -> dict:
    """The residual plot of ``family`` on the test designs of a setting (``residuals_<setting>_<family>.png``),
    coloured by the load per width; empty when the family was not scored."""
    panels = {}
    for pair, (Xt, Yt, predictions) in paper.tests.items():
        if family not in predictions:
            return {}
        for j, output in enumerate(OUTPUTS):
            panels[(pair, output)] = (Yt[:, j], predictions[family][:, j], Xt[:, INPUTS.index("w")])
    if not panels:
        return {}
    name = f"residuals_{paper.name}_{family.replace(':', '-').replace('+', '-')}"
    residual_plot(out / f"{name}.png", family, panels, colour_name="w")
    return {name: out / f"{name}.png"}


def build_table1(out_dir, n_train: int = 250, n_test: int = 100, gearbox=None, workers: int | None = None,
                 progress: bool = False, families: Sequence[str] = TABLE1_FAMILIES,
                 params: dict[str, dict] | None = None, oracle=None, adaptive: AdaptiveSettings | None = None,
                 curves: bool = True, paper_setting: bool = True, extra_jobs: Sequence[Job] = ()) -> Table1Result:
    """Build the Table 1 report.

    Parameters
    ----------
    out_dir : path
        Output folder (created); datasets go to ``<out_dir>/datasets`` and are reused when present.
    n_train, n_test : int
        Points of the training and of the independent test design per pair (both settings).
    gearbox : Gearbox, path or None
        Gear set (None = the embedded default).
    workers : int, optional
        Oracle worker processes (default: the DOE runner's choice).
    progress : bool
        Show the DOE progress bars.
    families : sequence of str
        Family specifications (see :func:`surrogates.compare.parse_family`).
    params : dict, optional
        Extra constructor parameters per family specification.
    oracle : callable, optional
        Module-level oracle for :func:`doe.sample.sample_dataset` (default: the TEHL solver).
    adaptive : AdaptiveSettings, optional
        Train on adaptive designs (:func:`surrogates.adaptive.adaptive_sample`) sized by their target accuracy
        instead of ``n_train``-point Latin hypercubes; the stopping estimate is reported beside the test R2
        (the dynamic box only; the paper's setting keeps its Latin hypercubes).
    curves : bool
        Write learning curves (:mod:`studies.learning_curves`) of the dynamic box: every family refitted on
        growing parts of the training design (the adaptive rounds, or nested prefixes of the Latin hypercube),
        scored on the test design.
    paper_setting : bool
        Also score every family in the seed's own setting (:func:`paper_spaces`: the quasi-static ranges of
        its studies, sampled linearly), on its own designs in ``<out_dir>/datasets/paper``, its models in
        ``<out_dir>/registry_paper.parquet``.
    extra_jobs : sequence of studies.job_pool.Job
        Other jobs for the same workers, run beside the designs and fits (results dropped; the main job
        compiles the dynamics kernels so).

    Returns
    -------
    Table1Result
        ``table``, ``best`` and ``best_model_ids`` are those of the dynamic box (the models of the loop);
        ``paper`` holds the paper's setting.
    """
    # the budget is checked before any sampling: families it cannot fit are skipped with a note
    families, skipped = feasible_families(families, int(n_train) if adaptive is None else adaptive.budget)
    if int(n_test) < 10:
        raise ValueError(f"n_test must be at least 10, {n_test} was given")
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    gb, pairs = _pairs(gearbox)
    run = _Run(out, gb, workers, progress, oracle, tuple(families), params, out / "registry.parquet")
    dyn = _Setting("dynamic", int(n_train), int(n_test), adaptive=adaptive, curves=curves)
    setups, paper_st = [dyn], None
    if paper_setting:
        paper_st, points, paper_skipped = _paper_setting(run, pairs, int(n_train), int(n_test))
        setups.append(paper_st)
    scored = {}

    def score(name: str, work: dict) -> None:  # as soon as a setting's fits are done, beside the other's jobs
        scored[name] = (_score_setting(run, pairs, dyn, work) if name == "dynamic"
                        else _score_paper(run, pairs, paper_st, points, paper_skipped, work))

    _sample_and_fit(run, pairs, setups, extra_jobs, on_setting=score)
    dynamic, paper = scored["dynamic"], scored.get("paper")
    settings = {"n_train": int(n_train), "n_test": int(n_test), "train_seed": TRAIN_SEED, "test_seed": TEST_SEED,
                "families": list(families), "skipped_families": skipped, "gearbox_hash": gb.content_hash(),
                "pairs": list(pairs), "adaptive": None if adaptive is None else adaptive.to_dict()}
    files, wall, sentences = _write_outputs(run, dynamic, paper, settings, t_start)
    return Table1Result(out_dir=out, table=dynamic.table, files=files, best=dynamic.best,
                        best_model_ids=dynamic.best_ids, registry=run.registry, meets_target=dynamic.meets,
                        wall_time=wall, adaptive=dynamic.adaptive, paper=paper, summary=sentences)


class _Run(NamedTuple):
    """What every setting of one Table 1 run shares."""

    out: Path
    gearbox: object
    workers: int | None
    progress: bool
    oracle: object
    families: tuple
    params: dict | None
    registry: Path


@dataclass(frozen=True)
class _Setting:
    """One setting of Table 1: its budget, its box per pair (None: the gearbox's dynamic design space), the
    subfolder of its datasets and the prefix of its plots."""

    name: str
    n_train: int
    n_test: int
    spaces: dict | None = None
    folder: str = ""
    adaptive: AdaptiveSettings | None = None
    curves: bool = False
    families: tuple | None = None  #: the families of this setting (None: the run's)

    @property
    def prefix(self) -> str:
        return "" if not self.folder else f"{self.folder}_"


@dataclass
class Table1Setting:
    """The scores of one setting of Table 1 (see :func:`build_table1`).

    ``table`` has one row per pair x family x output; ``best`` maps each pair to the family with the highest
    worst-output R2, ``best_ids`` to its registry id; ``meets`` says whether that family reaches R2 >= 0.999 on
    every output of every pair.
    """

    name: str
    table: pd.DataFrame
    best: dict
    best_ids: dict
    meets: bool
    datasets: dict
    files: dict
    settings: dict
    adaptive: dict = field(default_factory=dict)
    curve_rows: list = field(default_factory=list)
    tests: dict = field(default_factory=dict)  #: pair -> (X_test, Y_test, {family: predictions})


def _paper_setting(run: _Run, pairs, n_train: int, n_test: int) -> tuple[_Setting, list, dict]:
    """The paper's own setting (its boxes per pair), its operating points and the families it cannot fit."""
    families, skipped = feasible_families(run.families, n_train)
    spaces, points = paper_spaces(run.gearbox, pairs)
    return _Setting("paper", n_train, n_test, spaces=spaces, folder="paper", families=tuple(families)), points, skipped


def _score_paper(run: _Run, pairs, st: _Setting, points: list, skipped: dict, work: dict) -> Table1Setting:
    """The paper's own setting: its scores and residual plot; its models go to a registry of their own, so the
    loop's registry (and what reads its last model of a family) stays as it was."""
    paper = _score_setting(run._replace(families=st.families, registry=run.out / "registry_paper.parquet"),
                           pairs, st, work)
    paper.settings.update(registry="registry_paper.parquet", operating_points=[list(op) for op in points],
                          skipped_families=skipped, spaces={p: sp.to_dict() for p, sp in st.spaces.items()})
    paper.files.update(residual_files(paper, run.out))
    return paper


def paper_operating_points(gb) -> list[tuple[float, float]]:
    """The operating points (input speed [rpm], torque [N m]) of the seed's studies on ``gb``
    (:func:`studies.cases.cases_from_operating`): every case of every study, once."""
    cases = cases_from_operating(gb)
    return sorted({(c.speed_rpm, c.torque_nm) for study in cases.cases.values() for c in study})


def paper_spaces(gb, pairs) -> tuple[dict, list]:
    """The seed's own design space per pair: the quasi-static kinematics of its studies' operating points,
    no margin, sampled linearly (seed section 2.3; :func:`doe.space.operating_points_space`)."""
    points = paper_operating_points(gb)
    return {pair: operating_points_space(gb, pair, points) for pair in pairs}, points


def _score_setting(run: _Run, pairs, st: _Setting, work: dict) -> Table1Setting:
    """Register and score every family on every pair of one setting from its designs and fits (``work``, from
    :func:`_sample_and_fit`); write its parity plots."""
    rows, best, best_ids, files, summary, curve_rows, tests = [], {}, {}, {}, {}, [], {}
    datasets = work["datasets"]
    for pair in pairs:
        train, test, ad = work["designs"][pair]
        cmp, curve = work["fitted"][pair]
        table, predictions = _score_pair(run, pair, train, test, cmp)
        if ad is not None:
            summary[pair] = _adaptive_summary(ad, table)
        if curve is not None:
            curve_rows.append(curve)
        worst = table.groupby("family")["r2"].min()
        best[pair] = str(worst.idxmax())
        best_ids[pair] = dict(zip(table["family"], table["model_id"], strict=False))[best[pair]]
        Xt, Yt = test.xy(INPUTS, OUTPUTS)
        tests[pair] = (Xt, Yt, predictions)
        files.update(_parity_files(run.out, st.prefix, pair, Yt, predictions, cmp))
        rows.append(table)
    table = pd.concat(rows, ignore_index=True)[COLUMNS]
    meets = all(float(table[(table["pair"] == p) & (table["family"] == f)]["r2"].min()) >= R2_TARGET
                for p, f in best.items())
    settings = {"n_train": st.n_train, "n_test": st.n_test, "train_seed": TRAIN_SEED, "test_seed": TEST_SEED}
    return Table1Setting(st.name, table, best, best_ids, meets, datasets, files, settings, summary, curve_rows,
                         tests)


COLUMNS = ["pair", "paper_r2", "paper_rmse", "family", "output", "r2", "rmse", "nrmse", "mae", "max_abs_error",
           "n", "fit_time_s", "predict_time_s", "n_train", "n_test", "n_test_outside_box", "n_test_clipped",
           "model_id"]
"""The columns of a Table 1 row, in order."""


def sample_design(task: dict):
    """One design of Table 1, sampled serially, resumed or reused (module-level, for the job's workers):
    ``(dataset, reused)`` (:func:`_dataset`)."""
    return _dataset(task["pair"], task["n"], task["seed"], task["path"], task["gearbox"], 1, task["progress"],
                    task["oracle"], task["space"])


def _design_jobs(run: _Run, pair: str, st: _Setting, serial: bool) -> list[Job]:
    """The sampling jobs of a pair's training design (none when it is adaptive: made beforehand) and test design
    in one setting; the per-point progress is shown only when they run in this process."""
    folder = run.out / "datasets" / st.folder
    space = None if st.spaces is None else st.spaces[pair]
    common = {"pair": pair, "gearbox": run.gearbox, "oracle": run.oracle, "space": space,
              "progress": run.progress and serial}
    names = (("train", st.n_train, TRAIN_SEED), ("test", st.n_test, TEST_SEED))
    return [Job(f"{st.name}/{pair}/{name}", sample_design,
                {**common, "n": n, "seed": seed, "path": folder / f"{pair}-{name}-n{n}-seed{seed}.parquet"})
            for name, n, seed in names if not (name == "train" and st.adaptive is not None)]


def _adaptive_train(run: _Run, pair: str, st: _Setting):
    """The adaptive training design of a pair (sampled in this process with its own workers), as a job result."""
    ad, reused = _adaptive_dataset(pair, st.adaptive, run.out, run.gearbox, run.workers, run.progress, run.oracle)
    return ad.dataset, reused, ad


def _sample_and_fit(run: _Run, pairs, setups: Sequence[_Setting], extra_jobs: Sequence[Job] = (),
                    on_setting=None) -> dict:
    """Every design and fit of Table 1's settings as one graph of jobs on the job's workers
    (:func:`studies.job_pool.run_jobs`): a pair's fits start as soon as its two designs are done, before the next
    designs, so that no core waits for the slowest task of a step. Each design and fit is the same function of
    its inputs wherever it runs (seeded fits on one thread), so the datasets and scores do not depend on it.

    ``extra_jobs`` run on the same workers (their results are dropped; a detached one's is in its ``future``),
    e.g. compiling the kernels of a later step on one worker while the other compiles the oracle's.
    ``on_setting(name, work)`` is called in this process as soon as every fit of a setting is done (its scoring
    and plots go on while the workers run the other setting's jobs). Returns ``{setting: {"designs": {pair:
    (train, test, adaptive)}, "fitted": {pair: (comparison, curve)}, "datasets": records}}``."""
    work = {st.name: {"designs": {}, "fitted": {}, "datasets": {}} for st in setups}
    by_name = {st.name: st for st in setups}
    found: dict[str, tuple] = {}
    for st in setups:  # adaptive designs choose their points from their own fits: sequential, beforehand
        if st.adaptive is not None:
            for pair in pairs:
                found[f"{st.name}/{pair}/train"] = _adaptive_train(run, pair, st)
    with _pool(run.workers) as pool:
        jobs = [job for st in setups for pair in pairs for job in _design_jobs(run, pair, st, not pool.parallel)]
        n_fits = len(setups) * len(pairs)
        with steps(len(jobs) + n_fits, "table1 designs and fits", show=run.progress, unit="task") as bar:
            parts: dict[tuple, dict] = {}  # (setting, pair) -> {job key: result} of its fit jobs

            def done(key: str, result) -> list[Job]:
                if key in extra:
                    return []
                name, pair, what = key.split("/")
                if what.startswith("fit"):
                    mine = parts[(name, pair)]
                    mine[key] = result
                    if any(v is None for v in mine.values()):
                        return []
                    bar.update(1, f"{name}/{pair}/fit")
                    work[name]["fitted"][pair] = _assemble_fits(mine, found, name, pair)
                    if len(work[name]["fitted"]) == len(pairs):
                        _designs_of(work[name], found, name, pairs)
                        if on_setting is not None:
                            on_setting(name, work[name])
                    return []
                bar.update(1, key)
                found[key] = result
                return _fit_job(run, by_name[name], pair, found, work[name]["datasets"], parts)

            for key in list(found):  # adaptive training designs finished above
                name, pair, _ = key.split("/")
                jobs += _fit_job(run, by_name[name], pair, found, work[name]["datasets"], parts)
            extra = {job.key for job in extra_jobs}
            run_jobs(pool, [*extra_jobs, *jobs], done)
    return work


def _designs_of(work: dict, found: dict, name: str, pairs) -> None:
    """A setting's (train, test, adaptive result or None) per pair, from the finished design jobs."""
    for pair in pairs:
        train, test = found[f"{name}/{pair}/train"], found[f"{name}/{pair}/test"]
        work["designs"][pair] = (train[0], test[0], train[2] if len(train) > 2 else None)


def _pool(workers):
    """The active job pool (:func:`studies.job_pool.job_pool`), or one of this call's own."""
    pool = active_pool()
    return contextlib.nullcontext(pool) if pool is not None else job_pool(workers)


def _fit_job(run: _Run, st: _Setting, pair: str, found: dict, datasets: dict, parts: dict) -> list[Job]:
    """The fit jobs of a pair once both its designs are in ``found`` (recorded in ``datasets`` and checked; their
    keys in ``parts[(setting, pair)]``, see :func:`fit_jobs`)."""
    keys = [f"{st.name}/{pair}/{name}" for name in ("train", "test")]
    if not all(k in found for k in keys):
        return []
    (train, reused_tr, *_), (test, reused_te) = (found[k] for k in keys)
    if train.content_hash == test.content_hash:
        raise ValueError(f"{pair}: the test dataset is identical to the training dataset")
    for name, ds, reused in (("train", train, reused_tr), ("test", test, reused_te)):
        datasets[f"{pair}/{name}"] = {"path": _relative(ds.path, run.out), "n_rows": int(len(ds.frame)),
                                     "n_ok": ds.n_ok, "content_hash": ds.content_hash, "reused": reused}
        _check_enough_solves(pair, name, ds)
    families = list(run.families if st.families is None else st.families)
    task = {"pair": pair, "train": train, "test": test, "families": families, "params": run.params,
            "curves": st.curves}
    jobs = fit_jobs(f"{st.name}/{pair}/fit", task)
    parts[(st.name, pair)] = {job.key: None for job in jobs}
    return jobs


def fit_jobs(key: str, task: dict) -> list[Job]:
    """:func:`fit_pair` of a task as independent jobs (:func:`fit_part`), so that the workers share a pair's fits:
    the MLP (the longest fit) alone and the other families together at the full size, and with the learning
    curve each smaller size of the MLP alone and the other families' curve together
    (:func:`studies.learning_curves.table1_curve_parts`); the longest first. :func:`merge_fit_parts` gives
    :func:`fit_pair`'s result from theirs: every fit is the same function of its inputs, seeded, on one thread."""
    n_ok = int(task["train"].n_ok)
    kept, _ = feasible_families(task["families"], n_ok) if n_ok else ([], {})
    cold = [f for f in kept if parse_family(f)[0] in COLD_FAMILIES]
    groups = [g for g in ([[f] for f in cold] + [[f for f in kept if f not in cold]]) if g]
    specs = [("fit", g, None) for g in groups] or [("fit", list(task["families"]), None)]
    if task["curves"]:
        specs += [("curve", list(f), list(n)) for f, n in table1_curve_parts(task["train"], task["test"], kept)]
    return [Job(f"{key}:{i}", fit_part, {**task, "part": part, "part_families": fams, "sizes": sizes},
                priority=1) for i, (part, fams, sizes) in enumerate(specs)]


def _assemble_fits(results: dict, found: dict, name: str, pair: str) -> tuple:
    """``(comparison, curve)`` of a pair from its fit jobs' results (:func:`merge_fit_parts`)."""
    train, test = found[f"{name}/{pair}/train"][0], found[f"{name}/{pair}/test"][0]
    out = merge_fit_parts(pair, train, test, list(results.values()))
    return out["comparison"], out["curve"]


def _score_pair(run: _Run, pair: str, train, test, cmp):
    """Register the fitted families of one pair (``cmp``, :func:`fit_pair`); the table with the registry ids and
    the count of negative h_c predictions, and each family's test predictions."""
    Xt = test.xy(INPUTS, OUTPUTS)[0]
    paper = PAPER_TABLE1.get(pair, {})
    table = cmp.table.assign(pair=pair, paper_r2=paper.get("r2", np.nan), paper_rmse=paper.get("rmse", np.nan))
    ids = {}
    for spec, model in cmp.models.items():
        metrics = {"test": cmp.evaluations[spec].as_dict(), "test_dataset_hash": test.content_hash}
        ids[spec] = save_model(run.registry, model, pair=pair, dataset_hash=train.content_hash, metrics=metrics,
                               identity=dataset_identity(train.metadata))
    table["model_id"] = table["family"].map(ids)
    # test predictions of h_c that the model gave negative and that were returned as 0 (the seed's raw
    # polynomial far from its data); a positive prediction is never exactly 0
    predictions = {spec: _predict_quiet(m, Xt) for spec, m in cmp.models.items()}
    hc = OUTPUTS.index("h_c")
    zeros = {spec: int(np.sum(pred[:, hc] == 0.0)) for spec, pred in predictions.items()}
    table["n_test_clipped"] = [zeros[f] if o == "h_c" else 0 for f, o in zip(table["family"], table["output"],
                                                                               strict=True)]
    return table, predictions


def _parity_files(out: Path, prefix: str, pair: str, Yt, predictions: dict, cmp) -> dict:
    """One parity plot per output of a pair (``parity_<prefix><pair>_<output>.png``)."""
    files = {}
    for j, output in enumerate(OUTPUTS):
        preds = {spec: pred[:, j] for spec, pred in predictions.items()}
        r2 = {spec: cmp.evaluations[spec].score(output).r2 for spec in cmp.models}
        png = out / f"parity_{prefix}{pair}_{output}.png"
        parity_plot(png, pair, output, Yt[:, j], preds, r2)
        files[f"parity_{prefix}{pair}_{output}"] = png
    return files


def _write_outputs(run: _Run, dynamic: Table1Setting, paper: Table1Setting | None, settings: dict,
                   t_start: float) -> tuple[dict, float, dict]:
    """Write the learning curves, ``table1.csv`` (and ``table1_paper.csv``), ``table1.md`` and ``table1.json``;
    the written files, the wall time [s] and the sentence per setting."""
    out, files = run.out, dict(dynamic.files)
    if dynamic.curve_rows:
        files.update(write_learning_curves(pd.concat(dynamic.curve_rows, ignore_index=True), out, R2_TARGET))
    files["csv"] = out / "table1.csv"
    dynamic.table.to_csv(files["csv"], index=False)
    sentences = setting_sentences(dynamic, paper)
    if paper is not None:
        files.update(paper.files)
        files["paper_csv"] = out / "table1_paper.csv"
        paper.table.to_csv(files["paper_csv"], index=False)
    files["md"] = out / "table1.md"
    files["md"].write_text(_markdown(dynamic.table, dynamic.best, dynamic.meets, settings, dynamic.datasets,
                                     dynamic.adaptive, bool(dynamic.curve_rows), paper=paper, sentences=sentences))
    wall = time.perf_counter() - t_start
    files["json"] = out / "table1.json"
    payload = {"settings": settings, "paper_table1": PAPER_TABLE1, "rows": dynamic.table.to_dict(orient="records"),
               "best": dynamic.best, "best_model_ids": dynamic.best_ids, "meets_target": dynamic.meets,
               "r2_target": R2_TARGET, "datasets": dynamic.datasets, "registry": _relative(run.registry, out),
               "wall_time_s": wall, "adaptive": dynamic.adaptive, "summary": sentences,
               "paper_setting": None if paper is None else _setting_payload(paper, out)}
    files["json"].write_text(json.dumps(payload, indent=2, default=json_default))
    return files, wall, sentences


def _setting_payload(st: Table1Setting, out: Path) -> dict:
    """The JSON record of one setting."""
    return {"settings": st.settings, "rows": st.table.to_dict(orient="records"), "best": st.best,
            "best_model_ids": st.best_ids, "meets_target": st.meets, "datasets": st.datasets,
            "files": {k: _relative(v, out) for k, v in st.files.items()}}


def fit_pair(task: dict) -> dict:
    """Table 1's fits of one pair (module-level, for worker processes): every family fitted on the training design
    and scored on the test design (:func:`surrogates.compare.compare_families`), and the learning curve
    (:func:`studies.learning_curves.table1_curves`) when ``task["curves"]``."""
    pair, train, test, families = task["pair"], task["train"], task["test"], task["families"]
    X, Y = train.xy(INPUTS, OUTPUTS)
    Xt, Yt = test.xy(INPUTS, OUTPUTS)
    box = box_from_metadata(train.metadata, INPUTS)
    params = family_params(families, train.metadata, task["params"])
    with warnings.catch_warnings():  # a negative h_c returned as 0 is counted and stated in the report
        warnings.simplefilter("ignore", NonPhysicalWarning)
        cmp = compare_families(X, Y, Xt, Yt, families, box=box, params=params)
    curve = None
    if task["curves"]:
        curve = table1_curves(pair, train, test, families, cmp.table.assign(pair=pair), box=box, params=params)
    return {"comparison": cmp, "curve": curve}


def fit_part(task: dict) -> dict:
    """One job of :func:`fit_jobs` (module-level, for worker processes): ``task["part"]`` ``"fit"``, the families
    ``task["part_families"]`` fitted on the training design and scored (:func:`surrogates.compare.compare_families`),
    or ``"curve"``, their learning-curve fits at ``task["sizes"]``
    (:func:`studies.learning_curves.table1_curve_part`)."""
    pair, train, test, families = task["pair"], task["train"], task["test"], task["part_families"]
    box = box_from_metadata(train.metadata, INPUTS)
    params = family_params(task["families"], train.metadata, task["params"])
    if task["part"] == "curve":
        return {"part": "curve", "families": task["families"], "rows": table1_curve_part(
            pair, train, test, families, task["sizes"], box=box, params=params)}
    X, Y = train.xy(INPUTS, OUTPUTS)
    Xt, Yt = test.xy(INPUTS, OUTPUTS)
    with warnings.catch_warnings():  # a negative h_c returned as 0 is counted and stated in the report
        warnings.simplefilter("ignore", NonPhysicalWarning)
        cmp = compare_families(X, Y, Xt, Yt, families, box=box, params=params)
    return {"part": "fit", "families": task["families"], "curves": task["curves"], "comparison": cmp}


def merge_fit_parts(pair: str, train, test, results: Sequence[dict]) -> dict:
    """:func:`fit_pair`'s result from the results of its :func:`fit_jobs`: the comparisons' rows, models and
    evaluations in the order of the families, and the learning curve's rows as
    :func:`studies.learning_curves.table1_curves` orders them."""
    fits = [r for r in results if r["part"] == "fit"]
    families = fits[0]["families"]
    rank = {f: i for i, f in enumerate(families)}
    table = pd.concat([r["comparison"].table for r in fits], ignore_index=True)
    table = table.iloc[np.argsort(table["family"].map(rank).to_numpy(), kind="stable")].reset_index(drop=True)
    models = {f: m for r in fits for f, m in r["comparison"].models.items()}
    evals = {f: e for r in fits for f, e in r["comparison"].evaluations.items()}
    skipped = {f: n for r in fits for f, n in r["comparison"].skipped.items()}
    order = sorted(models, key=rank.get)
    cmp = Comparison(table=table, evaluations={f: evals[f] for f in order}, models={f: models[f] for f in order},
                     skipped=skipped)
    curve = None
    if fits[0]["curves"]:
        curve = merge_curve_parts(pair, train, test, families, cmp.table.assign(pair=pair),
                                  [r["rows"] for r in results if r["part"] == "curve"])
    return {"comparison": cmp, "curve": curve}


def _relative(path: Path, holder: Path) -> str:
    """A path as stored in a file of ``holder``: relative to that folder (the folder can be moved whole)."""
    return os.path.relpath(Path(path).resolve(), holder.resolve())


MIN_OK_FRACTION = 0.9  #: below this share of successful oracle solves a dataset is not used silently


def _check_enough_solves(pair: str, name: str, ds) -> None:
    """Refuse a dataset whose oracle solves mostly failed, naming the first failure."""
    n = len(ds.frame)
    if n and ds.n_ok >= MIN_OK_FRACTION * n:
        return
    failed = ds.frame[ds.frame["status"] != "ok"]
    reason = str(failed["reason"].iloc[0]) if len(failed) else "no rows"
    raise ValueError(f"{pair} {name} dataset {ds.path}: only {ds.n_ok} of {n} oracle solves succeeded "
                     f"(at least {MIN_OK_FRACTION:.0%} needed); first failure: {reason[:300]}")


def _predict_quiet(model, X):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        warnings.simplefilter("ignore", NonPhysicalWarning)  # counted as n_test_clipped
        return model.predict(X)

