"""Tooth-friction power loss of a mesh: Ohlendorf's closed form and the quasi-static references it is checked with.

With a constant friction coefficient mu, the mean friction loss of a mesh over a mesh cycle is

    P_V = mu H_V P,   H_V = pi (u + 1) / (z_1 u cos beta_b) (1 - eps_alpha + eps_1^2 + eps_2^2)

(Ohlendorf [1]; also Niemann and Winter [2], ISO/TR 14179-2 [3]), P the power through the mesh, u = z_2 / z_1,
eps_1 and eps_2 the addendum contact ratios of pinion (driver, 1) and wheel (driven, 2): the parts of the path of
contact between the pitch point and the tip of gear 1 (recess) and of gear 2 (approach), over the base pitch.

Derivation (spur, beta_b = 0): a point of the path at the distance s from the pitch point slides at
|w_1 - w_2'| |s|, with w_2' the wheel's signed angular speed (w_2' = -w_1 / u external). Each point of the path is
passed once per mesh cycle at the base-circle speed v_b = w_1 r_b1, so the mean loss is
mu |w_1 - w_2'| / p_b int F_j(s) |s| ds with F_j the load of the pair at s. Ohlendorf's idealisation: F in single
contact, F / 2 in the two double-contact zones at the ends of the path (1 < eps_alpha < 2, the pitch point in the
single-contact zone: eps_1 <= 1 and eps_2 <= 1). Then int F_j |s| ds = F p_b^2 (1 - eps_alpha + eps_1^2 + eps_2^2) / 2,
and with P = F v_b and p_b = 2 pi r_b1 / z_1: P_V / (mu P) = (|w_1 - w_2'| / w_1) pi / z_1 (...).
|w_1 - w_2'| / w_1 = 1 + 1/u external.

Internal mesh (pinion 1 = planet, wheel 2 = ring): both turn the same way, |w_1 - w_2'| / w_1 = 1 - z_1 / |z_2|. The
same formula holds with the sign convention **z_2 = -|z_2| and u = z_2 / z_1 < 0**: (u + 1) / u = 1 - 1 / |u|
(the convention of DIN 3960, in which an internal gear's number of teeth, and so u, is negative, and which
Niemann and Winter [2] follow). For a planetary, P and the angular speeds are those in the carrier frame. Where
an addendum contact ratio exceeds 1 the pitch point lies in a double-contact zone and the bracket overstates the
idealisation's own integral (:func:`idealised_loss_factor`).

References
----------
.. [1] Ohlendorf, H., Verlustleistung und Erwaermung von Stirnraedern, Dissertation, TU Muenchen, 1958.
.. [2] Niemann, G., Winter, H., Maschinenelemente Band II, 2nd ed., Springer, 1989, the chapter on the losses of gears
   (Verlustleistung).
.. [3] ISO/TR 14179-2:2001, Gears - Thermal capacity - Part 2: Thermal load-carrying capacity.
"""

from __future__ import annotations

import math

import numpy as np

from dynamics.geometry import MeshGeometry
from dynamics.pair_states import pair_states
from dynamics.responses import nominal_sliding_speed
from dynamics.simulate import kernel_input
from dynamics.system import build_system

__all__ = ["ohlendorf_loss_factor", "contact_ratios", "mesh_loss_factor", "idealised_loss_factor",
           "quasi_static_losses", "quasi_static_pair_states",
           "FRICTION_LAWS"]

#: friction of :func:`quasi_static_losses`: the run's law (smooth sign tanh(u_s / u_ref)) or mu0 sign(u_s)
FRICTION_LAWS = ("law", "sign")


def ohlendorf_loss_factor(z1: int, z2: int, eps_1: float, eps_2: float, beta_b: float = 0.0) -> float:
    """Ohlendorf's gear loss factor H_V [-] (module docstring, [1]).

    Parameters
    ----------
    z1, z2 : int
        Teeth of the pinion (driver) and the wheel; z2 < 0 for an internal wheel (u = z2 / z1 < 0).
    eps_1, eps_2 : float
        Addendum contact ratios of pinion and wheel [-].
    beta_b : float
        Base helix angle [rad].
    """
    if z1 <= 0 or z2 == 0 or (z2 < 0 and abs(z2) <= z1):
        raise ValueError(f"z1 must be positive and z2 non-zero (negative for an internal wheel larger than the "
                         f"pinion), z1={z1!r} and z2={z2!r} were given")
    if not (eps_1 >= 0 and eps_2 >= 0):
        raise ValueError(f"eps_1 and eps_2 must be non-negative, {eps_1!r} and {eps_2!r} were given")
    u = z2 / z1
    eps_alpha = eps_1 + eps_2
    return math.pi * (u + 1.0) / (z1 * u * math.cos(beta_b)) * (1.0 - eps_alpha + eps_1**2 + eps_2**2)


