"""Periodic steady states of a gearbox at constant speed: shooting on the integrator's own flow over one mesh period.

At a constant sun speed every excitation of the model is periodic in the mesh period T = 1 / f_mesh: each mesh's
tooth pairs sit at ``x = x_s + (f_mesh t + phase_m + j) p_b`` (:mod:`dynamics.integrate`), so all meshes repeat
after T whatever their phases; the planets' phasing only shifts the meshes within the period. The steady state is a
fixed point of the flow over T (the same fixed-step RK4 as :func:`dynamics.simulate.simulate`, with ``steps`` steps
per period, :func:`dynamics.integrate.advance_kernel`) of the full state: displacements q, velocities v and the
integral state z of the speed-controlled load. A sub-harmonic (period-2T) response shows as a Floquet multiplier
through -1 of the period-T orbit (:mod:`dynamics.periodic`). Lubricated meshes carry the pairs' loads of the
previous step as the start of their contact solve; the flow starts them at the loads of its start state, so the
flow is a function of (q, v, z) alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dynamics.contact import sliding_sign
from dynamics.errors import errors_of
from dynamics.integrate import KernelArrays, PreparedKernel, advance_kernel, prepare_kernel, run_kernel
from dynamics.model import static_solution
from dynamics.periodic import PeriodicOrbit, monodromy, shoot
from dynamics.simulate import kernel_input, time_grid
from dynamics.system import BuiltSystem, build_system
from dynamics.variational import advance_tangent, dry_only

__all__ = ["GearFlow", "SpeedFlow", "gear_flow", "steady_orbit", "steps_per_period"]


@dataclass(frozen=True)
class GearFlow:
    """The flow of a gearbox over one mesh period at one speed, on the packed state x = (q, v, z)."""

    speed_rpm: float
    torque_nm: float
    system: BuiltSystem = field(repr=False)
    arrays: KernelArrays = field(repr=False)
    kernel: PreparedKernel = field(repr=False)
    steps: int  #: RK4 steps per mesh period
    period: float  #: mesh period [s]
    x_static: np.ndarray = field(repr=False)  #: the static state (q0, 0, z0) that simulate starts from
    static_force: np.ndarray = field(repr=False)  #: static mesh forces [N]
    scale: np.ndarray = field(repr=False)  #: typical size of each state component [m, m/s, m s]

    @property
    def n_dof(self) -> int:
        return self.system.model.n_dof

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self.period / self.steps

    @property
    def force_scale(self) -> float:
        """Largest static mesh force [N]."""
        return float(np.max(np.abs(self.static_force)))

    def unpack(self, x):
        """(q, v, z) of a packed state (n,) or batch (k, n)."""
        nd = self.n_dof
        x = np.asarray(x, dtype=float)
        return x[..., :nd], x[..., nd: 2 * nd], x[..., 2 * nd]

    def __call__(self, x, p=None):
        """The state after one mesh period from x at t = 0 ((n,) or a batch (k, n)); ``p`` is ignored."""
        q, v, z = self.unpack(x)
        q1, v1, z1, _ = advance_kernel(self.kernel, q, v, z, self.dt, self.steps)
        return np.concatenate([np.atleast_2d(q1), np.atleast_2d(v1), np.atleast_1d(z1)[:, None]], axis=1).reshape(
            np.shape(x))

    def tangent(self, x, p=None):
        """(flow(x), M): the state after one period and the monodromy M = d flow / d x at x; dry meshes from the
        variational equations (:func:`dynamics.variational.advance_tangent`), lubricated ones by forward
        differences of the flow (:func:`dynamics.periodic.monodromy`). ``p`` is ignored."""
        x = np.asarray(x, dtype=float)
        if not dry_only(self.kernel):
            x1 = self(x)
            return x1, monodromy(self, x, self.speed_rpm, self.scale, x1=x1, batched=True)
        nd = self.n_dof
        return advance_tangent(self.kernel, x[:nd], x[nd: 2 * nd], x[2 * nd], self.dt, self.steps)

    def mesh_forces(self, x, periods: int = 1) -> np.ndarray:
        """Mesh forces [N] at every step of ``periods`` periods from x, (periods * steps, n_meshes) (run_kernel)."""
        q, v, z = self.unpack(x)
        arrays = self.arrays._replace(load_integral_state=float(z))
        n = periods * self.steps
        return run_kernel(arrays, q, v, self.dt, n, 0, 1)[3]

    def dynamic_factor(self, x) -> np.ndarray:
        """max |F_m(t)| / |F_static,m| over one period per mesh [-] (as ``SimulationResult.dynamic_factor``)."""
        return np.max(np.abs(self.mesh_forces(x)), axis=0) / np.abs(self.static_force)


def steps_per_period(gearbox, speed_rpm: float, torque_nm: float, *, steps_per_mesh: int = 48,
                     steps_per_mode: int = 10) -> int:
    """RK4 steps per mesh period at a speed: the step of :func:`dynamics.integrate.choose_step` rounded down to a
    whole fraction of the period (a sweep fixes it at its lowest speed, so the discrete flow is smooth in speed)."""
    system = build_system(gearbox, speed_rpm, torque_nm)
    geo = system.geometry
    omega_c, f_mesh = geo.carrier_speeds(speed_rpm)["carrier"], geo.mesh_frequency(speed_rpm)
    dt = time_grid(system.model, omega_c, f_mesh, 1.0, 0.0, steps_per_mesh, steps_per_mode, 1)[0]
    return int(math.ceil(1.0 / (f_mesh * dt) - 1e-9))


def gear_flow(gearbox, speed_rpm: float, torque_nm: float, *, lubrication=None, steps: int | None = None,
              stiffness: str = "tvms", n_table: int = 121, load_time_constant: float = 0.01,
              scale: np.ndarray | None = None) -> GearFlow:
    """The one-period flow of a gearbox at a sun speed [rpm] and torque [N m], built as :func:`simulate` builds.

    ``steps`` RK4 steps per mesh period (default :func:`steps_per_period`); ``scale`` the typical sizes of the
    state components (default: the static mesh deflection F/k for q, 2 pi f_mesh times it for v, the load's time
    constant times it for z: the ratio z/q of the load control's own modes, whose triple pole makes M - I
    non-normal, so that a poor z scale amplifies the finite-difference error of M).
    """
    if lubrication is not None and not hasattr(lubrication, "mesh_law"):
        raise ValueError(f"lubrication must be None or an object with a mesh_law method, {lubrication!r} was given")
    system = build_system(gearbox, speed_rpm, torque_nm, lubrication=lubrication, stiffness=stiffness,
                          n_table=n_table)
    geo, model = system.geometry, system.model
    omega_c, f_mesh = geo.carrier_speeds(speed_rpm)["carrier"], geo.mesh_frequency(speed_rpm)
    arrays, q0 = kernel_input(system, torque_nm, omega_c, f_mesh, load_time_constant)
    if arrays.doff is not None and np.any((arrays.doff[..., 0] != 0) & (arrays.doff[..., 1] != 0)):
        # a run-out turns at its member's speed relative to the carrier, not at a multiple of the mesh frequency
        raise ValueError("the gearbox has a run-out ([errors] sun_eccentricity or ring_eccentricity): its response "
                         "is not periodic with the mesh period, so it has no periodic orbit to shoot for; use "
                         "simulate (time marching) or set the eccentricities to 0")
    if steps is None:
        steps = steps_per_period(gearbox, speed_rpm, torque_nm)
    if int(steps) < 8:
        raise ValueError(f"steps must be at least 8 per mesh period, {steps!r} was given")
    _, static_force = static_solution(model, torque_nm)
    f_s = float(np.max(np.abs(static_force)))
    if scale is None:
        delta = f_s / float(np.max(model.mesh_stiffness))
        nd = model.n_dof
        scale = np.concatenate([np.full(nd, delta), np.full(nd, 2 * math.pi * f_mesh * delta),
                                [load_time_constant * delta]])
    x0 = np.concatenate([q0, np.zeros(model.n_dof), [arrays.load_integral_state]])
    return GearFlow(float(speed_rpm), float(torque_nm), system, arrays, prepare_kernel(arrays), int(steps),
                    1.0 / f_mesh, x0, np.asarray(static_force, dtype=float), np.asarray(scale, dtype=float))


class SpeedFlow:
    """``flow(x, speed_rpm)`` for continuation in speed: one :class:`GearFlow` per speed (cached), all with the
    same steps per period and state scale (those of ``reference``).

    A dry gearbox without manufacturing errors is not rebuilt at every speed: only the speed-dependent parts of
    the kernel change. The carrier speed enters the constant matrices as the gyroscopic term (linear in it) and
    the centripetal stiffness and load (quadratic), so K, C and f_ext at any speed are the quadratic Lagrange
    interpolation, exact up to rounding, of three built speeds (the reference and 1.25 and 1.5 times it); the mesh
    frequency is the geometry's, and the friction table is the law's, ``mu_0 tanh(u_s / u_ref)`` at the speed
    (:func:`dynamics.contact.sliding_sign`). Tooth stiffness, relief, mesh vectors, masses and the static mesh
    forces do not depend on speed. ``rebuild=True`` (or a lubricated gearbox, whose film tables depend on speed,
    or one with errors) builds every speed in full.
    """

    def __init__(self, gearbox, torque_nm: float, reference: GearFlow, *, rebuild: bool = False, **options):
        self.gearbox, self.torque_nm, self.reference, self.options = gearbox, float(torque_nm), reference, options
        self._cache: dict[float, GearFlow] = {reference.speed_rpm: reference}
        self.rebuild = bool(rebuild or options.get("lubrication") is not None or errors_of(gearbox) is not None
                            or options.get("stiffness", "tvms") != "tvms")
        self._basis: list[GearFlow] | None = None

    def at(self, speed_rpm: float) -> GearFlow:
        key = float(speed_rpm)
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = self._full(key) if self.rebuild else self._interpolated(key)
        return self._cache[key]

    def _full(self, speed_rpm: float) -> GearFlow:
        return gear_flow(self.gearbox, speed_rpm, self.torque_nm, steps=self.reference.steps,
                         scale=self.reference.scale, **self.options)

    def _interpolated(self, n: float) -> GearFlow:
        if self._basis is None:
            n0 = self.reference.speed_rpm
            self._basis = [self.reference, self._full(1.25 * n0), self._full(1.5 * n0)]
        basis, ref = self._basis, self.reference
        ns = [b.speed_rpm for b in basis]
        w = [math.prod((n - nj) / (ni - nj) for j, nj in enumerate(ns) if j != i) for i, ni in enumerate(ns)]

        def mix(values):
            return sum(wi * np.asarray(v, dtype=float) for wi, v in zip(w, values, strict=True))

        geo, model = ref.system.geometry, ref.system.model
        mu0 = self.gearbox.mesh.dry_friction_coefficient
        mutab = np.array([mu0 * sliding_sign(geo, line.pair, n, ref.system.laws[line.pair].x)
                          for line in model.meshes])
        fm = geo.mesh_frequency(n)
        x_static = mix([b.x_static for b in basis])  # a start guess only: the static state is not polynomial
        arrays = ref.arrays._replace(K=mix([b.arrays.K for b in basis]), C=mix([b.arrays.C for b in basis]),
                                     fext=mix([b.arrays.fext for b in basis]), fm=float(fm), mutab=mutab,
                                     load_integral_state=float(x_static[-1]))
        return GearFlow(n, self.torque_nm, ref.system, arrays, prepare_kernel(arrays), ref.steps, 1.0 / fm,
                        x_static, ref.static_force, ref.scale)

    def __call__(self, x, speed_rpm):
        return self.at(speed_rpm)(x)

    def tangent(self, x, speed_rpm):
        """(flow(x), M) at a speed (:meth:`GearFlow.tangent`)."""
        return self.at(speed_rpm).tangent(x)


def steady_orbit(flow: GearFlow, x0=None, *, tol: float = 1e-9, march: int = 0) -> PeriodicOrbit:
    """The periodic steady state of a gear flow by shooting (:func:`dynamics.periodic.shoot`), from x0 (default
    the static start state) marched ``march`` periods first; the monodromy from :meth:`GearFlow.tangent`
    (variational equations where dry, differences where lubricated), at the orbit itself.
    """
    x = flow.x_static if x0 is None else np.asarray(x0, dtype=float)
    for _ in range(int(march)):
        x = flow(x)
    return shoot(flow, x, flow.speed_rpm, flow.scale, tol=tol, batched=True, jacobian=lambda y, p: flow.tangent(y))
