"""The gearbox's efficiency over its speed and torque ranges, dry and lubricated: a grid of dynamic runs.

Every grid point is a run of :func:`dynamics.simulate.simulate` at a sun speed and torque of the gearbox's
``[operating]`` ranges (``speed_range_rpm``, ``torque_range_nm``), on the DOE's task runner
(:func:`doe.sweep_runner.run_tasks`: serial, local processes or Dask), whose responses
(:func:`dynamics.responses.system_responses`) give the gearbox efficiency 1 - P_V / (T_sun w_sun) and the mesh
losses P_V (tooth friction: friction force times sliding speed, averaged over whole mesh cycles). Each run records
a whole number of mesh periods after a start-up of a whole number of them (the speed control's integral state
starts at the quasi-static friction loss, so a few tens of periods settle it: on the default gearbox, 20 + 10
periods give the efficiency of 100 + 40 periods within 5e-5, dry at 500 and 4000 rpm and lubricated with a main
job's surrogates at 500, 2000 and 4000 rpm).

The loss is the tooth friction only: no churning, windage, bearing or seal losses (docs/power_loss.md). With the
dry law's constant boundary coefficient the efficiency hardly changes over the map (Ohlendorf's P_V = mu H_V P is
proportional to the power); the lubricated map follows the film surrogates' traction.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from doe.progress import steps
from dynamics.gearbox import load_gearbox
from dynamics.geometry import cached_geometry
from dynamics.integrate import InstabilityError
from dynamics.simulate import simulate
from studies.job_pool import run_tasks

__all__ = ["EfficiencyMap", "operating_grid", "efficiency_point", "efficiency_map", "plot_efficiency_map",
           "write_efficiency_map", "efficiency_map_markdown", "efficiency_map_report", "efficiency_map_section",
           "EFFICIENCY_MAP_HEADING", "EXAMPLE_GEARBOX", "shipped_counterpart"]

EFFICIENCY_MAP_HEADING = "Efficiency map"
EXAMPLE_GEARBOX = Path(__file__).resolve().parents[1] / "examples" / "simple_planetary.toml"
"""The second shipped gearbox (beside the embedded default)."""


def shipped_counterpart(gearbox):
    """The other shipped gearbox when ``gearbox`` is one of the two (the embedded default and
    :data:`EXAMPLE_GEARBOX`, by content hash), else None."""
    shipped = [load_gearbox(), load_gearbox(EXAMPLE_GEARBOX)] if EXAMPLE_GEARBOX.is_file() else [load_gearbox()]
    hashes = [g.content_hash() for g in shipped]
    if len(shipped) < 2 or gearbox.content_hash() not in hashes:
        return None
    return shipped[1 - hashes.index(gearbox.content_hash())]


@dataclass(frozen=True)
class EfficiencyMap:
    """The runs of an efficiency map: one row per (label, speed, torque) in ``frame`` (SI units, efficiency [-])."""

    gearbox: str
    gearbox_hash: str
    speeds_rpm: np.ndarray  #: (n_speed,) [rpm]
    torques_nm: np.ndarray  #: (n_torque,) [N m]
    #: label, speed_rpm, torque_nm, efficiency, power_loss_w, input_power_w, the pair types' losses and efficiencies,
    #: min_lambda, out_of_box (largest share of a mesh's pair-steps outside the surrogates' w box), failed
    frame: pd.DataFrame
    settings: dict = field(default_factory=dict)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(self.frame["label"]))

    def grid(self, label: str, column: str = "efficiency") -> np.ndarray:
        """A column as a (n_speed, n_torque) array for one label (NaN where a run failed)."""
        rows = self.frame[self.frame["label"] == label]
        if column not in rows:  # every run of the map failed
            return np.full((self.speeds_rpm.size, self.torques_nm.size), np.nan)
        table = rows.pivot(index="speed_rpm", columns="torque_nm", values=column)
        return table.reindex(index=self.speeds_rpm, columns=self.torques_nm).to_numpy(dtype=float)


def operating_grid(gearbox, n_speed: int = 4, n_torque: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Evenly spaced sun speeds [rpm] and torques [N m] over the gearbox's ``[operating]`` ranges, ends included."""
    for name, n in (("n_speed", n_speed), ("n_torque", n_torque)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 2:
            raise ValueError(f"{name} must be a whole number >= 2, {n!r} was given")
    op = gearbox.operating
    return np.linspace(*op.speed_range_rpm, n_speed), np.linspace(*op.torque_range_nm, n_torque)


def efficiency_point(task: dict) -> dict:
    """One run of the map (module-level, for worker processes): its efficiency and losses, or why it failed."""
    gb, speed, torque = task["gearbox"], float(task["speed_rpm"]), float(task["torque_nm"])
    f_mesh = cached_geometry(gb).mesh_frequency(speed)
    row = {"label": task["label"], "speed_rpm": speed, "torque_nm": torque}
    try:
        res = simulate(gb, speed, torque, duration=task["cycles"] / f_mesh, transient=task["transient_cycles"] / f_mesh,
                       lubrication=task["lubrication"])
    except (InstabilityError, ValueError) as exc:
        return {**row, "failed": f"{type(exc).__name__}: {exc}"}
    r = res.responses
    pairs = dict.fromkeys(name.split("/")[0] for name in res.mesh_names)
    return {**row, "efficiency": r["gearbox.efficiency"], "power_loss_w": r["gearbox.power_loss_w"],
            "input_power_w": res.tribology["input_power_w"], "min_lambda": r["gearbox.min_lambda"],
            **{f"{p}.power_loss_w": r[f"{p}.power_loss_w"] for p in pairs},
            **{f"{p}.efficiency": r[f"{p}.efficiency"] for p in pairs}, **_out_of_box(res.out_of_box),
            "wall_time_s": res.wall_time, "failed": ""}


def _out_of_box(report: dict | None) -> dict:
    """A lubricated run's largest share of a mesh's pair-steps whose load lay outside the surrogates' w box, and the
    share of positions with R, srr or u_e outside it (0 for a dry run)."""
    worst = (report or {}).get("worst", {})
    return {"out_of_box": float(worst.get("out_of_box", 0.0)),
            "kinematic_out_of_box": float(worst.get("kinematic_fraction", 0.0))}


def efficiency_map(gearbox, lubrications: dict, *, n_speed: int = 4, n_torque: int = 4, cycles: int = 10,
                   transient_cycles: int = 20, workers: int | None = 1, scheduler: str | None = None,
                   show_progress: bool = False) -> EfficiencyMap:
    """Run the map: every label of ``lubrications`` (label -> None for dry, or a lubrication model) at every
    point of :func:`operating_grid`.

    Parameters
    ----------
    gearbox : Gearbox
    lubrications : dict
        Label -> contact law of :func:`dynamics.simulate.simulate` (``None``: dry).
    n_speed, n_torque : int
        Grid points over the speed and torque ranges (>= 2 each).
    cycles, transient_cycles : int
        Mesh periods recorded, and discarded before, at each point (>= 1).
    workers, scheduler :
        Local worker processes (1: serial, None: every core) or a Dask scheduler (:func:`doe.sweep_runner.run_tasks`).
    """
    if not lubrications:
        raise ValueError("lubrications must name at least one contact law (e.g. {'dry': None})")
    for name, n in (("cycles", cycles), ("transient_cycles", transient_cycles)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"{name} must be a whole number >= 1, {n!r} was given")
    speeds, torques = operating_grid(gearbox, n_speed, n_torque)
    tasks = [{"gearbox": gearbox, "label": label, "lubrication": lub, "speed_rpm": float(n), "torque_nm": float(t),
              "cycles": cycles, "transient_cycles": transient_cycles}
             for label, lub in lubrications.items() for n in speeds for t in torques]
    with steps(len(tasks), "efficiency map", show=show_progress, unit="run") as bar:
        rows = run_tasks(efficiency_point, tasks, workers=workers, scheduler=scheduler,
                         on_done=lambda i: bar.update(1, f"{tasks[i]['label']} {tasks[i]['speed_rpm']:g} rpm"))
    models = {label: getattr(lub, "name", type(lub).__name__) for label, lub in lubrications.items() if lub is not None}
    settings = {"n_speed": n_speed, "n_torque": n_torque, "cycles": cycles, "transient_cycles": transient_cycles,
                "lubrications": {label: models.get(label, "dry") for label in lubrications}}
    return EfficiencyMap(gearbox.name, gearbox.content_hash(), speeds, torques, pd.DataFrame(rows), settings)


def plot_efficiency_map(emap: EfficiencyMap, path) -> Path:
    """Contours of the gearbox efficiency [%] over sun speed and torque, one panel per label; PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = emap.labels
    fig, axes = plt.subplots(1, len(labels), figsize=(5.2 * len(labels), 4.2), squeeze=False)
    for ax, label in zip(axes[0], labels, strict=True):
        eta = 100.0 * emap.grid(label)
        finite = eta[np.isfinite(eta)]
        if finite.size == 0:
            ax.set_title(f"{label}: every run failed")
            continue
        lo, hi = float(finite.min()), float(finite.max())
        levels = np.linspace(lo, hi if hi > lo + 1e-6 else lo + 1e-3, 12)
        cs = ax.contourf(emap.speeds_rpm, emap.torques_nm, eta.T, levels=levels, cmap="viridis")
        ax.contour(emap.speeds_rpm, emap.torques_nm, eta.T, levels=levels, colors="k", linewidths=0.4)
        S, T = np.meshgrid(emap.speeds_rpm, emap.torques_nm)
        ax.plot(S.ravel(), T.ravel(), "w.", ms=3)
        fig.colorbar(cs, ax=ax, label="gearbox efficiency [%]", format="%.3f")
        ax.set(xlabel="sun speed [rpm]", ylabel="sun torque [N m]", title=f"{label}: {lo:.3f} to {hi:.3f} %")
    fig.suptitle(f"{emap.gearbox}: tooth-friction efficiency (no churning, bearing or windage losses)", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def efficiency_map_markdown(emap: EfficiencyMap) -> str:
    """A Markdown page: the range per label and the table of efficiencies [%] (speed rows, torque columns)."""
    lines = [f"# Efficiency map: {emap.gearbox}", "",
             "Gearbox efficiency 1 - P_V / (T_sun w_sun) of dynamic runs over the `[operating]` ranges; P_V is the "
             "tooth friction (friction force times sliding speed, averaged over whole mesh cycles); churning, "
             "windage, bearing and seal losses are not included (docs/power_loss.md). Settings: "
             f"`{json.dumps(emap.settings)}`.", ""]
    for label in emap.labels:
        eta = 100.0 * emap.grid(label)
        loss = emap.grid(label, "power_loss_w")
        box = np.nanmax(emap.grid(label, "out_of_box"))
        lines += [f"## {label}", "", f"Efficiency {np.nanmin(eta):.3f} to {np.nanmax(eta):.3f} %; tooth-friction "
                  f"loss {np.nanmin(loss):.1f} to {np.nanmax(loss):.1f} W; at most {box:.1%} of a mesh's pair-steps "
                  "outside the surrogates' load box.", "",
                  "| speed [rpm] \\ torque [N m] | " + " | ".join(f"{t:g}" for t in emap.torques_nm) + " |",
                  "|---|" + "---|" * emap.torques_nm.size]
        lines += [f"| {n:g} | " + " | ".join("failed" if math.isnan(e) else f"{e:.3f}" for e in row) + " |"
                  for n, row in zip(emap.speeds_rpm, eta, strict=True)]
        failed = emap.frame[(emap.frame["label"] == label) & (emap.frame["failed"].fillna("") != "")]
        lines += [""] + [f"- failed at {r.speed_rpm:g} rpm, {r.torque_nm:g} N m: {r.failed}"
                         for r in failed.itertuples()]
    return "\n".join(lines) + "\n"


def write_efficiency_map(emap: EfficiencyMap, out_dir) -> dict[str, Path]:
    """``efficiency_map.csv`` (every run), ``efficiency_map.png`` and ``efficiency_map.md`` in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    emap.frame.to_csv(out / "efficiency_map.csv", index=False)
    (out / "efficiency_map.md").write_text(efficiency_map_markdown(emap))
    return {"csv": out / "efficiency_map.csv", "png": plot_efficiency_map(emap, out / "efficiency_map.png"),
            "md": out / "efficiency_map.md"}


def _summary(emap: EfficiencyMap) -> dict:
    """Per label the efficiency range [-] and the failed runs."""
    out = {}
    for label in emap.labels:
        eta = emap.grid(label)
        out[label] = {"efficiency_min": float(np.nanmin(eta)), "efficiency_max": float(np.nanmax(eta)),
                      "power_loss_w_max": float(np.nanmax(emap.grid(label, "power_loss_w"))),
                      "out_of_box_max": float(np.nanmax(emap.grid(label, "out_of_box"))),
                      "failed": int(np.isnan(eta).sum())}
    return out


def efficiency_map_report(gearbox, lubrications: dict, *, n_speed: int = 4, n_torque: int = 4, cycles: int = 10,
                          transient_cycles: int = 20, workers: int | None = 1, scheduler: str | None = None,
                          out_dir=None, show_progress: bool = False) -> dict:
    """The CLI's and the main job's one call: :func:`efficiency_map`, written to ``out_dir`` when given."""
    emap = efficiency_map(gearbox, lubrications, n_speed=n_speed, n_torque=n_torque, cycles=cycles,
                          transient_cycles=transient_cycles, workers=workers, scheduler=scheduler,
                          show_progress=show_progress)
    files = write_efficiency_map(emap, out_dir) if out_dir is not None else {}
    return {"gearbox": emap.gearbox, "gearbox_hash": emap.gearbox_hash, "speeds_rpm": emap.speeds_rpm.tolist(),
            "torques_nm": emap.torques_nm.tolist(), "settings": emap.settings, "maps": _summary(emap),
            "efficiency": {label: emap.grid(label).tolist() for label in emap.labels},
            "files": [str(p) for p in files.values()]}


def _range_lines(maps: dict) -> list[str]:
    def box(m):
        share = m.get("out_of_box_max", 0.0)
        return f"; at most {share:.1%} of a mesh's pair-steps outside the surrogates' load box" if share > 0 else ""

    return [f"- {label}: gearbox efficiency {100 * m['efficiency_min']:.3f} to {100 * m['efficiency_max']:.3f} % "
            f"over the operating ranges ({m['failed']} failed runs); tooth friction only{box(m)}"
            for label, m in maps.items()]


def efficiency_map_section(out: Path, stage: dict | None) -> list[str]:
    """The main job report's section: the range per label, the table page and the plot, and the other shipped
    gearbox's dry map where the stage made one (empty without the stage)."""
    folder = Path(out) / "efficiency_map"
    if not stage or not (folder / "efficiency_map.md").exists():
        return []
    lines = ["", f"## {EFFICIENCY_MAP_HEADING}", "", *_range_lines(stage.get("maps", {})),
             "- [table](efficiency_map/efficiency_map.md), [csv](efficiency_map/efficiency_map.csv)",
             "- ![efficiency map](efficiency_map/efficiency_map.png)"]
    other = stage.get("other")
    if other and (folder / "other" / "efficiency_map.md").exists():
        lines += ["", f"The other shipped gearbox, {other['gearbox']} (dry; its surrogates are not this job's):", "",
                  *_range_lines(other["maps"]), "- [table](efficiency_map/other/efficiency_map.md)",
                  "- ![efficiency map of the other shipped gearbox](efficiency_map/other/efficiency_map.png)"]
    return lines
