"""An independent reference for the lubricated mesh power loss: the oracle's traction at the quasi-static pair loads.

The runner's lubricated loss of a mesh is the sum over its tooth pairs of the traction of the film tables at the
pair's load times the face width times the sliding speed (:mod:`dynamics.responses`). Its reference here takes
nothing from the film tables: at phases of a mesh cycle, the pairs' loads of the
dry set solved quasi-statically (:func:`dynamics.power_loss.quasi_static_pair_states`: stiffness sharing in the
whole set, no friction moments), the predictor's (the TEHL oracle's) friction per width f at each pair's
(R, srr, u_e, w = F / b) from the kinematics (:func:`dynamics.kinematics.surrogate_kinematics`), times b |u_s|; the
mean over the cycle (each point of the path is passed once per cycle) is taken with a Gauss-Legendre rule on each
segment between the instants at which a pair of any mesh enters or leaves (:func:`contact_phase_rule`):

    P_V = sum_i g_i sum_pairs f(R(x_j), srr(x_j), u_e(x_j), F_j / b) b |u_s(x_j)|,   sum_i g_i = 1.

:func:`runner_cycle` runs the runner's kernel with a lubrication model over one mesh period after the start-up and
re-evaluates its pairs at every step and at the reference's phases (for the oracle at the runner's own loads),
which separates the runner's loss from the reference into the table's error, the smooth sign of the friction
direction, the load sharing (film, friction moments, dynamics) and the vibration (docs/power_loss.md).
"""

from __future__ import annotations

import numpy as np

from dynamics.integrate import run_kernel
from dynamics.kinematics import surrogate_kinematics
from dynamics.pair_states import pair_states
from dynamics.power_loss import quasi_static_pair_states
from dynamics.responses import nominal_sliding_speed
from dynamics.simulate import kernel_input, time_grid
from dynamics.system import build_system
from tehl_solver.variables import INPUTS, OUTPUTS

__all__ = ["oracle_pair_power", "pair_loss", "contact_phase_rule", "lubricated_path_losses", "runner_cycle"]

_FRICTION = OUTPUTS.index("friction")


def oracle_pair_power(predictor, geometry, pair: str, speed_rpm: float, x, w, face_width: float):
    """Friction power of tooth pairs at positions x [m] with loads per width w [N/m] from a predictor [W].

    |f(R, srr, u_e, w)| b |u_s| with the kinematics at x (carrier frame) and u_s the nominal sliding speed
    (:func:`dynamics.responses.nominal_sliding_speed`). Returns the power and u_s [m/s] (for the runner's smooth
    sign |tanh(u_s / u_ref)|, :func:`dynamics.contact.sliding_sign`).
    """
    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float)
    if x.shape != w.shape or not np.all(np.isfinite(w) & (w > 0)):
        raise ValueError(f"x and w must have the same shape and w be positive and finite [N/m]; shapes {x.shape} "
                         f"and {w.shape} were given, smallest w {w.min() if w.size else None!r}")
    if x.size == 0:
        return np.zeros(0), np.zeros(0)
    reduced, u_e, srr, _ = surrogate_kinematics(geometry, pair, speed_rpm, x)
    columns = {"R": reduced, "srr": srr, "u_e": u_e, "w": w}
    f = np.abs(np.asarray(predictor.predict(np.column_stack([columns[n] for n in INPUTS])))[:, _FRICTION])
    u_s = nominal_sliding_speed(geometry, pair, speed_rpm, x)
    return f * face_width * np.abs(u_s), u_s


def pair_loss(predictor, geometry, pair: str, speed_rpm: float, x, force, face_width: float, weights,
              sliding_reference: float) -> tuple[float, float]:
    """Mean friction power of a mesh's pairs (n_phases, pairs) with a phase rule's weights [W]: the predictor's
    friction alone and times the smooth sign |tanh(u_s / sliding_reference)| of the runner's law."""
    on = np.isfinite(x) & (force > 0)
    power, u_s = oracle_pair_power(predictor, geometry, pair, speed_rpm, x[on], force[on] / face_width, face_width)
    plain, law = np.zeros(x.shape), np.zeros(x.shape)
    plain[on], law[on] = power, power * np.abs(np.tanh(u_s / sliding_reference))
    return float(weights @ plain.sum(axis=1)), float(weights @ law.sum(axis=1))


