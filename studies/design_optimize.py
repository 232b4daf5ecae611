"""Optimise a design file's objective under its constraints with true dynamic runs and GP surrogates.

:func:`optimize_design` reads a design file (:func:`doe.design_file.load_design`), evaluates the gearbox as it is
(the *baseline*: the base gearbox's values of the variables), and runs :func:`surrogates.optimize.
constrained_minimize` with :func:`doe.design_runs.evaluate_design` as the true function: an initial Latin
hypercube of true runs (or the rows of an existing design dataset of the same design), then batches chosen on the
Gaussian-process surrogates of the objective and of each constraint (constrained expected improvement and a
trust-region exploitation point), each batch verified by true runs. The reported optimum is the best feasible
*true* design point (its run is one of the rows); the surrogate's prediction there is recorded beside the verified
value, never in its place.

A constraint on a share of time with contact loss that must be 0 (``max = 0``) is flat on its feasible side; the
surrogates see it with a slack of :data:`SHARE_SLACK` (:class:`surrogates.optimize.Constraint`), the verdict on a
true run stays strict.

Outputs in ``out``: ``optimize_runs.parquet`` (every true design point, a design dataset with provenance and the
optimiser's settings), ``optimize_history.csv``, ``optimize.json``, ``optimize_history.png`` (objective per true
run and best so far), ``optimize_surface.png`` (for two variables: the final surrogate's objective over the box with
the runs, the optimum, the baseline and the constraint boundary), ``optimize.md`` and its self-contained
``optimize.html``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from doe.design_file import DesignSpace, load_design, scenario_column
from doe.design_runs import (
    design_columns,
    design_point,
    design_provenance,
    evaluate_design,
    load_design_dataset,
    write_design_dataset,
)
from dynamics.schema import FIELDS
from studies.design_study import design_lubrication
from studies.html_report import write_html_report
from surrogates.optimize import Constraint, constrained_minimize, fit_process

__all__ = ["SHARE_SLACK", "POSITIVE_QUANTITIES", "baseline_point", "optimize_design", "surrogate_constraints",
           "plot_history",
           "plot_surface"]

SHARE_SLACK = 1e-3
"""Slack the surrogates give a ``contact_loss_share`` bound (0.1 % of the time) [-]."""
POSITIVE_QUANTITIES = ("rms_n", "peak_to_peak_n", "dynamic_factor", "power_loss_w")
"""Response quantities that are positive by definition: a minimised one is modelled on a log scale."""
_DEFAULTS = {f.key: f.default for f in FIELDS}


def baseline_point(space: DesignSpace) -> np.ndarray:
    """The design point of the gearbox as it is: the base gearbox's value of each variable (its file's value,
    else the schema's default; the nominal speed or torque for an operating variable)."""
    x = []
    for var in space.variables:
        if var.key == "operating.speed_rpm":
            x.append(float(space.gearbox.operating.speed_rpm))
        elif var.key == "operating.torque_nm":
            x.append(float(space.gearbox.operating.torque_nm))
        else:
            table = space.gearbox.raw.get(var.table, {}) if var.table else space.gearbox.raw
            value = table.get(var.name, _DEFAULTS.get(var.key))
            if not isinstance(value, (int, float)):
                raise ValueError(f"{var.key}: the base gearbox has no numeric value ({value!r}) for a baseline")
            x.append(float(value))
    return np.array(x)


def surrogate_constraints(space: DesignSpace) -> tuple[Constraint, ...]:
    """The design's constraints for the optimiser (names: the design frame's constraint columns)."""
    out = []
    for c in space.constraints:
        slack = SHARE_SLACK if c.response.endswith(".contact_loss_share") else 0.0
        out.append(Constraint(c.name, lower=c.low, upper=c.high, slack=slack))
    return tuple(out)


