"""Contact laws of the meshes in table form: the hook between the dynamics and the lubrication model.

A :class:`MeshLaw` describes, for one mesh (the same for every set), what a tooth pair at position x along the
line of action (distance from the tangency point T_A, see :mod:`dynamics.geometry`) contributes:

* ``tooth_stiffness[x]``: single-pair stiffness k_t(x) (bending, shear, axial, fillet foundation of both teeth,
  and the Hertzian term for the dry law) [N/m];
* ``relief[x]``: profile modification (tip relief) as a separation subtracted from the pair's deformation [m];
* ``friction_coefficient[x]``: signed boundary/Coulomb coefficient (dry law) with a smooth sign of the sliding
  speed, tanh(u_s / u_ref) [-]; the friction force is mu |F_j| along t = z x e on the driven gear;
* lubricated slot, tables over (x, w) with w the pair's load per width: ``film_thickness`` h_c [m] (the gap of
  the pair becomes b/2 - h_c, seed Eq. 28), ``friction_per_width`` [N/m] (signed as above) and
  ``film_compliance`` 1 / k_oil [m/N] (seed Eq. 25), added in series to ``tooth_stiffness`` (Eq. 26); whether
  the Hertzian term stays in ``tooth_stiffness`` is the lubrication model's choice.

The integrator only interpolates these tables, so a surrogate is evaluated once per operating point when the
tables are built (:func:`lubricated_law`), never inside the time loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dynamics.description import Gearbox
from dynamics.geometry import SetGeometry, cached_geometry
from dynamics.integrate import SQUEEZE_MODES
from dynamics.mesh_stiffness import Tooth, hertz_stiffness, iso6336_stiffness, tooth_compliances

__all__ = ["MeshLaw", "gearbox_tooth", "tip_relief", "sliding_sign", "dry_law", "lubricated_law", "constant_law"]


@dataclass(frozen=True)
class MeshLaw:
    """Tabulated contact law of one mesh (see module docs). Arrays over ``x`` are uniform in x."""

    pair: str
    x: np.ndarray  #: positions along the line of action, x_start..x_end [m]
    base_pitch: float  #: [m]
    tooth_stiffness: np.ndarray  #: k_t(x) [N/m]
    relief: np.ndarray  #: [m]
    friction_coefficient: np.ndarray  #: signed mu(x) [-]
    half_backlash: float  #: b/2 [m]
    face_width: float  #: [m]
    constant_stiffness: float = 0.0  #: > 0: the mesh is one constant spring of this stiffness [N/m]
    w: np.ndarray | None = None  #: load-per-width grid of the lubricated tables [N/m]
    film_thickness: np.ndarray | None = None  #: h_c(x, w) [m]
    friction_per_width: np.ndarray | None = None  #: signed (x, w) [N/m]
    film_compliance: np.ndarray | None = None  #: 1/k_oil(x, w) [m/N]
    #: film compliance rate c_film/k_film^2 per unit width (x, w) [m^2 s/N] (squeeze-film damping), None: none
    compliance_rate: np.ndarray | None = None
    squeeze: str = "none"  #: squeeze-film damping: "none", "add" (beside c_m) or "replace" (in place of c_m)
    squeeze_entering: bool = True  #: also damp a pair entering contact (w = 0: read at the lightest load)

    @property
    def lubricated(self) -> bool:
        return self.film_thickness is not None

    @property
    def x_start(self) -> float:
        return float(self.x[0])

    @property
    def path_length(self) -> float:
        return float(self.x[-1] - self.x[0])

    @property
    def contact_ratio(self) -> float:
        return self.path_length / self.base_pitch

    def mesh_stiffness(self, phase) -> np.ndarray:
        """Mesh stiffness over the mesh cycle (sum over pairs in contact, relief and backlash ignored) [N/m]."""
        phase = np.mod(np.asarray(phase, dtype=float), 1.0)
        if self.constant_stiffness > 0:
            return np.full_like(phase, self.constant_stiffness)
        total = np.zeros_like(phase)
        for j in range(int(math.ceil(self.contact_ratio)) + 1):
            s = (phase + j) * self.base_pitch
            total += np.where(s <= self.path_length, np.interp(self.x_start + s, self.x, self.tooth_stiffness), 0.0)
        return total

    def mean_stiffness(self) -> float:
        return float(np.mean(self.mesh_stiffness(np.linspace(0, 1, 400, endpoint=False))))


def gearbox_tooth(gearbox: Gearbox, name: str, geometry: SetGeometry | None = None) -> Tooth:
    """The :class:`~dynamics.mesh_stiffness.Tooth` of a gear of a gearbox (``geometry`` saves recomputing it)."""
    t, mat = gearbox.tooth, gearbox.material
    internal = name == "ring"
    bodies = gearbox.bodies
    if internal:
        if geometry is None:
            geometry = cached_geometry(gearbox)
        bore = geometry.gears["ring"].root_radius + bodies["ring_rim_thickness"]
    else:
        bore = bodies["sun_bore_radius"] if name == "sun" else bodies["planet_bore_radius"]
    return Tooth(z=gearbox.teeth[name], module=t.module, pressure_angle=t.pressure_angle, face_width=t.face_width,
                 profile_shift=gearbox.profile_shift[name], addendum_coefficient=t.addendum_coefficient,
                 dedendum_coefficient=t.dedendum_coefficient, internal=internal,
                 youngs_modulus=mat.youngs_modulus, poisson_ratio=mat.poisson_ratio, bore_radius=bore)


def tip_relief(x, x_start, x_end, amount: float, length: float, shape: str = "linear") -> np.ndarray:
    """Tip relief of both gears as a separation along the path of contact [m].

    The driven gear's tip is at the start of the path, the driver's at the end; over ``length`` from each end
    the flank is relieved by ``amount * (1 - d / length) ** p`` (p = 1 linear, 2 parabolic), d the distance from
    that end.
    """
    if shape not in ("linear", "parabolic"):
        raise ValueError(f"tip relief shape must be 'linear' or 'parabolic', {shape!r} was given")
    if amount < 0 or length < 0:
        raise ValueError(f"tip relief amount and length must be non-negative, {amount!r}, {length!r} were given")
    x = np.asarray(x, dtype=float)
    if amount == 0 or length == 0:
        return np.zeros_like(x)
    p = 1 if shape == "linear" else 2
    out = np.zeros_like(x)
    for d in (x - x_start, x_end - x):
        inside = d < length
        out = out + np.where(inside, amount * np.clip(1 - d / length, 0, 1) ** p, 0.0)
    return out


def sliding_sign(geometry, pair: str, speed_rpm: float, x, reference: float = 0.05) -> np.ndarray:
    """Smooth sign tanh((v_A - v_B) / u_ref) of the driver's sliding over the driven flank at positions x [m].

    Tangential surface speeds along t = z x e: v_A = w_A x, v_B = w_B (x - L) external, (x + L) internal, with
    the angular speeds relative to the carrier; ``reference`` is u_ref [m/s].
    """
    mg = geometry.meshes[pair]
    speeds = geometry.carrier_speeds(speed_rpm)
    x = np.asarray(x, dtype=float)
    v_a = speeds[f"{mg.driver.name}_rel"] * x
    v_b = speeds[f"{mg.driven.name}_rel"] * (x + mg.line_length if mg.internal else x - mg.line_length)
    return np.tanh((v_a - v_b) / reference)


def dry_law(gearbox, geometry, pair: str, speed_rpm: float, *, n_points: int = 121, stiffness: str = "tvms",
            friction_coefficient: float | None = None, sliding_reference: float = 0.05,
            include_hertz: bool = True) -> MeshLaw:
    """The dry contact law of a mesh of a gearbox (constant backlash, boundary friction).

    Parameters
    ----------
    gearbox : dynamics.gearbox.Gearbox
    geometry : dynamics.geometry.SetGeometry
    pair : str
        ``sun-planet``, ``planet-planet`` or ``planet-ring``.
    speed_rpm : float
        Sun speed [rpm] (for the sliding direction and its smooth sign).
    n_points : int
        Table points along the path.
    stiffness : str
        ``tvms`` (potential-energy single-pair stiffness, pairs summed), ``mean`` (its cycle mean as a constant
        spring) or ``iso`` (ISO 6336-1 c_gamma_alpha b as a constant spring).
    friction_coefficient : float, optional
        Boundary friction coefficient; default the gearbox's ``mesh.dry_friction_coefficient``.
    sliding_reference : float
        Sliding speed of the smooth sign tanh(u_s / u_ref) [m/s].
    """
    if stiffness not in ("tvms", "mean", "iso"):
        raise ValueError(f"stiffness must be 'tvms', 'mean' or 'iso', {stiffness!r} was given")
    mg = geometry.meshes[pair]
    an, bn = mg.driver.name, mg.driven.name
    ta, tb = gearbox_tooth(gearbox, an, geometry), gearbox_tooth(gearbox, bn, geometry)
    x = np.linspace(mg.x_start, mg.x_end, n_points)
    rho_a, rho_b = mg.radii_of_curvature(x)
    compliance = np.zeros_like(x)
    for tooth, rho in ((ta, rho_a), (tb, rho_b)):
        for value in tooth_compliances(tooth, rho).values():
            compliance += value
    if include_hertz:
        compliance += 1.0 / hertz_stiffness(gearbox.tooth.face_width, gearbox.material.youngs_modulus,
                                            gearbox.material.poisson_ratio)
    k_t = 1.0 / compliance
    spec = gearbox.mesh
    relief = tip_relief(x, mg.x_start, mg.x_end, spec.tip_relief_amount, spec.tip_relief_length,
                        spec.tip_relief_shape)
    mu0 = spec.dry_friction_coefficient if friction_coefficient is None else float(friction_coefficient)
    if mu0 < 0:
        raise ValueError(f"friction_coefficient must be non-negative, {mu0!r} was given")
    mu = mu0 * sliding_sign(geometry, pair, speed_rpm, x, sliding_reference)
    law = MeshLaw(pair, x, mg.base_pitch, k_t, relief, mu, 0.5 * gearbox.tooth.backlash, gearbox.tooth.face_width)
    if stiffness == "mean":
        law = replace(law, constant_stiffness=law.mean_stiffness())
    elif stiffness == "iso":
        law = replace(law, constant_stiffness=iso6336_stiffness(ta, tb)["mesh"])
    return law


def lubricated_law(dry: MeshLaw, w: np.ndarray, film_thickness: np.ndarray, friction_per_width: np.ndarray,
                   film_compliance: np.ndarray, tooth_stiffness: np.ndarray | None = None, *,
                   keep_boundary_friction: bool = False, compliance_rate: np.ndarray | None = None,
                   squeeze: str = "none", squeeze_entering: bool = True) -> MeshLaw:
    """A lubricated law from a dry one and tables over (x, w) (the slot a lubrication model fills).

    Parameters
    ----------
    dry : MeshLaw
        The dry law of the same mesh (positions, relief, backlash).
    w : ndarray (n_w,)
        Geometric load-per-width grid [N/m]: positive, with a constant ratio w[k+1] / w[k] (the kernel reads it
        in log w, so that the light loads, where the film changes fastest, are resolved).
    film_thickness, friction_per_width, film_compliance : ndarray (n_x, n_w)
        h_c [m], signed friction per width [N/m], 1/k_oil [m/N].
    tooth_stiffness : ndarray (n_x,), optional
        Replacement k_t(x) (e.g. without the Hertzian term); default: the dry table unchanged.
    keep_boundary_friction : bool
        Keep the dry law's boundary friction coefficient as well (the kernel adds mu |F| and the friction per
        width); default False: the lubricated friction replaces it.
    compliance_rate : ndarray (n_x, n_w), optional
        The film's c_film/k_film^2 per unit width [m^2 s/N] (:attr:`tehl_solver.squeeze.FilmDamping.compliance_rate`),
        required unless ``squeeze`` is ``"none"``.
    squeeze : {"none", "add", "replace"}
        Squeeze-film damping k^2 r / b of each pair (:mod:`dynamics.integrate`) beside or in place of the
        empirical mesh damping, or none.
    squeeze_entering : bool
        Also damp a pair entering contact (it reads the tables at the lightest load).
    """
    w = np.asarray(w, dtype=float)
    shape = (dry.x.size, w.size)
    if squeeze not in SQUEEZE_MODES:
        raise ValueError(f"squeeze must be one of {', '.join(map(repr, SQUEEZE_MODES))}, {squeeze!r} was given")
    if squeeze != "none" and compliance_rate is None:
        raise ValueError(f"squeeze={squeeze!r} needs a compliance_rate table (n_x, n_w) [m^2 s/N]")
    tables = {"film_thickness": film_thickness, "friction_per_width": friction_per_width,
              "film_compliance": film_compliance}
    if compliance_rate is not None:
        tables["compliance_rate"] = compliance_rate
        if np.any(np.asarray(compliance_rate) < 0):
            raise ValueError("compliance_rate must be non-negative everywhere (a film only ever damps)")
    for name, table in tables.items():
        if np.shape(table) != shape:
            raise ValueError(f"{name} must have shape {shape} (positions x loads), {np.shape(table)} was given")
        if not np.all(np.isfinite(table)):
            raise ValueError(f"{name} must be finite everywhere")
    if w.size > 1 and not (np.all(w > 0) and np.allclose(np.diff(np.log(w)), np.log(w[1] / w[0]), rtol=1e-9)):
        raise ValueError("w must be a geometric grid (positive, with a constant ratio w[k+1] / w[k])")
    k = dry.tooth_stiffness if tooth_stiffness is None else np.asarray(tooth_stiffness, dtype=float)
    mu = dry.friction_coefficient if keep_boundary_friction else np.zeros_like(dry.friction_coefficient)
    return replace(dry, w=w, tooth_stiffness=k, friction_coefficient=mu,
                   film_thickness=np.asarray(film_thickness, float),
                   friction_per_width=np.asarray(friction_per_width, float),
                   film_compliance=np.asarray(film_compliance, float), constant_stiffness=0.0,
                   compliance_rate=None if compliance_rate is None else np.asarray(compliance_rate, float),
                   squeeze=squeeze, squeeze_entering=bool(squeeze_entering))


def constant_law(pair: str, stiffness: float, half_backlash: float = 0.0, face_width: float = 0.02) -> MeshLaw:
    """A constant-stiffness, frictionless law (lumped parameters given directly)."""
    if not (stiffness > 0 and math.isfinite(stiffness)):
        raise ValueError(f"mesh stiffness of {pair} must be positive and finite, {stiffness!r} was given")
    x = np.array([0.0, 1.0])
    return MeshLaw(pair, x, 1.0, np.full(2, stiffness), np.zeros(2), np.zeros(2), half_backlash, face_width,
                   constant_stiffness=float(stiffness))
