"""The thermal iteration of a TEHL solve (internal): Newton pressure solves with the generalised Reynolds
coefficients (a few chord steps) -> flow across the film (Eyring wall stress, velocity, effective viscosity) ->
energy equation (:mod:`tehl_solver.thermal`) -> Anderson mixing of the temperatures and Eyring factors, until
h_c, the peak temperature rise and the traction change by less than 1e-4 (relative) per iteration and the
temperatures by less than _CONVERGED_K (2 K)."""

from __future__ import annotations

import logging
import math

import numpy as np

from .isothermal import newton_reynolds
from .problem import _physical, _Setup
from .rheology import roelands_temperature_factor
from .thermal import (
    EnergyParameters,
    flow_field,
    gradient,
    layer_properties,
    layer_weights,
    solve_energy,
    surface_coefficient,
)
from .thermal_coeffs import thermal_coefficients

logger = logging.getLogger("tehl_solver.solve")

#: Newton steps per thermal iteration (inexact inner solves; the last solve is strict)
_INNER_NEWTON = 3
#: largest temperature change of the last thermal iteration [K] below which the inner solves take up to
#: _SETTLED_NEWTON chord steps instead of _INNER_NEWTON
_SETTLED_K = 2.0
_SETTLED_NEWTON = 6
#: convergence tolerance of the thermal iteration on the per-iteration change of h_c, the peak temperature rise
#: and the traction (relative; default, robust)
_TOL = (1e-4, 5e-5)
#: Anderson mixing factors (default, robust; and the last retry of a point that the robust settings do not converge)
_MIXING = (0.5, 0.35)
_LAST_MIXING = 0.2
#: iterates that Anderson mixing combines, and the largest temperature change per thermal iteration [K]
_DEPTH = 6
_TRUST_K = 40.0
#: a default-settings iteration (from the third on) whose temperature change [K] grows by more than the factor
#: _DIVERGE over the last one's, to more than _DIVERGE_K, is diverging: it hands over to the robust retry at once
#: (instead of after 20 iterations; the robust settings converge those points in a few iterations)
_DIVERGE = 2.5
_DIVERGE_K = 20.0
#: a cold start of a point whose Hertz pressure [Pa] exceeds _ROBUST_PH takes the robust settings from the first
#: iteration (:func:`tehl_solver.solve`): above ~1.8 GPa most default passes diverge or stagnate and hand over to the
#: robust pass, which starts again from the isothermal solution (the same pass, so the same answer, without the
#: default pass before it), and the robust settings converge the others in about as many iterations as the default
#: ones, to the robust tolerance
_ROBUST_PH = 1.8e9
#: a robust-settings iteration whose temperature change [K] grows by more than the factor _REJECT over the last
#: one's, to more than _REJECT_K, is rejected: the iteration goes back to the iterate before it (with its map value)
#: and takes a plain damped step from there, the mixing history left as it was; never twice in a row. A safeguard of
#: the Anderson step in the sense of Zhang, O'Donoghue & Boyd (2020, SIAM J. Optim. 30: 3170-3197): an extrapolation
#: that makes the residual jump does not enter the history that the next steps are fitted to (a fresh history
#: instead was tried: one envelope corner then needed 226 instead of 81 iterations)
_REJECT = 2.0
_REJECT_K = 50.0
#: a default-settings iteration from the 20th on whose outputs still change by more than 30 times the tolerance is
#: stagnating, and hands over to the robust retry, unless its temperature change [K] has fallen by the factor
#: _PROGRESS over the last _PROGRESS_SPAN iterations (a slowly converging heavy point, which the robust retry would
#: take again from the start, in more iterations); such a point carries on to the robust tolerance _TOL[1], up to
#: _PROGRESS_MAX iterations
_PROGRESS = 0.5
_PROGRESS_SPAN = 4
_PROGRESS_MAX = 45
#: from this iteration on, a default pass whose outputs still change by more than the tolerance (if by less than
#: 30 times it) and whose temperature change per iteration no longer falls (:func:`_falling`) is stagnating too
_STALL_AT = 30
#: a point whose first energy solve changes the temperatures by less than _EASY_K [K] (light heating) mixes with
#: the factor _EASY_BETA instead of _MIXING[0]: its map is contractive, and the lighter damping saves iterations
_EASY_K = 30.0
_EASY_BETA = 0.9
_REUSE = True
#: largest temperature change [K] at which settled outputs go to the final solve although the last inner solve
#: did not meet its tolerance
_FINAL_DT_K = 0.1
#: largest temperature change of the last thermal iteration [K] at which the outputs' change may end it: the outputs
#: (h_c, the peak rise in the pressurised film, the traction) can all change by less than the tolerance in one
#: iteration while the field still moves by tens of kelvin (a warm start of a 2.1 GPa point stopped so with 19 K per
#: iteration, h_c 3.9 % off; a robust pass stopped so after a jump of the change, peak rise 64 K against 43 K). The
#: converged passes of 180 cold starts ended at 0.004 K (median), 0.16 K (95th percentile), 1.8 K (the largest)
_CONVERGED_K = 2.0
#: chord steps of the final pressure solve before it falls back to full Newton steps (0: full Newton at once)
_FINAL_CHORD = 12
#: wall coupling of the moving heat source (seed Eq. 13): exact by GMRES over the banded energy LU
#: (:func:`tehl_solver.thermal.solve_energy`); "sparse" is the reference (dense blocks in a sparse LU, ~10x slower)
_WALLS = "krylov"
#: convection terms of the energy equation: conservative finite volumes (:mod:`tehl_solver.energy_fv`)
_SCHEME = "conservative"
#: largest temperature change of the last thermal iteration [K] below which the conservative rows take over
_SWITCH_K = 20.0

