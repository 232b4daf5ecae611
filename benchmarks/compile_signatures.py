"""Which numba kernels compile how many versions (signatures), and the CPU time of their compilation, over a
representative set of runs in one process with an empty numba cache.

The runs: a dry run, a lubricated one (a stand-in film predictor on the design-space boxes, as
``bench_lubricated_loop.py``), a lubricated one with squeeze-film damping, load sharing with a pin error
(error offsets ``doff`` in the kernel), the Newton reference of the contact solve, a periodic orbit's flow and
its monodromy (dry: the variational equations; lubricated: the flow) and the pair states that every run's
responses re-evaluate. A compile-event listener (``numba.core.event``, kind ``numba:compile``) records every
compilation with its CPU time (``time.process_time``) exclusive of the compilations nested in it (a kernel's
callees compile inside its own compilation); at the end every dispatcher of the ``dynamics`` and ``tehl_solver``
modules lists its signatures.

Usage: ``.venv/bin/python benchmarks/compile_signatures.py [--numba-cache DIR] [--runs dry,lubricated,...]``
(default: a fresh temporary cache, all runs). The script puts its own checkout first on ``sys.path``: run a
baseline checkout's copy of it to measure that code.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

RUNS = ("dry", "lubricated", "squeeze", "pin_error", "newton", "periodic_dry", "periodic_lubricated",
        "periodic_pin_error")


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--numba-cache", default=None, help="numba cache folder (default: a fresh empty one)")
    parser.add_argument("--runs", default=",".join(RUNS), help=f"comma-separated subset of {', '.join(RUNS)}")
    return parser.parse_args()


ARGS = _parse() if __name__ == "__main__" else None
if ARGS is not None:  # before numba is imported
    os.environ["NUMBA_CACHE_DIR"] = ARGS.numba_cache or tempfile.mkdtemp(prefix="numba-cold-")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's packages

import numba  # noqa: E402
import numpy as np  # noqa: E402
from bench_lubricated_loop import StandInFilm  # noqa: E402  (benchmarks/, the script's folder)
from numba.core import event  # noqa: E402


class CompileLog(event.Listener):
    """Every ``numba:compile`` event: dispatcher name, argument types and CPU [s] exclusive of nested ones."""

    def __init__(self):
        self.stack: list[list] = []
        self.records: list[dict] = []

    def on_start(self, ev):
        self.stack.append([time.process_time(), 0.0])

    def on_end(self, ev):
        start, nested = self.stack.pop()
        total = time.process_time() - start
        if self.stack:
            self.stack[-1][1] += total
        disp = ev.data.get("dispatcher")
        self.records.append({"kernel": f"{disp.py_func.__module__}.{disp.py_func.__name__}",
                             "args": str(ev.data.get("args")), "cpu_s": total - nested,
                             "top_level": not self.stack})


class PowerRate:
    """Squeeze compliance rate c/k^2 = 3e-17 (R / 10 mm) (w / 1e5 N/m)^-0.8 [m^2 s/N] (a stand-in predictor)."""

    def __init__(self, box=None):
        self.box_ = box

    def predict(self, X):
        from tehl_solver.variables import INPUTS
        X = np.asarray(X, dtype=float)
        return 3e-17 * (X[:, INPUTS.index("R")] / 0.01) * (X[:, INPUTS.index("w")] / 1e5) ** -0.8


def _lubrication(gearbox, squeeze=False):
    from doe.space import design_space
    from dynamics.kinematics import pairs_of
    from dynamics.lubrication import TabulatedLubrication
    from tehl_solver.variables import INPUTS
    lub = TabulatedLubrication({p: StandInFilm(design_space(gearbox, p).box(INPUTS)) for p in pairs_of(gearbox)},
                               name="stand-in film", out_of_box="clip")
    return lub.variant(damping=PowerRate(), squeeze=True, squeeze_mode="add") if squeeze else lub


def _run(name: str) -> None:
    """One run of the set (short: only what the kernels see matters)."""
    from dynamics.gearbox import load_gearbox
    from dynamics.simulate import simulate
    from dynamics.steady_state import gear_flow
    from studies.load_sharing import _pin_case, with_errors
    gearbox = load_gearbox()
    short = dict(duration=0.002, transient=0.001)
    if name in ("pin_error", "periodic_pin_error"):  # the load-sharing stage's case: 25 um on set 1's planet
        gearbox = with_errors(gearbox, _pin_case(gearbox.n_sets, 25e-6))
    if name in ("dry", "pin_error"):
        simulate(gearbox, 3000.0, 100.0, **short)
    elif name in ("lubricated", "squeeze", "newton"):
        simulate(gearbox, 3000.0, 100.0, lubrication=_lubrication(gearbox, name == "squeeze"),
                 contact_solve="newton" if name == "newton" else "read", **short)
    else:
        lub = _lubrication(gearbox) if name == "periodic_lubricated" else None
        flow = gear_flow(gearbox, 3000.0, 100.0, lubrication=lub)
        flow(flow.x_static)
        flow(np.stack([flow.x_static, flow.x_static]))
        if lub is None:
            flow.tangent(flow.x_static)
        flow.dynamic_factor(flow.x_static)


def _dispatchers() -> dict:
    """Every numba dispatcher of the loaded dynamics and tehl_solver modules: its signatures."""
    out = {}
    for mod_name, mod in list(sys.modules.items()):
        if not mod_name.startswith(("dynamics", "tehl_solver")) or mod is None:
            continue
        for attr, obj in vars(mod).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.py_func.__module__ == mod_name:
                sigs = [str(s) for s in obj.signatures]
                if sigs:
                    out[f"{mod_name}.{attr}"] = sigs
    return out


def main() -> None:
    log = CompileLog()
    event.register("numba:compile", log)
    runs = {}
    for name in ARGS.runs.split(","):
        t0, w0 = time.process_time(), time.perf_counter()
        n0 = len(log.records)
        _run(name)
        runs[name] = {"cpu_s": time.process_time() - t0, "wall_s": time.perf_counter() - w0,
                      "compile_cpu_s": sum(r["cpu_s"] for r in log.records[n0:]),
                      "compiled": sorted({r["kernel"].rsplit(".", 1)[1] for r in log.records[n0:]})}
    per_kernel: dict = {}
    for r in log.records:
        k = per_kernel.setdefault(r["kernel"], {"compilations": 0, "cpu_s": 0.0})
        k["compilations"] += 1
        k["cpu_s"] += r["cpu_s"]
    sigs = _dispatchers()
    print(json.dumps({
        "numba_cache": os.environ["NUMBA_CACHE_DIR"], "numba": numba.__version__, "runs": runs,
        "compile_cpu_s": sum(r["cpu_s"] for r in log.records),
        "compilations": len(log.records),
        "multi_version": {k: v for k, v in sigs.items() if len(v) > 1},
        "versions": {k: len(v) for k, v in sorted(sigs.items())},
        "per_kernel_cpu_s": {k: round(v["cpu_s"], 3) for k, v in sorted(per_kernel.items(),
                                                                       key=lambda kv: -kv[1]["cpu_s"])},
    }, indent=1))


if __name__ == "__main__":
    main()
