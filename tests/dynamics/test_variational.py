"""The monodromy of the one-period flow from the variational equations (dynamics.variational) against central
differences of the flow itself (an independent derivative of the same map), and shooting with it against shooting
with the finite-difference monodromy (the previous method)."""

import numpy as np
import pytest

from dynamics.gearbox import load_gearbox
from dynamics.lubrication import TabulatedLubrication
from dynamics.periodic import monodromy, shoot, sweep
from dynamics.steady_state import SpeedFlow, gear_flow
from dynamics.variational import advance_tangent, dry_only
from studies.response import SWEEP_OPTIONS
from tests.dynamics.test_out_of_box import FilmModel

SIMPLE = "examples/simple_planetary.toml"


@pytest.fixture(scope="module")
def flow():
    return gear_flow(load_gearbox(SIMPLE), 2000.0, 100.0)


@pytest.fixture(scope="module")
def orbit(flow):
    return shoot(flow, flow.x_static, flow.speed_rpm, flow.scale, batched=True)


def test_the_tangent_flow_is_the_flow_bit_for_bit_and_its_derivative_matches_central_differences(flow, orbit):
    x = orbit.state
    nd = flow.n_dof
    x1, M = advance_tangent(flow.kernel, x[:nd], x[nd: 2 * nd], x[2 * nd], flow.dt, flow.steps)
    assert np.array_equal(x1, flow(x))
    fd = monodromy(flow, x, flow.speed_rpm, flow.scale, batched=True, central=True)
    s = flow.scale
    scaled = lambda a: a * s[None, :] / s[:, None]  # noqa: E731
    # central differences with steps eps^(1/3) of the scale: truncation O(h^2) and rounding eps/h, about 1e-10
    # relative; measured 4.6e-8 in the scaled entries (largest scaled entry about 4.5), the differences' own error
    assert np.abs(scaled(M - fd)).max() < 1e-6
    assert np.abs(scaled(M)).max() > 1.0
    # one column along a direction equals M times it
    d = np.random.default_rng(0).standard_normal(x.size) * s
    _, col = advance_tangent(flow.kernel, x[:nd], x[nd: 2 * nd], x[2 * nd], flow.dt, flow.steps, directions=d)
    assert np.allclose(col[:, 0], M @ d, rtol=1e-10, atol=1e-12 * np.abs(M @ d).max())


def test_shooting_with_the_variational_monodromy_finds_the_same_orbit_and_multipliers(flow, orbit):
    fast = shoot(flow, flow.x_static, flow.speed_rpm, flow.scale, batched=True,
                 jacobian=lambda x, p: flow.tangent(x))
    assert fast.tangents >= 1 and fast.flows < orbit.flows / 5
    assert np.abs((fast.state - orbit.state) / flow.scale).max() < 1e-8
    # the forward-difference M of the old path carries its O(sqrt(eps)) error (1.3e-6 in the spectral radius,
    # measured); the central-difference M agrees to its own smaller error
    assert abs(fast.spectral_radius - orbit.spectral_radius) < 1e-5
    central = monodromy(flow, fast.state, flow.speed_rpm, flow.scale, batched=True, central=True)
    assert abs(fast.spectral_radius - np.abs(np.linalg.eigvals(central)).max()) < 1e-7


def test_sweep_with_the_response_settings_equals_the_finite_difference_sweep(flow):
    sf = SpeedFlow(load_gearbox(SIMPLE), 100.0, flow)
    grid = [2000.0, 2050.0, 2100.0]
    fast = sweep(sf, flow.x_static, grid, flow.scale, batched=True, jacobian=sf.tangent, **SWEEP_OPTIONS)
    slow = sweep(sf, flow.x_static, grid, flow.scale, batched=True)
    for a, b in zip(fast.orbits, slow.orbits, strict=True):
        assert np.abs((a.state - b.state) / flow.scale).max() < 1e-7
        assert abs(a.spectral_radius - b.spectral_radius) < 1e-5
    assert fast.flows + 7 * fast.tangents < slow.flows / 3


def test_lubricated_meshes_are_refused_and_the_flow_falls_back_to_differences():
    lub = gear_flow(load_gearbox(SIMPLE), 2000.0, 100.0, lubrication=TabulatedLubrication(FilmModel(),
                                                                                          out_of_box="clip"))
    assert not dry_only(lub.kernel)
    x = lub.x_static
    nd = lub.n_dof
    with pytest.raises(ValueError, match="dry meshes only"):
        advance_tangent(lub.kernel, x[:nd], x[nd: 2 * nd], x[2 * nd], lub.dt, lub.steps)
    x1, M = lub.tangent(x)
    assert np.array_equal(x1, lub(x)) and M.shape == (x.size, x.size)
