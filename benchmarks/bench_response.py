"""Frequency response of 40+ speeds: periodic orbits (shooting; run-up sweep and pseudo-arclength continuation)
against a time-marched sweep of the same accuracy, ratio measured in one run.

The time-marched sweep is the best case for marching: each speed starts from the last speed's end state (a slow
run-up) and marches whole mesh periods of the same RK4 flow until one period changes the scaled state by less
than ``--march-tol``; its accuracy is then measured against the shooting orbit (max mesh-force error over a period
over the largest static mesh force), and the tolerance is what makes that error <= 1e-6 at every speed. Also
checks, at three speeds of each shipped gearbox, dry and with stand-in film tables, the orbit against a long
time-marched run from simulate's static start (``--check``).

    python benchmarks/bench_response.py [--speeds 41] [--from 2000] [--to 6000] [--torque 100] [--check]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dynamics.gearbox import load_gearbox  # noqa: E402
from dynamics.integrate import run_kernel  # noqa: E402
from dynamics.lubrication import TabulatedLubrication  # noqa: E402
from dynamics.periodic import sweep  # noqa: E402
from dynamics.steady_state import SpeedFlow, gear_flow, steady_orbit, steps_per_period  # noqa: E402
from studies.response import SWEEP_OPTIONS, frequency_response  # noqa: E402


def lu_reference() -> float:
    """Median time of one 242 x 242 LU factorisation [s] (the machine reference of FINDINGS.md)."""
    a = np.random.default_rng(0).standard_normal((242, 242))
    times = []
    for _ in range(21):
        t = time.perf_counter()
        scipy.linalg.lu_factor(a)
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def force_error(flow, x, orbit_state) -> float:
    return float(np.abs(flow.mesh_forces(x) - flow.mesh_forces(orbit_state)).max() / flow.force_scale)


def marched_sweep(sf: SpeedFlow, grid, tol: float, max_periods: int = 20000):
    """Each speed from the last one's end state, whole periods until the scaled state changes by < tol."""
    x = sf.reference.x_static
    ends, periods = [], []
    for n in grid:
        flow = sf.at(n)
        count = 0
        while count < max_periods:
            x1 = flow(x)
            count += 1
            done = np.max(np.abs((x1 - x) / flow.scale)) < tol
            x = x1
            if done:
                break
        ends.append(x.copy())
        periods.append(count)
    return ends, periods


def fast_sweep(sf: SpeedFlow, grid, ref_state, tol: float = 1e-9, **options):
    """The run-up by shooting as studies.response runs it: monodromy from the variational equations, Newton from
    the last orbit and its monodromy, no march at the first speed."""
    return sweep(sf, ref_state, grid, sf.reference.scale, batched=True, tol=tol, jacobian=sf.tangent,
                 **{**SWEEP_OPTIONS, **options})


