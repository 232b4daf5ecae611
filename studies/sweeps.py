"""Speed sweeps in the time domain and their check against the Campbell diagram.

:func:`speed_sweep` runs :func:`dynamics.simulate.simulate` over a grid of sun speeds (dry, or with a lubrication
model), on the DOE's task runner (:func:`doe.sweep_runner.run_tasks`: serial, local processes or Dask), and keeps
per speed the dynamic factor and the peak-to-peak force of every pair (the largest over the sets) and the
amplitude spectra of the sun-planet mesh force and of the sun's acceleration on a common frequency grid (the
waterfall). :func:`resonance_peaks` finds the local maxima of the dynamic factor over speed;
:func:`check_peaks` compares each with the nearest excited crossing of the Campbell diagram
(:mod:`dynamics.campbell`) and says whether it lies within the tolerance (3 % by default) or why not.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from doe.progress import steps
from dynamics.campbell import campbell, plot_campbell
from dynamics.integrate import InstabilityError
from dynamics.results import spectrum
from dynamics.simulate import simulate
from studies.job_pool import run_tasks

__all__ = ["SpeedSweep", "sweep_point", "speed_sweep", "resonance_peaks", "check_peaks", "plot_waterfall",
           "write_sweep", "campbell_report", "sweep_report"]


@dataclass(frozen=True)
class SpeedSweep:
    """A sweep over sun speeds: per speed the scalars of every pair and the spectra on ``frequency``."""

    label: str
    speeds_rpm: np.ndarray
    torque_nm: float
    pairs: tuple
    dynamic_factor: np.ndarray  #: (n_speeds, n_pairs), largest over the sets [-]
    peak_to_peak: np.ndarray  #: (n_speeds, n_pairs) mesh-force peak-to-peak [N]
    mesh_frequency: np.ndarray  #: (n_speeds,) [Hz]
    frequency: np.ndarray  #: (n_freq,) [Hz]
    mesh_spectrum: np.ndarray  #: (n_speeds, n_freq) sun-planet mesh force (set 1) amplitude [N]
    accel_spectrum: np.ndarray  #: (n_speeds, n_freq) sun acceleration amplitude [m/s^2]
    failed: tuple = field(default_factory=tuple)  #: (speed, reason) of the runs that diverged


def sweep_point(task: dict) -> dict:
    """One speed of a sweep (module-level, for worker processes): the run's scalars and spectra."""
    gb, n = task["gearbox"], float(task["speed_rpm"])
    try:
        res = simulate(gb, n, float(task["torque_nm"]), duration=float(task["duration"]),
                       lubrication=task.get("lubrication"), transient=task.get("transient"))
    except (InstabilityError, ValueError) as exc:
        return {"speed_rpm": n, "failed": f"{type(exc).__name__}: {exc}"}
    pairs = tuple(dict.fromkeys(name.split("/")[0] for name in res.mesh_names))
    kv = res.dynamic_factor()
    ptp = np.ptp(res.mesh_force, axis=0)
    cols = {p: [i for i, name in enumerate(res.mesh_names) if name.startswith(p + "/")] for p in pairs}
    dt = float(res.time[1] - res.time[0])
    grid = np.asarray(task["frequency"], dtype=float)
    mesh = spectrum(res.mesh_force[:, cols[pairs[0]][0]], dt, res.mesh_frequency)
    acc = spectrum(res.acceleration["sun"], dt, res.mesh_frequency)
    return {"speed_rpm": n, "pairs": pairs, "mesh_frequency": float(res.mesh_frequency),
            "dynamic_factor": [float(kv[cols[p]].max()) for p in pairs],
            "peak_to_peak": [float(ptp[cols[p]].max()) for p in pairs],
            "mesh_spectrum": np.interp(grid, mesh.frequency, mesh.amplitude, right=0.0),
            "accel_spectrum": np.interp(grid, acc.frequency, acc.amplitude, right=0.0)}