def contact_ratios(mesh: MeshGeometry) -> tuple[float, float, float]:
    """eps_alpha, eps_1 (driver's addendum: pitch point to the driver's tip, x_end) and eps_2 (driven's addendum:
    x_start to the pitch point) of a mesh [-]."""
    p_b = mesh.base_pitch
    return mesh.contact_ratio, (mesh.x_end - mesh.x_pitch) / p_b, (mesh.x_pitch - mesh.x_start) / p_b


def mesh_loss_factor(mesh: MeshGeometry) -> float:
    """:func:`ohlendorf_loss_factor` of a mesh of the set geometry (driver = pinion; an internal driven gear with
    z2 < 0)."""
    _, eps_1, eps_2 = contact_ratios(mesh)
    z2 = -mesh.driven.teeth if mesh.internal else mesh.driven.teeth
    return ohlendorf_loss_factor(mesh.driver.teeth, z2, eps_1, eps_2)


def idealised_loss_factor(mesh: MeshGeometry, n_phase: int = 20000, law=None) -> float:
    """H_V with a load idealisation integrated numerically along the path [-] (midpoint rule over the phase).

    Without ``law``: Ohlendorf's, each of the n pairs in contact carries F / n. Equal to :func:`mesh_loss_factor`
    where the pitch point lies in the single-contact zone (eps_1, eps_2 <= 1); where an addendum contact ratio
    exceeds 1 the pitch point lies in a double-contact zone and the exact value of the idealisation is
    pi (u + 1) / (z_1 u) (1 - eps_alpha + eps_1^2 + eps_2^2 - (eps_1 - 1)_+^2 - (eps_2 - 1)_+^2) (1 <= eps_alpha <= 2).
    With a :class:`dynamics.contact.MeshLaw` ``law``: the pairs share F by their stiffness k(x_j) (a single mesh at
    a constant force, the deflection common to its pairs, no tip relief), the runner's quasi-static sharing
    without the rest of the set.
    """
    p_b, length = mesh.base_pitch, mesh.path_length
    phase = (np.arange(n_phase) + 0.5) / n_phase
    s = (phase[:, None] + np.arange(int(math.ceil(length / p_b)) + 1)) * p_b
    on = s <= length
    dist = np.abs(mesh.x_start + s - mesh.x_pitch)
    weight = on.astype(float) if law is None else np.where(on, np.interp(mesh.x_start + s, law.x,
                                                                         law.tooth_stiffness), 0.0)
    share = weight / weight.sum(axis=1, keepdims=True)
    z1, z2 = mesh.driver.teeth, (-mesh.driven.teeth if mesh.internal else mesh.driven.teeth)
    ratio = 1.0 + z1 / z2  # |w_1 - w_2'| / w_1 = 1 + 1/u
    # mean loss / (mu F w_1 r_b1) with r_b1 = z1 p_b / (2 pi)
    return float(ratio * np.mean((share * dist).sum(axis=1)) * 2.0 * math.pi / (z1 * p_b))


def _phase_states(model, laws, torque_nm: float, omega_c: float, f_mesh: float, times) -> tuple:
    """Bordered static systems of each phase (instantaneous mesh stiffness, meshes closed on the drive flank,
    the mechanism mode held by a multiplier as :func:`dynamics.model.static_solution` does): matrices (n, nd+1,
    nd+1) and right-hand sides (n, nd+1)."""
    nd = model.n_dof
    offsets = np.array([law.half_backlash for law in laws])
    mphi = model.mass * model.rigid_body_mode()
    A = np.zeros((len(times), nd + 1, nd + 1))
    b = np.zeros((len(times), nd + 1))
    for i, t in enumerate(times):
        k_t = np.array([law.mesh_stiffness(f_mesh * t + line.phase) for law, line in zip(laws, model.meshes,
                                                                                          strict=True)])
        _, _, K = model.linear_matrices(omega_c, k_t)
        A[i, :nd, :nd], A[i, :nd, nd], A[i, nd, :nd] = K, mphi, mphi
        b[i, :nd] = model.load_vector(torque_nm, omega_c) + model.projection.T @ (k_t * offsets)
    return A, b