def _thermal_coeffs(s: _Setup, T, factor):
    """``coeffs(P)`` of the generalised Reynolds equation at fixed temperatures ``T`` and Eyring factors
    ``factor`` (:func:`tehl_solver.thermal_coeffs.thermal_coefficients`, one compiled pass)."""
    lub = s.lub
    c = s.contact
    Z, wz = layer_weights(T.shape[1])
    scale_A = s.ph * s.b**3 / (c.R**2 * lub.density * c.u_e)
    scale_B = 1.0 / (lub.density * c.u_e)
    t_factor = np.ascontiguousarray(roelands_temperature_factor(T, lub))  # T is fixed during the Newton solve
    T = np.ascontiguousarray(T, dtype=float)
    factor = np.ascontiguousarray(factor, dtype=float)

    def coeffs(P):
        return thermal_coefficients(P, t_factor, factor, T, s.ph, lub, c.u1, c.u2, Z, wz, scale_A, scale_B)

    coeffs.t_factor = t_factor  # for the layer properties at the same temperatures
    return coeffs


class _Anderson:
    """Anderson mixing (type II) for the fixed point x = G(x) of the thermal iteration.

    Plain under-relaxed Picard iterations between temperature, shear-band position and pressure converge
    slowly or flip-flop at high sliding speeds; Anderson mixing over the last ``depth`` iterates
    (Walker & Ni 2011, SIAM J. Numer. Anal. 49: 1715-1735) converges in a few tens of iterations.
    """

    def __init__(self, depth: int, beta: float):
        self.depth = depth
        self.beta = beta
        self.x_last: np.ndarray | None = None
        self.f_last: np.ndarray | None = None
        # differences of successive iterates and residuals, one row each (the last ``depth``)
        self.dxs: list[np.ndarray] = []
        self.dfs: list[np.ndarray] = []

    def step(self, x: np.ndarray, gx: np.ndarray) -> np.ndarray:
        f = gx - x
        first = self.x_last is None
        if not first:
            self.dxs.append(x - self.x_last)
            self.dfs.append(f - self.f_last)
            if len(self.dxs) > self.depth:
                self.dxs.pop(0)
                self.dfs.pop(0)
        self.x_last, self.f_last = x, f
        if first:
            return x + self.beta * f
        dX = np.stack(self.dxs)  # rows: contiguous copies (stacking columns is several times slower)
        dF = np.stack(self.dfs)
        gamma = _least_squares(dF, f)
        return x + self.beta * f - np.ascontiguousarray((dX + self.beta * dF).T) @ gamma

    def reset(self):
        self.x_last = self.f_last = None
        self.dxs.clear()
        self.dfs.clear()


