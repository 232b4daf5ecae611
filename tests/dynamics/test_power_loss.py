"""Mesh power loss against Ohlendorf's closed form (dynamics.power_loss, dynamics.responses).

Ohlendorf's gear loss factor H_V = pi (u + 1) / (z1 u cos beta_b) (1 - eps_alpha + eps_1^2 + eps_2^2) (Ohlendorf,
dissertation TU Muenchen 1958; Niemann and Winter, Maschinenelemente II, 1989; ISO/TR 14179-2:2001) holds for a
constant friction coefficient and the load split F / 2 in double contact. The dynamic runner differs from it by its
load sharing (by stiffness, and between the sets of a planetary), by the friction's moment on the normal loads and by
the smooth sign of its dry friction; the tests below take these apart one at a time (numbers in docs/power_loss.md).
"""

import math

import numpy as np
import pytest

from dynamics.gearbox import default_gearbox_text, load_gearbox, parse_gearbox
from dynamics.geometry import cached_geometry
from dynamics.power_loss import (
    contact_ratios,
    idealised_loss_factor,
    mesh_loss_factor,
    ohlendorf_loss_factor,
    quasi_static_losses,
)
from dynamics.responses import cycle_mean
from dynamics.simulate import simulate
from dynamics.system import build_system
from tests.conftest import SIMPLE_TOML_CHANGES, edit_toml

SIMPLE = "examples/simple_planetary.toml"
#: (gearbox file, sun speed [rpm], torque [N m], window [s], samples per mesh period): slow enough to be
#: quasi-static, one recorded sample per step or two (the pairs are re-evaluated at exact states)
LOW_SPEED = {"dual-star": (None, 500.0, 100.0, 0.1, 1200), "simple": (SIMPLE, 150.0, 1000.0, 0.3, 3000)}


def test_closed_form_of_a_textbook_spur_pair():
    # 20/40 teeth, m = 2 mm, alpha = 20 deg, standard addenda (the conftest's simple set's sun-planet pair):
    # eps_1 = (sqrt(r_a1^2 - r_b1^2) - r_b1 tan alpha) / p_b by hand, independent of dynamics.geometry
    gearbox = parse_gearbox(edit_toml(default_gearbox_text(), SIMPLE_TOML_CHANGES))
    mesh = cached_geometry(gearbox).meshes["sun-planet"]
    alpha, p_b = math.radians(20.0), math.pi * 2e-3 * math.cos(math.radians(20.0))
    eps = [(math.sqrt((r + 2e-3) ** 2 - (r * math.cos(alpha)) ** 2) - r * math.cos(alpha) * math.tan(alpha)) / p_b
           for r in (20e-3, 40e-3)]
    assert contact_ratios(mesh)[1:] == pytest.approx(eps, rel=1e-9)
    assert contact_ratios(mesh)[0] == pytest.approx(1.635, abs=1e-3)  # eps_alpha of 20/40 teeth, 20 deg
    expected = math.pi * 3.0 / (20 * 2.0) * (1 - sum(eps) + eps[0] ** 2 + eps[1] ** 2)
    assert mesh_loss_factor(mesh) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.1662, abs=2e-4)
    # eps_alpha = 1 with the pitch point in the middle: (1 - 1 + 1/4 + 1/4) = 1/2
    assert ohlendorf_loss_factor(20, 40, 0.5, 0.5) == pytest.approx(math.pi * 1.5 / 20 * 0.5, rel=1e-12)


def test_internal_mesh_sign_convention():
    # planet 35 on ring 141: both turn the same way, the sliding is |w_1 - w_2| |s| = w_1 (1 - 35/141) |s|, which
    # the formula gives with z2 = -141, u = -141/35: (u + 1) / u = 1 - 35/141
    h = ohlendorf_loss_factor(35, -141, 0.8, 0.9)
    assert h == pytest.approx(math.pi * (1 - 35 / 141) / 35 * (1 - 1.7 + 0.64 + 0.81), rel=1e-12)
    assert ohlendorf_loss_factor(35, 141, 0.8, 0.9) / h == pytest.approx((1 + 35 / 141) / (1 - 35 / 141))
    with pytest.raises(ValueError, match="z2"):
        ohlendorf_loss_factor(35, -20, 0.8, 0.9)


