"""Run-up and run-down differ on a shipped gearbox: the simple example (examples/simple_planetary.toml, dry,
100 N m) near its main resonance at about 3600 rpm sun speed, where the teeth lose contact on the upper branch.

Two stable period-one orbits coexist at 3575 and 3600 rpm (dynamic factor about 1.9-2.0 without contact loss, and
3.6-3.9 with it); the lower one ends between 3600 and 3625 rpm, where a run-up jumps onto the upper one. Each claim
is checked by time marching of the same flow: a perturbed march returns to each coexisting orbit, and a march at
3625 rpm from the lower orbit of 3600 rpm ends on the orbit the run-up jumped to. The whole curve and the
run-down's jump back (below 3400 rpm, after a period-doubling window) are in benchmarks/bench_response.py
--hysteresis and docs/periodic.md.
"""

import numpy as np
import pytest

from dynamics.gearbox import load_gearbox
from dynamics.periodic import continuation, shoot, sweep
from dynamics.steady_state import SpeedFlow, gear_flow, steps_per_period
from studies.response import SWEEP_OPTIONS

SIMPLE = "examples/simple_planetary.toml"
UP = [3575.0, 3600.0, 3625.0]


@pytest.fixture(scope="module")
def sweeps():
    gb = load_gearbox(SIMPLE)
    ref = gear_flow(gb, UP[0], 100.0, steps=steps_per_period(gb, UP[0], 100.0))
    sf = SpeedFlow(gb, 100.0, ref)
    opts = {"batched": True, "jacobian": sf.tangent, **SWEEP_OPTIONS}
    up = sweep(sf, ref.x_static, UP, ref.scale, **opts)
    down = sweep(sf, up.orbits[-1].state, UP[::-1], ref.scale, **opts)
    return sf, up, down


def _kv(sf, orbit):
    return float(sf.at(orbit.parameter).dynamic_factor(orbit.state).max())


def _loses_contact(sf, orbit):
    return bool(np.any(np.min(np.abs(sf.at(orbit.parameter).mesh_forces(orbit.state)), axis=0) == 0.0))


def test_run_up_jumps_onto_the_upper_branch_and_run_down_stays_on_it(sweeps):
    sf, up, down = sweeps
    assert up.jumps == (2,) and down.jumps == ()
    kv_up = [_kv(sf, o) for o in up.orbits]
    kv_down = [_kv(sf, o) for o in down.orbits[::-1]]
    # measured: run-up 1.907 / 1.987 / 3.298, run-down 3.887 / 3.567 / 3.298
    assert kv_up[0] < 2.1 and kv_up[1] < 2.1 and kv_up[2] > 3.0
    assert kv_down[0] > 3.5 and kv_down[1] > 3.4 and kv_down[2] == pytest.approx(kv_up[2], abs=1e-9)
    assert up.stable.all() and down.stable.all()
    assert not _loses_contact(sf, up.orbits[1]) and _loses_contact(sf, down.orbits[1])


def test_both_coexisting_orbits_attract_a_perturbed_march(sweeps):
    sf, up, down = sweeps
    flow = sf.at(3600.0)
    rng = np.random.default_rng(0)
    for orbit in (up.orbits[1], down.orbits[1]):
        assert orbit.parameter == 3600.0
        x = orbit.state + 1e-2 * flow.scale * rng.standard_normal(flow.scale.size)
        start = np.max(np.abs((x - orbit.state) / flow.scale))
        for _ in range(300):
            x = flow(x)
        # measured: 1.3e-2 -> 3.9e-7 (lower), 2.1e-2 -> 3.0e-8 (upper)
        assert np.max(np.abs((x - orbit.state) / flow.scale)) < 1e-4 * start


def test_the_run_up_jump_is_confirmed_by_time_marching(sweeps):
    sf, up, _ = sweeps
    flow = sf.at(3625.0)
    x = up.orbits[1].state  # the lower orbit of 3600 rpm
    for _ in range(800):
        x = flow(x)
    error = np.abs(flow.mesh_forces(x) - flow.mesh_forces(up.orbits[2].state)).max() / flow.force_scale
    assert error < 1e-6  # measured 1e-13 after 800 periods (4e-8 after 400)


def test_continuation_finds_the_fold_where_the_lower_branch_ends(sweeps):
    # the lower branch loses contact from about 3605 rpm (grazing) and turns back at a fold (a multiplier through
    # +1) just past 3614 rpm, between the run-up's last low speed (3600) and its jump speed (3625)
    sf, up, _ = sweeps
    start = up.orbits[1]  # 3600 rpm, lower
    second = shoot(sf, start.state, 3605.0, sf.reference.scale, batched=True, jacobian=sf.tangent)
    change = float(np.linalg.norm((second.state - start.state) / sf.reference.scale))
    branch = continuation(sf, start, sf.reference.scale, p_min=3550.0, p_max=3650.0, ds=1.0, ds_min=1e-3,
                          ds_max=30.0, parameter_scale=5.0, state_weight=1.0 / change, max_points=40, batched=True,
                          jacobian=sf.tangent)
    folds = branch.folds()
    assert folds.size >= 1 and 3610.0 < folds[0] < 3620.0  # measured 3614.81
    kinds = [(kind, p) for _, kind, p in branch.events]
    assert kinds and kinds[0][0] == "fold" and 3610.0 < kinds[0][1] < 3620.0  # measured 3614.75
    assert branch.orbits[0].stable and not branch.orbits[-1].stable