def bench(args) -> dict:
    gb = load_gearbox(args.gearbox)
    grid = np.linspace(args.speed_from, args.speed_to, args.speeds)
    steps = steps_per_period(gb, grid[0], args.torque)
    ref = gear_flow(gb, grid[0], args.torque, steps=steps)
    sf = SpeedFlow(gb, args.torque, ref)
    for n in grid:  # build every speed's flow once, outside the timings (all methods share them)
        sf.at(n)
    sf.at(grid[0])(ref.x_static)  # compile
    sf.tangent(ref.x_static, grid[0])
    rows = {"lu_242_s": lu_reference(), "speeds": int(args.speeds), "steps_per_period": steps,
            "n_state": int(ref.x_static.size)}
    # the reference: the run-up's orbits to a tight tolerance, monodromy at each orbit (outside the timings)
    exact = fast_sweep(sf, grid, ref.x_static, tol=1e-12, reuse_distance=0.0, max_iter=25)
    t_fast, t_fd, t_march = [], [], []
    for k in range(args.repeats):  # interleaved
        t = time.perf_counter()
        up = fast_sweep(sf, grid, ref.x_static)
        t_fast.append(time.perf_counter() - t)
        if k == 0 and not args.no_fd:  # the finite-difference shooting of the last session, once
            t = time.perf_counter()
            fd = sweep(sf, ref.x_static, grid, ref.scale, batched=True)
            t_fd.append(time.perf_counter() - t)
        t = time.perf_counter()
        ends, periods = marched_sweep(sf, grid, args.march_tol)
        t_march.append(time.perf_counter() - t)
    march_err = [force_error(sf.at(n), e, o.state) for n, e, o in zip(grid, ends, exact.orbits, strict=True)]
    # the shooting's own error against an independent Newton path (finite-difference monodromy), where run
    other = fd if t_fd else exact
    shoot_err = [force_error(sf.at(n), o.state, r.state) for n, o, r in zip(grid, up.orbits, other.orbits,
                                                                              strict=True)]
    rows.update({"shooting_sweep_s": float(np.median(t_fast)), "marched_sweep_s": float(np.median(t_march)),
                 "ratio_march_over_shooting": float(np.median(t_march) / np.median(t_fast)),
                 "shooting_flows": up.flows, "shooting_tangent_monodromies": up.tangents,
                 "shooting_jump_speeds_rpm": [float(grid[i]) for i in up.jumps],
                 "shooting_max_force_error_against_fd_shooting": float(max(shoot_err)),
                 "march_periods": int(np.sum(periods)),
                 "march_tol": args.march_tol, "march_max_force_error": float(max(march_err)),
                 "shooting_all_stable": bool(up.stable.all()),
                 "max_spectral_radius_difference_to_reference": float(np.max(np.abs(
                     np.array([o.spectral_radius for o in up.orbits])
                     - np.array([o.spectral_radius for o in exact.orbits]))))})
    # the load-independent measure: the work in flows, a variational monodromy counted at its measured cost
    x = up.orbits[0].state
    t_flow, t_tangent = [], []
    for _ in range(7):
        t = time.perf_counter()
        sf.at(grid[0])(x)
        t_flow.append(time.perf_counter() - t)
        t = time.perf_counter()
        sf.tangent(x, grid[0])
        t_tangent.append(time.perf_counter() - t)
    cost = float(np.median(t_tangent) / np.median(t_flow))
    rows.update({"tangent_over_flow_time": cost, "shooting_work_in_flows": up.flows + cost * up.tangents,
                 "work_ratio_march_over_shooting": float(np.sum(periods)) / (up.flows + cost * up.tangents)})
    if t_fd:
        rows.update({"fd_shooting_sweep_s": t_fd[0], "fd_shooting_flows": fd.flows,
                     "ratio_fd_over_shooting": t_fd[0] / float(np.median(t_fast))})
    if args.no_continuation:
        return rows
    t = time.perf_counter()
    rep = frequency_response(gb, args.torque, grid[0], grid[-1], n_speeds=args.speeds, mode="continuation")
    rows["continuation_s"] = time.perf_counter() - t
    rows["continuation_orbits"] = rep["curves"]["continuation"]["orbits"]
    rows["continuation_flows"] = rep["curves"]["continuation"]["flows"]
    rows["ratio_march_over_continuation"] = rows["marched_sweep_s"] / rows["continuation_s"]
    return rows


def check(torque: float) -> list[dict]:
    """Orbit vs long time-marched run from the static start at three speeds of each shipped gearbox."""
    from tests.dynamics.test_out_of_box import FilmModel

    out = []
    for path, speeds in ((None, (2000.0, 3000.0, 4500.0)), ("examples/simple_planetary.toml", (1500.0, 2500.0,
                                                                                               4000.0))):
        gb = load_gearbox(path)
        for lub in (None, TabulatedLubrication(FilmModel(), out_of_box="clip")):
            for n in speeds:
                flow = gear_flow(gb, n, torque, lubrication=lub)
                orbit = steady_orbit(flow)  # the variational monodromy where dry
                periods = 600
                q0 = flow.x_static[: flow.n_dof]
                F = run_kernel(flow.arrays, q0, np.zeros(flow.n_dof), flow.dt, periods * flow.steps,
                               (periods - 1) * flow.steps, 1)[3]
                err = float(np.abs(F - flow.mesh_forces(orbit.state)).max() / flow.force_scale)
                out.append({"gearbox": gb.name, "lubricated": lub is not None, "speed_rpm": n,
                            "force_error": err, "stable": orbit.stable, "spectral_radius": orbit.spectral_radius})
                print(json.dumps(out[-1]), flush=True)
    return out