def _least_squares(dF: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Coefficients gamma of min ||f - dF^T gamma|| for the few rows of ``dF`` (Anderson's history): the normal
    equations by the eigen-decomposition of the small Gram matrix dF dF^T, directions whose singular value is below
    1e-6 of the largest left out (the eigenvalues' rounding, ~1e-16 of the largest, forbids a smaller cut-off).
    A few times cheaper than an SVD of the tall matrix (``numpy.linalg.lstsq``), with the same result where the
    history is well conditioned."""
    lam, V = np.linalg.eigh(dF @ dF.T)
    keep = lam > 1e-12 * lam[-1]
    if not keep.any():
        return np.zeros(dF.shape[0])
    Vk = V[:, keep]
    return Vk @ ((Vk.T @ (dF @ f)) / lam[keep])


def _smooth(a: np.ndarray) -> np.ndarray:
    """Three-point [1, 2, 1]/4 filter along x: the pressure gradient that drives the flow and the compression
    heating of the energy equation, so that node-to-node wiggles at a heavy-load pressure spike do not set off
    node-to-node temperature oscillations."""
    out = a.copy()
    out[1:-1] = 0.25 * a[:-2] + 0.5 * a[1:-1] + 0.25 * a[2:]
    return out


def _thermal(s: _Setup, rheology: str, robust: bool, iso, T_start=None, beta: float | None = None, tol=None):
    lub, c = s.lub, s.contact
    Z, wz = layer_weights(s.layers)
    T, lf = _start(s, iso, T_start, rheology)  # temperatures [K] and the log of the Eyring factor eta*/eta
    prm = _energy_parameters(s)
    P, H0 = iso.P, iso.H0
    mixer = _Anderson(depth=_DEPTH, beta=beta if beta is not None else _MIXING[1] if robust else _MIXING[0])
    max_outer = 150 if robust else 60
    max_step = 0.15 if robust else 0.5
    prev = (math.inf, math.inf, math.inf)
    tol = (_TOL if tol is None else tol)[1 if robust else 0]  # (default, robust) tolerances
    change = math.inf
    i0, flow, out = int(np.argmin(np.abs(s.grid.X))), None, iso
    # a warm start is near the solution: the conservative rows from the first iteration on
    dT = math.inf if T_start is None else 0.5 * _SWITCH_K
    conservative = _SCHEME == "advective"  # True once on the final rows
    final_failed, dT_history, saved, rejected = False, [], None, False
    for outer in range(1, max_outer + 1):
        factor = np.exp(lf)
        # inexact inner solves: a few chord Newton steps while the temperatures move by more than _SETTLED_K, more
        # once they settle (on the last converged inner solve's Newton matrix), and a strict solve at the end
        settled = dT < _SETTLED_K
        coeffs = _thermal_coeffs(s, T, factor)
        out = newton_reynolds(
            s.grid, coeffs, P, H0, max_step=max_step,
            max_iter=_SETTLED_NEWTON if settled else _INNER_NEWTON, tol=1e-6, chord=True,
            factors=out.factors if settled and _REUSE else None,
        )
        if not (np.all(np.isfinite(out.P)) and math.isfinite(out.H0) and out.H.min() > 0):
            return out, T, flow, outer, math.inf, False
        P, H0 = out.P, out.H0
        x, p, h = _physical(s, P, out.H)
        dpdx = _smooth(gradient(p, x))
        eta, _, rho, _ = layer_properties(p, T, lub, coeffs.t_factor)
        flow = flow_field(dpdx, h, eta, c.u1, c.u2, lub.eyring_stress, rheology, Z, wz)
        lf_new = np.log(flow.eta_eff / eta)
        # the advective rows while the temperatures still move by more than _SWITCH_K per iteration (they are
        # the more forgiving far from the solution), then the conservative ones, from a fresh mixing history
        scheme = _SCHEME if dT < _SWITCH_K or conservative else "advective"
        if scheme == "conservative" and not conservative:
            conservative = True
            mixer.reset()
        T_new = _energy(s, x, h, dpdx, rho, flow, prm, Z, T, scheme, _gmres_rtol(dT))
        if T_new is None:  # singular energy system (a diverging iterate)
            return out, T, flow, outer, math.inf, False
        dT_last = dT
        dT = float(np.max(np.abs(T_new - T)))
        if robust and _REJECT and saved and not rejected and dT > _REJECT_K and dT > _REJECT * dT_last:
            T, lf, T_new, lf_new, out = saved  # rejected: a plain damped step from the iterate before
            P, H0, dT, rejected = out.P, out.H0, dT_last, True
            T, lf = _mix(_Anderson(_DEPTH, mixer.beta), T, lf, T_new, lf_new, c.T0)  # the history stays as it was
            continue
        saved, rejected = (T, lf, T_new, lf_new, out), False
        dT_history.append(dT)
        if not robust and _DIVERGE and outer >= 3 and dT > _DIVERGE_K and dT > _DIVERGE * dT_last:
            return out, T, flow, outer, math.inf, False  # diverging: the robust retry instead
        if outer == 1 and not robust and dT < _EASY_K:
            mixer.beta = _EASY_BETA
        T, lf = _mix(mixer, T, lf, T_new, lf_new, c.T0)
        outputs = _outputs(s, out.H[i0], p, T_new, flow)
        # convergence on the outputs: film, peak temperature rise, traction (isolated nodes of a reverse-flow
        # inlet may keep flickering by a few hundredths of a kelvin without changing any of them)
        dh, d_rise, d_tau = _relative_changes(outputs, prev, lub.eyring_stress)
        prev = outputs
        change = max(dh, d_rise, d_tau)
        logger.debug("thermal iteration %d: dh=%.3g drise=%.3g dtau=%.3g (dT=%.3g K), %d Newton steps",
                     outer, dh, d_rise, d_tau, dT, out.iterations)
        tol = tol if robust else _default_tolerance(outer, change, tol, dT_history)
        if tol is None:
            break  # stagnating: hand over to the robust retry (exact wall coupling, heavier damping) early
        if change < tol and dT < _CONVERGED_K and (out.converged or (dT < _FINAL_DT_K and not final_failed)):
            # the strict pressure solve at the final temperatures; it also decides when the inexact inner solves
            # have not met their own tolerance but the temperatures have settled (below _FINAL_DT_K)
            final = _final_pressure(s, T, lf, P, H0, max_step)
            if final.converged or out.converged:
                return final, T, flow, outer, max(change, final.residual), final.converged
            final_failed = True  # tried once for unconverged inner solves; next time only after one converges
    return out, T, flow, outer, change, False


def _start(s: _Setup, iso, T_start, rheology: str):
    """Starting temperatures [K] and Eyring log factors of a thermal pass: T0 and 0 (Newtonian) from a cold start;
    a warm start's temperatures and the Eyring factors of its pressure and temperatures."""
    if T_start is None:
        return np.full((s.grid.n, s.layers), s.contact.T0), np.zeros((s.grid.n, s.layers))
    return T_start, _eyring_log_factor(s, iso.P, iso.H, T_start, rheology)


def _default_tolerance(outer: int, change: float, tol: float, dT_history: list[float]) -> float | None:
    """The tolerance of a default-settings iteration ``outer`` whose outputs changed by ``change``, or None where it
    stagnates: from the 20th iteration with changes above 30 times the tolerance unless the temperature change per
    iteration halves (:func:`_progressing`; then it carries on, to the robust tolerance, up to _PROGRESS_MAX
    iterations), or from the _STALL_AT-th with any change above the tolerance unless that change still falls
    (:func:`_falling`)."""
    if outer < 20 or change <= tol:
        return tol
    if change > 30.0 * tol:
        return None if outer >= _PROGRESS_MAX or not _progressing(dT_history) else min(tol, _TOL[1])
    return None if outer >= _STALL_AT and not _falling(dT_history) else tol


def _falling(dT_history: list[float]) -> bool:
    """Whether the temperature change per iteration [K] still falls at all: the median of the last four below 0.8
    of the median of the four before (a slow linear convergence falls, a flat or flickering history does not)."""
    if len(dT_history) < 8:
        return True
    return float(np.median(dT_history[-4:])) < 0.8 * float(np.median(dT_history[-8:-4]))


def _progressing(dT_history: list[float]) -> bool:
    """Whether the temperature change per iteration [K] has fallen by the factor ``_PROGRESS`` over the last
    ``_PROGRESS_SPAN`` iterations (a slow but steady convergence, not a stagnation)."""
    if not _PROGRESS or len(dT_history) <= _PROGRESS_SPAN:
        return False
    return dT_history[-1] < _PROGRESS * dT_history[-1 - _PROGRESS_SPAN]


def _final_pressure(s: _Setup, T, lf, P, H0: float, max_step: float):
    """One more pressure solve at the final temperatures and Eyring factors keeps p, h and T consistent: chord
    steps on one new Newton matrix (the state is close), full Newton steps if they do not converge."""
    coeffs = _thermal_coeffs(s, T, np.exp(lf))
    final = newton_reynolds(s.grid, coeffs, P, H0, max_step=max_step, max_iter=_FINAL_CHORD, chord=True)
    if not final.converged:
        final = newton_reynolds(s.grid, coeffs, P, H0, max_step=max_step, max_iter=80)
    return final


def _energy_parameters(s: _Setup) -> EnergyParameters:
    """The constant data of the energy solves of ``s``: oil properties and the moving-heat-source coefficients of
    the two solids (seed Eq. 13)."""
    lub, c = s.lub, s.contact
    return EnergyParameters(
        T0=c.T0,
        k_oil=lub.thermal_conductivity,
        cp=lub.specific_heat,
        rho0=lub.density,
        c_th=lub.thermal_expansion,
        jaeger1=surface_coefficient(s.solid1, c.u1, s.b),
        jaeger2=surface_coefficient(s.solid2, c.u2, s.b),
    )


def _mix(mixer: _Anderson, T, lf, T_new, lf_new, T0: float):
    """The next temperatures [K] and Eyring log factors from Anderson mixing of the state (T - T0)/100 K, lf,
    within a trust region: at most _TRUST_K (40 K) change per iteration, temperatures the Roelands law can take,
    lf <= 0."""
    n, nz = T.shape
    state = np.concatenate(((T - T0).ravel() / 100.0, lf.ravel()))
    g_state = np.concatenate(((T_new - T0).ravel() / 100.0, lf_new.ravel()))
    nxt = mixer.step(state, g_state)
    T_mix = T0 + 100.0 * nxt[: n * nz].reshape(n, nz)
    T = np.clip(np.clip(T_mix, T - _TRUST_K, T + _TRUST_K), T0 - 80.0, T0 + 800.0)
    return T, np.minimum(nxt[n * nz :].reshape(n, nz), 0.0)


def _outputs(s: _Setup, H_c: float, p, T_new, flow) -> tuple[float, float, float]:
    """The outputs whose changes decide convergence: central film H_c [-], peak temperature rise in the
    pressurised film [K] and traction per unit width in X units [Pa]."""
    wet = p > 0.0
    t_rise = float(np.max(T_new[wet]) - s.contact.T0) if wet.any() else 0.0
    tau_m = float(np.sum(0.5 * (flow.tau[:, 0] + flow.tau[:, -1]) * s.grid.width * wet))
    return float(H_c), t_rise, tau_m


def _relative_changes(outputs, prev, eyring_stress: float) -> tuple[float, float, float]:
    """Relative changes of film, temperature rise (over rise + 1 K) and traction (over |traction| + 2e-3 tau0)."""
    (hc, t_rise, tau_m), (hc0, rise0, tau0) = outputs, prev
    return (abs(hc - hc0) / abs(hc), abs(t_rise - rise0) / (abs(t_rise) + 1.0),
            abs(tau_m - tau0) / (abs(tau_m) + 1e-3 * eyring_stress * 2.0))


def _gmres_rtol(dT: float) -> float:
    """GMRES tolerance of the energy solve's wall coupling for an iteration whose predecessor changed the
    temperatures by ``dT`` [K]: 1e-6 per kelvin of that change, between 1e-8 (the strict value, near the
    solution) and 1e-4 (an inexact inner solve whose error, at most ~1e-4 of the change, is swamped by it)."""
    return min(1e-4, max(1e-8, 1e-6 * dT)) if math.isfinite(dT) else 1e-4


def _energy(s: _Setup, x, h, dpdx, rho, flow, prm, Z, T, scheme: str, rtol: float = 1e-8):
    """Temperatures from the energy equation (:func:`tehl_solver.thermal.solve_energy`), None if it fails.

    An iterate far from the solution (the first ones of an extreme point: Newtonian viscosities at Eyring
    stresses) may carry mass fluxes that make the wall rows of the conservative scheme too stiff for the
    Krylov coupling; such an iteration takes the advective rows instead (the next ones return to the
    conservative scheme, so a converged solution has its energy balance)."""
    for rows in dict.fromkeys((scheme, "advective")):
        try:
            T_new = solve_energy(
                x, s.grid.M, h, dpdx, rho, flow, prm, Z, T, M_upstream=s.grid.M_upstream, walls=_WALLS, scheme=rows,
                rtol=rtol,
            )
        except RuntimeError:
            continue
        if np.all(np.isfinite(T_new)):
            return T_new
    return None


def _eyring_log_factor(s: _Setup, P, H, T, rheology: str):
    """log(eta*/eta) of the flow at pressure ``P``, film ``H`` and temperatures ``T`` (clipped to <= 0)."""
    c = s.contact
    Z, wz = layer_weights(T.shape[1])
    x, p, h = _physical(s, P, H)
    dpdx = _smooth(gradient(p, x))
    eta, _, _, _ = layer_properties(p, T, s.lub)
    flow = flow_field(dpdx, h, eta, c.u1, c.u2, s.lub.eyring_stress, rheology, Z, wz)
    lf = np.log(flow.eta_eff / eta)
    return np.minimum(np.where(np.isfinite(lf), lf, 0.0), 0.0)
