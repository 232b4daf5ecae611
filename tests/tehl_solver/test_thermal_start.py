"""The start and the stop of the thermal iteration: the coarse-grid thermal start of a cold solve, and the stopping
rule that a warm start cannot satisfy falsely. Answers are compared with the same point solved to a 100 times
tighter tolerance of the thermal iteration (its fixed point, independent of the start)."""

import importlib
from pathlib import Path

import numpy as np

from tehl_solver import Contact, solve
from tehl_solver.solve import TEHLResult

thermal_loop = importlib.import_module("tehl_solver.thermal_loop")
solve_mod = importlib.import_module("tehl_solver.solve")
OUTPUTS = ("h_c", "h_min", "friction", "p_max", "dT_oil_max")
DATA = Path(__file__).resolve().parent / "data"


def _errors(r, ref) -> np.ndarray:
    """Relative differences of the outputs of ``r`` from ``ref`` (friction relative to |friction| + 1e-3 w, the peak
    oil rise relative to rise + 1 K, as in benchmarks/bench_tehl.py)."""
    floor = {"friction": 1e-3 * ref.contact.w, "dT_oil_max": 1.0}
    return np.array([abs(getattr(r, n) - getattr(ref, n)) / (abs(getattr(ref, n)) + floor.get(n, 0.0))
                     for n in OUTPUTS])


def _tight(monkeypatch, c):
    """``c`` solved with both tolerances of the thermal iteration 100 times tighter, from the isothermal solution (the
    coarse-grid start off: a path of its own)."""
    with monkeypatch.context() as m:
        m.setattr(thermal_loop, "_TOL", tuple(t / 100.0 for t in thermal_loop._TOL))
        m.setattr(solve_mod, "_COARSE_THERMAL_MIN", 10**9)
        return solve(c)


def _stored_neighbour() -> TEHLResult:
    """The solution of R = 3.45 mm, u_e = 1.37 m/s, srr = -0.10, w = 4.32e5 N/m that a benchmark's chain of warm starts
    (design seed 1604414839 in neighbour order) handed to the point of the first test (tests/tehl_solver/data)."""
    d = np.load(DATA / "warm_start_heavy.npz")
    R, u_e, srr, w, T0 = d["contact"]
    scalars = {name: d[name].item() for name in TEHLResult.SCALARS}
    return TEHLResult(**scalars, x=d["x"], p=d["p"], h=d["h"], T=d["T"], b=float(d["b"]), p_hertz=float(d["p_hertz"]),
                      contact=Contact(R=R, u_e=u_e, srr=srr, w=w, T0=T0))


def test_a_warm_start_of_a_heavy_point_does_not_stop_falsely(monkeypatch):
    """p_h = 2.14 GPa (R = 4.4 mm, u_e = 1.7 m/s, srr = 0.82, w = 5.5e5 N/m) warm-started from a neighbour: with the
    two rules off (no bound on the temperature change at the stop, the default settings above 1.8 GPa) the pass stops
    after 6 iterations, when the outputs change by less than 1e-4 while the temperatures still move by ~19 K per
    iteration: h_c 3.9 % and friction 8 % off the tight solution. With the rules on, warm and cold starts agree with
    the tight solution within the iteration's tolerance (measured: 1.4e-4 and 1e-5 of h_c)."""
    c = Contact(R=0.004389065106116327, u_e=1.7090918228909933, srr=0.8152901287208985, w=547276.7615377088)
    start = _stored_neighbour()
    tight = _tight(monkeypatch, c)
    warm, cold = solve(c, initial=start), solve(c)
    assert np.all(_errors(warm, tight) < 3e-4), _errors(warm, tight)
    assert np.all(_errors(cold, tight) < 3e-4), _errors(cold, tight)
    monkeypatch.setattr(thermal_loop, "_CONVERGED_K", float("inf"))
    monkeypatch.setattr(thermal_loop, "_ROBUST_PH", float("inf"))
    false = solve(c, initial=start)
    assert false.iterations <= 8 and _errors(false, tight)[0] > 3e-2  # the false convergence that the rules remove


def test_a_warm_start_at_light_load_moves_its_cavitation_front(monkeypatch):
    """A light point (p_h = 0.09 GPa: R = 52.6 mm, u_e = 2.44 m/s, srr = 1.17, w = 1.1e4 N/m) warm-started from the
    solution of a neighbour (R = 42.2 mm, u_e = 2.86 m/s, srr = 0.95, w = 2.03e4 N/m) whose outlet front lies upstream
    of its own: chord steps keep the active set of their matrix, so without the check at their convergence
    (``isothermal._ACTIVE_CHECK`` off) the front stays at the neighbour's X = 2.46 and the thermal iteration converges
    (temperature change 4e-5 K) to a shorter film, friction 1.2 % and h_c 6e-4 below the cold solution's (front at
    X = 2.65). With the check the warm start reaches the cold solution (measured: within 1e-8)."""
    iso = importlib.import_module("tehl_solver.isothermal")
    c = Contact(R=0.052563206855760825, u_e=2.4388292845337705, srr=1.169797197389716, w=10970.301086686919)
    start = solve(Contact(R=0.042195054011452036, u_e=2.864332794520089, srr=0.9470175070487645, w=20280.995834558064))
    cold, warm = solve(c), solve(c, initial=start)
    assert np.all(_errors(warm, cold) < 1e-5), _errors(warm, cold)
    front = [r.x[r.p > 0][-1] / r.b for r in (cold, warm)]
    assert front[0] == front[1] and front[0] > 2.6
    monkeypatch.setattr(iso, "_ACTIVE_CHECK", False)
    stuck = solve(c, initial=start)
    assert stuck.x[stuck.p > 0][-1] / stuck.b < 2.5 and _errors(stuck, cold)[2] > 5e-3  # the front kept upstream


def test_the_coarse_grid_start_shortens_a_fast_sliding_point(monkeypatch):
    """R = 3.08 mm, u_e = 19.6 m/s, srr = 0.40, w = 1.52e5 N/m (p_h 1.35 GPa, sliding 7.9 m/s, oil rise ~157 K): from
    the isothermal solution its default pass takes 24 thermal iterations on the 241-node grid; from the thermal
    solution on 121 nodes (to 3e-3) the 241-node pass takes 17 (measured), and its answer is at least as close to the
    same point solved 100 times tighter (from the isothermal solution) as the answer without the coarse start (the
    largest relative difference 4.5e-5 against 1.2e-4, measured)."""
    calls, inner = [], solve_mod._thermal

    def counted(*args, **kwargs):
        out = inner(*args, **kwargs)
        calls.append((args[0].grid.n, out[3], out[5]))
        return out

    c = Contact(R=3.08e-3, u_e=19.59, srr=0.40, w=1.52e5)
    monkeypatch.setattr(solve_mod, "_thermal", counted)
    r = solve(c)
    assert [(n, ok) for n, _, ok in calls] == [(121, True), (241, True)]
    assert r.iterations == calls[0][1] + calls[1][1]  # the coarse grid's iterations are counted too
    fine = calls[1][1]
    monkeypatch.setattr(solve_mod, "_COARSE_THERMAL_MIN", 10**9)
    calls.clear()
    old = solve(c)
    assert [n for n, _, _ in calls] == [241] and fine < calls[0][1]
    tight = _tight(monkeypatch, c)
    e_new, e_old = _errors(r, tight), _errors(old, tight)
    assert e_new.max() <= e_old.max() and e_new.max() < 1e-4, (e_new, e_old)