class _TrueRuns:
    """The true function of the optimiser: design points -> (objective in the minimised sense, constraints)."""

    def __init__(self, space: DesignSpace, law, workers, scheduler, sign: float, first_index: int = 0):
        self.space, self.law, self.workers, self.scheduler, self.sign = space, law, workers, scheduler, sign
        self.frames: list[pd.DataFrame] = []  # the given rows (a dataset), then each batch's
        self.next_index = first_index

    def __call__(self, X):
        frame = evaluate_design(self.space, X, lubrication=self.law, workers=self.workers, scheduler=self.scheduler,
                                first_index=self.next_index)
        self.next_index += len(frame)
        self.frames.append(frame)
        return self.outputs(frame)

    def outputs(self, frame: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f, G, P): the objective, the constraints and the objective's response in each scenario (its parts)."""
        f = self.sign * frame["objective"].to_numpy(dtype=float)
        G = np.column_stack([frame[c.name].to_numpy(dtype=float) for c in self.space.constraints]) \
            if self.space.constraints else np.zeros((len(frame), 0))
        P = self.sign * np.column_stack([frame[scenario_column(self.space.objective.response, s)].to_numpy(
            dtype=float) for s in self.space.scenarios])
        return f, G, P


def _initial_rows(space: DesignSpace, data, runs: _TrueRuns):
    """(X, f, G) of an existing design dataset of this design (refused if it is another design's)."""
    if data is None:
        return None
    frame, meta = load_design_dataset(data)
    if meta.get("design_hash") != space.content_hash():
        raise ValueError(f"data {str(data)!r} was made for another design (design hash "
                         f"{str(meta.get('design_hash'))[:12]}, this design {space.content_hash()[:12]})")
    frame = frame[frame["status"] == "ok"]
    if len(frame) < 2:
        raise ValueError(f"data {str(data)!r} holds {len(frame)} finished design points; at least 2 are needed")
    runs.next_index = int(frame["index"].max()) + 1
    runs.frames.append(frame.reset_index(drop=True))
    return (frame[list(space.names)].to_numpy(dtype=float), *runs.outputs(frame))


def _point_summary(space: DesignSpace, row, sense_sign: float) -> dict:
    """Variables, objective, constraints (with verdict) and the objective's response per scenario of one row."""
    out = {"x": {k: float(row[k]) for k in space.names}, "objective": float(row["objective"]),
           "constraints": {c.name: float(row[c.name]) for c in space.constraints},
           "feasible": bool(all(c.margin(float(row[c.name])) >= 0 for c in space.constraints)),
           "status": str(row["status"])}
    if space.objective is not None:
        out["per_scenario"] = {s.label: float(row[scenario_column(space.objective.response, s)])
                               for s in space.scenarios}
    return out


def optimize_design(design, out, *, budget: int = 45, n_initial: int = 10, batch_size: int = 3, seed: int = 0,
                    data=None, workers: int | None = 1, scheduler: str | None = None, ei_tol: float = 1e-3,
                    patience: int = 2, allow_foreign: bool = False, baseline: bool = True) -> dict:
    """Minimise (or maximise) a design file's objective under its constraints; verified by true runs.

    Parameters
    ----------
    design : path or DesignSpace
        The design file (it must state an ``[objective]``).
    out : path
        Folder of the outputs (module docstring).
    budget : int
        Most true design points of the search, the initial design and the verification included (each design
        point is one dynamic run per scenario); rows of ``data`` do not count.
    n_initial : int
        Points of the initial Latin hypercube (rows of ``data`` count towards it).
    batch_size : int
        Design points per iteration (run together, on ``workers``).
    seed : int
        Seed of the Latin hypercube, the candidates and the GP restarts.
    data : path, optional
        A design dataset of this design (``design sample``) whose rows start the search.
    workers, scheduler :
        Local worker processes or a Dask scheduler (:func:`doe.design_runs.evaluate_design`).
    ei_tol, patience :
        Stopping rule of :func:`surrogates.optimize.constrained_minimize`.
    allow_foreign : bool
        With ``tehl``: film surrogates trained for another gearbox (recorded).
    baseline : bool
        Also run the gearbox as it is (one design point, not counted in ``budget``).

    Returns
    -------
    dict
        The report (also ``optimize.json``): ``baseline`` and ``optimum`` (variables, verified objective and
        constraints, per-scenario objective response), ``improvement`` [-], ``n_true_points``,
        ``n_dynamic_runs``, ``stop_reason``, the optimiser's settings, wall times and the output files.
    """
    space = design if isinstance(design, DesignSpace) else load_design(design)
    if space.objective is None:
        raise ValueError(f"design {space.source}: no [objective] to optimise")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    law = design_lubrication(space, allow_foreign=allow_foreign)
    sign = 1.0 if space.objective.sense == "minimize" else -1.0
    runs = _TrueRuns(space, law, workers, scheduler, sign)
    initial = _initial_rows(space, data, runs)
    t1 = time.perf_counter()
    base = _baseline_run(space, law, runs) if baseline else None
    base_wall = time.perf_counter() - t1
    if base is not None and base["used"]:
        x0 = np.array([[base["row"][k] for k in space.names]], dtype=float)
        initial = _joined(initial, (x0, *runs.outputs(runs.frames[-1])))
    t0 = time.perf_counter()
    res = constrained_minimize(runs, space.bounds, surrogate_constraints(space), names=space.names,
                               n_initial=n_initial, initial=initial, batch_size=batch_size,
                               max_evaluations=budget - (1 if baseline else 0), ei_tol=ei_tol, patience=patience,
                               log_objective=_log_objective(space), n_parts=len(space.scenarios),
                               combine=_combine(space), seed=seed)
    wall = time.perf_counter() - t0
    frame = pd.concat(runs.frames, ignore_index=True)
    return _write_outputs(space, res, frame, None if base is None else base["row"], out, law, sign,
                          {"optimizer_wall_time_s": wall, "baseline_wall_time_s": base_wall,
                           "baseline_in_search": bool(base is not None and base["used"]), "data": data,
                           "budget": budget})


