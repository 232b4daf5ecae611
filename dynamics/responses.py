"""The designer's numbers of one dynamic run: mesh-force fluctuation, dynamic factor, contact loss, film over
roughness, mesh power loss and efficiency, per mesh, per pair type and for the gearbox.

:func:`mesh_tribology` re-evaluates the tooth pairs at the recorded states (:func:`dynamics.pair_states.pair_states`,
the kernel's own helpers; the run's forces are unchanged) and keeps per record and mesh the friction power and the
thinnest film; :func:`system_responses` reduces a result to flat keys ``<scope>.<quantity>`` in SI units:

* scope: each mesh (``sun-planet/1``, ...), each pair type (``sun-planet``, ``planet-planet``, ``planet-ring``:
  the worst over its sets, i.e. the max, the min for ``min_lambda`` and ``efficiency``, the sum for
  ``power_loss_w``) and ``gearbox`` (the worst over all meshes; the total loss; the gearbox efficiency);
* ``rms_n`` [N], ``peak_to_peak_n`` [N], ``dynamic_factor`` [-] (max |F| over the static mesh force),
  ``contact_loss_share`` [-] (share of the records with the mesh force <= 0: every pair open, or only the back
  flank in contact), ``min_lambda`` [-] (smallest h_c / sigma along the path, NaN for a dry run),
  ``power_loss_w`` [W] (friction force times sliding speed, summed over the pairs, averaged over whole mesh
  cycles), ``efficiency`` [-] (mesh: 1 - loss / P_m with P_m = mean mesh force times the base-circle speed
  r_b,A |w_A - w_c|, the power through the mesh in the carrier frame; gearbox: 1 - total loss / (T_sun w_sun)).

Composite roughness: sigma = sqrt(Rq_A^2 + Rq_B^2) with Rq = sqrt(pi / 2) Ra = 1.2533 Ra, the ratio of a
Gaussian height distribution, as in the specific film thickness Lambda = h / sqrt(Rq_A^2 + Rq_B^2) of Hamrock,
Schmid and Jacobson [1] (Eq. 8.3 and section 8.4). ISO 6336-22 [2] writes its lambda_GF with Ra = (Ra_A + Ra_B) / 2
instead; for equal flanks the two differ by the factor sqrt(2) 1.2533 = 1.7725 (Lambda = lambda_GF / 1.7725). The
film h_c is the central film of the film tables at the pair's load.

The loss is that of the tooth friction only: no churning, windage, bearing or seal losses.

References
----------
.. [1] Hamrock, B. J., Schmid, S. R., Jacobson, B. O., Fundamentals of Fluid Film Lubrication, 2nd ed., Marcel
   Dekker, 2004, chapter 8 (film parameter).
.. [2] ISO/TS 6336-22:2018, Calculation of load capacity of spur and helical gears - Part 22: Calculation of
   micropitting load capacity.
"""

from __future__ import annotations

import math

import numpy as np

from dynamics.geometry import SetGeometry
from dynamics.integrate import KernelArrays
from dynamics.pair_states import pair_states
from dynamics.results import SimulationResult
from dynamics.schema import flank_roughness

__all__ = ["QUANTITIES", "RQ_PER_RA", "ROUGHNESS_RULE", "nominal_sliding_speed", "composite_roughness",
           "mesh_tribology", "system_responses", "cycle_mean"]

#: the quantities of every scope, in order
QUANTITIES = ("rms_n", "peak_to_peak_n", "dynamic_factor", "contact_loss_share", "min_lambda", "power_loss_w",
              "efficiency")
RQ_PER_RA = math.sqrt(math.pi / 2.0)  #: Rq / Ra of a Gaussian height distribution [-]
ROUGHNESS_RULE = "sqrt(Rq_A^2 + Rq_B^2), Rq = sqrt(pi/2) Ra (Hamrock, Schmid, Jacobson 2004)"
#: how the pair-type and gearbox scopes reduce the meshes of a quantity
_REDUCE = {"min_lambda": np.nanmin, "power_loss_w": np.sum, "efficiency": np.min}


def nominal_sliding_speed(geometry: SetGeometry, pair: str, speed_rpm: float, x) -> np.ndarray:
    """Sliding speed of the driver's flank over the driven one along t = z x e at positions x [m], [m/s].

    ``u_s = w_A x - w_B (x - L)`` (external) or ``w_A x - w_B (x + L)`` (internal), with the angular speeds
    relative to the carrier [rad/s] and L the distance between the tangent points: the argument of
    :func:`dynamics.contact.sliding_sign`. Zero at the pitch point; its magnitude is |w_A -+ w_B| |x - x_pitch|.
    """
    mg = geometry.meshes[pair]
    speeds = geometry.carrier_speeds(speed_rpm)
    x = np.asarray(x, dtype=float)
    w_a, w_b = speeds[f"{mg.driver.name}_rel"], speeds[f"{mg.driven.name}_rel"]
    return w_a * x - w_b * (x + mg.line_length if mg.internal else x - mg.line_length)


def composite_roughness(gearbox, geometry: SetGeometry, pair: str) -> float:
    """Composite roughness sigma = sqrt(Rq_A^2 + Rq_B^2) of a gear pair's flanks [m] (:data:`ROUGHNESS_RULE`),
    from the gearbox's ``[roughness]`` Ra values."""
    ra = flank_roughness(gearbox.raw)
    mg = geometry.meshes[pair]
    return RQ_PER_RA * math.hypot(ra[mg.driver.name], ra[mg.driven.name])


