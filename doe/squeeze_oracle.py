"""The transient (squeeze-film) oracle over a gear pair's design space: a DOE output of its own.

:func:`squeeze_oracle` is the oracle of :mod:`tehl_solver.squeeze` as the DOE calls an oracle (module level,
``oracle(inputs, settings, robust) -> dict``): one design point (R, srr, u_e, w) in, the film's compliance rate
c_film/k_film^2 per unit width [m^2 s/N] (datum-free, docs/squeeze.md) with c_film, k_film and the isothermal h_c
out. Each point is an isothermal steady solve and the linearised squeeze problem warm-started from it (about
0.03 s); the retry runs both on the fine grid.

The steady datasets (:mod:`doe.dataset`) have fixed result columns (:data:`tehl_solver.variables.RESULTS`) and
stay as they are: a squeeze design is sampled over the same design space (:func:`doe.space.design_space`, a
seeded Latin hypercube of :mod:`doe.lhs`) into a frame of its own (:data:`SQUEEZE_COLUMNS`), written to Parquet
with its metadata and a content hash (:func:`write_squeeze_dataset`, :func:`load_squeeze_dataset`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping

import numpy as np
import pandas as pd

from doe.files import read_hashed_frame, write_hashed_frame
from doe.lhs import latin_hypercube
from doe.oracle import register_oracle, solver_settings
from doe.point import failure_reason
from doe.space import DEFAULT_MARGINS, as_gearbox, design_space
from tehl_solver.contact import Contact
from tehl_solver.provenance import content_hash
from tehl_solver.solve import solve
from tehl_solver.squeeze import film_damping
from tehl_solver.variables import INPUTS

__all__ = ["SQUEEZE_OUTPUTS", "SQUEEZE_UNITS", "SQUEEZE_COLUMNS", "SQUEEZE_LOAD_MARGIN", "SQUEEZE_MARGINS",
           "squeeze_oracle", "sample_squeeze", "squeeze_design_space", "write_squeeze_dataset", "load_squeeze_dataset"]

SQUEEZE_LOAD_MARGIN = (0.8, 0.4)
"""The w margin of the squeeze designs (below, above), as shares of the quasi-static range: down to 0.2 of the
lightest quasi-static load, not 0.02 as the steady designs (:data:`doe.space.DYNAMIC_LOAD_MARGIN`). The squeeze
term is a low-frequency damper, least valid for a lightly loaded, just-engaging pair (docs/coupling.md), and its
rate grows steeply as the load falls; the explicit time step is bounded by the largest rate in the tables
(:func:`dynamics.integrate.squeeze_damping_rate`), which at 0.02 of the lightest load made the squeeze study's runs
hundreds of times slower. Lighter loads read the rate at the box's lightest load (the queries are clipped to it).
The squeeze study's steady designs take the same margin, so that its film tables start where its damping tables do."""

SQUEEZE_MARGINS = {**DEFAULT_MARGINS, "w": SQUEEZE_LOAD_MARGIN}
"""The margins of the squeeze study's designs (:func:`doe.space.design_space`)."""

SQUEEZE_OUTPUTS = ("compliance_rate", "c_film", "k_film", "h_c")
"""The scalars of one squeeze point: c_film/k_film^2 [m^2 s/N] (the surrogate output), c_film [N s/m^2] and
k_film [N/m^2] at the datum R, and the isothermal central film thickness h_c [m]."""
SQUEEZE_UNITS = {"compliance_rate": "m^2 s/N", "c_film": "N s/m^2", "k_film": "N/m^2", "h_c": "m"}
SQUEEZE_COLUMNS = ("index", *INPUTS, *SQUEEZE_OUTPUTS, "status", "reason", "attempts", "wall_time")
_METADATA_KEY = b"tribodyn-squeeze"


def squeeze_design_space(gearbox, pair: str):
    """The design space of the squeeze study's designs: :func:`doe.space.design_space` with
    :data:`SQUEEZE_MARGINS` (the sampling scales as the steady designs')."""
    return design_space(gearbox, pair, margin=SQUEEZE_MARGINS)


@register_oracle
def squeeze_oracle(inputs: Mapping, settings: Mapping, robust: bool) -> dict:
    """The film damping of one design point (isothermal Newtonian, :func:`tehl_solver.squeeze.film_damping`).

    Parameters
    ----------
    inputs : mapping
        ``R`` [m], ``srr`` [-], ``u_e`` [m/s], ``w`` [N/m].
    settings : mapping
        ``lubricant``, ``solids``, ``T0`` [K], ``grid`` (resolved :func:`doe.oracle.solver_settings`; the
        thermal and rheology keys do not apply).
    robust : bool
        Retry: both solves on the ``"fine"`` grid.

    Returns
    -------
    dict
        :data:`SQUEEZE_OUTPUTS` and ``iterations``.
    """
    grid = "fine" if robust else settings.get("grid")
    solids = settings.get("solids", "steel")
    solids = solids if isinstance(solids, str) else tuple(solids)
    R, srr, u_e, w = (float(inputs[name]) for name in ("R", "srr", "u_e", "w"))
    T0 = float(settings["T0"])
    steady = solve(Contact(R=R, u_e=u_e, srr=srr, w=w, T0=T0), settings["lubricant"], solids, thermal=False,
                   grid=grid, robust=bool(robust))
    fd = film_damping(R, srr, u_e, w, settings["lubricant"], solids, T0=T0, grid=grid, initial=steady)
    return {"compliance_rate": fd.compliance_rate, "c_film": fd.c_film, "k_film": fd.k_film, "h_c": fd.h_c,
            "iterations": int(steady.iterations) + int(fd.iterations)}


