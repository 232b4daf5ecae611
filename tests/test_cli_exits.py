"""Exit codes as a script sees them: the error path ends with 2 every time, under parallel load; a read-only or
forbidden folder and a full disk give one ``Error:`` line, exit 2, and leave the folder as it was.

The stress test (marked ``stress``, about 20-40 s) forks 50 children of one process that has imported the dataset
reader, 2 at a time; each loads a dataset whose metadata were changed, prints the one error line and exits with
``sys.exit(2)`` through the interpreter's normal shutdown. Before the readers kept to the calling thread, 11 of 200
such children aborted with SIGABRT ("terminate called without an active exception") on a loaded 2-core machine:
an Arrow pool thread released the file's Python ``bytes`` during the shutdown (see :mod:`doe.files`).

The permission cases run the command as the user ``nobody`` (``setpriv``; root bypasses permission bits), the
read-only and full-disk cases in a private mount namespace (``unshare``) on a small tmpfs; each is skipped, with
the reason, where that tool or privilege is not available.
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from doe.dataset import write_dataset
from doe.schema import METADATA_KEY
from tests.test_cli_bad_inputs import _dataset_frame

ROOT = Path(__file__).resolve().parents[1]
N_RUNS, PARALLEL = 50, 2


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    base = tmp_path_factory.mktemp("exits")
    base.chmod(0o755)
    good = base / "d.parquet"
    write_dataset(good, _dataset_frame(), {"pair": "sun-planet", "oracle": "doe.oracle.tehl_oracle"})
    table = pq.read_table(good)
    meta = json.loads(table.schema.metadata[METADATA_KEY])
    meta["seed"] = {"edited": True}  # as tests/doe/test_tamper.py changes a key
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, METADATA_KEY: json.dumps(meta)}),
                   base / "tampered.parquet")
    for p in (good, base / "tampered.parquet"):
        p.chmod(0o644)
    return base


_FORKS = textwrap.dedent("""
    import os, sys
    from doe.dataset import load_dataset
    path, folder, n, parallel = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    codes, running = [], set()
    def reap():
        pid, status = os.wait()
        running.discard(pid)
        codes.append(os.waitstatus_to_exitcode(status))
    for i in range(n):
        while len(running) >= parallel:
            reap()
        pid = os.fork()
        if pid == 0:
            fd = os.open(os.path.join(folder, f"{i}.err"), os.O_WRONLY | os.O_CREAT)
            os.dup2(fd, 2)
            try:
                load_dataset(path)
            except ValueError as exc:
                print(f"Error: {exc}", file=sys.stderr)
            sys.exit(2)
        running.add(pid)
    while running:
        reap()
    print(" ".join(map(str, codes)))
""")


@pytest.mark.stress
def test_the_error_path_exits_2_every_time_under_parallel_load(datasets, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", _FORKS, str(datasets / "tampered.parquet"), str(tmp_path),
                          str(N_RUNS), str(PARALLEL)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    codes = list(map(int, out.stdout.split()))
    assert codes == [2] * N_RUNS, f"{sum(c != 2 for c in codes)} of {N_RUNS} runs did not exit with 2: {codes}"
    for i in range(N_RUNS):
        lines = (tmp_path / f"{i}.err").read_text().splitlines()
        assert len(lines) == 1 and "metadata hash mismatch" in lines[0], lines


def _cli(args, *, prefix=(), cwd, timeout=300):
    script = "import sys; from cli import app; app(sys.argv[1:], prog_name='tribodyn')"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TRIBODYN_LOG_DIR": str(cwd), "NUMBA_CACHE_DIR": str(_numba_cache())}
    return subprocess.run([*prefix, sys.executable, "-c", script, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def _numba_cache() -> Path:
    """numba caches its compiled kernels beside the sources, which the user nobody may not write to."""
    cache = Path(tempfile.gettempdir()) / "tribodyn-test-numba-cache-nobody"
    cache.mkdir(mode=0o777, exist_ok=True)
    cache.chmod(0o777)
    return cache


def _one_line(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2 and len(lines) == 1 and lines[0].startswith("Error: "), result.stderr
    return lines[0]


def _as_nobody() -> tuple[str, ...]:
    if os.geteuid() != 0:
        pytest.skip("switching to the user nobody needs root (a non-root run is itself the unprivileged case)")
    if shutil.which("setpriv") is None:
        pytest.skip("setpriv (util-linux) is not installed")
    prefix = ("setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups")
    if not _nobody_can_import(prefix):
        pytest.skip(f"the user nobody cannot read this checkout ({ROOT}, e.g. a clone inside a mode-0700 folder)")
    return prefix


@functools.cache
def _nobody_can_import(prefix: tuple[str, ...]) -> bool:
    """Whether the user nobody can run this checkout's code at all (its folders must be readable to others)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(_numba_cache())}
    probe = subprocess.run([*prefix, sys.executable, "-c", "import cli"], cwd=tempfile.gettempdir(), env=env,
                           capture_output=True, text=True, timeout=120)
    return probe.returncode == 0