def quasi_static_pair_states(gearbox, speed_rpm: float, torque_nm: float, *, n_phase: int = 2000,
                             friction: str = "law", friction_loads: bool = True, iterations: int = 10,
                             phases=None) -> tuple:
    """The tooth pairs of the dry set solved quasi-statically at ``n_phase`` phases of a mesh cycle.

    The quasi-static load sharing of :func:`quasi_static_losses` (its parameters; the set solved with each mesh's
    instantaneous stiffness, the friction moments fed back with ``friction_loads``). ``phases`` (in [0, 1) of a
    mesh period) replace the ``n_phase`` midpoints where given.

    Returns
    -------
    tuple
        ``(system, arrays, times, ps)``: the built dry system, its kernel input, the phases' times [s] (midpoints
        of ``n_phase`` equal parts of a mesh period) and the :class:`dynamics.pair_states.PairStates` there.
    """
    if friction not in FRICTION_LAWS:
        raise ValueError(f"friction must be one of {', '.join(FRICTION_LAWS)}, {friction!r} was given")
    if gearbox.mesh.tip_relief_amount > 0 and gearbox.mesh.tip_relief_length > 0:
        raise ValueError("quasi_static_losses needs a gearbox without tip relief (mesh.tip_relief_amount = "
                         f"{gearbox.mesh.tip_relief_amount!r}): its static solve keeps every pair closed")
    system = build_system(gearbox, speed_rpm, torque_nm)
    geo, model, laws = system.geometry, system.model, system.mesh_laws()
    omega_c, f_mesh = geo.carrier_speeds(speed_rpm)["carrier"], geo.mesh_frequency(speed_rpm)
    arrays, _ = kernel_input(system, torque_nm, omega_c, f_mesh, 0.01)
    mu0 = float(gearbox.mesh.dry_friction_coefficient)
    if friction == "sign":
        arrays = arrays._replace(mutab=mu0 * np.sign(arrays.mutab))
    times = (np.arange(int(n_phase)) + 0.5) / (int(n_phase) * f_mesh) if phases is None else (
        np.asarray(phases, dtype=float) / f_mesh)
    A, b = _phase_states(model, laws, torque_nm, omega_c, f_mesh, times)
    nd, phi, carrier = model.n_dof, model.rigid_body_mode(), model.dof("carrier", "u")
    zero = np.zeros((times.size, nd))
    Q = np.linalg.solve(A, b[..., None])[..., 0][:, :nd]
    for _ in range(int(iterations) if friction_loads else 0):
        ps = pair_states(arrays, times, Q, zero)
        x = np.nan_to_num(ps.x)
        f_fric = np.einsum("bmj,md->bd", ps.friction, arrays.GF0) + np.einsum("bmj,md->bd", ps.friction * x,
                                                                              arrays.GF1)
        # the load on the carrier takes the friction's moment on the mechanism (as the run's speed control does)
        f_fric[:, carrier] -= (f_fric @ phi) / phi[carrier]
        Q = np.linalg.solve(A, (b + np.pad(f_fric, ((0, 0), (0, 1))))[..., None])[..., 0][:, :nd]
    return system, arrays, times, pair_states(arrays, times, Q, zero)


def quasi_static_losses(gearbox, speed_rpm: float, torque_nm: float, *, n_phase: int = 2000, friction: str = "law",
                        friction_loads: bool = True, iterations: int = 10) -> dict:
    """Mean friction loss of every mesh with the quasi-static load sharing of the runner's own model [W].

    At ``n_phase`` phases of a mesh cycle the set is solved statically with each mesh's instantaneous stiffness
    (the sum of its pairs' k(x_j): the pairs share a mesh's load by their stiffness, as in the dynamic run at low
    speed); the tooth pairs are then evaluated with the kernel's helpers (:func:`dynamics.pair_states.pair_states`)
    and their friction power is F_f u_s (nominal sliding speed, no vibration). With ``friction_loads`` the
    friction forces are fed back as generalised forces until the state settles (fixed point, ``iterations``): a
    tooth's friction moment changes its normal load along the path by about mu x / r_b.

    Parameters
    ----------
    gearbox : Gearbox
        Without tip relief (the linear static solve assumes every pair on the path closed).
    speed_rpm, torque_nm : float
        Sun speed [rpm] and torque [N m].
    friction : str
        ``"law"``: the dry run's coefficient table (mu0 tanh(u_s / u_ref)); ``"sign"``: mu0 sign(u_s), Ohlendorf's.

    Returns
    -------
    dict
        ``mesh_names``, ``loss_w`` (nm,) [W], ``mesh_force_n`` (nm,) mean mesh force [N], ``mesh_power_w`` (nm,)
        mean mesh force times the base-circle speed in the carrier frame [W], ``loss_factor`` (nm,):
        loss / (mu0 mesh power) [-], comparable with :func:`mesh_loss_factor`; ``friction_coefficient`` mu0.
    """
    system, _, _, ps = quasi_static_pair_states(gearbox, speed_rpm, torque_nm, n_phase=n_phase, friction=friction,
                                                friction_loads=friction_loads, iterations=iterations)
    geo, model = system.geometry, system.model
    mu0 = float(gearbox.mesh.dry_friction_coefficient)
    loss, force, speed = [], [], []
    speeds = geo.carrier_speeds(speed_rpm)
    for m, line in enumerate(model.meshes):
        x = ps.x[:, m]
        on = np.isfinite(x)
        u = np.zeros_like(x)
        u[on] = nominal_sliding_speed(geo, line.pair, speed_rpm, x[on])
        loss.append(float((ps.friction[:, m] * u).sum(axis=1).mean()))
        force.append(float(ps.force[:, m].sum(axis=1).mean()))
        mg = geo.meshes[line.pair]
        speed.append(mg.driver.base_radius * abs(speeds[f"{mg.driver.name}_rel"]))
    power = np.abs(force) * np.array(speed)
    return {"mesh_names": tuple(f"{line.pair}/{line.set_index + 1}" for line in model.meshes),
            "loss_w": np.array(loss), "mesh_force_n": np.array(force), "mesh_power_w": power,
            "loss_factor": np.array(loss) / (mu0 * power), "friction_coefficient": mu0}