def hysteresis(args) -> dict:
    """Run-up and run-down of the simple example near its main resonance (dry), each jump confirmed by marching:
    from the orbit before the jump, ``--confirm-periods`` mesh periods at the jump speed must end on the orbit the
    sweep jumped to (max mesh-force error over the force scale); where the march's attractor is not a period-one
    orbit, a march from near the unstable orbit shooting found gives its period-two residual |flow(flow(x)) - x|
    beside the period-one one. Writes the plot."""
    gb = load_gearbox("examples/simple_planetary.toml")
    grid = np.arange(args.hyst_from, args.hyst_to + 1e-9, args.hyst_step)
    ref = gear_flow(gb, grid[0], args.torque, steps=steps_per_period(gb, grid[0], args.torque))
    sf = SpeedFlow(gb, args.torque, ref)
    t = time.perf_counter()
    frequency_response(gb, args.torque, grid[0], grid[-1], n_speeds=grid.size, mode="sweep", out_dir=args.hyst_out)
    out = {"wall_s": time.perf_counter() - t, "torque_nm": args.torque, "grid_rpm": [grid[0], grid[-1], grid.size],
           "curves": {}}
    opts = {"batched": True, "jacobian": sf.tangent, **SWEEP_OPTIONS}
    up = sweep(sf, ref.x_static, grid, ref.scale, **opts)
    down = sweep(sf, up.orbits[-1].state, grid[::-1], ref.scale, **opts)
    for label, branch, speeds in (("run-up", up, grid), ("run-down", down, grid[::-1])):
        rows = []
        for i in branch.jumps:
            flow = sf.at(speeds[i])
            x = branch.orbits[i - 1].state
            for _ in range(args.confirm_periods):
                x = flow(x)
            rows.append({"from_rpm": float(speeds[i - 1]), "to_rpm": float(speeds[i]),
                         "K_v_before": float(sf.at(speeds[i - 1]).dynamic_factor(branch.orbits[i - 1].state).max()),
                         "K_v_after": float(flow.dynamic_factor(branch.orbits[i].state).max()),
                         "march_force_error": force_error(flow, x, branch.orbits[i].state)})
        other = []
        for i in branch.other_attractor:
            flow = sf.at(speeds[i])
            # from near the unstable orbit (not on it: a march from the orbit itself stays there to rounding)
            x = branch.orbits[i].state + 1e-3 * flow.scale * np.random.default_rng(i).standard_normal(flow.scale.size)
            for _ in range(args.confirm_periods):
                x = flow(x)
            x1 = flow(x)
            other.append({"speed_rpm": float(speeds[i]), "spectral_radius": branch.orbits[i].spectral_radius,
                          "period_one_residual": float(np.max(np.abs((x1 - x) / flow.scale))),
                          "period_two_residual": float(np.max(np.abs((flow(x1) - x) / flow.scale)))})
        out["curves"][label] = {"jumps": rows, "other_attractor": other,
                                "stability_changes": [(k, p) for _, k, p in branch.events]}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=int, default=41)
    ap.add_argument("--from", dest="speed_from", type=float, default=2000.0)
    ap.add_argument("--to", dest="speed_to", type=float, default=6000.0)
    ap.add_argument("--torque", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--march-tol", type=float, default=5e-7,
                    help="the march stops when one period changes the scaled state by less (5e-7: max force error "
                         "about 5e-7 of the force scale, the largest that stays below 1e-6)")
    ap.add_argument("--no-fd", action="store_true", help="skip the finite-difference shooting sweep")
    ap.add_argument("--gearbox", default=None, help="gearbox TOML (default: the embedded default)")
    ap.add_argument("--no-continuation", action="store_true")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--hysteresis", action="store_true", help="run-up and run-down of the simple example with "
                    "the jumps confirmed by marching (and the plot in --hyst-out)")
    ap.add_argument("--hyst-from", type=float, default=3300.0)
    ap.add_argument("--hyst-to", type=float, default=3900.0)
    ap.add_argument("--hyst-step", type=float, default=25.0)
    ap.add_argument("--hyst-out", default="out/response-hysteresis")
    ap.add_argument("--confirm-periods", type=int, default=1500)
    args = ap.parse_args()
    if args.check:
        check(args.torque)
        return
    if args.hysteresis:
        print(json.dumps(hysteresis(args), indent=1))
        return
    print(json.dumps(bench(args), indent=1))


if __name__ == "__main__":
    main()
