"""Periodic steady states of the shipped gearboxes by shooting (dynamics.steady_state) against time marching.

The orbit from shooting must equal the steady state of a long time-marched run of the same integrator
(dynamics.integrate.run_kernel from simulate's static start) within 1e-6 of the largest static mesh force, dry and
with film tables from a stand-in predictor (tests/dynamics/test_out_of_box.FilmModel); its stability verdict must
agree with a march from a perturbed start (the distance decays at the rate of the largest multiplier).
"""

import numpy as np
import pytest

from dynamics.gearbox import load_gearbox
from dynamics.integrate import run_kernel
from dynamics.lubrication import TabulatedLubrication
from dynamics.steady_state import SpeedFlow, gear_flow, steady_orbit, steps_per_period
from tests.dynamics.test_out_of_box import FilmModel

SIMPLE = "examples/simple_planetary.toml"


def _marched_forces(flow, periods):
    """Mesh forces over the last of ``periods`` mesh periods of a run from simulate's static start [N]."""
    q0, nd = flow.x_static[: flow.n_dof], flow.n_dof
    return run_kernel(flow.arrays, q0, np.zeros(nd), flow.dt, periods * flow.steps, (periods - 1) * flow.steps,
                      1)[3]


@pytest.mark.parametrize("path, lubricated, speed", [
    (None, False, 3000.0), (None, True, 3000.0), (SIMPLE, False, 2000.0), (SIMPLE, True, 2000.0)])
def test_orbit_equals_the_long_time_marched_steady_state(path, lubricated, speed):
    gearbox = load_gearbox(path)
    lub = TabulatedLubrication(FilmModel(), out_of_box="clip") if lubricated else None
    flow = gear_flow(gearbox, speed, 100.0, lubrication=lub)
    orbit = steady_orbit(flow)
    assert orbit.residual <= 1e-9 and orbit.iterations <= 6
    assert orbit.stable
    error = np.abs(_marched_forces(flow, 300) - flow.mesh_forces(orbit.state)).max() / flow.force_scale
    # measured at 300 periods: default 1.1e-8 dry, 6.6e-9 lubricated (the lubricated contact solve's tolerance
    # floor is about 5e-9)
    assert error < 1e-6
    # and the march has not converged yet at 100 periods: the comparison is not trivially met by a short run
    assert np.abs(_marched_forces(flow, 100) - flow.mesh_forces(orbit.state)).max() / flow.force_scale > 1e-6


def test_stable_verdict_agrees_with_a_perturbed_march():
    flow = gear_flow(load_gearbox(SIMPLE), 2000.0, 100.0)
    orbit = steady_orbit(flow)
    rng = np.random.default_rng(1)
    x = orbit.state + 1e-2 * flow.scale * rng.standard_normal(orbit.state.size)
    dist = []
    for _ in range(300):
        x = flow(x)
        dist.append(np.max(np.abs((x - orbit.state) / flow.scale)))
    assert dist[-1] < 1e-3 * dist[0]  # attracted
    # the asymptotic decay per period is the largest multiplier's modulus (a Jordan block of the load control's
    # triple pole adds a polynomial factor: compare over 100 periods, within 3 %)
    rate = (dist[-1] / dist[-101]) ** (1 / 100)
    assert abs(rate - orbit.spectral_radius) < 0.03 * orbit.spectral_radius


def test_steps_per_period_rounds_the_simulate_step_to_a_whole_fraction():
    gearbox = load_gearbox(None)
    n = steps_per_period(gearbox, 3000.0, 100.0)
    flow = gear_flow(gearbox, 3000.0, 100.0, steps=n)
    assert n == 198  # 1 / (f_mesh dt) = 197.29 with simulate's dt (10 steps per period of 36.0 kHz)
    assert flow.dt <= 2.7768e-6 and abs(flow.dt * n - flow.period) < 1e-15
    with pytest.raises(ValueError, match="steps must be at least 8"):
        gear_flow(gearbox, 3000.0, 100.0, steps=4)


@pytest.mark.parametrize("path", [None, SIMPLE])
def test_a_speed_range_is_not_rebuilt_and_equals_the_full_build(path):
    # K (centripetal, quadratic in the carrier speed), C (gyroscopic, linear) and f_ext by quadratic interpolation
    # of three built speeds, exact up to rounding; the mesh frequency and the friction table at the speed
    gearbox = load_gearbox(path)
    ref = gear_flow(gearbox, 2000.0, 100.0, steps=200)
    speeds = SpeedFlow(gearbox, 100.0, ref)
    for n in (2345.6, 5900.0):  # inside and beyond the built speeds (2000, 2500, 3000)
        fast, full = speeds.at(n), gear_flow(gearbox, n, 100.0, steps=200, scale=ref.scale)
        for name in ("K", "C", "fext"):
            a, b = getattr(fast.arrays, name), getattr(full.arrays, name)
            assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max()  # measured 7e-15
        assert fast.arrays.fm == full.arrays.fm and np.array_equal(fast.arrays.mutab, full.arrays.mutab)
        assert np.array_equal(fast.static_force, full.static_force)
        x = full.x_static
        assert np.abs((fast(x) - full(x)) / ref.scale).max() < 1e-11  # measured 5.5e-13
    assert not speeds.rebuild
    lubricated = SpeedFlow(gearbox, 100.0, ref, lubrication=TabulatedLubrication(FilmModel(), out_of_box="clip"))
    assert lubricated.rebuild  # film tables depend on speed: built in full
