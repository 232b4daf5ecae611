"""The design level of the gear system: sample a design file's space with true dynamic runs, fit and score system
surrogates of the responses, and the Sobol' indices of each response over the design variables (docs/design.md).

- :func:`sample_design`: a seeded Latin hypercube (:func:`doe.lhs.latin_hypercube`) over the design file's
  variables, run by :func:`doe.design_runs.evaluate_design` (true dynamic runs, one per scenario; local processes
  or Dask; resumable from its checkpoint), written as a design dataset (Parquet with provenance and content hash).
- :func:`fit_design`: the surrogate families (:func:`surrogates.compare.compare_families`: ``rsm``, ``gp``,
  ``mlp``) fitted on a training design and scored on an independent one (hold-out R2, RMSE, NRMSE per output),
  each registered (:func:`surrogates.registry.save_model`) with the datasets' and the design's provenance, and the
  Sobol' indices (:func:`surrogates.sensitivity.sobol_indices`) of each output from the family that predicts it
  best on the hold-out design.
- :func:`design_lubrication`: the film surrogates of a ``tehl`` design, checked against its base gearbox.

The outputs fitted by default are the design file's objective and constraint columns and, per scenario, the
responses they name (``<response>@<label>``). A response is not always a smooth function of the variables (the
peak-to-peak force near a resonance, the contact-loss share, which is zero over much of a box and jumps where the
teeth separate): the hold-out scores say how well each one is predicted; an output whose best hold-out R2 is
below :data:`SMOOTH_R2` is flagged, and a constant one (no R2) is reported as such.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from doe.design_file import DesignSpace, load_design, scenario_column
from doe.design_runs import design_provenance, evaluate_design, load_design_dataset, write_design_dataset
from doe.lhs import latin_hypercube
from studies.surrogate_models import surrogate_lubrication
from surrogates.compare import compare_families
from surrogates.registry import save_model
from surrogates.sensitivity import sobol_indices
from tehl_solver.provenance import json_default

__all__ = ["DEFAULT_DESIGN_FAMILIES", "SMOOTH_R2", "CONSTANT_SPAN", "design_lubrication", "sample_design",
           "design_outputs", "fit_design", "checkpoint_for", "design_fit"]

log = logging.getLogger(__name__)

DEFAULT_DESIGN_FAMILIES = ("rsm:quadratic", "gp", "mlp")
"""Families fitted by :func:`fit_design`: a complete quadratic response surface, the Gaussian process, the MLP."""
CONSTANT_SPAN = 1e-6
"""Relative range [-] on the test design at or below which an output counts as constant: what is left there is
round-off and solver tolerance (a backlash that never opens moves the forces by about 1e-9 of their size)."""
SMOOTH_R2 = 0.9
"""Best hold-out R2 below which an output is flagged as not well predicted (not smooth over the box, or too few
points for its features)."""


def design_lubrication(space: DesignSpace, *, allow_foreign: bool = False):
    """None for a dry design; for ``tehl`` the film surrogates of ``design.models`` checked against the base gearbox
    (:func:`studies.surrogate_models.surrogate_lubrication`), with the design's ``out_of_box`` policy."""
    if space.lubrication == "dry":
        return None
    return surrogate_lubrication(Path(space.models), gearbox=space.gearbox, allow_foreign=allow_foreign,
                                 out_of_box=space.out_of_box)


def checkpoint_for(out: str | Path) -> Path:
    """The checkpoint journal of a design written to ``out``: ``<out>.checkpoint.jsonl`` beside it."""
    out = Path(out)
    return out.with_name(out.name + ".checkpoint.jsonl")


