"""The iteration policy of the thermal solve: which pass a point takes (default, robust, the last more damped one),
measured on the passes that :func:`tehl_solver.solve` runs and on the answers, against the same point with a rule
switched off and against the same point solved to a 100x tighter tolerance."""

import importlib
import math

import numpy as np

from tehl_solver import Contact, solve
from tests.tehl_solver.thermal_passes import count_thermal_passes

thermal_loop = importlib.import_module("tehl_solver.thermal_loop")
OUTPUTS = ("h_c", "h_min", "friction", "p_max", "dT_oil_max")


def _errors(r, ref) -> np.ndarray:
    """Relative differences of the outputs of ``r`` from ``ref`` (friction relative to |friction| + 1e-3 w, the peak
    oil rise relative to rise + 1 K, as in benchmarks/bench_tehl.py)."""
    floor = {"friction": 1e-3 * ref.contact.w, "dT_oil_max": 1.0}
    return np.array([abs(getattr(r, n) - getattr(ref, n)) / (abs(getattr(ref, n)) + floor.get(n, 0.0))
                     for n in OUTPUTS])


def test_a_heavily_loaded_point_takes_the_robust_pass_at_once(monkeypatch):
    """p_h = 2.3 GPa (R = 2.9 mm, u_e = 0.55 m/s): with the rule off its default pass diverges and hands over to the
    robust pass from the isothermal solution; with the rule on it runs that robust pass alone, so the answer is the
    same to the last bit, in fewer iterations."""
    c = Contact(R=0.002935082957882722, u_e=0.5476172423229528, srr=-0.42867622273959727, w=427181.1708923119)
    passes = count_thermal_passes(monkeypatch)
    r = solve(c)
    assert r.p_hertz > thermal_loop._ROBUST_PH
    assert len(passes) == 1 and passes[0][0] is True and passes[0][2]
    monkeypatch.setattr(thermal_loop, "_ROBUST_PH", math.inf)  # the rule off
    passes.clear()
    old = solve(c)
    assert [(p[0], p[2]) for p in passes] == [(False, False), (True, True)]
    assert passes[1][1] == r.iterations < old.iterations
    for name in OUTPUTS:
        assert getattr(r, name) == getattr(old, name), name


def test_a_point_below_the_threshold_keeps_its_default_pass(monkeypatch):
    """p_h = 1.76 GPa, just below the threshold: the default pass as before, the same answer to the last bit."""
    c = Contact(R=0.0023536997520545015, u_e=0.6579195866096923, srr=-0.3160400243019108, w=197443.82559444426)
    passes = count_thermal_passes(monkeypatch)
    r = solve(c)
    assert r.p_hertz < thermal_loop._ROBUST_PH and [p[0] for p in passes] == [False]
    monkeypatch.setattr(thermal_loop, "_ROBUST_PH", math.inf)
    old = solve(c)
    for name in OUTPUTS:
        assert getattr(r, name) == getattr(old, name), name


def test_a_heavy_point_that_converged_in_its_default_pass_is_at_least_as_close_to_the_tight_solution(monkeypatch):
    """p_h = 2.3 GPa, srr = 1.45 (R = 4.0 mm, u_e = 7.3 m/s): its default pass converged (to the default
    tolerance); the robust pass that it now takes converges to the robust tolerance, and every output is at least as
    close to the same point solved to a 100 times tighter tolerance (measured when the rule was written: the
    largest difference 8.4e-4 of h_c before, 9.7e-5 now)."""
    c = Contact(R=0.004033402925875452, u_e=7.308848733422183, srr=1.4537045897471037, w=569682.8181647182)
    passes = count_thermal_passes(monkeypatch)
    r = solve(c)
    assert [p[0] for p in passes] == [True]
    monkeypatch.setattr(thermal_loop, "_ROBUST_PH", math.inf)
    passes.clear()
    old = solve(c)
    assert [p[0] for p in passes] == [False]
    monkeypatch.setattr(thermal_loop, "_TOL", tuple(t / 100.0 for t in thermal_loop._TOL))
    tight = solve(c)
    e_new, e_old = _errors(r, tight), _errors(old, tight)
    assert np.all(e_new <= e_old), (e_new, e_old)
    assert e_new.max() < 2e-4


def test_a_rejected_anderson_step_keeps_the_robust_pass_off_a_false_convergence(monkeypatch):
    """p_h = 1.9 GPa, srr = -0.14 (R = 2.7 mm, u_e = 5.3 m/s): without the safeguard (``_REJECT`` 0) the robust pass
    stops where one small change of the outputs follows a jump of the temperature change, with a peak oil rise of
    64 K; the same point solved to a 100x tighter tolerance has 43 K. With rejected steps the pass converges to the
    tight answer (within the iteration's tolerance). A robust pass whose temperature change never jumps (the point of
    the first test) is the same to the last bit with and without the safeguard."""
    c = Contact(R=0.0027452905853306434, u_e=5.341779615767568, srr=-0.1353759432468229, w=272890.00924408884)
    reject, tol, converged_k = thermal_loop._REJECT, thermal_loop._TOL, thermal_loop._CONVERGED_K
    assert reject > 0.0
    monkeypatch.setattr(importlib.import_module("tehl_solver.solve"), "_COARSE_THERMAL_MIN", 10**9)  # the passes
    # from the isothermal solution (the coarse-grid start avoids this false convergence by itself)
    r = solve(c)
    monkeypatch.setattr(thermal_loop, "_REJECT", 0.0)  # the safeguard off
    monkeypatch.setattr(thermal_loop, "_CONVERGED_K", float("inf"))  # and the bound on the temperature change at the
    old = solve(c)  # stop, which avoids this false convergence by itself (the stop followed a jump of dT)
    monkeypatch.setattr(thermal_loop, "_CONVERGED_K", converged_k)
    monkeypatch.setattr(thermal_loop, "_TOL", tuple(t / 100.0 for t in thermal_loop._TOL))
    tight = solve(c)
    assert old.dT_oil_max - tight.dT_oil_max > 15.0  # the false convergence the safeguard removes
    assert np.all(_errors(r, tight) < 2e-4), _errors(r, tight)
    monkeypatch.setattr(thermal_loop, "_TOL", tol)
    quiet = Contact(R=0.002935082957882722, u_e=0.5476172423229528, srr=-0.42867622273959727, w=427181.1708923119)
    a = solve(quiet)
    monkeypatch.setattr(thermal_loop, "_REJECT", reject)
    b = solve(quiet)
    assert all(getattr(a, name) == getattr(b, name) for name in OUTPUTS)
