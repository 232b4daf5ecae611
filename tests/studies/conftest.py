"""Shared fixtures of the application-layer tests."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from filelock import FileLock


@pytest.fixture(scope="session")
def chromium():
    """Debian's chromium, installed with apt-get when missing (as root); the test is skipped otherwise.

    A file lock makes the pytest-xdist workers (each runs this session fixture) install it one at a time: a second
    apt-get beside a running one fails on dpkg's lock, and its test would be skipped on a fresh machine."""
    with FileLock(Path(tempfile.gettempdir()) / f"tribodyn-test-chromium-{os.getuid()}.lock"):
        return _chromium()


def _chromium() -> str:
    exe = shutil.which("chromium")
    if exe is None:
        if os.geteuid() != 0:
            pytest.skip("chromium is not installed and the tests do not run as root to install it")
        try:
            env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
            subprocess.run("apt-get update -qq && apt-get install -y -qq chromium", shell=True, check=True,
                           capture_output=True, timeout=900, env=env)
        except (subprocess.SubprocessError, OSError) as exc:
            pytest.skip(f"chromium could not be installed with apt-get: {exc}")
        exe = shutil.which("chromium")
        if exe is None:
            pytest.skip("apt-get ran but no chromium executable is on PATH")
    return exe
