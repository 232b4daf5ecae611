"""The lubricated pairs' contact read against the Newton solve it replaces and against an independent root finder.

Each lubricated tooth pair's spring force solves F = k (c0 + h_c(x, F / b)) (tooth and film in series, seed Eqs.
25-28), with h_c linear in log w between the table's nodes. The kernel reads it off the nodes
(:func:`dynamics.integrate._film_read`); the reference is Newton's method on the table
(:func:`dynamics.integrate._film_contact`, ``contact_solve="newton"``), stopped when a step is below 1e-5 of its
bracket; the independent check is scipy's brentq on the same piecewise film (xtol 1e-15 of the force).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from doe.space import design_space
from dynamics.integrate import (
    P_KREF,
    P_WIDTH,
    _cell_series,
    _exp_near,
    _film_contact,
    _film_read,
    _film_tables,
    _node_forces,
    kernel_force,
    run_kernel,
)
from dynamics.kinematics import pairs_of
from dynamics.lubrication import TabulatedLubrication
from dynamics.simulate import kernel_input, simulate, time_grid
from dynamics.system import build_system
from tehl_solver.variables import INPUTS

B = 0.02  # face width [m]
K_T = 3.0e8  # tooth pair stiffness [N/m]


class StandInFilm:
    """h_c ~ u_e^0.7 w^-0.13 R^0.43 [m] and friction 0.04 w tanh(srr / 0.02) [N/m] on a design-space box (the
    stand-in of benchmarks/bench_lubricated_loop.py)."""

    def __init__(self, box):
        self.box_ = box

    def predict(self, X):
        R, srr, u_e, w = np.asarray(X, dtype=float).T
        h = 1e-7 * (u_e / 5.0) ** 0.7 * (w / 1e5) ** -0.13 * (R / 0.01) ** 0.43
        return np.column_stack([h, 0.04 * w * np.tanh(srr / 0.02)])


def _one_mesh(n_w, w_lo=2e2, w_hi=5e5, h_ref=1e-7, soft=0.0):
    """Film tables of one mesh at two x nodes: h_c = h_ref (w / 1e5)^-0.13 (+ soft / w, a film much softer than
    the tooth at light loads) on a geometric w grid, and what the read needs of them."""
    w = np.geomspace(w_lo, w_hi, n_w)
    h = np.stack([h_ref * (w / 1e5) ** -0.13 + soft / w, 1.3 * h_ref * (w / 1e5) ** -0.13 + soft / w])[None]
    wgrid = np.array([[w[0], np.log(w[1] / w[0]), n_w]])
    prm = np.zeros((1, 15))
    prm[0, P_WIDTH], prm[0, P_KREF] = B, 1.0

    class Tables:
        hctab, cotab, fwtab = h, np.zeros_like(h), np.zeros_like(h)

    film, _ = _film_tables(Tables)
    fnode, fexp = _node_forces(wgrid, prm, n_w)
    return h, wgrid, film, np.ascontiguousarray(film[:, :, 0, 0]), fnode, fexp


def _film_at(h, wgrid, f, w):
    """The table's film at x weight f and load w: linear in log w between the nodes, clamped (as the kernel)."""
    w0, dlw, n_w = wgrid[0]
    s = np.clip(np.log(max(w, 1e-300) / w0) / dlw, 0.0, n_w - 1)
    return np.interp(s, np.arange(int(n_w)), (1 - f) * h[0, 0] + f * h[0, 1])


@pytest.mark.parametrize("n_w, soft, rtol", [(97, 0.0, 1e-12), (49, 0.0, 1e-12), (49, 2e-4, 1e-12),
                                             (25, 2e-4, 1e-10), (7, 0.0, 1e-6)])