def speed_sweep(gearbox, speeds_rpm, torque_nm: float, *, lubrication=None, label: str = "dry",
                duration: float = 0.05, transient: float | None = None, f_max: float = 8000.0, n_freq: int = 400,
                workers: int | None = 1, scheduler: str | None = None, show_progress: bool = False) -> SpeedSweep:
    """Simulate the gearbox at every speed of ``speeds_rpm`` [rpm] and torque ``torque_nm`` [N m].

    ``duration`` [s] is each run's recorded window (frequency resolution 1 / duration), ``transient`` [s] the
    start-up discarded (default: the simulator's); the spectra are kept up to ``f_max`` [Hz] on ``n_freq`` bins.
    The runs go to ``workers`` local processes (1 = in this process, None = every core) or a Dask ``scheduler``
    (:func:`doe.sweep_runner.run_tasks`); ``show_progress`` shows N of M runs with an ETA.
    """
    speeds = np.asarray(speeds_rpm, dtype=float)
    if speeds.ndim != 1 or speeds.size < 1 or np.any(speeds <= 0):
        raise ValueError(f"speeds_rpm must be positive speeds, {speeds.tolist()} was given")
    if not (f_max > 0 and int(n_freq) >= 2):
        raise ValueError(f"f_max must be positive and n_freq at least 2, {f_max!r} and {n_freq!r} were given")
    grid = np.linspace(0.0, f_max, int(n_freq))
    tasks = [{"gearbox": gearbox, "speed_rpm": float(n), "torque_nm": float(torque_nm), "duration": duration,
              "transient": transient, "lubrication": lubrication, "frequency": grid} for n in speeds]
    with steps(len(tasks), f"sweep {label}", show=show_progress, unit="run") as bar:
        rows = run_tasks(sweep_point, tasks, workers=workers, scheduler=scheduler,
                         on_done=lambda i: bar.update(1, f"{speeds[i]:g} rpm"))
    good = [r for r in rows if "failed" not in r]
    if not good:
        raise RuntimeError(f"every run of the sweep diverged; the first: {rows[0]['failed']}")
    pairs = good[0]["pairs"]
    nan = np.full(len(pairs), np.nan)

    def stack(key, width):
        return np.vstack([np.asarray(r[key]) if "failed" not in r else np.full(width, np.nan) for r in rows])

    return SpeedSweep(label, speeds, float(torque_nm), pairs, stack("dynamic_factor", nan.size),
                      stack("peak_to_peak", nan.size),
                      np.array([r.get("mesh_frequency", np.nan) for r in rows]), grid,
                      stack("mesh_spectrum", grid.size), stack("accel_spectrum", grid.size),
                      tuple((r["speed_rpm"], r["failed"]) for r in rows if "failed" in r))


def resonance_peaks(sweep: SpeedSweep, min_rise: float = 0.05) -> list[dict]:
    """Interior local maxima over speed of each pair's dynamic factor that stand out by at least ``min_rise``
    [-] (relative) above the lower of their two neighbours; the peak speed is refined by a parabola through
    the three grid points."""
    n = sweep.speeds_rpm
    out = []
    for j, pair in enumerate(sweep.pairs):
        kv = sweep.dynamic_factor[:, j]
        for i in range(1, n.size - 1):
            a, b, c = kv[i - 1], kv[i], kv[i + 1]
            if not (b > a and b >= c) or b < (1 + min_rise) * min(a, c):
                continue
            x0, x1, x2 = n[i - 1], n[i], n[i + 1]
            denom = (x0 - x1) * (x0 - x2) * (x1 - x2)
            A = (x2 * (b - a) + x1 * (a - c) + x0 * (c - b)) / denom
            B = (x2**2 * (a - b) + x1**2 * (c - a) + x0**2 * (b - c)) / denom
            peak = -B / (2 * A) if A < 0 else x1
            out.append({"speed_rpm": float(np.clip(peak, x0, x2)), "grid_speed_rpm": float(x1),
                        "dynamic_factor": float(b), "pair": pair})
    return sorted(out, key=lambda p: (p["speed_rpm"], p["pair"]))


