"""Canonical JSON and content hashes: the one way tribodyn turns settings, descriptions and metadata into an
identity.

Every layer records what produced its results (the oracle's settings, a gearbox description, a dataset's
metadata, a registered model, a result file). Two records are the same identity exactly when their canonical
JSON is the same, so the hash does not depend on key order, formatting or the container types of numbers.
It lives at the bottom of the package graph because every layer above needs it.
"""

from __future__ import annotations

import hashlib
import json
import math
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["json_default", "canonical_json", "content_hash", "short_hash", "to_jsonable", "source_hash",
           "solver_source_hash", "PROJECT_ROOT"]

PROJECT_ROOT = Path(__file__).resolve().parents[1]
"""The folder that holds the project's packages (``tehl_solver``, ``dynamics``, ...)."""


def json_default(obj: Any) -> Any:
    """``default=`` hook of :func:`json.dumps` for numpy scalars and arrays, paths, sets and dataclass-like objects.

    Raises
    ------
    TypeError
        For any other type, naming it, so that an unexpected object is never hashed by its ``repr``.
    """
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    if hasattr(obj, "to_dict"):
        return obj.to_dict()
    raise TypeError(f"a value of type {type(obj).__name__} is not JSON serialisable")


def to_jsonable(obj: Any) -> Any:
    """A copy of ``obj`` made of dicts, lists, str, int, float, bool and None (non-finite floats become None).

    For result files read by tools that reject NaN and infinity in JSON.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (np.ndarray, np.generic, Path, set, frozenset)) or hasattr(obj, "to_dict"):
        return to_jsonable(json_default(obj))
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def canonical_json(obj: Any) -> str:
    """Compact JSON with sorted keys: equal content gives equal text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=json_default)


def content_hash(obj: Any, tag: str = "") -> str:
    """SHA-256 (hex) of the canonical JSON of ``obj``, optionally prefixed by a tag that separates kinds of records."""
    text = canonical_json(obj)
    payload = (tag + "\0" + text) if tag else text
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()


def short_hash(obj: Any, n: int = 16, tag: str = "") -> str:
    """The first ``n`` hex digits of :func:`content_hash`, for ids a person reads."""
    return content_hash(obj, tag)[:n]


def source_hash(root, packages) -> str:
    """SHA-256 over the Python source files of ``packages`` below ``root`` (relative paths and bytes, sorted): the
    identity of the code that computed a result."""
    digest = hashlib.sha256()
    for package in packages:
        for path in sorted((Path(root) / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
    return digest.hexdigest()


@lru_cache(maxsize=1)
def solver_source_hash() -> str:
    """:func:`source_hash` of this installation's ``tehl_solver`` (the oracle's code), computed once per process."""
    return source_hash(PROJECT_ROOT, ("tehl_solver",))
