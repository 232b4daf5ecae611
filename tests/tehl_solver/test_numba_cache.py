"""A read-only install without a writable home still imports, and compiles each kernel once (tehl_solver.numba_cache).

Without the fallback, ``import tehl_solver`` raised ``RuntimeError: cannot cache function '_fill_jacobian': no
locator available`` in such a tree (checked by hand on numba 0.68 before the fallback). The case runs in a private
mount namespace (``unshare``, as tests/test_cli_exits.py does) on a read-only bind mount of a copy of the package,
and is skipped, with the reason, where that is not available.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tehl_solver.numba_cache import ensure_numba_cache

ROOT = Path(__file__).resolve().parents[2]

_PROBE = textwrap.dedent("""
    import json, os
    import numpy as np
    import tehl_solver
    from tehl_solver.energy_linalg import _scale_band_rows
    _scale_band_rows(np.ones((3, 4)), np.ones(4), 1, 1)
    stats = _scale_band_rows.stats
    print(json.dumps({"dir": os.environ.get("NUMBA_CACHE_DIR"), "file": tehl_solver.__file__,
                      "hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values())}))
""")


def _read_only_tree(tree: Path) -> tuple[str, ...]:
    if shutil.which("unshare") is None:
        pytest.skip("unshare (util-linux) is not installed")
    probe = subprocess.run(["unshare", "--mount", "--propagation", "private", "mount", "--bind", str(tree),
                            str(tree)], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot bind-mount a folder in a private mount namespace here: {probe.stderr.strip()}")
    return ("unshare", "--mount", "--propagation", "private", "sh", "-c",
            f'mount --bind "{tree}" "{tree}" && mount -o remount,bind,ro "{tree}" && "$@"', "sh")


def test_a_read_only_tree_and_home_fall_back_to_a_private_temporary_cache(tmp_path):
    tree, tmp = tmp_path / "tree", tmp_path / "tmp"
    shutil.copytree(ROOT / "tehl_solver", tree / "tehl_solver", ignore=shutil.ignore_patterns("__pycache__"))
    tmp.mkdir()
    wrapper = _read_only_tree(tree)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(PYTHONPATH=str(tree), HOME=str(tree), TMPDIR=str(tmp))  # numba's user-wide cache is read-only too
    runs = []
    for _ in range(2):
        out = subprocess.run([*wrapper, sys.executable, "-c", _PROBE], cwd=tree, env=env, capture_output=True,
                             text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-3000:]
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    cache = tmp / f"tribodyn-numba-cache-{os.getuid()}"
    assert runs[0]["file"] == str(tree / "tehl_solver" / "__init__.py")  # the read-only copy, not this tree
    assert [r["dir"] for r in runs] == [str(cache)] * 2
    assert (cache.stat().st_mode & 0o777) == 0o700
    assert (runs[0]["misses"], runs[1]["hits"], runs[1]["misses"]) == (1, 1, 0)  # compiled once, then loaded
    assert not (tree / "tehl_solver" / "__pycache__").exists()


def test_the_users_cache_folder_and_a_writable_tree_are_left_as_they_are(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert ensure_numba_cache(tmp_path) is None and os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    (tmp_path / "tehl_solver").mkdir()
    assert ensure_numba_cache(tmp_path) is None and "NUMBA_CACHE_DIR" not in os.environ
    assert (tmp_path / "tehl_solver" / "__pycache__").is_dir()