def sample_design(design, n: int, seed: int, out: str | Path, *, workers: int | None = 1,
                  scheduler: str | None = None, resume: bool = False, allow_foreign: bool = False) -> dict:
    """Sample a design file's space on a Latin hypercube of ``n`` points with true dynamic runs.

    Parameters
    ----------
    design : path or DesignSpace
        The design file (:func:`doe.design_file.load_design`) or a checked design.
    n, seed : int
        Points (>= 2) and seed (>= 0) of the Latin hypercube; another seed gives an independent test design.
    out : path
        Parquet file of the design dataset; the checkpoint ``<out>.checkpoint.jsonl`` lives beside it while the
        run is going and is removed when the dataset is written.
    workers, scheduler :
        Local worker processes (1: in this process) or a Dask scheduler address.
    resume : bool
        Continue an interrupted run from its checkpoint.
    allow_foreign : bool
        With ``tehl``: use film surrogates trained for another gearbox (recorded).

    Returns
    -------
    dict
        ``out``, ``content_hash``, ``n_points``, ``n_ok``, ``n_failed``, ``seed``, the median wall time of a
        point [s], the objective's range over the ok points, the total wall time [s].
    """
    space = design if isinstance(design, DesignSpace) else load_design(design)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    lhs = latin_hypercube(n, space.d, seed)
    X = space.from_unit(lhs.unit)
    law = design_lubrication(space, allow_foreign=allow_foreign)
    t0 = time.perf_counter()
    checkpoint = checkpoint_for(out)
    frame = evaluate_design(space, X, lubrication=law, workers=workers, scheduler=scheduler,
                            checkpoint=checkpoint, resume=resume)
    wall = time.perf_counter() - t0
    meta = {**design_provenance(space, law), "sampler": lhs.to_dict(), "n_points": int(n), "seed": int(seed),
            "kind": "latin-hypercube"}
    digest = write_design_dataset(out, frame, meta)
    checkpoint.unlink(missing_ok=True)
    return _sample_report(space, frame, out, digest, seed, wall)


def _sample_report(space: DesignSpace, frame, out: Path, digest: str, seed: int, wall: float) -> dict:
    ok = frame[frame["status"] == "ok"]
    objective = ok["objective"].to_numpy(dtype=float) if len(ok) else np.zeros(0)
    return {"out": str(out), "content_hash": digest, "design": space.name, "design_hash": space.content_hash(),
            "n_points": int(len(frame)), "n_ok": int(len(ok)), "n_failed": int(len(frame) - len(ok)),
            "seed": int(seed), "scenarios": [s.label for s in space.scenarios],
            "median_point_wall_time_s": float(np.median(frame["wall_time"])) if len(frame) else math.nan,
            "objective_range": [float(objective.min()), float(objective.max())] if objective.size else None,
            "objective": None if space.objective is None else space.objective.to_dict(), "wall_time_s": wall}


def design_outputs(space: DesignSpace) -> list[str]:
    """The default outputs of the system surrogates: ``objective``, each constraint column, and the named
    responses per scenario."""
    out = (["objective"] if space.objective is not None else []) + [c.name for c in space.constraints]
    return out + [scenario_column(r, s) for s in space.scenarios for r in space.responses]


def _xy(frame, space: DesignSpace, outputs: Sequence[str]):
    ok = frame[frame["status"] == "ok"]
    X = ok[list(space.names)].to_numpy(dtype=float)
    Y = ok[list(outputs)].to_numpy(dtype=float)
    good = np.all(np.isfinite(Y), axis=1)
    return X[good], Y[good]


def _load_pair(space: DesignSpace, data, test):
    train, meta = load_design_dataset(data)
    held, test_meta = load_design_dataset(test)
    for name, m in (("--data", meta), ("--test", test_meta)):
        if m.get("design_hash") != space.content_hash():
            raise ValueError(f"{name} dataset was sampled for another design (design hash "
                             f"{str(m.get('design_hash'))[:12]}, this design {space.content_hash()[:12]}): sample it "
                             "again for this design file")
    if meta["content_hash"] == test_meta["content_hash"] or meta.get("seed") == test_meta.get("seed"):
        raise ValueError("the test design must be independent of the training design (another seed); the two "
                         "datasets have the same content or the same seed")
    return train, meta, held, test_meta


