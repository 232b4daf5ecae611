"""Shared fixtures: gearbox descriptions for tests."""

from __future__ import annotations

import os
import re

import pytest
import threadpoolctl
import typer
import typer.main
import typer.testing

from doe.progress import set_quiet
from dynamics.gearbox import default_gearbox_text, load_gearbox, parse_gearbox

SIMPLE_TOML_CHANGES = {
    # A simple planetary set whose sun-planet pair is the textbook 20/40-tooth, 2 mm, 20 deg spur pair.
    'kind = "dual-star"': 'kind = "simple"',
    "sun = 29\nplanet_inner = 26\nplanet_outer = 35\nring = 141": "sun = 20\nplanet = 40\nring = 100",
    "sun = 0.0\nplanet_inner = 0.0\nplanet_outer = 0.0\nring = 0.0": "sun = 0.0\nplanet = 0.0\nring = 0.0",
    "n_sets = 4 ": "n_sets = 3 ",
}


def edit_toml(text: str, changes: dict[str, str]) -> str:
    """Apply literal replacements to TOML text, failing loudly if one does not match."""
    for old, new in changes.items():
        if old not in text:
            raise AssertionError(f"test fixture: {old!r} not found in the TOML text")
        text = text.replace(old, new)
    return text


def set_key(text: str, key: str, value: str) -> str:
    """Replace the value of ``key = ...`` (first occurrence) in TOML text."""
    new, count = re.subn(rf"^{re.escape(key)} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
    if count != 1:
        raise AssertionError(f"test fixture: key {key!r} not found")
    return new


def _registered(app: typer.Typer) -> tuple:
    """What typer builds a click command from: the app's commands and, recursively, its sub-apps."""
    return (app, tuple(c.callback for c in app.registered_commands),
            tuple((g.name, _registered(g.typer_instance)) for g in app.registered_groups))


_BUILT: dict[tuple, object] = {}


def _command_once(app: typer.Typer):
    """``typer.main.get_command`` built once per app and set of registered commands.

    typer's ``CliRunner.invoke`` rebuilds the whole click command tree from the app's signatures and annotations on
    every call (``typing.get_type_hints`` and ``inspect.signature`` of every command): about 0.1 s of CPU per
    invocation of this CLI, 80 % of a typical in-process CLI test. The built command is what ``app()`` runs; click
    commands keep no state between invocations (each gets a fresh context), so one build serves them all. The key
    holds the registered callbacks, so an app that gains a command is built again.
    """
    key = _registered(app)
    if key not in _BUILT:
        _BUILT[key] = typer.main.get_command(app)
    return _BUILT[key]


# typer.testing calls the name it imported (``from typer.main import get_command as _get_command``); where a typer
# release renames it, the assignment is inert and the runner builds the command on each call as before
if hasattr(typer.testing, "_get_command"):
    typer.testing._get_command = _command_once


def _one_thread_per_worker() -> None:
    """One BLAS / OpenMP thread in each pytest-xdist worker (``make test`` runs one worker per core).

    OpenBLAS and torch's OpenMP pool start one thread per core in every process; with a worker per core the
    threads of the workers outnumber the cores, and their spin-waits then burn the time the other worker needs.
    The variables are inherited by the processes that the tests start (the DOE workers pin themselves to one thread
    anyway, :func:`doe.workers.init_worker`); values the user has set are kept. A run in one process
    (``TEST_WORKERS=0``) keeps the libraries' defaults.
    """
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    threadpoolctl.threadpool_limits(int(os.environ["OPENBLAS_NUM_THREADS"]))


_one_thread_per_worker()


@pytest.fixture(autouse=True)
def _progress_shown():
    """Each test starts with the progress displays on: the CLI's ``--quiet`` sets a process-wide flag
    (:func:`doe.progress.set_quiet`) that outlives the invocation, and a test run after one with ``--quiet`` then
    saw no step lines. pytest-xdist runs each worker's files in an order that depends on timing, so such a leak
    fails at random; the flag is reset after each test too."""
    set_quiet(False)
    yield
    set_quiet(False)


@pytest.fixture(scope="session")
def default_gearbox():
    return load_gearbox()


@pytest.fixture(scope="session")
def default_text():
    return default_gearbox_text()


@pytest.fixture(scope="session")
def simple_text(default_text):
    return edit_toml(default_text, SIMPLE_TOML_CHANGES)


@pytest.fixture(scope="session")
def simple_gearbox(simple_text):
    return parse_gearbox(simple_text)