def _mesh_indices(names, meshes) -> list[int]:
    """Indices of the named meshes (all for None)."""
    if meshes is None:
        return list(range(len(names)))
    unknown = sorted(set(meshes) - set(names))
    if unknown:
        raise ValueError(f"unknown mesh(es) {unknown}; the gearbox's meshes are {', '.join(names)}")
    return [names.index(m) for m in meshes]


def contact_phase_rule(gearbox, speed_rpm: float, torque_nm: float, nodes: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Phases [mesh periods, in [0, 1)] and weights (sum 1) of a Gauss-Legendre rule between the contact changes.

    A pair of mesh m enters the path where its phase f_m t + phase_m passes a whole number and leaves where it
    passes a whole number plus frac(L_m / p_b); between these instants of all meshes the pairs in contact stay the
    same and the quasi-static loads vary smoothly (the loads jump where a pair enters or leaves, which limits an
    equal-step rule to first order). ``nodes`` Gauss points on each such segment.
    """
    if int(nodes) < 1:
        raise ValueError(f"nodes must be at least 1, {nodes!r} was given")
    system = build_system(gearbox, speed_rpm, torque_nm)
    cuts = []
    for line, law in zip(system.model.meshes, system.mesh_laws(), strict=True):
        if law.constant_stiffness <= 0:
            cuts += [(-line.phase) % 1.0, (law.path_length / law.base_pitch - line.phase) % 1.0]
    edges = np.unique(np.round(np.concatenate([[0.0, 1.0], np.asarray(cuts, dtype=float)]), 12))
    xi, wi = np.polynomial.legendre.leggauss(int(nodes))
    lo, width = edges[:-1, None], np.diff(edges)[:, None]
    return (lo + 0.5 * width * (xi + 1.0)).ravel(), (0.5 * width * wi).ravel()


def lubricated_path_losses(gearbox, speed_rpm: float, torque_nm: float, predictor, *, meshes=None, nodes: int = 3,
                           sliding_reference: float = 0.05) -> dict:
    """The reference: the predictor's friction at the quasi-static pair loads along the path (module docstring).

    Parameters
    ----------
    gearbox : Gearbox
        Without tip relief (:func:`dynamics.power_loss.quasi_static_pair_states`).
    speed_rpm, torque_nm : float
        Sun speed [rpm] and torque [N m].
    predictor : object
        ``predict(X)`` in the surrogate variables, e.g. :class:`dynamics.oracle_predictors.OraclePredictor`.
    meshes : sequence of str, optional
        Mesh names (``sun-planet/1``, ...); default all.
    nodes : int
        Gauss points per segment of the mesh cycle between contact changes (:func:`contact_phase_rule`); the
        predictor is called once per pair in contact at each.
    sliding_reference : float
        Sliding speed of the runner's smooth sign [m/s] (``TabulatedLubrication.sliding_reference``) for
        ``loss_law_w``.

    Returns
    -------
    dict
        ``mesh_names``, ``loss_w`` (per named mesh: the predictor's friction) [W], ``loss_law_w`` (times the smooth
        sign) [W], ``mesh_force_n`` mean mesh force [N], ``n_points`` pairs
        evaluated per mesh, ``phases`` and ``weights`` of the rule.
    """
    if not (sliding_reference > 0):
        raise ValueError(f"sliding_reference must be a positive speed [m/s], {sliding_reference!r} was given")
    phases, weights = contact_phase_rule(gearbox, speed_rpm, torque_nm, nodes)
    system, _, _, ps = quasi_static_pair_states(gearbox, speed_rpm, torque_nm, phases=phases, friction_loads=False)
    lines = system.model.meshes
    names = [f"{line.pair}/{line.set_index + 1}" for line in lines]
    picked = _mesh_indices(names, meshes)
    width = gearbox.tooth.face_width
    loss, law, force, points = [], [], [], []
    for m in picked:
        x, f = ps.x[:, m], ps.force[:, m]
        plain, smooth = pair_loss(predictor, system.geometry, lines[m].pair, speed_rpm, x, f, width, weights,
                                  sliding_reference)
        loss.append(plain)
        law.append(smooth)
        force.append(float(weights @ f.sum(axis=1)))
        points.append(int((np.isfinite(x) & (f > 0)).sum()))
    return {"mesh_names": tuple(names[m] for m in picked), "loss_w": np.array(loss), "loss_law_w": np.array(law),
            "mesh_force_n": np.array(force), "n_points": np.array(points), "phases": phases, "weights": weights}


def runner_cycle(gearbox, speed_rpm: float, torque_nm: float, lubrication, phases, weights, *,
                 transient: float | None = None) -> dict:
    """The runner's kernel with a lubrication model over one mesh period after the start-up, its pairs re-evaluated.

    The run's own start-up, step and speed control (:func:`dynamics.simulate.simulate`'s defaults: 48 steps per mesh
    period at the least, the transient max(0.02 s, 40 mesh periods)); then every step of one mesh period is
    recorded (stride 1, exact states) and its pairs evaluated (:func:`dynamics.pair_states.pair_states`). The
    sampled steps are those nearest to ``phases`` of the mesh cycle (with ``weights``: the rule of
    :func:`contact_phase_rule`, the reference's phases).

    Returns
    -------
    dict
        ``mesh_names``; ``loss_w`` (nm,): the table friction times the nominal sliding speed, mean over the period's
        steps [W]; ``vibration_w`` (nm,): friction times the vibration's sliding speed, mean [W]; ``loss_sampled_w``
        (nm,): the nominal loss by the rule at the sampled phases only [W]; ``x``, ``force``, ``friction``
        (n_phases, nm, pairs) at those phases [m, N, N]; ``phase_offset``: the largest distance of a sampled
        step from its phase [mesh periods]; ``mesh_force_n`` (nm,) mean [N]; ``geometry``, ``pairs``, ``steps``,
        ``time_step_s``.
    """
    phases, weights = np.asarray(phases, dtype=float), np.asarray(weights, dtype=float)
    if phases.ndim != 1 or phases.shape != weights.shape or not np.all((phases >= 0) & (phases < 1)):
        raise ValueError(f"phases (in [0, 1) of a mesh period) and weights must be 1-d of one length, shapes "
                         f"{phases.shape} and {weights.shape} were given")
    system = build_system(gearbox, speed_rpm, torque_nm, lubrication=lubrication)
    geo, model = system.geometry, system.model
    omega_c, f_mesh = geo.carrier_speeds(speed_rpm)["carrier"], geo.mesh_frequency(speed_rpm)
    arrays, q0 = kernel_input(system, torque_nm, omega_c, f_mesh, 0.01)
    dt, _, _, _, n_skip, _ = time_grid(model, omega_c, f_mesh, 1.0 / f_mesh, transient, 48, 10, 48)
    steps = int(round(1.0 / (f_mesh * dt)))
    Q, V, _, _ = run_kernel(arrays, q0, np.zeros(q0.size), dt, n_skip + steps, n_skip, 1)
    t = (n_skip + np.arange(Q.shape[0])) * dt
    ps = pair_states(arrays, t, Q, V)
    pairs = [line.pair for line in model.meshes]
    u = np.stack([nominal_sliding_speed(geo, p, speed_rpm, np.nan_to_num(ps.x[:, m])) for m, p in enumerate(pairs)],
                 axis=1)
    nominal = (ps.friction * u).sum(axis=2)
    # the steps nearest to the reference's phases of the mesh cycle (the same pairs in contact)
    target = phases
    offset = (f_mesh * t[:, None] - target[None, :] + 0.5) % 1.0 - 0.5
    pick = np.argmin(np.abs(offset), axis=0)
    vibration = (ps.friction * ps.vibration_sliding).sum(axis=2)
    return {"mesh_names": tuple(f"{line.pair}/{line.set_index + 1}" for line in model.meshes),
            "loss_w": nominal.mean(axis=0), "vibration_w": vibration.mean(axis=0),
            "loss_sampled_w": weights @ nominal[pick], "x": ps.x[pick], "force": ps.force[pick],
            "friction": ps.friction[pick], "mesh_force_n": ps.force.sum(axis=2).mean(axis=0), "geometry": geo,
            "pairs": pairs, "steps": steps, "time_step_s": dt,
            "phase_offset": float(np.abs(offset[pick, np.arange(pick.size)]).max()), "mesh_period_s": 1.0 / f_mesh}