def _log_objective(space: DesignSpace) -> bool:
    """Whether the objective's GPs model its logarithm: a minimised response that is positive by definition
    (:data:`POSITIVE_QUANTITIES`), whose values span the no-relief plateau down to a narrow optimum."""
    return space.objective.sense == "minimize" and space.objective.response.rpartition(".")[2] in POSITIVE_QUANTITIES


def _combine(space: DesignSpace) -> str:
    """How the minimised objective combines its per-scenario parts (a maximised worst case is a minimised
    best of the negated parts)."""
    how = space.objective.over_scenarios
    if space.objective.sense == "minimize" or how == "mean":
        return how
    return {"max": "min", "min": "max"}[how]


def _baseline_run(space: DesignSpace, law, runs: _TrueRuns) -> dict:
    """The gearbox as it is, one true design point; it joins the search's rows when it lies in the box."""
    x = baseline_point(space)
    row = design_point({"index": runs.next_index, "x": x.tolist(), "space": space, "lubrication": law})
    runs.next_index += 1
    lo, hi = space.bounds
    used = bool(np.all((x >= lo) & (x <= hi)) and row["status"] == "ok")
    if used:
        frame = pd.DataFrame.from_records([row], columns=design_columns(space))
        runs.frames.append(frame)
    return {"row": row, "used": used}


def _joined(a, b):
    """Two (X, f[, G]) tuples of given rows as one (either may be None)."""
    if a is None:
        return b
    return tuple(np.concatenate([p, q]) for p, q in zip(a, b, strict=True))


def _improvement(base: dict | None, opt: dict, sign: float) -> float:
    """Relative gain of the optimum over the baseline in the objective's sense [-] (NaN without a baseline)."""
    if base is None or not math.isfinite(base["objective"]) or base["objective"] == 0:
        return math.nan
    return sign * (base["objective"] - opt["objective"]) / abs(base["objective"])


