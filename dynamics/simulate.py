"""One dynamic run of a gearbox: build the system once, integrate, collect the results.

``simulate(gearbox, speed_rpm, torque_nm, duration=...)`` is the dry runner and the entry point of the
tribo-dynamic coupling: ``lubrication`` is ``None``/``"dry"`` or an object with a method
``mesh_law(gearbox, geometry, pair, speed_rpm, torque_nm, dry) -> MeshLaw`` that returns the lubricated law of a
mesh built from the dry one (:func:`dynamics.contact.lubricated_law`). Geometry, mesh laws, lumped parameters
and model are built once by :func:`dynamics.system.build_system`.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace

import numpy as np

from dynamics.description import Gearbox
from dynamics.errors import MeshErrors, errors_of, mesh_errors
from dynamics.gearbox import load_gearbox
from dynamics.integrate import LOAD_COLUMNS, choose_step, run_kernel, squeeze_damping_rate
from dynamics.lubrication import load_excursions
from dynamics.model import CARRIER, PlanetaryModel, contact_static_solution, static_solution
from dynamics.plots import plot_result
from dynamics.responses import mesh_tribology, system_responses
from dynamics.results import BENCH_NYQUIST_HZ, SimulationResult, lowpass, write_result
from dynamics.system import BuiltSystem, build_system, kernel_arrays, mean_mode_force

__all__ = ["SimulationResult", "simulate", "run_simulation", "kernel_input", "time_grid",
           "kernel_arrays", "mean_mode_force", "lowpass",
           "SENSORS", "CARRIER", "BENCH_NYQUIST_HZ"]

log = logging.getLogger(__name__)
SENSORS = {"sun": "input shaft bearing", "ring": "ring surface", "carrier": "output shaft bearing"}


def _positive(name, value):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be positive and finite, {value!r} was given")
    return float(value)


def time_grid(model: PlanetaryModel, omega_c: float, f_mesh: float, duration: float, transient, steps_per_mesh,
               steps_per_mode, samples_per_mesh, max_step: float = math.inf):
    """Step, highest natural frequency, transient, recording stride, skipped and total steps; the step is at most
    ``max_step`` [s] (the squeeze dampers' bound, infinite without them)."""
    _, _, K = model.linear_matrices(omega_c)
    w2 = np.linalg.eigvalsh(K / np.sqrt(np.outer(model.mass, model.mass)))
    f_max = math.sqrt(max(w2.max(), 1.0)) / (2 * math.pi)
    dt = min(choose_step(f_mesh, f_max, steps_per_mesh=steps_per_mesh, steps_per_mode=steps_per_mode), max_step)
    transient = max(0.02, 40.0 / f_mesh) if transient is None else float(transient)
    stride = max(1, int(round(1.0 / (samples_per_mesh * f_mesh * dt))))
    n_skip = int(math.ceil(transient / dt))
    return dt, f_max, transient, stride, n_skip, n_skip + int(math.ceil(duration / dt))


def kernel_input(system: BuiltSystem, torque_nm: float, omega_c: float, f_mesh: float, load_time_constant: float,
                  contact_solve: str = "read"):
    """Kernel arrays with the PID load control (and the lubricated pairs' ``contact_solve``), and the start state
    q0 at the nominal carrier angle."""
    model, laws = system.model, system.mesh_laws()
    phi = model.rigid_body_mode()
    m_rigid = float(phi @ (model.mass * phi))  # mechanism mode's mass in carrier-u units [kg]
    # PID speed control of the load: m s^3 + c s^2 + k s + k_i = m (s + 1/tau)^3 on the mechanism mode
    a_load = 1.0 / _positive("load_time_constant", load_time_constant)
    load_damping, load_stiffness, load_integral = 3 * m_rigid * a_load, 3 * m_rigid * a_load**2, m_rigid * a_load**3
    errors = _mesh_errors(system, omega_c)
    offsets = np.array([law.half_backlash for law in laws])
    if errors is not None:
        offsets = offsets + errors.backlash_change
    q0 = _static_state(model, torque_nm, omega_c, offsets, errors, 0.0)
    q0 = q0 - q0[model.dof("carrier", "u")] * phi  # at the nominal carrier angle (a rigid shift, no deformation)
    arrays = kernel_arrays(model, laws, f_mesh, omega_c, load_damping, load_stiffness, load_integral,
                           fext=model.load_vector(torque_nm, omega_c),
                           doff=None if errors is None or not np.any(errors.doff[..., 0]) else errors.doff,
                           backlash_change=None if errors is None else errors.backlash_change)._replace(
        contact_solve=contact_solve)
    # the integral part starts at the mean friction loss (phi_carrier = 1) of the quasi-static states over a mesh
    # period (instantaneous mesh stiffness, so that the tooth pairs share the load as they do in the run), so the
    # start-up transient does not have to wind it up
    n_phase = 24
    quasi = []
    for t in np.arange(n_phase) / (n_phase * f_mesh):
        k_t = np.array([law.mesh_stiffness(f_mesh * t + line.phase) for law, line in zip(laws, model.meshes,
                                                                                          strict=True)])
        q_t = _static_state(model, torque_nm, omega_c, offsets, errors, t, k_t)
        quasi.append(q_t - q_t[model.dof("carrier", "u")] * phi)
    z0 = mean_mode_force(arrays, np.array(quasi), phi, f_mesh, n_phase) / load_integral
    return arrays._replace(load_integral_state=z0), q0


def _mesh_errors(system: BuiltSystem, omega_c: float) -> MeshErrors | None:
    """The gearbox's manufacturing errors as the meshes see them (:mod:`dynamics.errors`), None without any."""
    errors = errors_of(system.gearbox)
    if errors is None:
        return None
    geo = system.geometry
    return mesh_errors(system.model, errors, omega_c * (geo.ratio - 1.0), omega_c, set_angle=geo.set_angles[0])


def _static_state(model: PlanetaryModel, torque_nm: float, omega_c: float, half_backlash, errors, t: float,
                  mesh_stiffness=None) -> np.ndarray:
    """Static state at time t [s]: linear with the drive flanks closed (no errors, as always), or with the error
    offsets of time t and the meshes unilateral (an error may open a mesh, :func:`contact_static_solution`)."""
    if errors is None:
        q, _ = static_solution(model, torque_nm, mesh_stiffness, carrier_speed=omega_c, mesh_offset=half_backlash)
        return q
    e = errors.offset(t)
    q, _, _ = contact_static_solution(model, torque_nm, half_backlash - e, half_backlash + e, mesh_stiffness,
                                      carrier_speed=omega_c)
    return q


def _static_force(system: BuiltSystem, torque_nm: float) -> np.ndarray:
    """Static mesh forces [N]: at rest, without backlash; with errors their constant part, meshes unilateral."""
    model = system.model
    errors = _mesh_errors(system, 0.0)
    if errors is None:
        return static_solution(model, torque_nm)[1]
    hb = np.array([law.half_backlash for law in system.mesh_laws()]) + errors.backlash_change
    e = errors.mean_offset()
    return contact_static_solution(model, torque_nm, hb - e, hb + e)[1]


def _sensors(model: PlanetaryModel, omega_c: float, t, Q, V, A):
    """Fixed-frame accelerations, speed fluctuations and bearing forces of sun, ring and carrier."""
    acc, speed_fl, bearing = {}, {}, {}
    for name in ("sun", "ring", "carrier"):
        ix, iy, iu = model.dof(name, "x"), model.dof(name, "y"), model.dof(name, "u")
        # fixed frame: R(Omega t) (r'' + 2 Omega z x r' - Omega^2 r), x component
        ax = A[:, ix] - 2 * omega_c * V[:, iy] - omega_c**2 * Q[:, ix]
        ay = A[:, iy] + 2 * omega_c * V[:, ix] - omega_c**2 * Q[:, iy]
        ang = omega_c * t
        acc[name] = np.cos(ang) * ax - np.sin(ang) * ay
        rows, k, c = model.bearings[name]
        fv = k * (Q @ rows.T) + c * (V @ rows.T)
        bearing[name] = np.hypot(fv[:, 0], fv[:, 1])
        if name != "ring":
            speed_fl[name] = V[:, iu] / model.radii[model.bodies.index(name)]
    return acc, speed_fl, bearing


def _check_options(speed_rpm, torque_nm, duration, transient, lubrication):
    speed_rpm = _positive("speed_rpm", speed_rpm)
    torque_nm = _positive("torque_nm", torque_nm)
    duration = _positive("duration", duration)
    if transient is not None and not (math.isfinite(transient) and transient >= 0):
        raise ValueError(f"transient must be non-negative and finite, {transient!r} was given")
    if lubrication not in (None, "dry") and not hasattr(lubrication, "mesh_law"):
        raise ValueError(f"lubrication must be None, 'dry' or an object with a mesh_law method, {lubrication!r} "
                         f"was given")
    return speed_rpm, torque_nm, duration


def simulate(gearbox, speed_rpm: float, torque_nm: float, *, duration: float = 0.2, lubrication=None,
             stiffness: str = "tvms", transient: float | None = None, steps_per_mesh: int = 48,
             steps_per_mode: int = 10, samples_per_mesh: int = 48, n_table: int = 121,
             load_time_constant: float = 0.01, contact_solve: str = "read") -> SimulationResult:
    """Simulate a gearbox at a sun speed and torque; record the steady-state window.

    Parameters
    ----------
    gearbox : dynamics.gearbox.Gearbox
    speed_rpm : float
        Sun speed [rpm] (positive).
    torque_nm : float
        Sun torque [N m] (positive: drives the carrier).
    duration : float
        Length of the recorded steady-state window [s].
    lubrication : None, "dry" or object
        ``None``/``"dry"``: dry law (constant backlash, boundary friction); otherwise an object with
        ``mesh_law(gearbox, geometry, pair, speed_rpm, torque_nm, dry)`` (the coupling's hook).
    stiffness : str
        ``tvms``, ``mean`` or ``iso`` (see :func:`dynamics.contact.dry_law`); a ``[lumped]`` mesh stiffness
        given in the gearbox file makes that mesh a constant spring.
    transient : float, optional
        Start-up time discarded before recording [s]; default max(0.02 s, 40 mesh periods).
    steps_per_mesh, steps_per_mode : int
        Step control (:func:`dynamics.integrate.choose_step`); with squeeze damping the step also keeps the
        dampers' largest decay rate c/m times the step at 1 or less (:func:`dynamics.integrate.squeeze_damping_rate`).
    samples_per_mesh : int
        Recorded samples per mesh period (at least; the stride is a whole number of steps).
    load_time_constant : float
        Time constant tau of the speed-controlled load on the carrier [s]: a PID coupling of the carrier rotation
        to its nominal motion with a triple pole at -1/tau on the mechanism mode. Its integral part takes up
        the meshes' friction losses, so that the carrier keeps its nominal angle on average (the load torque
        becomes the input torque times ratio and efficiency); it starts at the mean loss of the static state.
    contact_solve : str
        How each lubricated tooth pair's contact equation F = k (c0 + h_c(F / b)) is solved: ``"read"`` off the
        film table's nodes (default), ``"newton"``, the iteration it is checked against, or ``"series"`` (the
        read's cell root by a series, :mod:`dynamics.integrate`); all within about 5e-8 of the largest force.

    Raises
    ------
    ValueError
        Non-positive speed, torque or duration, or an unknown option; or, with a lubrication model whose
        ``out_of_box`` policy is ``"raise"``, queries outside its box (kinematic at tabulation, loads after the
        run; see :mod:`dynamics.lubrication`). ``SimulationResult.out_of_box`` holds the counts otherwise.
    dynamics.integrate.InstabilityError
        If the integration diverges (never NaN results).
    """
    t_start = time.perf_counter()
    speed_rpm, torque_nm, duration = _check_options(speed_rpm, torque_nm, duration, transient, lubrication)
    system = build_system(gearbox, speed_rpm, torque_nm, lubrication=None if lubrication == "dry" else lubrication,
                          stiffness=stiffness, n_table=n_table)
    geo, model = system.geometry, system.model
    omega_c = geo.carrier_speeds(speed_rpm)["carrier"]
    f_mesh = geo.mesh_frequency(speed_rpm)
    arrays, q0 = kernel_input(system, torque_nm, omega_c, f_mesh, load_time_constant, contact_solve)
    squeeze_rate = squeeze_damping_rate(arrays)  # 0 without squeeze damping: the step is as before
    max_step = 1.0 / squeeze_rate if squeeze_rate > 0 else math.inf
    dt, f_max, transient, stride, n_skip, n_steps = time_grid(model, omega_c, f_mesh, duration, transient,
                                                               steps_per_mesh, steps_per_mode, samples_per_mesh,
                                                               max_step)
    static_force = _static_force(system, torque_nm)
    t_setup = time.perf_counter() - t_start
    Q, V, A, F, counts, extremes, t_int = _integrate(arrays, q0, dt, n_steps, n_skip, stride)
    t = (n_skip + np.arange(Q.shape[0]) * stride + 0.5 * (stride - 1)) * dt  # window centres
    acc, speed_fl, bearing = _sensors(model, omega_c, t, Q, V, A)
    names = tuple(f"{m.pair}/{m.set_index + 1}" for m in model.meshes)
    settings = {
        "gearbox": gearbox.name, "gearbox_hash": gearbox.content_hash(), "speed_rpm": speed_rpm,
        "torque_nm": torque_nm, "duration_s": duration, "transient_s": transient,
        "lubrication": "dry" if lubrication in (None, "dry") else type(lubrication).__name__,
        "stiffness": stiffness, "time_step_s": dt, "steps_per_mesh": steps_per_mesh,
        "steps_per_mode": steps_per_mode, "carrier_speed_rpm": omega_c * 60 / (2 * math.pi),
        "highest_natural_frequency_hz": f_max, "n_dof": model.n_dof,
        **_optional_settings(squeeze_rate, max_step, lubrication, geo, gearbox, contact_solve),
    }
    out_of_box = _out_of_box(system, lubrication, names, counts, extremes)
    wall = time.perf_counter() - t_start
    return _with_responses(SimulationResult(settings, t, names, F, static_force, bearing, acc, speed_fl, f_mesh, dt,
                                            wall, {"setup": t_setup, "integration": t_int, "steps": n_steps},
                                            out_of_box), system, arrays, Q, V)


def _with_responses(result: SimulationResult, system: BuiltSystem, arrays, Q, V) -> SimulationResult:
    """The result with its tooth pairs re-evaluated at the records and its responses (:mod:`dynamics.responses`);
    their time is ``timings["responses"]`` [s]."""
    t0 = time.perf_counter()
    s = result.settings
    log.info("simulated %.3g s (+%.3g s transient) in %.2f s wall, dt = %.3g s", s["duration_s"], s["transient_s"],
             result.wall_time, result.time_step)
    tribology = mesh_tribology(system.gearbox, system.geometry, system.model, arrays, s["speed_rpm"], s["torque_nm"],
                               result.time, Q, V)
    result = replace(result, tribology=tribology)
    responses = system_responses(result)
    return replace(result, responses=responses, timings={**result.timings, "responses": time.perf_counter() - t0})


def _integrate(arrays, q0, dt: float, n_steps: int, n_skip: int, stride: int):
    """Run the kernel from q0 at rest: records Q, V, A, F, the load counts and extremes, and the wall time [s]."""
    t0 = time.perf_counter()
    nm = arrays.H.shape[0]
    counts = np.zeros((nm, len(LOAD_COLUMNS)), dtype=np.int64)
    extremes = np.tile([np.inf, 0.0], (nm, 1))
    Q, V, A, F = run_kernel(arrays, q0, np.zeros(q0.size), dt, n_steps, n_skip, stride, load_counts=counts,
                            load_extremes=extremes)
    return Q, V, A, F, counts, extremes, time.perf_counter() - t0


def _optional_settings(squeeze_rate, max_step, lubrication, geo, gearbox, contact_solve) -> dict:
    """Settings only some runs record (the others' settings stay as they were): the squeeze dampers' step bound,
    the lubrication model's provenance, the manufacturing errors (``[errors]``, when any is non-zero), the
    reference contact solve (``contact_solve="newton"``)."""
    out = {}
    if contact_solve != "read":
        out["contact_solve"] = contact_solve
    if squeeze_rate > 0:
        out["squeeze_step_limit_s"] = max_step
    if hasattr(lubrication, "provenance"):
        out["lubrication_model"] = lubrication.provenance(list(geo.meshes))
    if errors_of(gearbox) is not None:
        out["errors"] = dict(gearbox.raw.get("errors", {}))
    return out


def _out_of_box(system: BuiltSystem, lubrication, names, counts, extremes) -> dict | None:
    """The out-of-box report of a lubricated run (the lubrication model's own, with its policy, if it has one)."""
    laws = system.mesh_laws()
    lubricated = [m for m, law in enumerate(laws) if law.lubricated and law.constant_stiffness <= 0]
    if not lubricated:
        return None
    pick = [names[m] for m in lubricated]
    pairs = [laws[m].pair for m in lubricated]
    if hasattr(lubrication, "out_of_box_report"):
        return lubrication.out_of_box_report(pick, pairs, counts[lubricated], extremes[lubricated])
    w_ranges = [(float(laws[m].w[0]), float(laws[m].w[-1])) for m in lubricated]
    return load_excursions(pick, w_ranges, counts[lubricated], extremes[lubricated])


def run_simulation(gearbox_path=None, speed_rpm: float = 3000.0, torque_nm: float = 100.0, *,
                   duration: float = 0.2, lubrication: str = "dry", out=None, plot=None, **options) -> dict:
    """Load a gearbox, simulate, optionally write Parquet and plots; return the summary (the CLI's one call).

    Parameters
    ----------
    gearbox_path : str, Path or Gearbox, optional
        Gearbox TOML (None: the embedded default), or a gearbox already loaded.
    speed_rpm, torque_nm, duration :
        See :func:`simulate` [rpm], [N m], [s].
    lubrication : str or object
        ``dry``, or a lubrication model with a ``mesh_law`` method (see :func:`simulate`), e.g. the surrogates
        of a Table 1 run.
    out : str or Path, optional
        Parquet file for the time series and settings.
    plot : str or Path, optional
        Folder for the PNG plots.
    """
    if isinstance(lubrication, str) and lubrication != "dry":
        raise ValueError(f"lubrication must be 'dry' or a lubrication model, {lubrication!r} was given")
    gearbox = gearbox_path if isinstance(gearbox_path, Gearbox) else load_gearbox(gearbox_path)
    law = None if isinstance(lubrication, str) else lubrication
    result = simulate(gearbox, speed_rpm, torque_nm, duration=duration, lubrication=law, **options)
    summary = result.summary()
    files = []
    if out is not None:
        files.append(str(write_result(result, out)))
    if plot is not None:
        files.extend(str(p) for p in plot_result(result, plot))
    summary["files"] = files
    return summary
