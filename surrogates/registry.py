"""A Parquet registry of fitted surrogates: one row per model, no pickles.

Columns of a row:

- ``id``: first 16 hex digits of the content hash (:func:`tehl_solver.provenance.content_hash`) of family,
  pair, inputs, outputs, hyperparameters, parameter digest and dataset hash
  (the content; creation time and metrics excluded).
- ``format_version``: :data:`FORMAT_VERSION`; a file of another version is refused with
  :class:`RegistryFormatError`.
- ``family``: ``rsm``, ``gp`` or ``mlp``; ``pair``: gear pair of the training data (may be empty).
- ``inputs``, ``outputs``: JSON lists of column names.
- ``hyperparameters``: JSON of ``get_params()`` (the constructor arguments).
- ``parameters``: the fitted arrays (:meth:`Surrogate.get_state`) as an uncompressed ``.npz`` archive (see
  :func:`pack_arrays`), read back with ``np.load(allow_pickle=False)``. Only boolean, integer and floating
  dtypes are accepted when reading; nothing in it can execute code.
- ``parameters_sha256``: sha256 of the ``parameters`` bytes.
- ``dataset_hash``: content hash of the training dataset.
- ``identity``: JSON of the training identity (gearbox hash, pair, lubricant, solids, oil inlet temperature,
  solver settings, design-space box, dataset hash, oracle and its version; see :mod:`doe.identity`); ``{}`` for
  a model fitted on bare arrays. A loaded model carries it as ``identity_`` and its registry id as ``model_id_``.
- ``metrics``: JSON of the scores recorded with the model (may be ``{}``).
- ``created``: ISO-8601 UTC time of registration.
- ``versions``: JSON of library versions (python, numpy, scipy, scikit-learn, torch, tribodyn).
- ``row_hash``: content hash of every other column but ``parameters`` (covered by its digest); a row whose
  hash, parameter digest or id does not match its content is refused on loading (:class:`RegistryIntegrityError`).

The hashes detect accidental or naive edits; they are not a signature against someone who recomputes them.

Concurrent writers (several ``tribodyn fit`` into one file) are serialised by the writer lock of
:func:`doe.files.writer_lock`: each writer takes the lock, re-reads the file, merges its row and replaces the file
atomically (:func:`doe.files.write_atomic`: a temporary file in the same folder, flushed to disk, then renamed).
The lock file ``.<name>.lock`` exists only while a writer holds or waits for the lock; the last writer deletes
it. A failed write (a full disk) removes its temporary file and the lock file: the folder is left as it was. A
temporary file left by a writer that was killed is removed by the next writer.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import io
import json
import platform
import zipfile
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from doe.files import is_unreadable, lock_file, read_parquet, write_atomic, writer_lock
from tehl_solver.provenance import canonical_json, content_hash

from .ensemble import Ensemble
from .families import FAMILIES, make_model
from .protocol import Surrogate

__all__ = [
    "FORMAT_VERSION", "COLUMNS", "RegistryIntegrityError", "RegistryFormatError", "pack_arrays", "unpack_arrays",
    "library_versions", "model_row", "verify_row", "model_from_row", "save_model", "load_model", "ModelRecord",
    "model_record", "list_models", "ModelNotFoundError", "LOCK_TIMEOUT_S", "lock_path", "check_registry",
]

FORMAT_VERSION = 2
"""Layout of a registry file. Version 1 stored the parameters in a project-specific tensor container and had
no ``format_version`` column; version 2 stores them as an ``.npz`` archive."""

COLUMNS = ("id", "format_version", "family", "pair", "inputs", "outputs", "hyperparameters", "parameters",
           "parameters_sha256", "dataset_hash", "identity", "metrics", "created", "versions", "row_hash")
_ALLOWED_KINDS = "biuf"
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)
"""Fixed time stamp of the archive members, so that equal arrays give equal bytes (and ids)."""


class RegistryIntegrityError(ValueError):
    """A registry row does not match its hashes (tampered or corrupted)."""


class RegistryFormatError(ValueError):
    """A registry file was written in another format version than :data:`FORMAT_VERSION`."""


class ModelNotFoundError(KeyError, ValueError):
    """No model (or more than one) in the registry matches an id or id prefix (a user error, not a bug)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