def _write_outputs(space: DesignSpace, res, frame: pd.DataFrame, base_row, out: Path, law, sign: float,
                   timing: dict) -> dict:
    history = res.history.copy()
    if timing.get("baseline_in_search"):  # the last given row is the baseline
        history.loc[np.flatnonzero(history["kind"] == "given")[-1], "kind"] = "baseline"
    history["objective"] = sign * history["f"]
    history["best_objective_so_far"] = sign * history["best_so_far"]
    history["predicted_objective"] = sign * history["predicted_f"]
    history.to_csv(out / "optimize_history.csv", index=False)
    meta = {**design_provenance(space, law), "kind": "optimizer", "optimizer": res.settings,
            "stop_reason": res.stop_reason}
    digest = write_design_dataset(out / "optimize_runs.parquet", frame, meta)
    optimum = _optimum_row(space, frame, res)
    opt = {**_point_summary(space, optimum, sign), "index": int(optimum["index"]),
           "predicted_objective": sign * res.predicted_f, "predicted_objective_std": res.predicted_f_std}
    base = None if base_row is None else _point_summary(space, base_row, sign)
    report = {"design": space.name, "design_source": space.source, "design_hash": space.content_hash(),
              "sense": space.objective.sense, "objective": space.objective.to_dict(),
              "constraints": [c.to_dict() for c in space.constraints],
              "scenarios": [s.label for s in space.scenarios], "baseline": base, "optimum": opt,
              "improvement": _improvement(base, opt, sign), "n_true_points": res.n_evaluations,
              "n_dynamic_runs": (res.n_evaluations + (base is not None)) * len(space.scenarios),
              "n_given_points": int((history["kind"] == "given").sum()), "stop_reason": res.stop_reason,
              "settings": res.settings, "runs_content_hash": digest, **timing,
              "files": {k: str(out / v) for k, v in (("runs", "optimize_runs.parquet"),
                                                      ("history", "optimize_history.csv"),
                                                      ("history_plot", "optimize_history.png"),
                                                      ("report", "optimize.md"), ("html", "optimize.html"))}}
    plot_history(history, out / "optimize_history.png", space.objective.response)
    if space.d == 2:
        plot_surface(space, history, out / "optimize_surface.png", base, res.settings.get("constraints", []))
        report["files"]["surface_plot"] = str(out / "optimize_surface.png")
    (out / "optimize.json").write_text(json.dumps(report, indent=2, default=str))
    (out / "optimize.md").write_text(optimize_markdown(report, history, space))
    write_html_report(out / "optimize.md")
    return report


def _optimum_row(space: DesignSpace, frame: pd.DataFrame, res):
    """The design frame's row of the verified optimum (matched by its variables: the same true run)."""
    X = frame[list(space.names)].to_numpy(dtype=float)
    i = int(np.argmin(np.linalg.norm(space.to_unit(X) - space.to_unit(res.x[None, :]), axis=1)))
    if not np.allclose(X[i], res.x, rtol=1e-12, atol=0.0):
        raise RuntimeError("the optimiser's optimum is not one of the true runs: cannot report a verified value")
    return frame.iloc[i]


def plot_history(history: pd.DataFrame, path: Path, response: str) -> None:
    """Objective of every true run (by kind; infeasible ones hollow) and the best feasible so far."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    marks = {"given": "s", "baseline": "P", "initial": "o", "exploit": "^", "basin": "v", "explore": "D",
             "space-filling": "x", "verify": "*"}
    for kind, group in history.groupby("kind", sort=False):
        feas = group["feasible"].to_numpy(dtype=bool)
        ax.plot(group["evaluation"][feas], group["objective"][feas], marks.get(kind, "."), ls="", label=kind)
        if (~feas).any():
            ax.plot(group["evaluation"][~feas], group["objective"][~feas], marks.get(kind, "."), ls="", mfc="none",
                    color="grey", label=f"{kind} (infeasible)")
    ax.step(history["evaluation"], history["best_objective_so_far"], "k-", where="post", label="best feasible so far")
    ax.set_xlabel("true design point (each: one dynamic run per scenario)")
    ax.set_ylabel(f"objective: {response}")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_surface(space: DesignSpace, history: pd.DataFrame, path: Path, base: dict | None, constraints,
                 n: int = 60) -> None:
    """The objective's GP mean over the two variables (fitted on every finite true run), with the runs, the
    optimum, the baseline and the surrogates' constraint boundaries (mean at the bound)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = ~history["failed"].to_numpy(dtype=bool)
    X = history[list(space.names)].to_numpy(dtype=float)[ok]
    U = space.to_unit(X)
    g = np.linspace(0.0, 1.0, n)
    G = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    P = space.from_unit(G)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    mean = fit_process(U, history["objective"].to_numpy(dtype=float)[ok]).predict(G).reshape(n, n)
    cs = ax.contourf(P[:, 0].reshape(n, n), P[:, 1].reshape(n, n), mean, levels=30, cmap="viridis")
    fig.colorbar(cs, label=f"surrogate mean: {space.objective.response} ({space.objective.over_scenarios})")
    for c in constraints:
        vals = fit_process(U, history[c["name"]].to_numpy(dtype=float)[ok]).predict(G).reshape(n, n)
        for bound in (c["lower"], c["upper"]):
            if bound is not None and vals.min() < bound + c.get("slack", 0.0) < vals.max():
                ax.contour(P[:, 0].reshape(n, n), P[:, 1].reshape(n, n), vals, levels=[bound + c.get("slack", 0.0)],
                           colors="r", linestyles="--")
    feas = history["feasible"].to_numpy(dtype=bool)[ok]
    ax.plot(X[feas, 0], X[feas, 1], "w.", ms=6, label="true runs")
    ax.plot(X[~feas, 0], X[~feas, 1], "rx", ms=6, label="true runs, infeasible")
    best = history.loc[history["f"].where(history["feasible"]).idxmin()] if history["feasible"].any() else None
    if best is not None:
        ax.plot(best[space.names[0]], best[space.names[1]], "r*", ms=15, label="verified optimum")
    if base is not None:
        ax.plot(base["x"][space.names[0]], base["x"][space.names[1]], "ks", mfc="none", ms=9, label="baseline")
    ax.set_xlabel(f"{space.names[0]} [{space.variables[0].unit}]")
    ax.set_ylabel(f"{space.names[1]} [{space.variables[1].unit}]")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(v) -> str:
    return f"{v:.5g}" if isinstance(v, (float, int, np.floating)) and not isinstance(v, bool) else str(v)