@pytest.mark.parametrize("path", [None, SIMPLE])
def test_idealised_sharing_integrated_along_the_path_is_the_closed_form(path):
    # a second method: Ohlendorf's F / n sharing integrated numerically along each mesh's path
    for pair, mesh in cached_geometry(load_gearbox(path)).meshes.items():
        _, e1, e2 = contact_ratios(mesh)
        z2 = -mesh.driven.teeth if mesh.internal else mesh.driven.teeth
        # where an addendum contact ratio exceeds 1 the pitch point lies in a double-contact zone, and the exact
        # integral of the idealisation loses (eps - 1)^2 from the bracket
        exact = ohlendorf_loss_factor(mesh.driver.teeth, z2, e1, e2) - math.pi * (1 + mesh.driver.teeth / z2) / (
            mesh.driver.teeth) * (max(e1 - 1, 0) ** 2 + max(e2 - 1, 0) ** 2)
        assert idealised_loss_factor(mesh) == pytest.approx(exact, rel=1e-4), pair
        if max(e1, e2) <= 1:
            assert idealised_loss_factor(mesh) == pytest.approx(mesh_loss_factor(mesh), rel=1e-4), pair


@pytest.fixture(scope="module", params=sorted(LOW_SPEED))
def low_speed(request):
    path, speed, torque, duration, samples = LOW_SPEED[request.param]
    gearbox = load_gearbox(path)
    run = simulate(gearbox, speed, torque, duration=duration, samples_per_mesh=samples)
    return gearbox, run, quasi_static_losses(gearbox, speed, torque, n_phase=2000)


def test_the_runners_loss_at_low_speed_is_its_quasi_static_path_integral(low_speed):
    _, run, qs = low_speed
    tri, dt = run.tribology, run.time[1] - run.time[0]
    assert qs["mesh_names"] == run.mesh_names
    loss = np.array([run.responses[f"{name}.power_loss_w"] for name in run.mesh_names])
    vibration = tri["power_loss_vibration_w"]
    # the friction force times the nominal sliding speed, against the same pair loads solved quasi-statically
    # (stiffness sharing in the whole set, friction moments fed back, the run's own friction table)
    np.testing.assert_allclose(loss - vibration, qs["loss_w"], rtol=1e-3)
    # the vibration's share of the sliding speed takes a few tenths of a per cent
    assert np.all(np.abs(vibration) < 6e-3 * qs["loss_w"])
    np.testing.assert_allclose(np.abs(cycle_mean(run.mesh_force, dt, run.mesh_frequency)), qs["mesh_force_n"],
                               rtol=1e-4)


@pytest.mark.parametrize("path", [None, SIMPLE])
def test_load_sharing_explains_the_difference_to_ohlendorf(path):
    gearbox = load_gearbox(path)
    speed, torque = 500.0, (100.0 if path is None else 1000.0)
    laws = build_system(gearbox, speed, torque).laws
    # Ohlendorf's own friction (mu sign(u_s)) and no friction moments on the loads: only the load sharing differs
    qs = quasi_static_losses(gearbox, speed, torque, n_phase=1000, friction="sign", friction_loads=False)
    pair_of = np.array([name.split("/")[0] for name in qs["mesh_names"]])
    for pair, mesh in cached_geometry(gearbox).meshes.items():
        h = qs["loss_factor"][pair_of == pair].mean()
        # shared by stiffness, the pairs near the tips (the fastest sliding) carry less than F / 2: a lower loss
        assert h < idealised_loss_factor(mesh) * (1 - 5e-3), pair
        # a single mesh at a constant force shares by stiffness alone; in the set, the sets whose mesh is in double
        # contact (stiffer) at the time take more of the torque, which moves the loss back towards F / n
        assert h > idealised_loss_factor(mesh, law=laws[pair]) * (1 - 2e-3), pair
