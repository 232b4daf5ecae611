"""The training identity of a dataset, and of the surrogates fitted on it.

A surrogate reproduces the oracle only for the gearbox, pair, lubricant, solids, oil inlet temperature and
solver settings its training design was run with. :func:`dataset_identity` reads that identity from a
dataset's metadata (beside the design-space box, the dataset's content hash and the oracle that produced it);
:func:`run_identity` states what a run on a gearbox needs; :func:`identity_mismatches` names every difference,
so that a consumer can refuse a model trained for something else with one clear line.
"""

from __future__ import annotations

from collections.abc import Mapping

from doe.oracle import materials_record, solver_settings

__all__ = ["MATCHED_KEYS", "dataset_identity", "run_identity", "identity_mismatches"]

MATCHED_KEYS = ("gearbox_hash", "pair", "lubricant", "solids", "T0", "thermal", "rheology")
"""What must agree between a model's training identity and a run; the rest of an identity is a record."""

_LABELS = {
    "gearbox_hash": "gearbox (content hash)",
    "pair": "gear pair",
    "lubricant": "lubricant",
    "solids": "solids",
    "T0": "oil inlet temperature [K]",
    "thermal": "thermal solve",
    "rheology": "rheology",
}


def dataset_identity(metadata: Mapping) -> dict:
    """The training identity recorded in a dataset's metadata (see :mod:`doe.dataset`)."""
    solver = dict(metadata.get("solver", {}))
    space = dict(metadata.get("design_space", {}))
    return {
        "gearbox_hash": metadata.get("gearbox_hash"),
        "gearbox_name": metadata.get("gearbox_name"),
        "pair": metadata.get("pair"),
        "lubricant": metadata.get("lubricant"),
        "solids": metadata.get("solids"),
        "T0": solver.get("T0"),
        "thermal": solver.get("thermal"),
        "rheology": solver.get("rheology"),
        "box": {v["name"]: [v["low"], v["high"]] for v in space.get("variables", [])},
        "dataset_hash": metadata.get("content_hash"),
        "oracle": metadata.get("oracle"),
        "oracle_version": metadata.get("package_version"),
        "oracle_source": metadata.get("solver_source"),  # hash of the solver's code (recorded, not matched)
    }


def run_identity(gearbox, pair: str, solver_overrides: Mapping | None = None) -> dict:
    """What a run on ``gearbox`` needs of the model of ``pair`` (the keys of :data:`MATCHED_KEYS`)."""
    settings = solver_settings(solver_overrides, gearbox=gearbox)
    materials = materials_record(settings)
    return {
        "gearbox_hash": gearbox.content_hash(),
        "pair": pair,
        "lubricant": materials["lubricant"],
        "solids": materials["solids"],
        "T0": float(settings["T0"]),
        "thermal": bool(settings["thermal"]),
        "rheology": str(settings["rheology"]),
    }


def _describe(key: str, value) -> str:
    if key == "gearbox_hash" and isinstance(value, str):
        return value[:16]
    if key in ("lubricant",) and isinstance(value, Mapping):
        return str(value.get("name"))
    if key == "solids" and isinstance(value, list):
        return "/".join(str(s.get("name")) for s in value if isinstance(s, Mapping))
    return repr(value)


def identity_mismatches(model_identity: Mapping | None, expected: Mapping) -> list[str]:
    """Every matched key on which a model's identity differs from a run's, as readable phrases."""
    if not model_identity:
        return ["the model records no training identity (it was not fitted on a tribodyn dataset)"]
    out = []
    for key in MATCHED_KEYS:
        have, want = model_identity.get(key), expected.get(key)
        if have != want:
            detail = f"{_describe(key, have)} against {_describe(key, want)}"
            if key in ("lubricant", "solids") and _describe(key, have) == _describe(key, want):
                detail = f"{_describe(key, have)} with other properties"
            out.append(f"{_LABELS[key]}: trained on {detail} of this run")
    return out
