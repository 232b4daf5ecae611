"""The registry under concurrent writers, killed writers and edits; physical predictions and policy values.

The concurrency test runs 4 writer processes for 20 rounds each, all released together by a barrier every
round into one registry: without the lock, their unlocked read-modify-write lost registrations in most rounds.
Every id a writer was told is registered must be in the file at the end (an exact count, 80).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from surrogates.protocol import NonPhysicalError, NonPhysicalWarning
from surrogates.registry import (
    ModelNotFoundError,
    RegistryIntegrityError,
    list_models,
    load_model,
    lock_path,
    model_record,
    save_model,
)
from surrogates.rsm import RSM

ROOT = Path(__file__).resolve().parents[2]
N_WRITERS, N_ROUNDS = 4, 20


def _data(seed: int, n: int = 20):
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(0.005, 0.02, n), rng.uniform(-0.5, 0.5, n), rng.uniform(1, 10, n),
                         rng.uniform(5e4, 5e5, n)])
    h_c = 2e-7 * (X[:, 0] / 0.01) ** 0.43 * (X[:, 2] / 2) ** 0.7 * (X[:, 3] / 1e5) ** -0.13
    return X, np.column_stack([h_c, 0.03 * X[:, 3] * np.tanh(10 * X[:, 1])])


def _tiny_model(seed: int) -> RSM:
    X, Y = _data(seed)
    return RSM(basis="linear", extrapolation="ignore").fit(X, Y)


def _writer(registry: str, worker: int, barrier, queue) -> None:
    ids = []
    for r in range(N_ROUNDS):
        model = _tiny_model(1000 * worker + r)  # fitted before the barrier: the writes collide
        barrier.wait(timeout=600)  # generous: on a loaded machine the writers start slowly
        ids.append(save_model(registry, model, pair="sun-planet"))
    queue.put((worker, ids))


_WRITERS = textwrap.dedent("""
    import json, multiprocessing, sys, time
    from queue import Empty
    from tests.surrogates.test_registry_reliability import N_WRITERS, _writer
    ctx = multiprocessing.get_context("fork")  # this fresh process imported the registry once, threads at 1
    barrier, queue = ctx.Barrier(N_WRITERS), ctx.Queue()
    procs = [ctx.Process(target=_writer, args=(sys.argv[1], w, barrier, queue)) for w in range(N_WRITERS)]
    for p in procs:
        p.start()
    reported, deadline = {}, time.monotonic() + 900
    while len(reported) < N_WRITERS and time.monotonic() < deadline:
        try:
            worker, ids = queue.get(timeout=1.0)
            reported[worker] = ids
        except Empty:
            if any(p.exitcode not in (None, 0) for p in procs):
                break
    for p in procs:
        p.join(30)
    print(json.dumps({"exitcodes": [p.exitcode for p in procs], "reported": reported}))