def mesh_tribology(gearbox, geometry: SetGeometry, model, arrays: KernelArrays, speed_rpm: float, torque_nm: float,
                   time, Q, V) -> dict:
    """The pairs' friction power and film of every mesh at the recorded states of a run.

    Parameters
    ----------
    gearbox, geometry, model, arrays :
        The run's gearbox, set geometry, model (its ``meshes`` in kernel order) and kernel input.
    speed_rpm, torque_nm : float
        Sun speed [rpm] and torque [N m].
    time, Q, V : ndarray
        The recorded times [s], displacements [m] and velocities [m/s], (n,) and (n, nd).

    Returns
    -------
    dict
        ``power_loss_w`` (n, nm): sum over the pairs of friction force times sliding speed (nominal and
        vibration part) [W]; ``min_film_m`` (n, nm): the thinnest h_c of the pairs in contact [m] (NaN: dry or
        none in contact); ``line_speed_m_s`` (nm,): base-circle speed r_b,A |w_A - w_c| [m/s];
        ``composite_roughness_m`` (nm,) [m]; ``input_power_w``: T_sun w_sun [W]; ``roughness_rule``.
    """
    ps = pair_states(arrays, time, Q, V)
    pairs = [line.pair for line in model.meshes]
    speeds = geometry.carrier_speeds(speed_rpm)
    u_nom = np.zeros_like(ps.x)
    for m, pair in enumerate(pairs):
        on = np.isfinite(ps.x[:, m])
        u_nom[:, m][on] = nominal_sliding_speed(geometry, pair, speed_rpm, ps.x[:, m][on])
    power = (ps.friction * (u_nom + ps.vibration_sliding)).sum(axis=2)
    film = ps.film
    has_film = np.isfinite(film).any(axis=2)
    min_film = np.full(power.shape, np.nan)
    min_film[has_film] = np.nanmin(film[has_film], axis=1)
    line_speed = [geometry.meshes[p].driver.base_radius * abs(speeds[f"{geometry.meshes[p].driver.name}_rel"])
                  for p in pairs]
    rough = {p: composite_roughness(gearbox, geometry, p) for p in set(pairs)}
    return {"power_loss_w": power, "min_film_m": min_film, "line_speed_m_s": np.array(line_speed),
            "composite_roughness_m": np.array([rough[p] for p in pairs]),
            "input_power_w": float(torque_nm) * speeds["sun"], "roughness_rule": ROUGHNESS_RULE}


def cycle_mean(series: np.ndarray, sample_step: float, mesh_frequency: float) -> np.ndarray:
    """Mean over the whole mesh cycles at the start of a uniformly sampled series (axis 0) [series units].

    The first ``round(k / (f_m dt))`` samples, k the number of whole mesh periods in the series; all samples when
    the series is shorter than one period.
    """
    series = np.asarray(series, dtype=float)
    per_cycle = 1.0 / (mesh_frequency * sample_step)
    cycles = math.floor(series.shape[0] / per_cycle + 1e-9)
    n = series.shape[0] if cycles < 1 else max(1, min(series.shape[0], int(round(cycles * per_cycle))))
    return series[:n].mean(axis=0)


def _mesh_rows(result: SimulationResult) -> dict[str, np.ndarray]:
    """Every quantity per mesh (arrays over ``result.mesh_names``)."""
    tri = result.tribology
    f = result.mesh_force
    dt = float(result.time[1] - result.time[0]) if result.time.size > 1 else result.time_step
    loss = cycle_mean(tri["power_loss_w"], dt, result.mesh_frequency)
    mesh_power = np.abs(cycle_mean(f, dt, result.mesh_frequency)) * tri["line_speed_m_s"]
    film = tri["min_film_m"]
    with np.errstate(invalid="ignore", divide="ignore"):
        if np.isfinite(film).any():
            lam = np.array([np.nanmin(film[:, m]) if np.isfinite(film[:, m]).any() else np.nan
                            for m in range(f.shape[1])]) / tri["composite_roughness_m"]
        else:
            lam = np.full(f.shape[1], np.nan)
        eff = 1.0 - loss / mesh_power
    return {"rms_n": np.sqrt(np.mean(f**2, axis=0)), "peak_to_peak_n": np.ptp(f, axis=0),
            "dynamic_factor": result.dynamic_factor(), "contact_loss_share": np.mean(f <= 0.0, axis=0),
            "min_lambda": lam, "power_loss_w": loss, "efficiency": eff}


def system_responses(result: SimulationResult) -> dict[str, float]:
    """The responses of a run, flat keys ``<scope>.<quantity>`` (module docstring), SI units.

    Raises
    ------
    ValueError
        If the result carries no pair evaluation (``result.tribology`` None: not made by
        :func:`dynamics.simulate.simulate`).
    """
    if result.tribology is None:
        raise ValueError("result.tribology is None: the responses need the pair evaluation that "
                         "dynamics.simulate.simulate records")
    rows = _mesh_rows(result)
    out: dict[str, float] = {}
    for i, name in enumerate(result.mesh_names):
        out.update({f"{name}.{q}": float(rows[q][i]) for q in QUANTITIES})
    pair_of = np.array([name.split("/")[0] for name in result.mesh_names])
    for pair in dict.fromkeys(pair_of):
        pick = pair_of == pair
        out.update({f"{pair}.{q}": _reduce(q, rows[q][pick]) for q in QUANTITIES})
    out.update({f"gearbox.{q}": _reduce(q, rows[q]) for q in QUANTITIES if q != "efficiency"})
    out["gearbox.efficiency"] = 1.0 - out["gearbox.power_loss_w"] / result.tribology["input_power_w"]
    return out


def _reduce(quantity: str, values: np.ndarray) -> float:
    """The worst of a quantity over meshes (max; min for lambda and efficiency; the sum of the losses)."""
    if quantity == "min_lambda" and not np.isfinite(values).any():
        return math.nan
    return float(_REDUCE.get(quantity, np.max)(values))