def _point(index: int, x: np.ndarray, settings: Mapping) -> dict:
    """One row: the oracle with one robust retry; a failure is recorded, not raised."""
    start = time.perf_counter()
    point = dict(zip(INPUTS, map(float, x), strict=True))
    reasons = []
    for attempt, robust in ((1, False), (2, True)):
        try:
            out = squeeze_oracle(point, settings, robust)
            values = {k: float(out[k]) for k in SQUEEZE_OUTPUTS}
            if not (math.isfinite(values["compliance_rate"]) and values["compliance_rate"] > 0):
                raise ValueError(f"non-positive compliance rate {values['compliance_rate']!r}")
            return {"index": index, **point, **values, "status": "ok", "reason": "", "attempts": attempt,
                    "wall_time": time.perf_counter() - start}
        except Exception as exc:  # noqa: BLE001 - every failure of the oracle is recorded, not raised
            reasons.append(("robust retry: " if robust else "first attempt: ") + failure_reason(exc))
    return {"index": index, **point, **dict.fromkeys(SQUEEZE_OUTPUTS, math.nan), "status": "failed",
            "reason": "; ".join(reasons), "attempts": 2, "wall_time": time.perf_counter() - start}


def sample_squeeze(pair: str, n: int, seed: int, *, gearbox=None, margin=None, scales=None,
                   settings: Mapping | None = None, progress: Callable[[int, int], None] | None = None
                   ) -> tuple[pd.DataFrame, dict]:
    """Sample the squeeze oracle over a pair's design space (serially, one BLAS thread per solve).

    Parameters
    ----------
    pair : str
        ``sun-planet``, ``planet-planet`` (dual-star only) or ``planet-ring``.
    n, seed : int
        Points (>= 2) and seed (>= 0) of the Latin hypercube; another seed gives an independent test design.
    gearbox : Gearbox, path or None
        The gearbox (None: the embedded default); supplies the oil and its inlet temperature.
    margin, scales :
        As for :func:`doe.space.design_space`; ``margin`` None: :data:`SQUEEZE_MARGINS`.
    settings : mapping, optional
        Overrides of :data:`doe.oracle.DEFAULT_SETTINGS` (``grid``, ``lubricant``, ``solids``, ``T0``).
    progress : callable, optional
        Called with (points done, n) after each point.

    Returns
    -------
    (pandas.DataFrame, dict)
        The rows (:data:`SQUEEZE_COLUMNS`, sorted by index) and the metadata (pair, design space, sampler,
        settings, gearbox hash, oracle name).
    """
    gb = as_gearbox(gearbox)
    space = design_space(gb, pair, margin=SQUEEZE_MARGINS if margin is None else margin, scales=scales)
    design = latin_hypercube(n, len(INPUTS), seed)
    points = space.from_unit(design.unit)
    solver = solver_settings(settings, gearbox=gb)
    rows = []
    for i, x in enumerate(points):
        rows.append(_point(i, x, solver))
        if progress is not None:
            progress(i + 1, len(points))
    frame = pd.DataFrame.from_records(rows, columns=list(SQUEEZE_COLUMNS))
    metadata = {"pair": pair, "n_points": int(n), "seed": int(seed), "design_space": space.to_dict(),
                "sampler": design.to_dict(), "solver": solver, "gearbox_hash": gb.content_hash(),
                "gearbox_name": gb.name, "oracle": f"{squeeze_oracle.__module__}.{squeeze_oracle.__qualname__}",
                "inputs": list(INPUTS), "outputs": list(SQUEEZE_OUTPUTS), "units": SQUEEZE_UNITS}
    return frame, metadata


def _rows_hash(frame: pd.DataFrame) -> str:
    cols = [c for c in SQUEEZE_COLUMNS if c != "wall_time"]  # the wall time is a measurement
    return content_hash(json.loads(frame[cols].to_json(orient="split", double_precision=15)), tag="squeeze-rows")


def write_squeeze_dataset(path, frame: pd.DataFrame, metadata: Mapping) -> str:
    """Write a squeeze design to Parquet with its metadata and content hash; returns the hash."""
    missing = [c for c in SQUEEZE_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"frame lacks the squeeze columns {missing}")
    return write_hashed_frame(path, frame[list(SQUEEZE_COLUMNS)], _METADATA_KEY, metadata, _rows_hash)


def load_squeeze_dataset(path) -> tuple[pd.DataFrame, dict]:
    """Read a squeeze design written by :func:`write_squeeze_dataset`; a changed row is an error."""
    return read_hashed_frame(path, _METADATA_KEY, "squeeze dataset", _rows_hash)
