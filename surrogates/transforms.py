"""Column checks and input/output transforms shared by the surrogate families.

Helpers of :class:`surrogates.protocol.Surrogate`: column names, finite 2-D arrays, the selection of the
log-transformed columns and the scales of the asinh-transformed ones.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse

__all__ = ["LOG_INPUT_CANDIDATES", "ASINH_INPUT_DEFAULTS", "PER_LOAD_OUTPUT_DEFAULTS", "LOAD_INPUT", "column_names",
           "as_2d", "log_mask", "asinh_scales", "per_load_mask"]

LOG_INPUT_CANDIDATES: tuple[str, ...] = ("R", "u_e", "w")
"""Inputs that ``log_inputs="auto"`` takes the logarithm of when they are positive in the training data."""

ASINH_INPUT_DEFAULTS: dict[str, float] = {"srr": 1e-4}
"""Inputs that ``asinh_inputs="auto"`` maps through ``asinh(x / scale)``, with their scales. The traction of an
Eyring fluid is ``tau0 asinh(eta u_e srr / (h tau0))``: it rises steeply over |srr| ~ h tau0 / (eta u_e)
(1e-5 to 1e-3 in gear contacts) and grows only logarithmically beyond, so friction is close to linear in
``asinh(srr / scale)`` with a scale of that order, and nearly a step in srr itself."""


LOAD_INPUT = "w"
"""The input that ``per_load_outputs`` divides by: the load per unit face width [N/m]."""

PER_LOAD_OUTPUT_DEFAULTS: tuple[str, ...] = ("friction",)
"""Outputs that ``per_load_outputs="auto"`` models per unit load. The traction force of a lubricated line
contact is ``mu w``: over the loads of a gear mesh (a factor of 100-400 from the lightest to the heaviest pair)
the force spans as many decades as the load, while the traction coefficient ``mu`` changes by a factor of a few
(it saturates with the pressure of the Eyring limiting stress). A model of ``mu`` is smooth in log w; one of the
force must reproduce the factor ``w`` itself, and it misses at the heavy loads that dominate the force's
variance."""


def column_names(given, n: int, default: Sequence[str], prefix: str) -> tuple[str, ...]:
    """The given column names (one per column), else ``default`` when it fits, else ``prefix0, prefix1, ...``."""
    if given is not None:
        names = tuple(str(v) for v in given)
        if len(names) != n:
            raise ValueError(f"{prefix} names must have one entry per column ({n}), {len(names)} were given")
        return names
    if len(default) == n:
        return tuple(default)
    return tuple(f"{prefix}{i}" for i in range(n))


def as_2d(a, what: str) -> np.ndarray:
    """``a`` as a finite 2-D float array with at least one row and one column (a 1-D ``y`` becomes a column).

    Raises
    ------
    TypeError
        For a sparse matrix (sparse input is not supported).
    ValueError
        For complex, non-finite, empty or wrongly shaped data, naming ``what`` and the shape.
    """
    if scipy.sparse.issparse(a):
        raise TypeError(f"{what} is a sparse matrix; sparse input is not supported, pass a dense array")
    arr = np.asarray(a)
    if arr.dtype.kind == "c":
        raise ValueError(f"{what} must be real: Complex data not supported")
    arr = arr.astype(float, copy=False)
    if arr.ndim == 1 and what == "y":
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{what} must be a 2-D array of shape (n_samples, n_columns), got shape {arr.shape}; "
                         f"Reshape your data, e.g. with reshape(-1, 1) for one column or reshape(1, -1) for one row")
    if arr.shape[0] == 0:
        raise ValueError(f"{what} must have at least one row, 0 were given")
    if arr.shape[1] == 0:
        raise ValueError(f"{what} has 0 feature(s) (shape={arr.shape}) while a minimum of 1 is required.")
    if not np.all(np.isfinite(arr)):
        n_bad = int(np.sum(~np.isfinite(arr)))
        raise ValueError(f"{what} must be finite; it contains {n_bad} NaN/inf values")
    return arr


def log_mask(spec, names: tuple[str, ...], data: np.ndarray, candidates: Sequence[str] | None,
            what: str) -> np.ndarray:
    """Boolean mask of the columns to log-transform from a ``log_inputs``/``log_outputs`` specification."""
    n = len(names)
    positive = np.all(data > 0.0, axis=0)
    if spec is None or spec is False:
        return np.zeros(n, dtype=bool)
    if isinstance(spec, str):
        if spec != "auto":
            raise ValueError(f"{what} must be 'auto', None or a list of column names/indices, "
                             f"{spec!r} was given")
        if candidates is None:
            return positive.copy()
        return np.array([name in candidates for name in names], dtype=bool) & positive
    mask = np.zeros(n, dtype=bool)
    for item in spec:
        if isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            if not 0 <= int(item) < n:
                raise ValueError(f"{what} index must be in [0, {n - 1}], {item} was given")
            mask[int(item)] = True
        elif str(item) in names:
            mask[names.index(str(item))] = True
        else:
            raise ValueError(f"{what} entry {item!r} is not a column; valid names are {list(names)}")
    bad = mask & ~positive
    if np.any(bad):
        cols = [names[i] for i in np.flatnonzero(bad)]
        raise ValueError(f"{what} asks for the log of {cols}, which must be positive in the training data")
    return mask


def asinh_scales(spec, names: tuple[str, ...]) -> np.ndarray:
    """Per-column asinh scale (0 = no asinh transform) from an ``asinh_inputs`` specification."""
    scales = np.zeros(len(names))
    if spec is None or spec is False:
        return scales
    if isinstance(spec, str):
        if spec != "auto":
            raise ValueError(f"asinh_inputs must be 'auto', None or a mapping of column to scale, {spec!r} was given")
        spec = {k: v for k, v in ASINH_INPUT_DEFAULTS.items() if k in names}
    if not hasattr(spec, "items"):
        raise ValueError(f"asinh_inputs must be 'auto', None or a mapping of column to scale, {spec!r} was given")
    for key, scale in spec.items():
        if isinstance(key, (int, np.integer)) and 0 <= int(key) < len(names):
            i = int(key)
        elif str(key) in names:
            i = names.index(str(key))
        else:
            raise ValueError(f"asinh_inputs entry {key!r} is not a column; valid names are {list(names)}")
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"asinh_inputs scale of {names[i]!r} must be positive and finite, {scale!r} was given")
        scales[i] = float(scale)
    return scales


def per_load_mask(spec, input_names: tuple[str, ...], output_names: tuple[str, ...], X: np.ndarray
                  ) -> tuple[np.ndarray, int]:
    """Outputs to model per unit load (divided by :data:`LOAD_INPUT`) and the load column, from a
    ``per_load_outputs`` specification.

    ``"auto"`` takes :data:`PER_LOAD_OUTPUT_DEFAULTS` among the outputs when the inputs have a load column that
    is positive in the training data, and nothing otherwise; an explicit list needs that column.

    Returns
    -------
    mask : ndarray of bool, one per output
    load_column : int
        Index of the load input, -1 when the mask is empty.
    """
    mask = np.zeros(len(output_names), dtype=bool)
    if spec is None or spec is False:
        return mask, -1
    has_load = LOAD_INPUT in input_names
    positive = has_load and bool(np.all(X[:, input_names.index(LOAD_INPUT)] > 0.0))
    if isinstance(spec, str):
        if spec != "auto":
            raise ValueError(f"per_load_outputs must be 'auto', None or a list of output names, {spec!r} was given")
        if not positive:
            return mask, -1
        spec = [name for name in PER_LOAD_OUTPUT_DEFAULTS if name in output_names]
    for item in spec:
        if str(item) not in output_names:
            raise ValueError(f"per_load_outputs entry {item!r} is not an output; valid names are {list(output_names)}")
        mask[output_names.index(str(item))] = True
    if not mask.any():
        return mask, -1
    if not positive:
        raise ValueError(f"per_load_outputs {[output_names[i] for i in np.flatnonzero(mask)]} divides by the input "
                         f"{LOAD_INPUT!r}, which must be an input ({list(input_names)}) positive in the training data")
    return mask, input_names.index(LOAD_INPUT)