def fit_design(design, data, test, *, families: Sequence[str] = DEFAULT_DESIGN_FAMILIES,
               outputs: Sequence[str] | None = None, registry: str | Path | None = None, n_base: int = 1024,
               seed: int = 0) -> dict:
    """Fit system surrogates of a design's responses, score them on an independent design, register them.

    Parameters
    ----------
    design : path or DesignSpace
    data, test : path
        Training and test design datasets of this design (:func:`sample_design`, different seeds).
    families : sequence of str
        Family specifications (:func:`surrogates.compare.parse_family`).
    outputs : sequence of str, optional
        Columns to fit (default :func:`design_outputs`).
    registry : path, optional
        Registry file the models are appended to; None registers nothing.
    n_base : int
        Sobol' base sample (a power of 2); ``n_base (d + 2)`` surrogate evaluations per output.
    seed : int
        Seed of the Sobol' sequence.

    Returns
    -------
    dict
        ``scores`` (one row per family and output: hold-out r2, rmse, nrmse, fit time), ``best`` (output ->
        family, hold-out R2, flag), ``sobol`` (one row per output and variable), ``model_ids``, the sizes.
    """
    space = design if isinstance(design, DesignSpace) else load_design(design)
    outputs = list(outputs) if outputs is not None else design_outputs(space)
    train, meta, held, test_meta = _load_pair(space, data, test)
    missing = [c for c in outputs if c not in train.columns]
    if missing:
        raise ValueError(f"the datasets have no column {missing[0]!r}; valid outputs: objective, the constraint "
                         "columns and <response>@<scenario> columns")
    X, Y = _xy(train, space, outputs)
    Xt, Yt = _xy(held, space, outputs)
    if X.shape[0] < 3 or Xt.shape[0] < 2:
        raise ValueError(f"too few ok points to fit and score: {X.shape[0]} training, {Xt.shape[0]} test")
    comparison = compare_families(X, Y, Xt, Yt, families, box=space.bounds, output_names=outputs,
                                  params={f: {"input_names": list(space.names)} for f in families})
    model_ids = _register(registry, comparison, space, meta, test_meta) if registry is not None else {}
    best = _best(comparison, outputs, Yt)
    sobol = _sobol(comparison, space, best, n_base, seed)
    table = comparison.table
    return {"design": space.name, "design_hash": space.content_hash(), "n_train": int(X.shape[0]),
            "n_test": int(Xt.shape[0]), "train_hash": meta["content_hash"], "test_hash": test_meta["content_hash"],
            "outputs": outputs, "families": list(comparison.models), "skipped": dict(comparison.skipped),
            "scores": table[["family", "output", "r2", "rmse", "nrmse", "max_abs_error", "fit_time_s"]]
            .to_dict(orient="records"), "best": best, "sobol": sobol, "model_ids": model_ids,
            "registry": None if registry is None else str(registry), "smooth_r2": SMOOTH_R2}


def _best(comparison, outputs: Sequence[str], Y_test: np.ndarray) -> dict:
    """Per output: the family with the best hold-out R2, its R2 and RMSE, and a note where it falls short.

    An output whose range on the test design is at most :data:`CONSTANT_SPAN` of its magnitude is constant to
    round-off (e.g. a tip-relief amount with a zero relief length): its R2 says nothing, and no family is chosen.
    """
    out = {}
    for j, name in enumerate(outputs):
        rows = comparison.table[comparison.table["output"] == name]
        finite = rows[np.isfinite(rows["r2"].to_numpy(dtype=float))]
        y = Y_test[:, j]
        if finite.empty or np.ptp(y) <= CONSTANT_SPAN * np.max(np.abs(y)):
            out[name] = {"family": None, "r2": math.nan, "rmse": float(rows["rmse"].min()),
                         "note": f"constant on the test design (range {np.ptp(y):.3g}): no R2, no Sobol' indices"}
            continue
        row = finite.loc[finite["r2"].idxmax()]
        r2 = float(row["r2"])
        note = "" if r2 >= SMOOTH_R2 else f"best hold-out R2 {r2:.3f} < {SMOOTH_R2}: not smooth over the box"
        out[name] = {"family": str(row["family"]), "r2": r2, "rmse": float(row["rmse"]), "note": note}
    return out


