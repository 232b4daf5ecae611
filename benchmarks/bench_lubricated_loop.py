"""Benchmark of the lubricated time loop against the dry one, in the same process.

The default dual-star gearbox at 3000 rpm / 100 N m, 0.2 s recorded after 0.05 s, with a stand-in film predictor on
the default design-space boxes (Dowson-Higginson-like h_c, tanh traction), so that the predictor's own cost is not
in it. Three cases, interleaved: dry, lubricated with the contact read (the default, ``contact_solve="read"``) and
lubricated with the reference Newton solve on the tables (``contact_solve="newton"``, the former kernel's algorithm;
in this kernel it runs through a function call per pair) and lubricated with the read whose cell root is an inverse
series (``contact_solve="series"``). Reports the medians over ``--repeats`` runs of the
integration alone (``SimulationResult.timings``), the ratios lubricated / dry of both paths, the largest difference
of the two paths' mesh forces, and one 242 x 242 ``scipy.linalg.lu_factor`` as the machine's reference time.

``--base DIR``: a checkout of the baseline code (e.g. ``git worktree add /tmp/base 60c910b``). Its kernel module
``DIR/dynamics/integrate.py`` (numpy and numba only) is loaded beside this one, and its ``run_kernel`` integrates the
same kernel arrays (dry and lubricated read, from :func:`dynamics.simulate.kernel_input`), interleaved with this
tree's: the ratios new / baseline of both loops, CPU time of the integration (one thread: less sensitive to a
loaded machine than wall time; the trees take turns in running first), and the largest difference of the mesh
forces of the two trees. The script puts
its own checkout first on ``sys.path`` (run from a worktree, it measures that worktree's code, not an installed copy).
Usage: ``.venv/bin/python benchmarks/bench_lubricated_loop.py [--repeats 7] [--duration 0.2] [--base DIR]``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's packages, not an installed copy

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from doe.space import design_space  # noqa: E402
from dynamics.gearbox import load_gearbox  # noqa: E402
from dynamics.integrate import LOAD_COLUMNS, run_kernel  # noqa: E402
from dynamics.kinematics import pairs_of  # noqa: E402
from dynamics.lubrication import TabulatedLubrication  # noqa: E402
from dynamics.simulate import kernel_input, simulate, time_grid  # noqa: E402
from dynamics.system import build_system  # noqa: E402
from tehl_solver.variables import INPUTS  # noqa: E402


class StandInFilm:
    """h_c ~ u_e^0.7 w^-0.13 R^0.43 [m] and friction 0.04 w tanh(srr / 0.02) [N/m] on a design-space box."""

    def __init__(self, box):
        self.box_ = box

    def predict(self, X):
        R, srr, u_e, w = np.asarray(X, dtype=float).T
        h = 1e-7 * (u_e / 5.0) ** 0.7 * (w / 1e5) ** -0.13 * (R / 0.01) ** 0.43
        return np.column_stack([h, 0.04 * w * np.tanh(srr / 0.02)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--duration", type=float, default=0.2)
    parser.add_argument("--base", type=Path, default=None, help="checkout of the baseline code")
    args = parser.parse_args()
    gearbox = load_gearbox()
    lubricated = TabulatedLubrication({p: StandInFilm(design_space(gearbox, p).box(INPUTS)) for p in pairs_of(gearbox)},
                                      name="stand-in film", out_of_box="clip")
    cases = {"dry": (None, "read"), "lubricated_read": (lubricated, "read"),
             "lubricated_newton": (lubricated, "newton"), "lubricated_series": (lubricated, "series")}
    for lub, solve in cases.values():  # compile (or load the cached kernel) outside the timings
        simulate(gearbox, 3000.0, 100.0, duration=0.005, transient=0.0, lubrication=lub, contact_solve=solve)
    times = {name: [] for name in cases}
    steps, forces = {}, {}
    for _ in range(args.repeats):
        for name, (lub, solve) in cases.items():  # interleaved, so that a change of the machine's load hits all
            run = simulate(gearbox, 3000.0, 100.0, duration=args.duration, transient=0.05, lubrication=lub,
                           contact_solve=solve)
            times[name].append(run.timings["integration"])
            steps[name], forces[name] = run.timings["steps"], run.mesh_force
    medians = {name: statistics.median(values) for name, values in times.items()}
    difference = np.abs(forces["lubricated_read"] - forces["lubricated_newton"]).max()
    print(json.dumps({
        "case": "default gearbox, 3000 rpm, 100 N m",
        "duration_s": args.duration,
        "repeats": args.repeats,
        "steps": steps,
        "integration_median_s": medians,
        "integration_min_s": {name: min(values) for name, values in times.items()},
        "ratio_read_to_dry": medians["lubricated_read"] / medians["dry"],
        "ratio_newton_to_dry": medians["lubricated_newton"] / medians["dry"],
        "ratio_series_to_dry": medians["lubricated_series"] / medians["dry"],
        "max_mesh_force_difference_series_newton_relative": float(
            np.abs(forces["lubricated_series"] - forces["lubricated_newton"]).max()
            / np.abs(forces["lubricated_newton"]).max()),
        "max_mesh_force_difference_read_newton_n": float(difference),
        "relative_to_largest_mesh_force": float(difference / np.abs(forces["lubricated_newton"]).max()),
        "lu_factor_242_s": _lu_time(),
        "n_w": lubricated.n_w,
        **({} if args.base is None else _against_base(gearbox, lubricated, args)),
    }, indent=2))


def _against_base(gearbox, lubricated, args) -> dict:
    """This tree's kernel and the baseline tree's on the same kernel arrays, interleaved: CPU-time medians, ratios
    and the largest mesh-force difference of each loop (see the module docstring)."""
    # an importable copy (numba's cache of the copy's kernels rebuilds them by importing the module by name)
    folder = Path(tempfile.mkdtemp(prefix="bench-loop-base-"))
    shutil.copy(args.base / "dynamics" / "integrate.py", folder / "tribodyn_base_integrate.py")
    sys.path.insert(0, str(folder))
    base = importlib.import_module("tribodyn_base_integrate")
    runs = {}
    for name, lub in (("dry", None), ("lubricated", lubricated)):
        system = build_system(gearbox, 3000.0, 100.0, lubrication=lub)
        geo = system.geometry
        omega_c, f_mesh = geo.carrier_speeds(3000.0)["carrier"], geo.mesh_frequency(3000.0)
        arrays, q0 = kernel_input(system, 100.0, omega_c, f_mesh, 0.01)
        dt, _, _, stride, n_skip, n_steps = time_grid(system.model, omega_c, f_mesh, args.duration, 0.05, 48, 10, 48)
        runs[name] = (arrays, q0, dt, n_steps, n_skip, stride)
    kernels = {"new": run_kernel, "base": base.run_kernel}
    cpu = {(loop, tree): [] for loop in runs for tree in kernels}
    forces = {}
    for repeat in range(args.repeats + 1):  # the first round compiles (or loads the cached kernels)
        for loop, (arrays, q0, dt, n_steps, n_skip, stride) in runs.items():
            # the trees take turns in running first: with a fixed order, on a loaded machine, the tree that always ran
            # first had a dry loop 1.29x slower than the other in one run, which runs in shuffled order did not show
            for tree, kernel in list(kernels.items())[::1 if repeat % 2 else -1]:
                nm = arrays.H.shape[0]
                counts = np.zeros((nm, len(LOAD_COLUMNS)), dtype=np.int64)
                t0 = time.thread_time()
                forces[loop, tree] = kernel(arrays, q0, np.zeros(q0.size), dt, n_steps, n_skip, stride,
                                            load_counts=counts, load_extremes=np.tile([np.inf, 0.0], (nm, 1)))[3]
                if repeat:
                    cpu[loop, tree].append(time.thread_time() - t0)
    med = {f"{loop}_{tree}": statistics.median(v) for (loop, tree), v in cpu.items()}
    return {"base": str(args.base), "cpu_median_s": med,
            "cpu_ratio_lubricated_to_dry": {tree: med[f"lubricated_{tree}"] / med[f"dry_{tree}"] for tree in kernels},
            "cpu_ratio_new_to_base": {loop: med[f"{loop}_new"] / med[f"{loop}_base"] for loop in runs},
            "max_mesh_force_difference_new_base_relative": {
                loop: float(np.abs(forces[loop, "new"] - forces[loop, "base"]).max()
                            / np.abs(forces[loop, "base"]).max()) for loop in runs},
            "lu_factor_242_s_after": _lu_time()}


def _lu_time(repeats: int = 21) -> float:
    """Median time of one 242 x 242 LU factorisation on one BLAS thread [s], the machine reference of the README's
    times."""
    a = np.random.default_rng(0).normal(size=(242, 242)) + 242 * np.eye(242)
    times = []
    with threadpool_limits(1):
        for _ in range(repeats):
            t0 = time.perf_counter()
            scipy.linalg.lu_factor(a)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


if __name__ == "__main__":
    main()
