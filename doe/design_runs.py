"""Design points of the gear system through true dynamic runs: one gearbox copy, one run per scenario.

The oracle of the design level (docs/design.md): a design point ``x`` of a :class:`doe.design_file.DesignSpace`
is the base gearbox with the gearbox variables' values (:meth:`~doe.design_file.DesignSpace.gearbox_at`, validated
like a file), run by :func:`dynamics.simulate.simulate` at each scenario's sun speed and torque; the responses of
each run are the flat ``<scope>.<quantity>`` numbers of :func:`dynamics.responses.system_responses`, stored per
scenario as ``<response>@<label>`` columns, and the objective and constraints of the design file are reduced from them
(:func:`doe.design_file.objective_and_constraints`).

:func:`evaluate_design` runs the points on the DOE's task runner (:func:`doe.sweep_runner.run_tasks`: in this
process, on local worker processes, each on one BLAS thread, or on a Dask cluster), in batches (two points per
local worker, :data:`DASK_BATCH` on Dask); each finished batch's rows are appended to a checkpoint journal
(:class:`doe.checkpoint.Journal`, keyed by the points, the design's content hash, the lubrication's provenance and
the code), so an interrupted run loses at most the batch in flight and ``resume=True`` runs only the rest. A
scenario whose integration diverges or is refused is recorded (NaN responses, ``status`` ``failed`` with the
reason), never raised. The rows are sorted by index; only the wall times are measurements.

:func:`write_design_dataset` / :func:`load_design_dataset` store a design as Parquet, replaced atomically
(:func:`doe.files.write_atomic`), with its metadata (the design, the design file's hash, the base gearbox's content
hash, the film models' ids for ``tehl``, the sampler) and a content hash of the rows that the loader verifies.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from doe.checkpoint import Journal, Memory, run_key
from doe.datahash import content_hash
from doe.design_file import DesignSpace, objective_and_constraints, scenario_column
from doe.files import read_hashed_frame, write_hashed_frame
from doe.sweep_runner import run_tasks
from dynamics.integrate import InstabilityError
from dynamics.kinematics import pairs_of
from dynamics.responses import QUANTITIES, system_responses
from dynamics.simulate import simulate
from tehl_solver.provenance import canonical_json

__all__ = ["DESIGN_METADATA_KEY", "run_responses", "design_point", "evaluate_design", "design_columns",
           "response_columns", "design_provenance", "write_design_dataset", "load_design_dataset", "BATCH_PER_WORKER",
           "DASK_BATCH"]

DESIGN_METADATA_KEY = b"tribodyn-design"
BATCH_PER_WORKER = 2
"""Points per local worker in one batch of :func:`evaluate_design` (a batch is journaled when it is done)."""
DASK_BATCH = 32
"""Points in one batch on a Dask cluster (whose size this process does not know)."""
_MEASURED = ("wall_time",)


def run_responses(result) -> dict[str, float]:
    """The flat responses of one dynamic run, ``<scope>.<quantity>`` [SI]: those the run recorded
    (:func:`dynamics.responses.system_responses`, ``result.responses``), computed here if it holds none."""
    return dict(result.responses) if result.responses is not None else system_responses(result)


def design_point(task: Mapping) -> dict:
    """One design point (module-level, for worker processes): its runs, responses and reduced numbers.

    ``task`` holds ``index``, ``x`` (the point, units of the gearbox file), ``space`` (a DesignSpace) and
    ``lubrication`` (None for dry, or a lubrication model of :func:`dynamics.simulate.simulate`).
    """
    start = time.perf_counter()
    space: DesignSpace = task["space"]
    x = np.asarray(task["x"], dtype=float)
    row: dict = {"index": int(task["index"]), **dict(zip(space.names, map(float, x), strict=True))}
    reasons = []
    try:
        gearbox = space.gearbox_at(x)
    except ValueError as exc:
        gearbox, reasons = None, [f"gearbox: {exc}"]
    for scenario in space.scenarios:
        speed, torque = space.operating_at(x, scenario)
        t0 = time.perf_counter()
        responses, result = {}, None
        if gearbox is not None:
            try:
                result = simulate(gearbox, speed, torque, duration=space.duration, lubrication=task["lubrication"])
                responses = run_responses(result)
            except (InstabilityError, ValueError) as exc:
                reasons.append(f"{scenario.label}: {type(exc).__name__}: {exc}"[:500])
        for name in response_columns(space):
            row[scenario_column(name, scenario)] = float(responses.get(name, math.nan))
        row.update(_out_of_box(result, scenario.label))
        row[f"wall_time@{scenario.label}"] = time.perf_counter() - t0
    objective, constraints = objective_and_constraints(space, row)
    row.update({"objective": objective, **constraints})
    row.update({"status": "failed" if reasons else "ok", "reason": "; ".join(reasons),
                "wall_time": time.perf_counter() - start})
    return row


def _out_of_box(result, label: str) -> dict[str, float]:
    """The film models' out-of-box shares of a lubricated run: the worst mesh's share of pair-steps whose load left
    the table's w range, and of positions with R, srr or u_e outside the box [-] (NaN: dry or failed)."""
    report = None if result is None else result.out_of_box
    worst = (report or {}).get("worst", {})
    return {f"out_of_box_load@{label}": float(worst.get("out_of_box", math.nan)),
            f"out_of_box_kinematic@{label}": float(worst.get("kinematic_fraction", math.nan))}


