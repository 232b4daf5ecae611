"""The runner's lubricated mesh loss against the oracle's traction at the quasi-static pair loads, term by term.

The reference (:func:`dynamics.lubricated_loss.lubricated_path_losses`): the TEHL oracle's friction per width at each
pair's (R, srr, u_e, w) along the path of contact, at the dry set's quasi-static loads, times b |u_s|, averaged over a
mesh cycle with a Gauss rule between the contact changes. The runner: the same oracle through film tables of
``--n-x`` x ``--n-w`` nodes per pair type (:class:`dynamics.lubrication.TabulatedLubrication` over
:class:`dynamics.oracle_predictors.OraclePredictor`), one mesh period after the start-up, every step re-evaluated
(:func:`dynamics.lubricated_loss.runner_cycle`). The difference, per mesh, in per cent of the reference:

* load sharing: the oracle at the runner's own pair loads (film in the gap and in series, friction moments,
  dynamics) against the oracle at the quasi-static loads, both at the rule's phases;
* smooth sign: the runner's friction direction tanh(u_s / 0.05 m/s) on the oracle at the runner's loads;
* table: the runner's table friction against the oracle at the same (x, w), at the rule's phases;
* quadrature: the runner's loss over every step against the rule at its phases;
* vibration: the friction times the vibration's part of the sliding speed.

Default: the default gearbox at 500 rpm / 100 N m, the sets' first meshes, the thermal oracle with Eyring traction on
the solver's default grid (the settings of the DOE's designs, :data:`doe.oracle.DEFAULT_SETTINGS`). Prints a Markdown
table and the oracle solves, wall times and one 242 x 242 ``scipy.linalg.lu_factor`` as the machine's reference.
Usage: ``.venv/bin/python benchmarks/bench_lubricated_loss.py [--isothermal] [--grid coarse] [--n-x 17] [--n-w 13]
[--nodes 3] [--all-sets] [--no-film]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg

from dynamics.gearbox import load_gearbox
from dynamics.lubricated_loss import contact_phase_rule, lubricated_path_losses, pair_loss, runner_cycle
from dynamics.lubrication import TabulatedLubrication
from dynamics.oracle_predictors import OraclePredictor


def _machine_reference() -> float:
    a = np.random.default_rng(0).random((242, 242))
    t0 = time.perf_counter()
    scipy.linalg.lu_factor(a)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gearbox", default=None)
    ap.add_argument("--speed", type=float, default=500.0)
    ap.add_argument("--torque", type=float, default=100.0)
    ap.add_argument("--isothermal", action="store_true")
    ap.add_argument("--grid", default=None, help="the oracle's grid (coarse, default, fine or a node count)")
    ap.add_argument("--n-x", type=int, default=17)
    ap.add_argument("--n-w", type=int, default=13)
    ap.add_argument("--nodes", type=int, default=3)
    ap.add_argument("--all-sets", action="store_true")
    ap.add_argument("--no-film", action="store_true", help="tables without the film's thickness and compliance "
                    "(the friction alone): the load sharing is then the friction moments' and the dynamics'")
    args = ap.parse_args()
    lu = [_machine_reference() for _ in range(3)]
    gb = load_gearbox(args.gearbox)
    oracle = OraclePredictor.for_gearbox(gb, thermal=not args.isothermal,
                                         **({} if args.grid is None else {"grid": args.grid}))
    t0 = time.perf_counter()
    phases, weights = contact_phase_rule(gb, args.speed, args.torque, args.nodes)
    lub = TabulatedLubrication(oracle, n_x=args.n_x, n_w=args.n_w, out_of_box="clip", film=not args.no_film,
                               film_stiffness=not args.no_film)
    run = runner_cycle(gb, args.speed, args.torque, lub, phases, weights)
    t_run, n_table = time.perf_counter() - t0, oracle.n_solves
    meshes = [n for n in run["mesh_names"] if args.all_sets or n.endswith("/1")]
    ref = lubricated_path_losses(gb, args.speed, args.torque, oracle, meshes=meshes, nodes=args.nodes,
                                 sliding_reference=lub.sliding_reference)
    t_ref, b = time.perf_counter() - t0 - t_run, gb.tooth.face_width
    print(f"{'thermal' if not args.isothermal else 'isothermal'} oracle, grid {args.grid or 'default'}; table "
          f"{args.n_x} x {args.n_w}; {phases.size} phases ({args.nodes} Gauss nodes per segment); {args.speed:g} rpm, "
          f"{args.torque:g} N m; runner step {run['time_step_s']:.3g} s, {run['steps']} steps per mesh period, "
          f"largest phase offset {run['phase_offset']:.2g}{'; no film in the tables' if args.no_film else ''}")
    print("\n| mesh | reference [W] | ref. with smooth sign [W] | runner + vibration [W] | load sharing | smooth sign "
          "| table | quadrature | vibration | total |\n|---|---|---|---|---|---|---|---|---|---|")
    for k, name in enumerate(meshes):
        m = run["mesh_names"].index(name)
        plain, law = pair_loss(oracle, run["geometry"], run["pairs"][m], args.speed, run["x"][:, m],
                               run["force"][:, m], b, weights, lub.sliding_reference)
        r0, loss, sampled, vib = ref["loss_w"][k], run["loss_w"][m], run["loss_sampled_w"][m], run["vibration_w"][m]
        terms = [plain - r0, law - plain, sampled - law, loss - sampled, vib, loss + vib - r0]
        print(f"| {name} | {r0:.4f} | {ref['loss_law_w'][k]:.4f} | {loss + vib:.4f} | "
              + " | ".join(f"{100 * d / r0:+.2f} %" for d in terms) + " |")
    print(f"\noracle solves: table {n_table}, reference and runner's loads {oracle.n_solves - n_table}; wall: runner "
          f"{t_run:.1f} s, references {time.perf_counter() - t0 - t_run:.1f} s (quasi-static {t_ref:.1f} s); "
          f"lu_factor 242 x 242: {1e3 * min(lu):.2f} ms")


if __name__ == "__main__":
    main()