def check_peaks(peaks, crossings, speeds_rpm, tolerance: float = 0.03, min_participation: float = 0.05) -> list:
    """Each resonance peak of a sweep against the nearest crossing of the Campbell diagram whose mode the mesh
    excites (participation >= ``min_participation``): the relative speed difference and a verdict."""
    excited = [c for c in crossings if c["participation"] >= min_participation]
    step = float(np.max(np.diff(speeds_rpm))) if len(speeds_rpm) > 1 else 0.0
    out = []
    for p in peaks:
        if not excited:
            out.append({**p, "verdict": "no excited crossing in the diagram"})
            continue
        c = min(excited, key=lambda c: abs(c["speed_rpm"] - p["speed_rpm"]))
        rel = (p["speed_rpm"] - c["speed_rpm"]) / c["speed_rpm"]
        if abs(rel) <= tolerance:
            verdict = f"within {tolerance:.0%}"
        elif step / c["speed_rpm"] > tolerance:
            verdict = f"grid too coarse: a step of {step:.0f} rpm is {step / c['speed_rpm']:.1%} of the speed"
        else:
            verdict = ("off by more than the tolerance: the modes are those of the mean mesh stiffness, which "
                       "the time-varying stiffness and contact loss of the run shift; or another, unexcited cause")
        out.append({**p, "crossing_speed_rpm": c["speed_rpm"], "order": c["order"], "mode": c["mode"],
                    "mode_type": c["type"], "frequency_hz": c["frequency_hz"], "relative_difference": float(rel),
                    "verdict": verdict})
    return out