def test_the_read_solves_the_tables_equation_to_the_precision_of_its_grid(n_w, soft, rtol):
    # forces from 0.3 of the lightest node's to twice the heaviest node's, start loads off by up to a factor 3:
    # brentq on the same piecewise film is the reference. The read's error bound is about y^9 / 8e6 of the
    # force for the log step y of the grid (y = 0.08 / 0.16 / 0.33 / 1.3 here), plus rounding
    h, wgrid, film, fh0, fnode, fexp = _one_mesh(n_w, soft=soft)
    w0, dlw = wgrid[0, 0], wgrid[0, 1]
    rng = np.random.default_rng(7)
    worst_read = worst_newton = 0.0
    for _ in range(400):
        f = rng.uniform()
        F = np.exp(rng.uniform(np.log(0.3 * w0 * B), np.log(2.0 * wgrid[0, 0] * np.exp(dlw * (n_w - 1)) * B)))
        c0 = F / K_T - _film_at(h, wgrid, f, F / B)
        guess = F * np.exp(rng.uniform(-1.1, 1.1))
        # every argument passed, `series` too, as the kernel passes them: no second compiled version of the read
        F_read, n, t, flank = _film_read(film, fh0, fnode, fexp, 0, 0, 0, 1, f, w0, dlw, n_w, K_T, c0, -1.0,
                                         guess / B, False)
        F_newton, _, flank_newton = _film_contact(h, 0, 0, 1, f, w0, dlw, n_w, K_T, c0, -1.0, guess, B)
        hi = K_T * (c0 + _film_at(h, wgrid, f, 0.0))
        exact = brentq(lambda G, f=f, c0=c0: G - K_T * (c0 + _film_at(h, wgrid, f, G / B)), 0.0, hi,
                       xtol=1e-15 * hi, rtol=1e-15)
        assert flank == flank_newton == 1
        assert 0 <= n + t <= n_w - 1
        worst_read = max(worst_read, abs(F_read - exact) / exact)
        worst_newton = max(worst_newton, abs(F_newton - exact) / hi)
    assert worst_read <= rtol
    # the Newton reference stops on its step (1e-5 of the bracket), not on its error: within twice that
    assert worst_newton <= 2e-5


def test_the_read_takes_the_back_flank_and_no_contact_as_the_newton_solve():
    h, wgrid, film, fh0, fnode, fexp = _one_mesh(49)
    w0, dlw = wgrid[0, 0], wgrid[0, 1]
    h_max = h[0, 0, 0]
    for c_drive, c_back, expected in ((-2 * h_max, 1e-6, -1), (-2 * h_max, -1.5 * h_max, 0),
                                      (-0.5 * h_max, 1e-6, 1)):
        F, _, _, flank = _film_read(film, fh0, fnode, fexp, 0, 0, 0, 1, 0.0, w0, dlw, 49, K_T, c_drive, c_back, 0.0,
                                    False)
        F_n, _, flank_n = _film_contact(h, 0, 0, 1, 0.0, w0, dlw, 49, K_T, c_drive, c_back, 0.0, B)
        assert flank == flank_n == expected
        assert F == pytest.approx(F_n, rel=2e-5, abs=0.0) if expected else F == 0.0


@pytest.fixture(scope="module")
def stand_in(default_gearbox):
    return TabulatedLubrication({p: StandInFilm(design_space(default_gearbox, p).box(INPUTS))
                                 for p in pairs_of(default_gearbox)}, name="stand-in film", out_of_box="clip")


@pytest.mark.parametrize("speed, torque", [(3000.0, 100.0), (4000.0, 400.0), (2000.0, 25.0)])
def test_kernel_forces_of_the_read_equal_the_newton_solve(default_gearbox, stand_in, speed, torque):
    # states of a lubricated run (a mesh period after 2 ms of start-up), each pair starting from its load of the
    # state before: the mesh forces of both paths agree within the reference's own tolerance
    system = build_system(default_gearbox, speed, torque, lubrication=stand_in)
    geo = system.geometry
    omega_c, f_mesh = geo.carrier_speeds(speed)["carrier"], geo.mesh_frequency(speed)
    arrays, q0 = kernel_input(system, torque, omega_c, f_mesh, 0.01)
    dt, *_ = time_grid(system.model, omega_c, f_mesh, 0.01, 0.0, 48, 10, 48)
    n_skip = int(2e-3 / dt)
    Q, V, _, _ = run_kernel(arrays, q0, np.zeros_like(q0), dt, n_skip + 48, n_skip, 1)
    reference = arrays._replace(contact_solve="newton")
    worst, loaded = 0.0, 0
    for k in range(1, Q.shape[0]):
        t = (n_skip + k) * dt
        _, _, w = kernel_force(reference, Q[k - 1], V[k - 1], t - dt)
        _, f_read, w_read = kernel_force(arrays, Q[k], V[k], t, wstate=w)
        _, f_newton, w_newton = kernel_force(reference, Q[k], V[k], t, wstate=w)
        scale = np.maximum(np.abs(f_newton), 1.0)
        worst = max(worst, float(np.max(np.abs(f_read - f_newton) / scale)))
        loaded += int(np.count_nonzero(w_newton))
    assert loaded > Q.shape[0] * len(system.model.meshes)  # more than one loaded pair per mesh on average
    assert worst <= 2e-5


def test_contact_solve_is_validated_and_recorded_only_for_the_reference(default_gearbox, stand_in):
    with pytest.raises(ValueError, match="contact_solve must be one of read, newton, series, 'brent' was given"):
        simulate(default_gearbox, 3000.0, 100.0, duration=1e-3, transient=0.0, lubrication=stand_in,
                 contact_solve="brent")
    run = simulate(default_gearbox, 3000.0, 100.0, duration=1e-3, transient=0.0, lubrication=stand_in,
                   contact_solve="newton")
    assert run.settings["contact_solve"] == "newton"
    assert "contact_solve" not in simulate(default_gearbox, 3000.0, 100.0, duration=1e-3, transient=0.0,
                                           lubrication=stand_in).settings


