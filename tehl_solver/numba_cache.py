"""Where numba keeps the compiled kernels (``cache=True``) when the installed tree cannot hold them.

numba writes a kernel's cache beside its source (``<package>/__pycache__``); where that folder is not writable
(a read-only install, a container run by another user) it falls back to the user's cache folder
(``~/.cache/numba``), and where that is not writable either, ``@njit(cache=True)`` raises ``RuntimeError: cannot
cache function ...: no locator available`` when the module is imported. :func:`ensure_numba_cache` runs before
the first kernel is defined (this module runs it on import, and this package's ``__init__`` imports it first)
and, in that last case only, points numba at a private
folder of the temporary directory, ``<tmp>/tribodyn-numba-cache-<uid>``, so that the package imports and each
kernel is compiled once per machine and user rather than in every process. A ``NUMBA_CACHE_DIR`` set by the user
is always kept as it is.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["ensure_numba_cache"]

# the packages whose modules define cached kernels (siblings of this one in the installed tree)
KERNEL_PACKAGES = ("tehl_solver", "dynamics")


def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists or can be made, and takes a file: numba's own test of a cache folder."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _user_cache() -> Path:
    """numba's user-wide cache folder (``appdirs.user_cache_dir`` of the app ``numba``; XDG on Linux)."""
    from numba.misc.appdirs import AppDirs

    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


def ensure_numba_cache(root: str | os.PathLike | None = None) -> Path | None:
    """Give numba a writable cache folder when neither the tree's ``__pycache__`` nor the user's cache is one.

    Parameters
    ----------
    root : path-like, optional
        Folder that holds the kernel packages; by default the one this module is installed in.

    Returns
    -------
    Path or None
        The fallback folder now in ``NUMBA_CACHE_DIR`` (and ``numba.config.CACHE_DIR``), or None where nothing
        was changed: the user's ``NUMBA_CACHE_DIR`` is set, or numba's own locations are writable.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    in_tree = [root / p / "__pycache__" for p in KERNEL_PACKAGES if (root / p).is_dir()]
    if all(_writable(folder) for folder in in_tree) or _writable(_user_cache()):
        return None
    uid = os.getuid()
    fallback = Path(tempfile.gettempdir()) / f"tribodyn-numba-cache-{uid}"
    try:
        fallback.mkdir(mode=0o700, exist_ok=True)
        st = fallback.lstat()
    except OSError:  # numba will say that it cannot cache, naming the kernel
        return None
    if not fallback.is_dir() or fallback.is_symlink() or st.st_uid != uid:
        return None  # not ours (numba loads compiled code from there): numba says that it cannot cache
    os.environ["NUMBA_CACHE_DIR"] = str(fallback)  # inherited by spawned workers and read by numba on import
    import numba

    numba.config.CACHE_DIR = str(fallback)
    return fallback


ensure_numba_cache()