def plot_waterfall(sweep: SpeedSweep, path, which: str = "mesh_spectrum", orders=(1, 2, 3)) -> None:
    """Waterfall (speed x frequency, colour = amplitude in dB) of a sweep's spectra with the mesh orders."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    amp = getattr(sweep, which)
    db = 20 * np.log10(np.maximum(amp, np.nanmax(amp) * 1e-5) / np.nanmax(amp))
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [3, 1.2]})
    mesh = ax.pcolormesh(sweep.frequency, sweep.speeds_rpm, db, shading="nearest", cmap="viridis", vmin=-60)
    for k in orders:
        ax.plot(k * sweep.mesh_frequency, sweep.speeds_rpm, "w--", lw=0.8)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("sun speed [rpm]")
    label = "sun-planet mesh force" if which == "mesh_spectrum" else "sun acceleration"
    ax.set_title(f"{label}, {sweep.label} (dashed: mesh orders {', '.join(map(str, orders))})")
    fig.colorbar(mesh, ax=ax, label="amplitude [dB re max]")
    for j, pair in enumerate(sweep.pairs):
        ax2.plot(sweep.dynamic_factor[:, j], sweep.speeds_rpm, "o-", ms=3, label=pair)
    ax2.set_xlabel("dynamic factor K_v [-]")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_sweep(sweeps: list[SpeedSweep], checks: dict, out_dir) -> dict[str, Path]:
    """``sweep.json`` (scalars per speed, peaks and checks), ``sweep.md`` and one waterfall PNG per sweep."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    record = {"sweeps": [], "checks": checks}
    lines = ["# Speed sweep", ""]
    for sw in sweeps:
        for which in ("mesh_spectrum", "accel_spectrum"):
            p = out / f"waterfall_{sw.label}_{which.split('_')[0]}.png"
            plot_waterfall(sw, p, which)
            paths[f"{sw.label}_{which}"] = p
        record["sweeps"].append({"label": sw.label, "speeds_rpm": sw.speeds_rpm.tolist(), "pairs": list(sw.pairs),
                                 "torque_nm": sw.torque_nm, "dynamic_factor": sw.dynamic_factor.tolist(),
                                 "peak_to_peak_n": sw.peak_to_peak.tolist(), "failed": [list(f) for f in sw.failed]})
        lines += [f"## {sw.label}", "", "| speed [rpm] | " + " | ".join(f"K_v {p}" for p in sw.pairs) + " |",
                  "|---|" + "---|" * len(sw.pairs)]
        lines += [f"| {n:.0f} | " + " | ".join(f"{v:.3f}" for v in row) + " |"
                  for n, row in zip(sw.speeds_rpm, sw.dynamic_factor, strict=True)]
        lines += ["", "| peak [rpm] | K_v | pair | crossing [rpm] | order | mode | type | difference | verdict |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for c in checks.get(sw.label, []):
            lines.append(f"| {c['speed_rpm']:.0f} | {c['dynamic_factor']:.3f} | {c['pair']} | "
                         f"{c.get('crossing_speed_rpm', float('nan')):.0f} | {c.get('order', '-')} | "
                         f"{c.get('mode', '-')} | {c.get('mode_type', '-')} | "
                         f"{c.get('relative_difference', float('nan')):+.1%} | {c['verdict']} |")
        lines.append("")
    paths["json"] = out / "sweep.json"
    paths["json"].write_text(json.dumps(record, indent=1))
    paths["md"] = out / "sweep.md"
    paths["md"].write_text("\n".join(lines) + "\n")
    return paths


def campbell_report(gearbox, speeds_rpm, orders=(1, 2, 3), out_dir=None, min_participation: float = 0.05) -> dict:
    """The CLI's one call for ``tribodyn campbell``: the diagram, its crossings (those the mesh excites
    flagged) and, with ``out_dir``, ``campbell.png``, ``campbell.md`` and ``campbell.json``."""
    d = campbell(gearbox, speeds_rpm, orders)
    out = {"speeds_rpm": d.speeds_rpm.tolist(), "orders": list(d.orders), "mesh_hz_per_rpm": d.mesh_hz_per_rpm,
           "frequencies_hz": d.frequencies.tolist(), "mode_types": list(d.types),
           "crossings": [{**c, "excited": c["participation"] >= min_participation} for c in d.crossings],
           "files": []}
    if out_dir is not None:
        path = Path(out_dir)
        path.mkdir(parents=True, exist_ok=True)
        plot_campbell(d, path / "campbell.png", min_participation)
        lines = ["# Campbell diagram", "", f"Mesh frequency f_m = {d.mesh_hz_per_rpm:.5f} Hz per sun rpm; orders "
                 f"{', '.join(map(str, d.orders))}. Excited: mesh participation >= {min_participation:g} (the "
                 "meshes' stiffness fluctuations add up on the mode; planet phasing cancels the others).", "",
                 "| speed [rpm] | order | mode | frequency [Hz] | type | participation | excited |",
                 "|---|---|---|---|---|---|---|"]
        lines += [f"| {c['speed_rpm']:.0f} | {c['order']} | {c['mode']} | {c['frequency_hz']:.1f} | {c['type']} | "
                  f"{c['participation']:.3f} | {'yes' if c['excited'] else 'no'} |" for c in out["crossings"]]
        (path / "campbell.md").write_text("\n".join(lines) + "\n")
        (path / "campbell.json").write_text(json.dumps(out, indent=1))
        out["files"] = [str(path / f"campbell.{ext}") for ext in ("png", "md", "json")]
    return out


def sweep_report(gearbox, speeds_rpm, torque_nm: float, *, lubrications: dict, duration: float = 0.05,
                 orders=(1, 2, 3, 4), tolerance: float = 0.03, workers: int | None = 1, scheduler=None,
                 out_dir=None) -> dict:
    """The CLI's one call for ``tribodyn sweep``: one sweep per lubrication (label -> None for dry or a model),
    its resonance peaks checked against the Campbell diagram over the same speeds, written to ``out_dir``."""
    speeds = np.asarray(speeds_rpm, dtype=float)
    diagram = campbell(gearbox, np.linspace(0.0, speeds.max() * 1.1, 45), orders)
    sweeps, checks = [], {}
    for label, lub in lubrications.items():
        sw = speed_sweep(gearbox, speeds, torque_nm, lubrication=lub, label=label, duration=duration,
                         workers=workers, scheduler=scheduler)
        sweeps.append(sw)
        checks[label] = check_peaks(resonance_peaks(sw), diagram.crossings, speeds, tolerance)
    files = write_sweep(sweeps, checks, out_dir) if out_dir is not None else {}
    return {"speeds_rpm": speeds.tolist(), "torque_nm": float(torque_nm),
            "sweeps": {sw.label: {"pairs": list(sw.pairs), "dynamic_factor": sw.dynamic_factor.tolist(),
                                  "failed": [list(f) for f in sw.failed]} for sw in sweeps},
            "checks": checks, "files": [str(p) for p in files.values()]}