@pytest.mark.parametrize("speed, torque", [(3000.0, 100.0), (2000.0, 25.0)])
def test_whole_runs_of_the_read_equal_the_newton_reference(default_gearbox, stand_in, speed, torque):
    # 10 ms of the default gearbox from the static state with the stand-in film, the read (default) against the
    # Newton reference: the runs differ by the reference's stopping tolerance (1e-5 of its bracket per solve)
    # carried through the dynamics, measured 3.4e-8 and 4.3e-8 of the largest mesh force (peak-to-peak 7.9e-8 and
    # 5.7e-8 relative); allowed 1e-6
    read = simulate(default_gearbox, speed, torque, duration=0.01, transient=0.0, lubrication=stand_in)
    newton = simulate(default_gearbox, speed, torque, duration=0.01, transient=0.0, lubrication=stand_in,
                      contact_solve="newton")
    largest = np.abs(newton.mesh_force).max()
    assert np.abs(read.mesh_force - newton.mesh_force).max() <= 1e-6 * largest
    spread_read = np.ptp(read.mesh_force, axis=0)
    spread_newton = np.ptp(newton.mesh_force, axis=0)
    np.testing.assert_allclose(spread_read, spread_newton, rtol=1e-6)
    assert np.all(spread_newton > 0.05 * largest)  # the meshes vibrate: the comparison is not of constants


@pytest.mark.parametrize("y, rtol", [(0.08, 1e-9), (0.16, 1e-7), (0.33, 1e-5)])
def test_the_cells_series_root_is_within_its_bound(y, rtol):
    # a exp(y t) = p + dh t constructed from its exact root t on [0, 1], films from rigid (dh = 0) to 1e4 times
    # softer than the tooth: the force's error k |dh| dt relative to the force, bound about 0.14 eps y^5 |dh| / a
    # (measured 1.0e-10 / 1.5e-8 / 3.2e-6)
    worst = 0.0
    for beta in (0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0, 1e4):
        dh = -beta * y
        for t in np.linspace(0.0, 1.0, 101):
            p = np.exp(y * t) - dh * t
            worst = max(worst, abs(dh) * abs(_cell_series.py_func(1.0, p, dh, y) - t) / (p + dh * t))
    assert worst <= rtol


@pytest.mark.parametrize("speed, torque", [(3000.0, 100.0), (2000.0, 25.0)])
def test_whole_runs_of_the_series_root_equal_the_newton_reference(default_gearbox, stand_in, speed, torque):
    # as the read's whole runs above, with contact_solve="series": measured 3.5e-8 and 4.2e-8 of the largest mesh force
    # (2.7e-9 / 3.3e-9 from the read's runs; peak-to-peak 7.4e-8 and 5.6e-8 relative); allowed 1e-6
    series = simulate(default_gearbox, speed, torque, duration=0.01, transient=0.0, lubrication=stand_in,
                      contact_solve="series")
    newton = simulate(default_gearbox, speed, torque, duration=0.01, transient=0.0, lubrication=stand_in,
                      contact_solve="newton")
    largest = np.abs(newton.mesh_force).max()
    assert np.abs(series.mesh_force - newton.mesh_force).max() <= 1e-6 * largest
    np.testing.assert_allclose(np.ptp(series.mesh_force, axis=0), np.ptp(newton.mesh_force, axis=0), rtol=1e-6)
    assert series.settings["contact_solve"] == "series"


def test_the_roots_exponential_is_the_librarys_to_rounding():
    # the cell root's exp without a library call (so that the roots of all pairs vectorise): against math.exp,
    # itself within 1 ulp (glibc), over the root's range |y (t - 1/2)| <= y / 2 for load steps y up to 4
    u = np.linspace(-2.0, 2.0, 4001)
    err = np.array([abs(_exp_near(v) - math.exp(v)) / math.exp(v) for v in u])
    assert err.max() < 6e-15
    small = np.abs(u) <= 0.2  # the default grids: y = 0.16
    assert err[small].max() < 1e-15