""")


def test_concurrent_writers_lose_no_registration(tmp_path):
    """The writers are forked from one fresh process (one import of the registry, not one per writer: a spawned
    writer re-imported torch and scikit-learn, most of this test's time); forking this multi-threaded test
    process itself may deadlock."""
    registry = tmp_path / "registry.parquet"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", _WRITERS, str(registry)], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["exitcodes"] == [0] * N_WRITERS, (result["exitcodes"], out.stderr[-3000:])
    reported = {int(w): ids for w, ids in result["reported"].items()}
    assert sorted(reported) == list(range(N_WRITERS)), "the writers did not finish"
    told = {i for ids in reported.values() for i in ids}
    assert len(told) == N_WRITERS * N_ROUNDS  # distinct models
    stored = list_models(registry)
    assert set(stored["id"]) == told and len(stored) == N_WRITERS * N_ROUNDS
    for model_id in list(told)[:5]:
        assert load_model(registry, model_id).model_id_ == model_id  # every row still verifies
    assert not list(tmp_path.glob(".registry.parquet.*.tmp"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["registry.parquet"]  # no temp file, no lock file left
    assert not lock_path(registry).exists()


_SLOW_WRITER = textwrap.dedent("""
    import sys, time
    import pandas as pd
    from surrogates.registry import save_model
    from tests.surrogates.test_registry_reliability import _tiny_model

    real = pd.DataFrame.to_parquet
    def slow(self, where, **kw):
        where.write(b"PAR1 half a file")       # part of the file is on disk ...
        open(sys.argv[2], "w").close()          # ... the parent is told ...
        time.sleep(60)                          # ... and kills us here
    pd.DataFrame.to_parquet = slow
    save_model(sys.argv[1], _tiny_model(7), pair="sun-planet")
""")


def test_a_writer_killed_during_the_write_loses_nothing_and_its_junk_goes(tmp_path):
    registry = tmp_path / "registry.parquet"
    first = save_model(registry, _tiny_model(1), pair="sun-planet")
    before = registry.read_bytes()
    marker = tmp_path / "in-write"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_WRITER, str(registry), str(marker)], cwd=ROOT, env=env)
    try:
        deadline = time.monotonic() + 90
        while not marker.exists():
            assert proc.poll() is None and time.monotonic() < deadline, "the writer never reached its write"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
    assert registry.read_bytes() == before
    assert len(list(tmp_path.glob(".registry.parquet.*.tmp"))) == 1  # the killed writer's temporary file
    second = save_model(registry, _tiny_model(2), pair="sun-planet")  # takes the dead writer's lock at once
    assert not list(tmp_path.glob(".registry.parquet.*.tmp"))
    assert set(list_models(registry)["id"]) == {first, second}


EDITS = [("metrics", '{"r2": 1.0}'), ("identity", '{"pair": "planet-ring"}'), ("pair", "planet-ring"),
         ("hyperparameters", '{"basis": "cubic"}'), ("created", "2000-01-01")]


@pytest.mark.parametrize(("column", "value"), EDITS)
def test_an_edited_row_is_refused(tmp_path, column, value):
    registry = tmp_path / "registry.parquet"
    model_id = save_model(registry, _tiny_model(3), pair="sun-planet", metrics={"r2": 0.9})
    frame = pd.read_parquet(registry)
    frame.loc[0, column] = value
    frame.to_parquet(registry, index=False)
    with pytest.raises(RegistryIntegrityError, match="modified after registration|does not match"):
        load_model(registry, model_id)
    with pytest.raises(RegistryIntegrityError):
        model_record(registry, model_id)


def test_an_unknown_model_is_a_user_error_not_a_bare_key_error(tmp_path):
    registry = tmp_path / "registry.parquet"
    save_model(registry, _tiny_model(4))
    with pytest.raises(ModelNotFoundError) as info:
        load_model(registry, "ffffffff")
    assert isinstance(info.value, ValueError) and isinstance(info.value, KeyError)
    assert str(info.value).startswith("model 'ffffffff' is not in the registry")  # no KeyError quotes


def test_a_garbage_registry_is_refused_before_any_lock_file(tmp_path):
    registry = tmp_path / "registry.parquet"
    registry.write_bytes(b"not parquet")
    with pytest.raises(ValueError, match="not a readable Parquet file"):
        save_model(registry, _tiny_model(5))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["registry.parquet"]


def test_the_seed23_rsm_far_outside_its_box_never_returns_a_negative_film():
    # measured before this check: h_c = -275 m at 100x the box, with only an extrapolation warning
    X, Y = _data(11, 60)
    model = RSM(basis="seed23", extrapolation="warn").fit(X, Y)
    far = X[:5] * np.array([100.0, 1.0, 100.0, 100.0])
    raw = model.set_params(extrapolation="ignore")
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonPhysicalWarning)
        h_ignore = raw.predict(far)[:, 0]  # "ignore": no warning, and still no negative film
    assert np.all(h_ignore >= 0.0)
    model.set_params(extrapolation="warn")
    with pytest.warns(NonPhysicalWarning, match="negative h_c"):
        h = model.predict(far)[:, 0]
    assert np.all(h >= 0.0) and np.any(h == 0.0)
    model.set_params(extrapolation="raise")
    with pytest.raises((NonPhysicalError, ValueError)):
        model.predict(far)


def test_friction_keeps_its_sign():
    X, Y = _data(12, 40)
    model = RSM(basis="linear", extrapolation="ignore").fit(X, Y)
    assert np.any(model.predict(X)[:, 1] < 0)  # the signed traction is not clipped


def test_a_bad_policy_set_after_fitting_is_refused_at_its_first_use():
    model = _tiny_model(6)
    model.set_params(extrapolation="bogus")
    with pytest.raises(ValueError, match="extrapolation must be one of"):
        model.predict(_data(6)[0])
    model.set_params(extrapolation="warn", box_tol=-1.0)
    with pytest.raises(ValueError, match="box_tol must be non-negative"):
        model.predict(_data(6)[0])


def test_the_polynomial_degree_is_bounded_before_any_work():
    X, Y = _data(8)
    start = time.perf_counter()
    with pytest.raises(ValueError, match="at most 12"):
        RSM(basis="poly99999").fit(X, Y)
    assert time.perf_counter() - start < 1.0