def _sobol(comparison, space: DesignSpace, best: dict, n_base: int, seed: int) -> list[dict]:
    """First and total Sobol' indices of each output over the variables, from its best family."""
    rows = []
    for j, name in enumerate(comparison.table["output"].drop_duplicates()):
        family = best[name]["family"]
        if family is None:
            continue
        model = comparison.models[family]

        def predict(Z, model=model, j=j):
            return np.asarray(model.predict(Z), dtype=float).reshape(Z.shape[0], -1)[:, j]

        result = sobol_indices(predict, space.bounds.T, space.names, n_base=n_base, seed=seed, output_names=[name])
        rows += [{**r, "family": family} for r in result.rows()]
    return rows


def _register(registry, comparison, space: DesignSpace, meta: dict, test_meta: dict) -> dict:
    """Append every fitted model to the registry with its scores and the design's provenance."""
    identity = {"level": "design", "design_hash": space.content_hash(), "design_file_hash": space.file_hash(),
                "gearbox_hash": space.gearbox.content_hash(), "lubrication": space.lubrication,
                "film_models": meta.get("film_models"), "test_hash": test_meta["content_hash"],
                "variables": [v.to_dict() for v in space.variables]}
    ids = {}
    for spec, model in comparison.models.items():
        metrics = {"test": comparison.evaluations[spec].as_dict()}
        ids[spec] = save_model(registry, model, pair="design:" + space.name, dataset_hash=meta["content_hash"],
                               metrics=metrics, identity=identity)
    return ids


def design_fit(design, *, data=None, test=None, out=None, n_train: int = 40, n_test: int = 20, seed: int = 0,
               workers: int | None = 1, scheduler: str | None = None, families: Sequence[str] = DEFAULT_DESIGN_FAMILIES,
               outputs: Sequence[str] | None = None, registry: str | Path | None = None, n_base: int = 1024) -> dict:
    """``design fit``: fit on given datasets, or first sample a training and an independent test design.

    Without ``data`` and ``test``, ``out`` (a folder) receives ``train.parquet`` (Latin hypercube of ``n_train``
    points, ``seed``) and ``test.parquet`` (``n_test`` points, ``seed + 1``) from :func:`sample_design`; then
    :func:`fit_design`. With ``out``, the report is also written to ``out/fit.json``. The registry defaults to
    ``out/design-registry.parquet`` when ``out`` is given.
    """
    space = design if isinstance(design, DesignSpace) else load_design(design)
    if (data is None) != (test is None):
        raise ValueError("give both --data and --test (a training and an independent test design), or neither "
                         "(then both are sampled into --out)")
    out = None if out is None else Path(out)
    sampled = {}
    if data is None:
        if out is None:
            raise ValueError("--out (a folder) is needed to sample the training and test designs")
        out.mkdir(parents=True, exist_ok=True)
        data, test = out / "train.parquet", out / "test.parquet"
        for name, path, n, s in (("train", data, n_train, seed), ("test", test, n_test, seed + 1)):
            sampled[name] = sample_design(space, n, s, path, workers=workers, scheduler=scheduler)
    if registry is None and out is not None:
        registry = out / "design-registry.parquet"
    report = fit_design(space, data, test, families=families, outputs=outputs, registry=registry, n_base=n_base,
                        seed=seed)
    report.update({"data": str(data), "test": str(test), "sampled": sampled})
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "fit.json").write_text(json.dumps(report, default=json_default, indent=1))
        report["report"] = str(out / "fit.json")
    return report