def test_the_packed_read_equals_the_newton_reference_on_random_states(default_gearbox, stand_in):
    # the kernel's read (its cell roots packed: only the pairs in contact inside the load grid have one) against
    # the reference path (_lubricated_pair_newton in the kernel's pair loop) on states of a run scaled by s: s < 0
    # puts the meshes on their back flanks, s = 0.05 opens them (contact loss), s = 8 loads them above the grid's
    # last node; the same tables on a grid that starts 300 times heavier put loads below its first node; the
    # previous loads (the walk's start) drawn at random between none and twice the grid's heaviest load. Mesh
    # forces within the reference's tolerance (1e-5 of its bracket per pair: 2e-5 of the force allowed, as above),
    # the carried loads likewise.
    system = build_system(default_gearbox, 3000.0, 100.0, lubrication=stand_in)
    geo = system.geometry
    omega_c, f_mesh = geo.carrier_speeds(3000.0)["carrier"], geo.mesh_frequency(3000.0)
    arrays, q0 = kernel_input(system, 100.0, omega_c, f_mesh, 0.01)
    dt, *_ = time_grid(system.model, omega_c, f_mesh, 0.01, 0.0, 48, 10, 48)
    Q, V, _, _ = run_kernel(arrays, q0, np.zeros_like(q0), dt, 400, 300, 10)
    rng = np.random.default_rng(20)
    seen = {"back": 0, "open": 0, "below": 0, "above": 0, "inside": 0}
    worst_force = worst_load = 0.0
    shifted = arrays._replace(wgrid=arrays.wgrid * [300.0, 1.0, 1.0])
    for k, s, read in itertools.product(range(Q.shape[0]), (-1.0, 0.05, 1.0, 8.0), (arrays, shifted)):
        reference = read._replace(contact_solve="newton")
        w_lo = read.wgrid[:, :1]
        w_hi = w_lo * np.exp(read.wgrid[:, 1:2] * (read.wgrid[:, 2:] - 1))
        t = (300 + 10 * k) * dt
        w = rng.uniform(0.0, 2.0, (len(w_lo), 4)) * w_hi * (rng.random((len(w_lo), 4)) < 0.8)
        _, f_read, w_read = kernel_force(read, s * Q[k], s * V[k], t, wstate=w)
        _, f_newton, w_newton = kernel_force(reference, s * Q[k], s * V[k], t, wstate=w)
        worst_force = max(worst_force, float(np.max(np.abs(f_read - f_newton) / np.maximum(np.abs(f_newton), 1.0))))
        worst_load = max(worst_load, float(np.max(np.abs(w_read - w_newton) / np.maximum(w_newton, 1.0))))
        np.testing.assert_array_equal(w_read == 0.0, w_newton == 0.0)  # the same pairs in contact
        on = w_newton > 0.0
        seen["back"] += int(np.count_nonzero(f_newton < 0.0))
        seen["open"] += int(np.count_nonzero(f_newton == 0.0))
        seen["below"] += int(np.count_nonzero(on & (w_newton < w_lo)))
        seen["above"] += int(np.count_nonzero(w_newton > w_hi))
        seen["inside"] += int(np.count_nonzero(on & (w_newton >= w_lo) & (w_newton <= w_hi)))
    assert min(seen.values()) > 10, seen  # every case occurred
    assert worst_force <= 2e-5
    assert worst_load <= 2e-5


def test_the_load_counters_of_the_read_equal_the_newton_reference(default_gearbox, stand_in):
    # loads outside the table are counted as before: the stand-in's tables on a grid of 9 loads from 100 times
    # its lightest (22.9 to 82.7 kN/m; the run's loads 10-104 kN/m) put pair-steps of a run at 3000 rpm / 100 N m
    # below and above the grid; the read's counters (and the extreme loads queried) equal the Newton reference's
    system = build_system(default_gearbox, 3000.0, 100.0, lubrication=stand_in)
    geo = system.geometry
    omega_c, f_mesh = geo.carrier_speeds(3000.0)["carrier"], geo.mesh_frequency(3000.0)
    arrays, q0 = kernel_input(system, 100.0, omega_c, f_mesh, 0.01)
    arrays = arrays._replace(wgrid=np.column_stack([100.0 * arrays.wgrid[:, 0], arrays.wgrid[:, 1],
                                                    np.full(len(arrays.wgrid), 9.0)]))
    dt, *_ = time_grid(system.model, omega_c, f_mesh, 0.01, 0.0, 48, 10, 48)
    result = {}
    for solve in ("read", "newton"):
        counts = np.zeros((arrays.H.shape[0], 4), dtype=np.int64)
        extremes = np.tile([np.inf, 0.0], (arrays.H.shape[0], 1))
        run_kernel(arrays._replace(contact_solve=solve), q0, np.zeros_like(q0), dt, 2000, 500, 10,
                   load_counts=counts, load_extremes=extremes)
        result[solve] = counts, extremes
    np.testing.assert_array_equal(result["read"][0], result["newton"][0])
    np.testing.assert_allclose(result["read"][1], result["newton"][1], rtol=2e-5)
    below, above = result["read"][0][:, 1:3].sum(axis=0)
    assert below > 0 and above > 0
