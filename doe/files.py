"""Files beside the user's data: atomic replacement, the writer lock, killed writers' temporary files, snapshot reads.

Every Parquet file the project writes for the user (a dataset, a surrogate registry) is replaced atomically: the
new content goes to a temporary file ``.<name>.<32 hex>.tmp`` in the target's folder, is flushed to disk and then
renamed over the target, so that a reader sees the old file or the new one, never half of one. A failed write
removes its temporary file, so that the folder is left as it was.

Killed writers. While a writer fills its temporary file it holds an advisory lock (``flock``) on it; the kernel
drops that lock when the process ends, however it ends. A temporary file whose lock can be taken therefore belongs
to a writer that is gone, and the next write to the same target removes it (:func:`remove_stale_temps`). The
cleanup is bounded: it looks only at names of this module's pattern for that one target (regular files, no links
followed), never at a file a live writer holds, and removes at most :data:`STALE_LIMIT` files per write.

The writer lock (:func:`writer_lock`), for read-modify-write updates such as a registry's. A lock file
``.<name>.lock`` exists only while a writer holds it or waits for it: the holder deletes it, still holding the
lock, when it is done, so no lock file stays behind after the last writer. This is safe against two writers
because a writer counts as the holder only when, after ``flock`` granted it the lock, the path still names the
very file it locked (same device and inode): a waiter that was granted the lock on a file its predecessor has just
deleted sees that the path is gone (or names a newer file) and starts over, so at any moment at most one process
holds the lock on the file the path names. Only the holder deletes the file. A writer killed while it holds the
lock leaves the empty lock file behind, without a lock on it: the next writer takes it at once and deletes it
when done. A writer that waits longer than its timeout gives up with a :class:`ValueError`.

Reading (:func:`read_parquet`): one open file descriptor, read into memory that Arrow owns and decoded in the
calling thread. The file is opened once, so a writer that replaces it meanwhile cannot mix two versions. No Python
object (``bytes``, a Python file) is handed to Arrow and no Arrow thread pool is started: a thread pool's late
clean-up task that releases a Python object must take the interpreter lock, and during the interpreter's
shutdown that kills the thread inside C++ code (``pthread_exit`` unwinding through a ``noexcept`` frame), which
aborts the process with "terminate called without an active exception" after a clean exit.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import time
import uuid
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import BinaryIO

import pyarrow as pa
import pyarrow.parquet as pq

from tehl_solver.provenance import canonical_json

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["STALE_LIMIT", "LOCK_POLL_S", "temp_path", "lock_file", "write_atomic", "remove_stale_temps",
           "writer_lock", "read_parquet", "is_unreadable", "write_hashed_frame", "read_hashed_frame"]

STALE_LIMIT = 64
"""Most temporary files of killed writers one write removes (a folder full of them costs a bounded time)."""
LOCK_POLL_S = 0.05
"""Interval at which a writer waiting for :func:`writer_lock` tries again [s]."""

_TEMP_TAIL = r"\.[A-Za-z0-9_]{8,32}\.tmp"
"""What follows ``.<name>`` in a temporary file's name: 32 hex digits (this module), or the 8 characters of
:func:`tempfile.mkstemp` (the registry's writer of earlier versions)."""


def temp_path(path: Path) -> Path:
    """A fresh temporary file name beside ``path``: ``.<name>.<32 hex digits>.tmp``."""
    return path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"


def lock_file(path: str | os.PathLike) -> Path:
    """The lock file of :func:`writer_lock` for ``path``: ``.<name>.lock`` beside it (present only while held)."""
    path = Path(path)
    return path.with_name(f".{path.name}.lock")


def _named(exc: OSError, path: Path) -> OSError:
    """An OS error that names ``path`` when it names no file (a failed write or flush names none)."""
    if exc.filename is None and exc.errno is not None:
        return OSError(exc.errno, exc.strerror or str(exc), str(path))
    return exc


def _open_temp(path: Path) -> tuple[Path, BinaryIO]:
    """Create and lock a new temporary file for ``path``; the path is checked to name the file locked.

    A cleaner can take the lock of a file between its creation and its locking and delete it (it looks like a dead
    writer's then); the check after locking sees that and creates another one.
    """
    for _ in range(8):
        tmp = temp_path(path)
        handle = open(tmp, "xb")  # noqa: SIM115 - returned open; opened like any new file: the umask applies
        if fcntl is None:  # pragma: no cover
            return tmp, handle
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        except OSError:  # no locks on some network mounts: the file is still removed on failure
            return tmp, handle
        with contextlib.suppress(FileNotFoundError):
            if os.path.samestat(os.fstat(handle.fileno()), os.stat(tmp)):
                return tmp, handle
        handle.close()
    raise OSError(errno.EAGAIN, "temporary files are removed as fast as they are made", str(path))


def write_atomic(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> None:
    """Replace ``path`` atomically by what ``write(handle)`` writes to a binary file handle.

    The temporary file is removed if anything fails (the folder is then as it was); stale temporary files of
    killed writers of the same target are removed first (:func:`remove_stale_temps`). An :class:`OSError`
    without a file name (a failed write on a full disk) is raised again naming ``path``.
    """
    path = Path(path)
    remove_stale_temps(path)
    try:
        tmp, handle = _open_temp(path)
    except OSError as exc:
        raise _named(exc, path) from exc
    try:
        with handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _named(exc, path) from exc
        raise


def _stale_candidates(path: Path) -> list[Path]:
    pattern = re.compile(rf"\.{re.escape(path.name)}{_TEMP_TAIL}")
    try:
        names = [entry.name for entry in os.scandir(path.parent)
                 if pattern.fullmatch(entry.name) and entry.is_file(follow_symlinks=False)]
    except OSError:  # the folder cannot be listed: nothing to clean
        return []
    return [path.parent / name for name in sorted(names)]


def remove_stale_temps(path: str | os.PathLike, limit: int = STALE_LIMIT) -> int:
    """Remove at most ``limit`` temporary files of killed writers of ``path``; return how many were removed.

    A file counts as a killed writer's when its lock can be taken without waiting (a live writer holds it). Only
    regular files named like :func:`temp_path` (or :func:`tempfile.mkstemp`'s 8 characters) for this target are
    considered; links are not followed. Without ``flock`` (not POSIX) nothing is removed.
    """
    if fcntl is None:  # pragma: no cover
        return 0
    removed = 0
    for stale in _stale_candidates(Path(path)):
        if removed >= limit:
            break
        try:
            fd = os.open(stale, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:  # gone meanwhile, or not ours to open
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if os.path.samestat(os.fstat(fd), os.stat(stale, follow_symlinks=False)):
                os.unlink(stale)
                removed += 1
        except OSError:  # a live writer holds it (EWOULDBLOCK), it is gone, or it may not be removed
            pass
        finally:
            os.close(fd)
    return removed


def _take(lock: Path, deadline: float) -> int | None:
    """One attempt at the lock: the descriptor of the locked file the path still names, or None to try again."""
    fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    try:
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    raise TimeoutError from None
                time.sleep(LOCK_POLL_S)
        try:
            if os.path.samestat(os.fstat(fd), os.stat(lock, follow_symlinks=False)):
                return fd
        except FileNotFoundError:  # the previous holder deleted it: try again with a new one
            pass
    except BaseException:
        os.close(fd)
        raise
    os.close(fd)
    return None


@contextlib.contextmanager
def writer_lock(path: str | os.PathLike, timeout: float) -> Iterator[None]:
    """Hold the exclusive writer lock of ``path`` (see the module notes); its lock file is deleted on release.

    Parameters
    ----------
    path : str or path-like
        The file whose writers are serialised (it need not exist).
    timeout : float
        Longest wait for another writer [s].

    Raises
    ------
    ValueError
        If another writer holds the lock for longer than ``timeout``.
    OSError
        If the lock file cannot be made (read-only folder, permission denied, no inode left); it names ``path``.
    """
    path = Path(path)
    lock = lock_file(path)
    if fcntl is None:  # pragma: no cover - not POSIX: a lock file that stays, as filelock makes it
        from filelock import FileLock

        with FileLock(lock, timeout=timeout):
            yield
        return
    deadline = time.monotonic() + timeout
    fd = None
    try:
        while fd is None:
            fd = _take(lock, deadline)
    except TimeoutError:
        raise ValueError(f"{path}: another writer held its lock {lock} for more than {timeout:g} s") from None
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
    try:
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)  # still holding it: a waiter granted the lock on this file sees it is gone
        os.close(fd)


def read_parquet(path: str | os.PathLike) -> pa.Table:
    """Read a whole Parquet file as one consistent snapshot, in the calling thread (see the module notes).

    Convert it with ``to_pandas(use_threads=False)`` to stay in the calling thread.

    Raises
    ------
    OSError
        If the file cannot be opened or read (with its errno and name, see :func:`is_unreadable`).
    pyarrow.ArrowException
        If it is not a readable Parquet file (truncated, corrupt).
    """
    try:
        with pa.OSFile(str(path), "rb") as source:
            buffer = source.read_buffer()  # Arrow-owned memory: no Python object behind it
    except OSError as exc:
        if exc.errno is None:
            raise
        raise OSError(exc.errno, os.strerror(exc.errno), str(path)) from exc  # Arrow's text names no file
    return pq.ParquetFile(pa.BufferReader(buffer)).read(use_threads=False)


def is_unreadable(exc: BaseException) -> bool:
    """Whether an error of :func:`read_parquet` says the file cannot be read at all (permission denied, an I/O
    error: an :class:`OSError` with an errno and the file's name), not that its content is not Parquet."""
    return isinstance(exc, OSError) and exc.errno is not None and exc.filename is not None


def write_hashed_frame(path: str | os.PathLike, frame, key: bytes, metadata: Mapping, rows_hash) -> str:
    """Write a pandas frame to Parquet atomically, with ``metadata`` plus the frame's content hash
    (``rows_hash(frame)``) as canonical JSON under the schema metadata ``key``; returns the hash."""
    digest = rows_hash(frame)
    table = pa.Table.from_pandas(frame, preserve_index=False)
    meta = {**dict(metadata), "content_hash": digest}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), key: canonical_json(meta).encode("utf-8")})
    write_atomic(Path(path), lambda handle: pq.write_table(table, handle))
    return digest


def read_hashed_frame(path: str | os.PathLike, key: bytes, kind: str, rows_hash):
    """Read a frame of :func:`write_hashed_frame` and its metadata; a file without ``key`` (not a ``kind``) or
    whose rows no longer give the stored content hash (the file was changed) is a ``ValueError``."""
    table = read_parquet(path)
    raw = (table.schema.metadata or {}).get(key)
    if raw is None:
        raise ValueError(f"{str(path)!r} is not a {kind} (no {key.decode()} metadata)")
    meta = json.loads(raw)
    frame = table.to_pandas(use_threads=False)
    if rows_hash(frame) != meta.get("content_hash"):
        raise ValueError(f"{str(path)!r}: the rows do not match the stored content hash (the file was changed)")
    return frame, meta