def optimize_markdown(report: dict, history: pd.DataFrame, space: DesignSpace) -> str:
    """The Markdown report of an optimisation: baseline against the verified optimum, the history table, plots."""
    names = list(space.names)
    cons = [c.name for c in space.constraints]
    lines = [f"# Design optimisation: {report['design']}", "",
             f"Objective: {report['sense']} {report['objective']['over_scenarios']}"
             f"({report['objective']['response']}) over the scenarios {', '.join(report['scenarios'])}; "
             f"constraints: {', '.join(_constraint_text(c) for c in report['constraints']) or 'none'}. "
             f"{report['n_true_points']} true design points ({report['n_dynamic_runs']} dynamic runs) in "
             f"{report['optimizer_wall_time_s']:.0f} s; stop: {report['stop_reason']}.", "",
             "The optimum is the best feasible true run; the surrogate's prediction at that point when it was chosen "
             "is shown beside it (NaN for a point of the initial design).", "",
             "| | " + " | ".join(names + ["objective"] + cons + ["feasible"]) + " |",
             "|---" * (len(names) + len(cons) + 3) + "|"]
    for label, point in (("baseline (the gearbox as it is)", report["baseline"]), ("verified optimum",
                                                                                  report["optimum"])):
        if point is not None:
            lines.append(f"| {label} | " + " | ".join(
                [_fmt(point["x"][k]) for k in names] + [_fmt(point["objective"])]
                + [_fmt(point["constraints"][c]) for c in cons] + [str(point["feasible"])]) + " |")
    opt = report["optimum"]
    lines += ["", f"Surrogate prediction at the optimum: {_fmt(opt['predicted_objective'])} +- "
                  f"{_fmt(opt['predicted_objective_std'])}; verified: {_fmt(opt['objective'])}. Improvement over the "
                  f"baseline: {100 * report['improvement']:.1f} %.", ""]
    if "per_scenario" in opt:
        lines += ["Objective response per scenario (optimum / baseline): " + ", ".join(
            f"{k}: {_fmt(v)}" + (f" / {_fmt(report['baseline']['per_scenario'][k])}" if report["baseline"] else "")
            for k, v in opt["per_scenario"].items()), ""]
    lines += ["![optimisation history](optimize_history.png)", ""]
    if space.d == 2:
        lines += ["![response surface](optimize_surface.png)", ""]
    cols = ["evaluation", "kind", *names, "objective", *cons, "feasible", "best_objective_so_far",
            "predicted_objective", "predicted_f_std"]
    lines += ["## History", "", "| " + " | ".join(cols) + " |", "|---" * len(cols) + "|"]
    for _, row in history.iterrows():
        lines.append("| " + " | ".join(_fmt(row[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def _constraint_text(c: dict) -> str:
    parts = [f"{c['over_scenarios']}({c['response']})"]
    return (f"{c['min']} <= " if c["min"] is not None else "") + parts[0] + \
        (f" <= {c['max']}" if c["max"] is not None else "")
