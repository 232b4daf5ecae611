"""How well a table over (x, c0) would reproduce the lubricated pairs' contact read (the kernel's ``_film_read``).

A table of the solved spring force F(x, c0) per mesh, read bilinearly, would replace the kernel's walk and cell root
(docs/coupling.md). At the table's x nodes it can be exact; between them the read interpolates the tooth stiffness
k(x) and the film h_c(x, w) linearly in x and solves F = k (c0 + h_c(x, F / b)) at that x, which no interpolation
of nodal forces reproduces: F ~ k (c0 + h_c) is a product of two functions linear in x. This study takes the exact
read at the middle of x cells of width dx / refine (``--refine``) and compares it with two interpolations of the
exact reads at the cell's ends, at the same c0: the mean of the two forces ("force") and k(x) times the mean of the
two deflections F / k = c0 + h_c ("film": the solved film interpolated, the product k (c0 + h_c) kept). Loads
from 0.5 N to 8 kN (geometric), every distinct mesh of the default gearbox at 3000 rpm / 100 N m with the stand-in
film of bench_lubricated_loop.py. Reported per mesh and scheme: the
largest error relative to the pair's force where all three reads lie in one cell of the w grid ("inside"), and the
largest absolute error [N] anywhere (at the first node's kink: below it the film is clamped, F = k (c0 + h_c(w_0)),
above it the film is compliant, and the kink's c0 moves with x).

Usage: ``.venv/bin/python benchmarks/study_contact_table.py [--refine 1] [--loads 200]``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from bench_lubricated_loop import StandInFilm  # benchmarks/, the script's folder

from doe.space import design_space
from dynamics.gearbox import load_gearbox
from dynamics.integrate import _compile, _film_read
from dynamics.kinematics import pairs_of
from dynamics.lubrication import TabulatedLubrication
from dynamics.simulate import kernel_input
from dynamics.system import build_system
from tehl_solver.variables import INPUTS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refine", type=int, default=1, help="table x nodes per film-table x cell")
    parser.add_argument("--loads", type=int, default=200)
    args = parser.parse_args()
    gearbox = load_gearbox()
    lub = TabulatedLubrication({p: StandInFilm(design_space(gearbox, p).box(INPUTS)) for p in pairs_of(gearbox)},
                               name="stand-in film", out_of_box="clip")
    system = build_system(gearbox, 3000.0, 100.0, lubrication=lub)
    geo = system.geometry
    arrays, _ = kernel_input(system, 100.0, geo.carrier_speeds(3000.0)["carrier"], geo.mesh_frequency(3000.0), 0.01)
    s_ = _compile(arrays)
    report = {}
    for m in sorted({int(np.flatnonzero(s_.fmap == t)[0]) for t in set(s_.fmap.tolist())}):
        report[f"mesh {m}"] = _mesh_errors(s_, arrays, m, args.refine, args.loads)
    print(json.dumps({"refine": args.refine, "loads": args.loads, "errors": report}, indent=2))


def _mesh_errors(s_, arrays, m, refine, n_loads) -> dict:
    """The largest errors of the two interpolations on mesh m (see the module docstring)."""
    w0, dlw, nw = arrays.wgrid[m]
    nw = int(nw)
    ktab = arrays.ktab[m]
    nx = ktab.size

    def read(i, f, c0):
        k = ktab[i] * (1 - f) + ktab[i + 1] * f
        force, n, _, _ = _film_read(s_.film, s_.fh0, s_.fnode, s_.fexp, s_.fmap[m], m, i, i + 1, f, w0, dlw, nw, k,
                                    c0, -1.0, 0.0)
        return force, n, k

    worst = {"force": [0.0, 0.0], "film": [0.0, 0.0]}  # [inside, relative; anywhere, N]
    for i in range(nx - 1):
        for part in range(refine):
            fa, fb = part / refine, (part + 1) / refine
            h0 = s_.fh0[s_.fmap[m], i]
            for load in np.geomspace(0.5, 8e3, n_loads):
                c0 = load / ktab[i] - 0.9 * h0
                (F_a, n_a, k_a), (F_b, n_b, k_b) = read(i, fa, c0), read(i, fb, c0)
                F_m, n_m, k_m = read(i, 0.5 * (fa + fb), c0)
                if F_m <= 0.0 or F_a <= 0.0 or F_b <= 0.0:
                    continue
                inside = n_a == n_b == n_m and n_m > 0
                guesses = {"force": 0.5 * (F_a + F_b), "film": k_m * 0.5 * (F_a / k_a + F_b / k_b)}
                for scheme, guess in guesses.items():
                    error = abs(guess - F_m)
                    if inside:
                        worst[scheme][0] = max(worst[scheme][0], error / F_m)
                    worst[scheme][1] = max(worst[scheme][1], error)
    return {scheme: {"inside_w_cell_relative": v[0], "anywhere_n": v[1]} for scheme, v in worst.items()}


if __name__ == "__main__":
    main()