def response_columns(space: DesignSpace) -> tuple[str, ...]:
    """Every response a run of the design's gearbox gives (the names of :func:`run_responses`)."""
    pairs = pairs_of(space.gearbox)
    n_sets = int(space.gearbox.raw["layout"]["n_sets"])
    scopes = [f"{p}/{k}" for p in pairs for k in range(1, n_sets + 1)] + list(pairs) + ["gearbox"]
    return tuple(f"{s}.{q}" for q in QUANTITIES for s in scopes)


def design_columns(space: DesignSpace) -> list[str]:
    """The columns of a design frame, in order."""
    per_scenario = [scenario_column(r, s) for s in space.scenarios for r in response_columns(space)]
    per_scenario += [f"out_of_box_{kind}@{s.label}" for s in space.scenarios for kind in ("load", "kinematic")]
    return (["index", *space.names, *per_scenario, "objective", *(c.name for c in space.constraints),
             "status", "reason", "wall_time", *(f"wall_time@{s.label}" for s in space.scenarios)])


def design_provenance(space: DesignSpace, lubrication=None) -> dict:
    """What produced a design's rows: the design, its file hash, the gearbox, the film models (``tehl``)."""
    film = None
    if lubrication is not None and hasattr(lubrication, "provenance"):
        film = lubrication.provenance(pairs_of(space.gearbox))
    return {"design": space.to_dict(), "design_hash": space.content_hash(), "design_file_hash": space.file_hash(),
            "design_source": space.source, "gearbox_hash": space.gearbox.content_hash(),
            "gearbox_name": space.gearbox.name, "lubrication": space.lubrication, "film_models": film,
            "oracle": f"{design_point.__module__}.{design_point.__qualname__}"}


def _check_lubrication(space: DesignSpace, lubrication) -> None:
    if space.lubrication == "dry" and lubrication not in (None, "dry"):
        raise ValueError("the design is dry (design.lubrication = \"dry\"); a lubrication model was given")
    if space.lubrication == "tehl" and lubrication in (None, "dry"):
        raise ValueError("the design asks for lubrication = \"tehl\": give its film surrogates as a lubrication "
                         "model (studies.design_study builds it from design.models)")


def evaluate_design(space: DesignSpace, X, *, lubrication=None, workers: int | None = 1,
                    scheduler: str | None = None, checkpoint: str | Path | None = None, resume: bool = False,
                    first_index: int = 0, on_batch=None) -> pd.DataFrame:
    """True dynamic runs of the design points ``X`` (n, d), one per scenario; one row per point.

    Parameters
    ----------
    space : DesignSpace
    X : array-like of shape (n, d)
        Design points in the units of the gearbox file (inside ``space.bounds``).
    lubrication : None or object
        None for a dry design; for ``tehl`` the film surrogates' lubrication model (checked against the base
        gearbox by the caller).
    workers, scheduler :
        Local worker processes (1: in this process; None: every core) or a Dask scheduler address
        (:func:`doe.sweep_runner.run_tasks`).
    checkpoint : path, optional
        Journal of the finished points (see the module docstring); ``resume`` continues an interrupted run.
    first_index : int
        Index of the first point (a later batch of an adaptive design continues the indices).
    on_batch : callable, optional
        Called with (points done, n) after each batch.

    Returns
    -------
    pandas.DataFrame
        :func:`design_columns`, sorted by index.
    """
    X = space.check_points(X)
    _check_lubrication(space, lubrication)
    law = None if lubrication in (None, "dry") else lubrication
    settings = {"design": space.content_hash(), "lubrication": canonical_json(design_provenance(space, law))}
    key = run_key(X, settings, design_point) + (f"+{first_index}" if first_index else "")
    indices = range(first_index, first_index + X.shape[0])
    store = Journal(Path(checkpoint), key, indices, resume) if checkpoint is not None else Memory()
    try:
        todo = [{"index": i, "x": X[i - first_index].tolist(), "space": space, "lubrication": law}
                for i in indices if i not in store.rows]
        size = BATCH_PER_WORKER * (workers or os.cpu_count() or 1) if scheduler is None else DASK_BATCH
        for start in range(0, len(todo), size):
            batch = todo[start:start + size]
            for row in run_tasks(design_point, batch, workers=None if scheduler else workers, scheduler=scheduler):
                store.add(row)
            if on_batch is not None:
                on_batch(len(store.rows), len(indices))
    finally:
        store.close()
    return _frame(space, store.rows)


def _frame(space: DesignSpace, rows: Mapping[int, Mapping]) -> pd.DataFrame:
    columns = design_columns(space)
    frame = pd.DataFrame.from_records([rows[i] for i in sorted(rows)], columns=columns)
    for name in columns:
        frame[name] = frame[name].astype(int if name == "index" else object if name in ("status", "reason")
                                         else float)
    return frame


def _rows_hash(frame: pd.DataFrame) -> str:
    return content_hash(frame, [c for c in frame.columns if not c.startswith(_MEASURED)])


def write_design_dataset(path: str | Path, frame: pd.DataFrame, metadata: Mapping) -> str:
    """Write a design frame to Parquet (atomically) with its metadata and content hash; returns the hash.

    The content hash covers every column but the wall times (a rerun of the same design hashes alike).
    """
    return write_hashed_frame(path, frame, DESIGN_METADATA_KEY, {**dict(metadata), "columns": list(frame.columns)},
                              _rows_hash)


def load_design_dataset(path: str | Path) -> tuple[pd.DataFrame, dict]:
    """Read a design dataset of :func:`write_design_dataset`; a changed row is an error."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"design dataset {str(path)!r} does not exist or is not a file")
    return read_hashed_frame(path, DESIGN_METADATA_KEY, "design dataset", _rows_hash)