LOCK_TIMEOUT_S = 120.0
"""How long a writer waits for the registry's lock before giving up [s] (a write takes well under a second)."""


# ---------------------------------------------------------------------------------------------- arrays
def pack_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    """Named bool/int/float arrays as the bytes of an uncompressed ``.npz`` archive (``np.load`` reads it).

    The archive is the one :func:`numpy.savez` writes (one ``<name>.npy`` member per array, in the ``.npy``
    format of :func:`numpy.lib.format.write_array`), with the members in sorted order and a fixed time stamp,
    so that the bytes, and the parameter digest and model id made from them, depend on the arrays alone.
    """
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name in sorted(arrays):
            arr = np.asarray(arrays[name])
            if arr.dtype.kind not in _ALLOWED_KINDS:
                raise TypeError(f"array {name!r} has dtype {arr.dtype}, only bool/int/float arrays can be stored")
            with archive.open(zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_TIME), "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.ascontiguousarray(arr), allow_pickle=False)
    return buffer.getvalue()


def unpack_arrays(blob: bytes) -> dict[str, np.ndarray]:
    """Inverse of :func:`pack_arrays` through ``np.load(allow_pickle=False)``; only bool/int/float arrays."""
    try:
        with np.load(io.BytesIO(bytes(blob)), allow_pickle=False) as archive:
            out = {name: archive[name].copy() for name in archive.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise RegistryIntegrityError(f"parameters are not an .npz archive of numeric arrays ({exc})") from None
    for name, arr in out.items():
        if arr.dtype.kind not in _ALLOWED_KINDS:
            raise RegistryIntegrityError(f"array {name!r} has dtype {arr.dtype}, which is not allowed")
    return out


# ---------------------------------------------------------------------------------------------- rows
def library_versions() -> dict[str, str]:
    """Versions of the libraries that fitted a model."""
    return dict(_installed_versions())


@functools.lru_cache(maxsize=1)
def _installed_versions() -> tuple[tuple[str, str], ...]:
    """:func:`library_versions`, read once per process: each read parses seven packages' metadata files (about
    20 ms of CPU time per saved model), and the installed versions do not change while a process runs."""
    out = [("python", platform.python_version())]
    for pkg in ("numpy", "scipy", "scikit-learn", "torch", "pandas", "pyarrow", "tribodyn"):
        try:
            out.append((pkg, version(pkg)))
        except PackageNotFoundError:
            out.append((pkg, "not installed"))
    return tuple(out)


def _content_id(row: dict) -> str:
    keys = ("family", "pair", "inputs", "outputs", "hyperparameters", "parameters_sha256", "dataset_hash",
            "identity")
    return content_hash({k: row[k] for k in keys})[:16]


def _row_hash(row: dict) -> str:
    return content_hash({k: row[k] for k in COLUMNS if k not in ("row_hash", "parameters")})


def model_row(model: Surrogate, *, pair: str = "", dataset_hash: str = "",
              metrics: dict | None = None, identity: dict | None = None) -> dict:
    """The registry row of a fitted model (a dict with the :data:`COLUMNS`)."""
    blob = pack_arrays(model.get_state())
    row = {
        "format_version": FORMAT_VERSION,
        "family": model.family,
        "pair": str(pair or ""),
        "inputs": canonical_json(list(model.input_names_)),
        "outputs": canonical_json(list(model.output_names_)),
        "hyperparameters": canonical_json(model.get_params(deep=False)),
        "parameters": blob,
        "parameters_sha256": hashlib.sha256(blob).hexdigest(),
        "dataset_hash": str(dataset_hash or ""),
        "identity": canonical_json(identity or {}),
        "metrics": canonical_json(metrics or {}),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": canonical_json(library_versions()),
    }
    row["id"] = _content_id(row)
    row["row_hash"] = _row_hash(row)
    return row


def verify_row(row: dict) -> None:
    """Raise :class:`RegistryIntegrityError` unless the row's hashes and id match its content."""
    blob = bytes(row["parameters"])
    if hashlib.sha256(blob).hexdigest() != row["parameters_sha256"]:
        raise RegistryIntegrityError(f"model {row['id']}: the fitted parameters do not match their sha256; "
                                     f"the row was modified after registration")
    if _row_hash(row) != row["row_hash"]:
        raise RegistryIntegrityError(f"model {row['id']}: the row hash does not match its content; "
                                     f"the row was modified after registration")
    if _content_id(row) != row["id"]:
        raise RegistryIntegrityError(f"model {row['id']}: the id does not match the model's content")


def _tuples_back(cls, params: dict) -> dict:
    """JSON has no tuples: give back tuples where the constructor's default is one (hidden, bounds, ...)."""
    defaults = inspect.signature(cls.__init__).parameters
    return {key: tuple(value) if isinstance(value, list) and key in defaults
            and isinstance(defaults[key].default, tuple) else value for key, value in params.items()}


def _ensemble_from(params: dict) -> Ensemble:
    """An unfitted :class:`Ensemble` from its stored hyperparameters, its members' parameters as they were."""
    member = params.get("member_family")
    if member not in FAMILIES:
        raise ValueError(f"member_family must be one of {sorted(FAMILIES)}, {member!r} was given")
    if not isinstance(params.get("params") or {}, dict):
        raise ValueError(f"params must be a mapping of the members' parameters, {params.get('params')!r} was given")
    members = _tuples_back(FAMILIES[member], dict(params.get("params") or {}))
    return Ensemble(**{**params, "params": members or params.get("params")})


def model_from_row(row: dict) -> Surrogate:
    """Rebuild a fitted model from a verified row.

    Raises
    ------
    RegistryIntegrityError
        If the row's hashes do not match its content, or (naming the entry) its content does not rebuild a model
        (an unknown family, a hyperparameter or a state entry the family does not accept).
    """
    verify_row(row)
    try:
        params = json.loads(row["hyperparameters"])
        if row["family"] == Ensemble.family:
            model = _ensemble_from(params)
        else:
            model = make_model(row["family"], **(_tuples_back(FAMILIES[row["family"]], params)
                                                if row["family"] in FAMILIES else params))
        model = model.set_state(unpack_arrays(bytes(row["parameters"])), json.loads(row["inputs"]),
                                json.loads(row["outputs"]))
    except RegistryIntegrityError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        raise RegistryIntegrityError(f"model {row['id']} ({row['family']!r} family) cannot be rebuilt from its "
                                     f"registry row: {exc}") from None
    model.identity_ = json.loads(row["identity"])
    model.model_id_ = str(row["id"])
    return model


# ---------------------------------------------------------------------------------------------- file
def _read(path: Path) -> pd.DataFrame:
    if not path.exists():
        return pd.DataFrame({c: pd.Series(dtype=object) for c in COLUMNS})
    if not path.is_file():
        raise ValueError(f"registry {path} is not a file")
    try:
        # one read of the whole file: a reader that opened the path twice could mix the footer of one version
        # with the pages of the next when a writer replaces the file in between
        frame = read_parquet(path).to_pandas(use_threads=False)
    except (pa.ArrowException, OSError, ValueError) as exc:
        if is_unreadable(exc):  # permission denied, an I/O error: a file system error, not a foreign file
            raise
        raise ValueError(f"registry {path} is not a readable Parquet file (truncated or not a registry?): "
                         f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    try:
        found = sorted({int(v) for v in frame["format_version"]}) if "format_version" in frame.columns else [1]
    except (TypeError, ValueError):
        raise RegistryFormatError(f"registry {path}: its format_version column is not an integer") from None
    if "parameters" in frame.columns and found != [FORMAT_VERSION] and len(frame):
        raise RegistryFormatError(f"registry {path} has format version {found[0]}; this tribodyn reads version "
                                  f"{FORMAT_VERSION} only: fit the models again into a new registry")
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"{path} is not a surrogate registry: it lacks the columns {missing}")
    return frame


def check_registry(registry) -> Path:
    """Check, before any work, that ``registry`` is absent (it will be created) or a readable registry file.

    Raises
    ------
    ValueError, RegistryFormatError
        If the path is a folder or the file is not a registry of :data:`FORMAT_VERSION`.
    """
    path = Path(registry)
    if path.is_dir():
        raise ValueError(f"registry {path} is a folder, not a file")
    _read(path)
    return path


def lock_path(registry) -> Path:
    """The lock file that serialises the writers of a registry (``.<name>.lock`` beside it, while one writes)."""
    return lock_file(registry)


def save_model(registry, model: Surrogate, *, pair: str = "", dataset_hash: str = "",
               metrics: dict | None = None, identity: dict | None = None) -> str:
    """Append a fitted model to the registry file (created when missing); return its id.

    A model whose content id is already registered is not added twice (the first row is kept). The write
    holds the registry's lock (:func:`lock_path`), re-reads the file and replaces it atomically, so concurrent
    writers lose no registration.

    Raises
    ------
    ValueError
        If the registry file is not a readable registry, or its lock is held longer than
        :data:`LOCK_TIMEOUT_S`.
    OSError
        If the folder cannot be created or written (no space left, read-only, permission denied).
    """
    path = Path(registry)
    row = model_row(model, pair=pair, dataset_hash=dataset_hash, metrics=metrics, identity=identity)
    check_registry(path)  # a folder or a foreign file is refused before the lock file is made
    path.parent.mkdir(parents=True, exist_ok=True)
    with writer_lock(path, timeout=LOCK_TIMEOUT_S):
        frame = _read(path)
        if row["id"] in set(frame["id"]):
            return row["id"]
        new = pd.DataFrame([row], columns=list(COLUMNS))
        frame = new if frame.empty else pd.concat([frame, new], ignore_index=True)
        write_atomic(path, lambda handle: frame.to_parquet(handle, index=False))
    return row["id"]


def _row(registry, model_id: str) -> dict:
    path = Path(registry)
    if not path.exists():
        raise FileNotFoundError(f"registry {path} does not exist")
    frame = _read(path)
    hits = frame[frame["id"].astype(str).str.startswith(str(model_id))] if model_id else frame.iloc[:0]
    if len(hits) == 0:
        raise ModelNotFoundError(f"model {model_id!r} is not in the registry {path} ({len(frame)} models)")
    if len(hits) > 1:
        raise ModelNotFoundError(f"model id prefix {model_id!r} is ambiguous in {path}: {list(hits['id'])}")
    return hits.iloc[0].to_dict()


def load_model(registry, model_id: str) -> Surrogate:
    """Load a model by id (or unique id prefix); a tampered row raises :class:`RegistryIntegrityError`."""
    return model_from_row(_row(registry, model_id))


@dataclass(frozen=True)
class ModelRecord:
    """A registry row without the parameter bytes; JSON columns decoded."""

    id: str
    family: str
    pair: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    hyperparameters: dict
    dataset_hash: str
    identity: dict
    metrics: dict
    created: str
    versions: dict


def model_record(registry, model_id: str) -> ModelRecord:
    """The verified metadata of one registered model."""
    row = _row(registry, model_id)
    verify_row(row)
    return ModelRecord(id=row["id"], family=row["family"], pair=row["pair"],
                       inputs=tuple(json.loads(row["inputs"])), outputs=tuple(json.loads(row["outputs"])),
                       hyperparameters=json.loads(row["hyperparameters"]), dataset_hash=row["dataset_hash"],
                       identity=json.loads(row["identity"]), metrics=json.loads(row["metrics"]), created=row["created"],
                       versions=json.loads(row["versions"]))


def list_models(registry) -> pd.DataFrame:
    """The registry without the parameter bytes (one row per model)."""
    frame = _read(Path(registry))
    return frame.drop(columns=["parameters"]).reset_index(drop=True)
