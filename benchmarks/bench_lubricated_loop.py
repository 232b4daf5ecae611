"""Benchmark of the lubricated time loop against the dry one, in the same process.

The default dual-star gearbox at 3000 rpm / 100 N m, 0.2 s recorded after 0.05 s, with a stand-in film predictor on
the default design-space boxes (Dowson-Higginson-like h_c, tanh traction), so that the predictor's own cost is not
in it. Reports the medians over ``--repeats`` runs of the integration alone (``SimulationResult.timings``) and the
ratio lubricated / dry: the cost of the tables' reads and of each pair's contact solve with its film.
Usage: ``.venv/bin/python benchmarks/bench_lubricated_loop.py [--repeats 7] [--duration 0.2]``.
"""

from __future__ import annotations

import argparse
import json
import statistics

import numpy as np

from doe.space import design_space
from dynamics.gearbox import load_gearbox
from dynamics.kinematics import pairs_of
from dynamics.lubrication import TabulatedLubrication
from dynamics.simulate import simulate
from tehl_solver.variables import INPUTS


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
    args = parser.parse_args()
    gearbox = load_gearbox()
    lubricated = TabulatedLubrication({p: StandInFilm(design_space(gearbox, p).box(INPUTS)) for p in pairs_of(gearbox)},
                                      name="stand-in film", out_of_box="clip")
    cases = {"dry": None, "lubricated": lubricated}
    for lub in cases.values():  # compile (or load the cached kernel) outside the timings
        simulate(gearbox, 3000.0, 100.0, duration=0.005, transient=0.0, lubrication=lub)
    times = {name: [] for name in cases}
    steps = {}
    for _ in range(args.repeats):
        for name, lub in cases.items():  # interleaved, so that a change of the machine's load hits both
            run = simulate(gearbox, 3000.0, 100.0, duration=args.duration, transient=0.05, lubrication=lub)
            times[name].append(run.timings["integration"])
            steps[name] = run.timings["steps"]
    medians = {name: statistics.median(values) for name, values in times.items()}
    print(json.dumps({
        "case": "default gearbox, 3000 rpm, 100 N m",
        "duration_s": args.duration,
        "repeats": args.repeats,
        "steps": steps,
        "integration_median_s": medians,
        "integration_min_s": {name: min(values) for name, values in times.items()},
        "ratio_lubricated_to_dry": medians["lubricated"] / medians["dry"],
        "n_w": lubricated.n_w,
    }, indent=2))


if __name__ == "__main__":
    main()