@pytest.fixture()
def public(datasets):
    """A folder the user nobody can reach (pytest's own are the owner's only), with a copy of the dataset."""
    folder = Path(tempfile.mkdtemp(prefix="tribodyn-exits-"))
    folder.chmod(0o755)
    shutil.copy(datasets / "d.parquet", folder / "d.parquet")
    (folder / "d.parquet").chmod(0o644)
    yield folder
    for p in folder.rglob("*"):
        p.chmod(0o755 if p.is_dir() else 0o644)
    shutil.rmtree(folder)


def test_a_folder_without_write_permission(public):
    prefix = _as_nobody()
    locked = public / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    fit = _cli(["fit", "--data", str(public / "d.parquet"), "--family", "rsm", "--basis", "linear", "--registry",
                str(locked / "reg.parquet")], prefix=prefix, cwd=locked)
    line = _one_line(fit)
    assert "--registry" in line and "is not writable: no write permission (EACCES)" in line, line
    sample = _cli(["sample", "--pair", "sun-planet", "--n", "4", "--seed", "1", "--out", str(locked / "d.parquet")],
                  prefix=prefix, cwd=locked)
    assert "no write permission (EACCES)" in _one_line(sample)
    assert list(locked.iterdir()) == []


_READ = textwrap.dedent("""
    import sys
    from doe.dataset import load_dataset
    from surrogates.registry import list_models
    for read in (load_dataset, list_models):
        try:
            read(sys.argv[1])
        except OSError as exc:
            print(type(exc).__name__, exc.errno, exc.filename)
""")


