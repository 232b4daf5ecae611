"""Frequency response of a gearbox in speed from periodic steady states: continuation, run-up and run-down.

:func:`frequency_response` follows the branch of mesh-periodic orbits (:mod:`dynamics.steady_state`) over a sun
speed range by pseudo-arclength continuation (through folds, both stable and unstable parts, with the Floquet
multipliers of each orbit and the kind of each change of stability), and emulates a slow run-up and run-down on a
speed grid (each speed started from the last one's orbit; where that orbit ceased to exist or lost stability, the
state is marched in time until it settles: a jump). It writes the curves as JSON and Parquet and plots the dynamic
factor max|F_m| / F_static per gear pair against speed.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from dynamics.periodic import Branch, continuation, shoot, sweep
from dynamics.steady_state import SpeedFlow, gear_flow, steps_per_period
from studies.surrogate_models import named_lubrications

__all__ = ["frequency_response", "lubricated_response", "plot_response", "MODES", "SWEEP_OPTIONS"]

log = logging.getLogger(__name__)
#: what :func:`frequency_response` computes
MODES = ("continuation", "sweep", "both")
#: the run-up and run-down's Newton settings (:func:`dynamics.periodic.sweep`) beside the variational monodromy:
#: a fresh monodromy wherever a step with the last one contracts by less than 10; the orbit's multipliers from a
#: monodromy taken within 1e-2 of the static deflection of it; 6 Newton iterations from the last orbit before the
#: state is marched to the attractor (a jump); the first speed shot from the static state directly
SWEEP_OPTIONS = {"contraction": 0.1, "reuse_distance": 1e-2, "max_iter": 6, "settle_start": False}


def _rows(label: str, branch: Branch, sf: SpeedFlow, names) -> list[dict]:
    rows = []
    jumps, other = set(branch.jumps), set(branch.other_attractor)
    for i, o in enumerate(branch.orbits):
        flow = sf.at(o.parameter)
        forces = flow.mesh_forces(o.state)
        kv = np.max(np.abs(forces), axis=0) / np.abs(flow.static_force)
        row = {"curve": label, "index": i, "speed_rpm": o.parameter, "stable": o.stable,
               "spectral_radius": o.spectral_radius, "jump": i in jumps, "other_attractor": i in other,
               "contact_loss": bool(np.any(np.min(np.abs(forces), axis=0) == 0.0))}
        row.update({f"K_v {n}": float(v) for n, v in zip(names, kv, strict=True)})
        rows.append(row)
    return rows


def _check(gearbox_speeds, n_speeds, mode):
    low, high = gearbox_speeds
    for name, v in (("speed_from", low), ("speed_to", high)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be positive and finite [rpm], {v!r} was given")
    if not low < high:
        raise ValueError(f"speed_from must be below speed_to, {low!r} and {high!r} were given")
    if int(n_speeds) < 2:
        raise ValueError(f"n_speeds must be at least 2, {n_speeds!r} was given")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, {mode!r} was given")


def frequency_response(gearbox, torque_nm: float, speed_from: float, speed_to: float, *, n_speeds: int = 41,
                       mode: str = "both", lubrication=None, out_dir=None, max_points: int = 400) -> dict:
    """Dynamic factor of every mesh against sun speed from periodic orbits (the CLI's one call for ``response``).

    Parameters
    ----------
    gearbox : dynamics.gearbox.Gearbox
    torque_nm : float
        Sun torque [N m].
    speed_from, speed_to : float
        Sun speed range [rpm].
    n_speeds : int
        Grid speeds of the run-up and run-down (and the continuation's nominal step, (to - from) / (n - 1)).
    mode : str
        ``continuation``, ``sweep`` (run-up and run-down) or ``both``.
    lubrication : object, optional
        A lubrication model with ``mesh_law`` (None: dry).
    out_dir : str or Path, optional
        Folder for ``response.json``, ``response.parquet`` and ``response.png``.
    max_points : int
        Most orbits of the continuation.

    Returns
    -------
    dict
        Settings and provenance, per curve the jumps and changes of stability, the folds, the flows spent and the
        files written; the per-orbit rows are in the Parquet file (and under ``rows``).
    """
    _check((speed_from, speed_to), n_speeds, mode)
    t0 = time.perf_counter()
    steps = steps_per_period(gearbox, speed_from, torque_nm)  # the lowest speed's: fixed along the curve
    ref = gear_flow(gearbox, speed_from, torque_nm, lubrication=lubrication, steps=steps)
    sf = SpeedFlow(gearbox, torque_nm, ref, lubrication=lubrication)
    names = [f"{m.pair}/{m.set_index + 1}" for m in ref.system.model.meshes]
    grid = np.linspace(speed_from, speed_to, int(n_speeds))
    dp = float(grid[1] - grid[0])
    curves, rows = {}, []
    if mode in ("continuation", "both"):
        start = shoot(sf, ref.x_static, speed_from, ref.scale, batched=True, jacobian=sf.tangent)
        second = shoot(sf, start.state, speed_from + dp, ref.scale, batched=True, jacobian=sf.tangent)
        # the state's change over one grid step weighs as much as the step itself in the arclength
        change = float(np.linalg.norm((second.state - start.state) / ref.scale))
        branch = continuation(sf, start, ref.scale, p_min=speed_from, p_max=speed_to, ds=1.0, ds_min=1e-3,
                              ds_max=30.0, parameter_scale=dp, state_weight=1.0 / max(change, 1e-6),
                              max_points=max_points, batched=True, jacobian=sf.tangent)
        curves["continuation"] = branch
    if mode in ("sweep", "both"):
        opts = {"batched": True, "jacobian": sf.tangent, **SWEEP_OPTIONS}
        curves["run-up"] = sweep(sf, ref.x_static, grid, ref.scale, **opts)
        curves["run-down"] = sweep(sf, curves["run-up"].orbits[-1].state, grid[::-1], ref.scale, **opts)
    summary = {}
    for label, branch in curves.items():
        rows += _rows(label, branch, sf, names)
        summary[label] = {"orbits": len(branch.orbits), "flows": branch.flows, "monodromies": branch.tangents,
                          "jump_speeds_rpm": [float(branch.parameters[i]) for i in branch.jumps],
                          "other_attractor_speeds_rpm": [float(branch.parameters[i]) for i in branch.other_attractor],
                          "stability_changes": [{"kind": k, "speed_rpm": p} for _, k, p in branch.events],
                          "fold_speeds_rpm": [float(p) for p in branch.folds()]}
    report = {
        "settings": {"gearbox": gearbox.name, "gearbox_hash": gearbox.content_hash(), "torque_nm": float(torque_nm),
                     "speed_from_rpm": float(speed_from), "speed_to_rpm": float(speed_to),
                     "n_speeds": int(n_speeds), "mode": mode, "steps_per_mesh_period": steps,
                     "lubrication": "dry" if lubrication is None else type(lubrication).__name__,
                     "lubrication_source": None if lubrication is None else getattr(lubrication, "name", None),
                     "monodromy": "finite differences of the flow" if lubrication is not None else
                                  "variational equations (dynamics.variational)",
                     "method": "shooting on the one-mesh-period RK4 flow (dynamics.steady_state), pseudo-arclength "
                               "continuation and run-up / run-down (dynamics.periodic)"},
        "meshes": names, "curves": summary, "wall_s": time.perf_counter() - t0, "rows": rows, "files": [],
    }
    if out_dir is not None:
        report["files"] = [str(p) for p in _write(report, Path(out_dir))]
    return report


def lubricated_response(gearbox, torque_nm: float, speed_from: float, speed_to: float, *, lubrication: str = "dry",
                        models=None, model_ids=(), allow_foreign: bool = False, out_of_box: str = "clip",
                        **options) -> dict:
    """:func:`frequency_response` with the contact law by name (the CLI's one call for ``response``).

    Parameters
    ----------
    lubrication : str
        ``dry`` or ``tehl`` (the film tables of the surrogates of ``models``,
        :func:`studies.surrogate_models.named_lubrications`).
    models, model_ids, allow_foreign, out_of_box :
        See :func:`studies.surrogate_models.surrogate_lubrication`; ``models`` is needed for ``tehl``.
    **options :
        Passed to :func:`frequency_response` (``n_speeds``, ``mode``, ``out_dir``, ``max_points``).

    Returns
    -------
    dict
        The report of :func:`frequency_response`, with ``foreign_models`` (the mismatches ``allow_foreign`` let
        through) under ``settings``.
    """
    if lubrication not in ("dry", "tehl"):
        raise ValueError(f"--lubrication must be dry or tehl for a response, {lubrication!r} was given")
    law = named_lubrications(lubrication, models, model_ids, gearbox=gearbox, allow_foreign=allow_foreign,
                             out_of_box=out_of_box)[lubrication]
    report = frequency_response(gearbox, torque_nm, speed_from, speed_to, lubrication=law, **options)
    report["settings"]["foreign_models"] = list(getattr(law, "foreign_models", []) or [])
    return report


def _write(report: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    table = pd.DataFrame(report["rows"])
    pq = out / "response.parquet"
    table.to_parquet(pq, index=False)
    js = out / "response.json"
    js.write_text(json.dumps({k: v for k, v in report.items() if k != "rows"}, indent=1))
    png = out / "response.png"
    plot_response(table, report["meshes"], png, title=f"{report['settings']['gearbox']}, "
                                                      f"{report['settings']['torque_nm']:g} N m")
    return [js, pq, png]


def plot_response(table: pd.DataFrame, meshes, path, title: str = "", per_mesh: bool = False) -> Path:
    """Dynamic factor against speed, one panel per gear pair: the continuation's stable parts solid and unstable
    parts dashed, run-up (^) and run-down (v) markers (hollow grey x where the orbit is unstable: the state there
    is on another attractor), jumps as arrows. The largest over the pair's sets, or (``per_mesh``) one colour per
    mesh. ``path`` may be a file name or a binary file object (PNG)."""
    import matplotlib  # here, not at the module's import: a process that fits and never plots skips pyplot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = list(dict.fromkeys(m.split("/")[0] for m in meshes))
    fig, axes = plt.subplots(len(pairs), 1, figsize=(7, 2.6 * len(pairs)), sharex=True, squeeze=False)
    for ax, pair in zip(axes[:, 0], pairs, strict=True):
        cols = [f"K_v {m}" for m in meshes if m.startswith(pair + "/")]
        groups = [(c, c.split(" ", 1)[1]) for c in cols] if per_mesh else [(cols, pair)]
        for g, (col, name) in enumerate(groups):
            colour = f"C{g}" if per_mesh else None
            for curve, style in (("continuation", None), ("run-up", "^"), ("run-down", "v")):
                part = table[table["curve"] == curve]
                if part.empty:
                    continue
                kv = (part[col] if per_mesh else part[col].max(axis=1)).to_numpy()
                n, stable = part["speed_rpm"].to_numpy(), part["stable"].to_numpy()
                if style is None:
                    _plot_branch(ax, n, kv, stable, colour or "C0", f"{name} " if per_mesh else "")
                    continue
                c = colour or ("C1" if style == "^" else "C2")
                ax.plot(n[stable], kv[stable], style, ms=4, mfc="none", color=c,
                        label=curve if g == 0 else None)
                if (~stable).any():
                    ax.plot(n[~stable], kv[~stable], "x", ms=4, color="0.5",
                            label=f"{curve}, unstable orbit" if g == 0 else None)
                for i in np.flatnonzero(part["jump"].to_numpy()):
                    if i > 0:
                        ax.annotate("", xy=(n[i], kv[i]), xytext=(n[i - 1], kv[i - 1]),
                                    arrowprops={"arrowstyle": "->", "color": c})
        ax.set_ylabel(f"K_v {pair} [-]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("sun speed [rpm]")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
    return Path(path) if isinstance(path, str | Path) else path


def _plot_branch(ax, n, kv, stable, colour="C0", prefix=""):
    """The continuation: stable segments solid, unstable dashed (a segment takes the kind of its end points)."""
    labelled = set()
    for i in range(len(n) - 1):
        ok = bool(stable[i] and stable[i + 1])
        label = f"{prefix}continuation, {'stable' if ok else 'unstable'}"
        ax.plot(n[i: i + 2], kv[i: i + 2], "-" if ok else "--", color=colour,
                label=None if label in labelled else label)
        labelled.add(label)
