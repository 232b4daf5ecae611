"""The compiled versions of the dynamics kernels (dynamics.integrate, module docstring): over runs of every kind, each
kernel compiles in one version, two where it takes the error offsets (with and without errors); and the empty inputs
that make it so (no squeeze table, no start cells) and the version without errors give the results of the inputs
they stand for, bit for bit.

numba compiles a function once per combination of its arguments' types; None is a type of its own, so kernels
whose optional inputs were "an array or None" compiled in up to five versions on a cold cache. The checks compare
two paths through the kernel that must agree exactly by arithmetic: error offsets whose terms all have zero
amplitude against none (the kernel skips a zero term, d = h q either way); a squeeze table of zeros in the mode
that adds it to the empirical damping (c_j + 0 = c_j, to rounding: the damping's quotient is rounded in another
order beside the squeeze term) against the empty table; the start cells of the film read
computed once per step (run_kernel) against the empty cells, found in every stage (advance_kernel).

The version check sees every version compiled in its process, those of other tests' direct kernel calls included
(pytest-xdist runs several test files in one worker): such calls pass every argument as the package passes it.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numpy.testing import assert_allclose

import dynamics.integrate
import dynamics.pair_states
import dynamics.variational
from dynamics.gearbox import with_values
from dynamics.integrate import P_SQZ, advance_kernel, kernel_force, run_kernel
from dynamics.lubrication import TabulatedLubrication
from dynamics.pair_states import pair_states
from dynamics.simulate import kernel_input, simulate, time_grid
from dynamics.steady_state import gear_flow
from dynamics.system import build_system
from tehl_solver.variables import INPUTS

KERNEL_MODULES = (dynamics.integrate, dynamics.pair_states, dynamics.variational)


class LinearFilm:
    """h_c = 1 um - 1e-12 m^2/N w, friction 0.05 w sign(srr): a stand-in film predictor (SI)."""

    def predict(self, X):
        R, srr, u_e, w = np.asarray(X).T
        return np.column_stack([1e-6 - 1e-12 * w, 0.05 * w * np.sign(srr)])


class PowerRate:
    """Squeeze compliance rate c/k^2 = 3e-17 (R / 10 mm) (w / 1e5 N/m)^-0.8 [m^2 s/N]."""

    def predict(self, X):
        X = np.asarray(X, dtype=float)
        return 3e-17 * (X[:, INPUTS.index("R")] / 0.01) * (X[:, INPUTS.index("w")] / 1e5) ** -0.8


@pytest.fixture(scope="module")
def lubrication():
    return TabulatedLubrication(LinearFilm(), n_x=11, n_w=9, w_max=3e5, out_of_box="clip")


def _versions() -> dict:
    """Every kernel of the dynamics modules that has been compiled or loaded: its signatures."""
    return {f"{mod.__name__}.{name}": list(obj.signatures) for mod in KERNEL_MODULES for name, obj in vars(mod).items()
            if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.signatures}


def test_every_kernel_has_one_version_after_runs_of_every_kind(default_gearbox, lubrication):
    pinned = with_values(default_gearbox, "errors", pin_tangential=[25e-6, 0.0, 0.0, 0.0])
    squeeze = lubrication.variant(damping=PowerRate(), squeeze=True, squeeze_mode="add")
    short = dict(duration=0.001, transient=0.0005)
    for gearbox in (default_gearbox, pinned):  # each run's responses re-evaluate its pairs (pair_states)
        for lub, solve in ((None, "read"), (lubrication, "read"), (lubrication, "newton"), (squeeze, "read")):
            simulate(gearbox, 3000.0, 100.0, lubrication=lub, contact_solve=solve, **short)
        for lub in (None, lubrication):  # the periodic flows: advance_kernel, batches, the variational equations
            flow = gear_flow(gearbox, 3000.0, 100.0, lubrication=lub, steps=64)
            flow(np.stack([flow.x_static, flow.x_static]))
            if lub is None:
                flow.tangent(flow.x_static)
    # the kernels called from Python have their versions listed whether they were compiled or loaded from numba's
    # cache; their argument types decide those of the kernels they call (listed only where compiled: a cold cache)
    versions = _versions()
    for kernel in ("integrate._run", "integrate._rhs", "integrate._advance_batch", "integrate._loads_at",
                   "pair_states._evaluate", "variational._advance_tangent"):
        assert f"dynamics.{kernel}" in versions
    # two versions only where they differ by the error offsets, None or a float array (nm, n_terms, 3)
    offsets = "Array(float64, 3, 'C', False, aligned=True)"
    several = {name: [str(s) for s in sigs] for name, sigs in versions.items()
               if len(sigs) > 2 or len({str(s).replace("none", offsets) for s in sigs}) > 1}
    assert not several, f"kernels compiled in versions other than with and without error offsets: {several}"
    assert len(versions["dynamics.integrate._run"]) == 2  # dry and lubricated, squeeze or not; with errors or not


@pytest.fixture(scope="module")
def lubricated_input(default_gearbox, lubrication):
    system = build_system(default_gearbox, 3000.0, 100.0, lubrication=lubrication)
    geo = system.geometry
    omega_c, f_mesh = geo.carrier_speeds(3000.0)["carrier"], geo.mesh_frequency(3000.0)
    arrays, q0 = kernel_input(system, 100.0, omega_c, f_mesh, 0.01)
    dt = time_grid(system.model, omega_c, f_mesh, 0.002, 0.001, 48, 10, 48)[0]
    return arrays, q0, dt


def test_error_terms_of_zero_amplitude_give_the_run_without_terms(lubricated_input):
    arrays, q0, dt = lubricated_input
    assert arrays.doff is None
    nm, v0 = arrays.H.shape[0], np.zeros(q0.size)
    zero = arrays._replace(doff=np.zeros((nm, 3, 3)) + [0.0, 300.0, 0.5])  # zero amplitudes, some frequency
    F0 = run_kernel(arrays, q0, v0, dt, 200, 0, 1)[3]
    F1 = run_kernel(zero, q0, v0, dt, 200, 0, 1)[3]
    assert np.abs(F0).max() > 0 and np.array_equal(F0, F1)
    a0 = advance_kernel(arrays, q0, v0, arrays.load_integral_state, dt, 50)
    a1 = advance_kernel(zero, q0, v0, arrays.load_integral_state, dt, 50)
    assert all(np.array_equal(x, y) for x, y in zip(a0, a1, strict=True))
    t, Q = np.array([0.0, 3 * dt]), np.stack([q0, q0])
    p0, p1 = pair_states(arrays, t, Q, 0 * Q), pair_states(zero, t, Q, 0 * Q)
    assert all(np.array_equal(x, y, equal_nan=True) for x, y in zip(p0, p1, strict=True))
    assert np.array_equal(kernel_force(arrays, q0, v0, 1e-4)[0], kernel_force(zero, q0, v0, 1e-4)[0])


def test_a_zero_squeeze_table_added_to_the_damping_gives_the_run_without_squeeze(lubricated_input):
    arrays, q0, dt = lubricated_input
    assert np.all(arrays.prm[:, P_SQZ] == 0)  # no squeeze: the kernel gets the empty table
    prm = arrays.prm.copy()
    prm[:, P_SQZ] = 1.0  # "add": c_j = c_m k / k_ref + k^2 r / b with r = 0
    zero = arrays._replace(prm=prm, sqtab=np.zeros(arrays.hctab.shape))
    v0 = np.zeros(q0.size)
    F0 = run_kernel(arrays, q0, v0, dt, 200, 0, 1)[3]
    F1 = run_kernel(zero, q0, v0, dt, 200, 0, 1)[3]
    # the same damping c_m/k_ref k / (1 + k co), rounded in another order with the table (integrate._pair_force)
    assert_allclose(F1, F0, rtol=1e-12, atol=1e-12 * np.abs(F0).max())
    rate = zero._replace(sqtab=np.full(arrays.hctab.shape, 1e-15))  # the table is read where it is not empty
    assert not np.array_equal(F0, run_kernel(rate, q0, v0, dt, 200, 0, 1)[3])


def test_start_cells_once_per_step_equal_the_cells_of_every_stage(lubricated_input):
    arrays, q0, dt = lubricated_input
    n = 120
    Q, V, _, _ = run_kernel(arrays, q0, np.zeros(q0.size), dt, n + 1, 0, 1)  # the film read with its start cells
    q, v, _, _ = advance_kernel(arrays, q0, np.zeros(q0.size), arrays.load_integral_state, dt, n,
                                wstate0=np.zeros((arrays.H.shape[0], 4)))  # the empty cells: found per stage
    assert np.array_equal(q, Q[n]) and np.array_equal(v, V[n])