def test_a_file_without_read_permission_is_a_file_system_error_not_a_corrupt_one(public):
    """The readers raise the OSError (EACCES, naming the file) that the command line reports as a file system
    error; before, the dataset reader called it "not a readable Parquet file (truncated or corrupt?)". (The
    commands' own path options refuse an unreadable file before the library sees it.)"""
    prefix = _as_nobody()
    secret = public / "d.parquet"
    secret.chmod(0o000)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(_numba_cache())}
    out = subprocess.run([*prefix, sys.executable, "-c", _READ, str(secret)], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [f"PermissionError 13 {secret}"] * 2


def _in_private_tmpfs(size_kb: int) -> tuple[str, ...]:
    if shutil.which("unshare") is None:
        pytest.skip("unshare (util-linux) is not installed")
    probe = subprocess.run(["unshare", "--mount", "--propagation", "private", "mount", "-t", "tmpfs", "tmpfs", "/mnt"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs in a private mount namespace here: {probe.stderr.strip()}")
    return ("unshare", "--mount", "--propagation", "private", "sh", "-c",
            f'mount -t tmpfs -o size={size_kb}k tmpfs "$0" && cd "$0" && "$@"')


_RO = textwrap.dedent("""
    import os, subprocess, sys
    here = os.getcwd()
    os.mkdir("ro")
    subprocess.run(["mount", "-o", "remount,ro", here], check=True)
    os.chdir("ro")
    from cli import app
    app(sys.argv[1:], prog_name="tribodyn")
""")


@pytest.mark.parametrize("command", ["fit", "sample", "simulate"])
def test_a_read_only_file_system(datasets, tmp_path, command):
    wrapper = _in_private_tmpfs(256)
    args = {"fit": ["fit", "--data", str(datasets / "d.parquet"), "--family", "rsm", "--basis", "linear",
                    "--registry", "reg.parquet"],
            "sample": ["sample", "--pair", "sun-planet", "--n", "4", "--seed", "1", "--out", "d.parquet"],
            "simulate": ["simulate", "--speed-rpm", "3000", "--torque-nm", "100", "--duration", "0.002", "--out",
                         "s.parquet"]}[command]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TRIBODYN_LOG_DIR": str(tmp_path)}
    result = subprocess.run([*wrapper, str(tmp_path), sys.executable, "-c", _RO, *args], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=300)
    line = _one_line(result)
    assert "EROFS" in line or "read-only file system" in line, line


_FULL = textwrap.dedent("""
    import json, os, sys
    import doe.sample
    from tests.doe.oracles import film_oracle
    import surrogates.adaptive
    doe.sample.tehl_oracle = film_oracle            # the machinery is under test, not the TEHL solve
    surrogates.adaptive.tehl_oracle = film_oracle
    from cli import app
    free, args = int(sys.argv[1]), sys.argv[2:]
    os.mkdir("work")
    st = os.statvfs(".")
    with open("filler", "wb") as handle:            # outside the command's folder: the disk is full but free
        handle.write(b"\\0" * max(st.f_bavail * st.f_frsize - free, 0))
    os.chdir("work")
    code = 0
    try:
        app(args, prog_name="tribodyn")
    except SystemExit as exc:
        code = exc.code
    print(json.dumps({"rc": code, "left": sorted(os.listdir("."))}))
""")


@pytest.fixture(scope="module")
def training(tmp_path_factory):
    """40 points of the stand-in film oracle: enough for the seed's 23-term basis, whose predictions here raise
    warnings (the line a failed fit used to print after its Error line)."""
    from doe.sample import sample_dataset
    from tests.doe.oracles import film_oracle

    path = tmp_path_factory.mktemp("training") / "train.parquet"
    sample_dataset("planet-ring", 40, 3, path, workers=1, oracle=film_oracle)
    return path


def _on_full_disk(command_args, free: int, tmp_path):
    wrapper = _in_private_tmpfs(512)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TRIBODYN_LOG_DIR": str(tmp_path)}
    out = subprocess.run([*wrapper, str(tmp_path), sys.executable, "-c", _FULL, str(free), *command_args], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=300)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["rc"] == 2, out.stderr
    return _one_line(subprocess.CompletedProcess(out.args, 2, out.stdout, out.stderr)), report["left"]


def test_a_full_disk_during_fit(training, tmp_path):
    line, left = _on_full_disk(["fit", "--data", str(training), "--family", "rsm", "--registry", "reg.parquet"],
                               4096, tmp_path)
    assert "reg.parquet" in line and "ENOSPC" in line, line
    assert left == []  # no registry, no temporary file, no lock file


def test_a_full_disk_during_simulate(tmp_path):
    line, left = _on_full_disk(["simulate", "--speed-rpm", "3000", "--torque-nm", "100", "--duration", "0.005",
                                "--out", "s.parquet"], 4096, tmp_path)
    assert "ENOSPC" in line and left == [], line


def test_a_full_disk_before_the_first_point_of_sample(tmp_path):
    line, left = _on_full_disk(["sample", "--pair", "planet-ring", "--n", "40", "--seed", "1", "--workers", "1",
                                "--out", "d.parquet", "--no-progress"], 0, tmp_path)
    assert "ENOSPC" in line and left == [], line  # not even the journal's first line fitted: nothing is kept


def test_a_full_disk_during_sample_keeps_the_finished_points_and_says_so(tmp_path):
    """The one exception to "the folder as it was": the journal of finished points, the run's resumable state
    (the oracle's points are the expensive part), kept only when it holds points and named on the one line."""
    line, left = _on_full_disk(["sample", "--pair", "planet-ring", "--n", "40", "--seed", "1", "--workers", "1",
                                "--out", "d.parquet", "--no-progress"], 4096, tmp_path)
    assert "ENOSPC" in line and "finished points are kept in d.parquet.checkpoint.jsonl" in line, line
    assert "--resume" in line and left == ["d.parquet.checkpoint.jsonl"]


ADAPTIVE = ["sample", "--pair", "planet-ring", "--adaptive", "--n0", "20", "--batch", "10", "--budget", "40", "--seed",
            "1", "--workers", "1", "--out", "d.parquet", "--no-progress"]


def test_a_full_disk_before_the_first_point_of_an_adaptive_sample(tmp_path):
    line, left = _on_full_disk(ADAPTIVE, 0, tmp_path)
    assert "ENOSPC" in line and left == [], line  # nor the journal of rounds: nothing is kept


def test_a_full_disk_during_an_adaptive_sample_keeps_the_finished_points_and_says_so(tmp_path):
    """As a plain sample: the rounds' journal and checkpoints are kept when they hold points, and named."""
    line, left = _on_full_disk(ADAPTIVE, 3 * 4096, tmp_path)
    assert "ENOSPC" in line and "finished points are kept in d.parquet.adaptive.json" in line, line
    assert "--resume" in line and "d.parquet.adaptive.json" in left, left
    assert all(name == "d.parquet.adaptive.json" or name.startswith("d.parquet.round") for name in left), left
