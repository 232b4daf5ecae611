"""The seed's tribo-dynamic studies (section 4.2 and the trends of section 5), dry against lubricated.

Each study runs :func:`dynamics.simulate.simulate` for the dry law (constant backlash, boundary friction) and for
a lubrication model (:class:`dynamics.lubrication.TabulatedLubrication` from a surrogate or the oracle), and
reports per case the peak-to-peak and RMS mesh force, the dynamic factor and the relative change from dry to
lubricated, plus whether the seed's findings hold in this model. The cases follow the gearbox
(:mod:`studies.cases`); for the default gearbox they are the seed's:

* ``speed`` (Figs. 13-14): 100 N m at 2000 / 3000 / 4000 rpm; the lubrication effect grows with speed.
* ``torque`` (Figs. 15-16): 3000 rpm at 100 / 200 / 300 N m; the lubrication effect shrinks with torque.
* ``modification`` (Fig. 17): sun-planet mesh, tip relief against none at 100 and 400 N m; relief helps at low
  torque and less at high torque.
* ``vibration`` (Figs. 19-22): peak-to-peak accelerations at the three sensor places (input shaft bearing = sun,
  ring surface = ring, output shaft bearing = carrier) over 500-3000 rpm at 25 N m and over 25-100 N m at
  3000 rpm; accelerations grow with speed and with torque, and lubrication raises them.

A finding is stated only where the cases measure it: a trend needs at least two points of its sweep.

The library writes nothing; :func:`studies.study_report.write_study` turns a :class:`StudyResult` into markdown,
CSV, JSON and PNGs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from doe.progress import steps
from dynamics.gearbox import with_values
from dynamics.kinematics import cached_geometry, static_mesh_force
from dynamics.simulate import SENSORS, SimulationResult, simulate
from studies.cases import STUDIES, Case, StudyCases, cases_from_operating
from studies.job_pool import run_tasks

__all__ = ["StudyResult", "run_studies", "run_study", "simulate_task", "tip_relief_design"]

FIGURE_PAIRS = ("sun-planet", "planet-ring")  # the seed shows these two (planet-planet behaves as sun-planet)


@dataclass
class StudyResult:
    """Rows of a study (one per case, lubrication and mesh) with the time histories behind its plots."""

    name: str
    rows: list[dict]
    findings: list[dict]
    histories: dict = field(default_factory=dict)  #: (case label, lubrication) -> SimulationResult
    settings: dict = field(default_factory=dict)


def tip_relief_design(gearbox, torque_nm: float = 100.0):
    """A gearbox with linear tip relief on every mesh, sized for a design torque.

    Amount: the deflection of a single tooth pair under the design mesh force, F / (c' b), with the single-pair
    stiffness per width c' = 14 N/(mm um) of ISO 6336-1; length: the two-pair zone (eps - 1) p_b of the
    sun-planet mesh ("long" relief).
    """
    geometry = cached_geometry(gearbox)
    force = static_mesh_force(gearbox, torque_nm)
    amount = force / (1.4e10 * gearbox.tooth.face_width)
    mesh = geometry.meshes["sun-planet"]
    length = (mesh.contact_ratio - 1.0) * mesh.base_pitch
    relieved = with_values(
        gearbox, "mesh", tip_relief_amount=amount, tip_relief_length=length, tip_relief_shape="linear"
    )
    return relieved, {"tip_relief_amount_m": amount, "tip_relief_length_m": length}


def simulate_task(task: dict) -> SimulationResult:
    """One run of a study: :func:`dynamics.simulate.simulate` of a task's gearbox, speed, torque, duration,
    transient and lubrication (module-level, for worker processes)."""
    return simulate(task["gearbox"], task["speed_rpm"], task["torque_nm"], duration=task["duration"],
                    transient=task["transient"], lubrication=task["lubrication"])


def run_study(
    name: str,
    gearbox,
    lubrication,
    *,
    duration: float = 0.05,
    transient: float = 0.08,
    cases: list[Case] | None = None,
    study_cases: StudyCases | None = None,
    progress=None,
    workers: int | None = 1,
    scheduler: str | None = None,
    show_progress: bool = False,
) -> StudyResult:
    """Run one study, dry and lubricated.

    Parameters
    ----------
    name : str
        ``speed``, ``torque``, ``modification`` or ``vibration``.
    gearbox : dynamics.gearbox.Gearbox
    lubrication : object
        A lubrication model for :func:`simulate` (``mesh_law`` hook).
    duration : float
        Recorded steady-state window of each run [s].
    transient : float
        Start-up time discarded before recording [s]; the speed control of the load settles in about 70 ms.
    cases : list of Case, optional
        Override the study's operating points (tests use fewer).
    study_cases : StudyCases, optional
        The cases of every study (default: :func:`studies.cases.cases_from_operating` of the gearbox).
    progress : callable, optional
        Called with a short text after each run (in the order the runs finish).
    workers : int or None
        Local worker processes for the runs (:func:`doe.sweep_runner.run_tasks`; 1 = one after the other in this
        process, None = every core). Every run is the same function of its case on one BLAS thread, so the rows
        do not depend on the worker count (tested bit for bit).
    scheduler : str, optional
        Address of a Dask scheduler instead of local workers.
    show_progress : bool
        Show N of M runs with an ETA (:func:`doe.progress.steps`).
    """
    plan = _StudyPlan.of(name, gearbox, lubrication, duration, transient, cases, study_cases)
    with steps(len(plan.tasks), f"study {name}", show=show_progress, unit="run") as bar:
        def done(i):
            bar.update(1, f"{plan.labels[i][0]}, {plan.labels[i][1]}")
            if progress is not None:
                progress(f"{name}: {plan.labels[i][0]}, {plan.labels[i][1]}")

        results = run_tasks(simulate_task, plan.tasks, workers=workers, scheduler=scheduler, on_done=done)
    return plan.result(results)


@dataclass
class _StudyPlan:
    """The runs of one study (tasks for :func:`simulate_task`, each with its case and lubrication label) and how
    they become a :class:`StudyResult`."""

    name: str
    cases: list
    tasks: list
    labels: list
    settings: dict

    @classmethod
    def of(cls, name, gearbox, lubrication, duration, transient, cases, study_cases) -> _StudyPlan:
        if name not in STUDIES:
            raise ValueError(f"study must be one of {', '.join(STUDIES)}, {name!r} was given")
        study_cases = cases_from_operating(gearbox) if study_cases is None else study_cases
        cases = study_cases.of(name) if cases is None else cases
        relief_gearbox, relief = (None, {})
        if name == "modification":
            relief_gearbox, relief = tip_relief_design(gearbox, study_cases.relief_design_torque_nm)
        variants = [("dry", None), ("TEHL", lubrication)]
        if hasattr(lubrication, "variant"):  # the film's own share: the same lubricated run without the film
            variants.append(("TEHL, no film", lubrication.variant(film=False, film_stiffness=False)))
        tasks, labels = [], []
        for case in cases:
            for lub_label, lub in variants:
                tasks.append({"gearbox": relief_gearbox if case.tip_relief else gearbox, "speed_rpm": case.speed_rpm,
                              "torque_nm": case.torque_nm, "duration": duration, "transient": transient,
                              "lubrication": lub})
                labels.append((case.label, lub_label))
        settings = {"duration_s": duration, "transient_s": transient,
                    "lubrication": getattr(lubrication, "name", type(lubrication).__name__),
                    "cases_source": study_cases.source, "cases_adjusted": list(study_cases.adjusted), **relief}
        return cls(name, cases, tasks, labels, settings)

    def keys(self) -> list[tuple]:
        """What makes two runs the same run: gearbox, operating point, windows and lubrication label (the
        lubrication models of one :func:`run_studies` call are the same objects in every study)."""
        return [(t["gearbox"].content_hash(), t["speed_rpm"], t["torque_nm"], t["duration"], t["transient"], lub)
                for t, (_, lub) in zip(self.tasks, self.labels, strict=True)]

    def result(self, results: list) -> StudyResult:
        histories = dict(zip(self.labels, results, strict=True))
        rows = []
        for case in self.cases:
            rows.extend(_case_rows(case, {lub: r for (label, lub), r in histories.items() if label == case.label}))
        return StudyResult(self.name, rows, _findings(self.name, rows, self.cases), histories, dict(self.settings))


def run_studies(names, gearbox, lubrication, *, duration: float = 0.05, transient: float = 0.08,
                study_cases: StudyCases | None = None, workers: int | None = 1, scheduler: str | None = None,
                show_progress: bool = False) -> dict[str, StudyResult]:
    """Several studies (:func:`run_study` each) as one map of their runs: a run that two studies share (the
    nominal point is a case of the speed, torque, modification and vibration studies) is made once, and no
    worker waits for the end of one study before the next starts. Every run is the same function of its task,
    so each study's result is the one :func:`run_study` gives. Returns ``{name: StudyResult}`` in the order of
    ``names``."""
    study_cases = cases_from_operating(gearbox) if study_cases is None else study_cases
    plans = [_StudyPlan.of(n, gearbox, lubrication, duration, transient, None, study_cases) for n in names]
    unique, tasks, where = {}, [], []
    for plan in plans:
        for key, task in zip(plan.keys(), plan.tasks, strict=True):
            if key not in unique:
                unique[key] = len(tasks)
                tasks.append(task)
            where.append(unique[key])
    labels = [f"{plan.name}: {c}, {lub}" for plan in plans for c, lub in plan.labels]
    first = {i: labels[where.index(i)] for i in range(len(tasks))}
    with steps(len(tasks), "studies", show=show_progress, unit="run") as bar:
        results = run_tasks(simulate_task, tasks, workers=workers, scheduler=scheduler,
                            on_done=lambda i: bar.update(1, first[i]))
    out, k = {}, 0
    for plan in plans:
        out[plan.name] = plan.result([results[where[k + j]] for j in range(len(plan.tasks))])
        k += len(plan.tasks)
    return out


def _mesh_stats(result: SimulationResult, pair: str) -> dict:
    i = result.mesh_names.index(f"{pair}/1")
    f = result.mesh_force[:, i]
    return {
        "peak_to_peak_n": float(np.ptp(f)),
        "rms_n": float(np.sqrt(np.mean(f**2))),
        "mean_n": float(np.mean(f)),
        "dynamic_factor": float(np.max(np.abs(f)) / abs(result.static_mesh_force[i])),
    }


def _case_rows(case: Case, results: dict[str, SimulationResult]) -> list[dict]:
    rows = []
    for pair in FIGURE_PAIRS:
        dry, lub = _mesh_stats(results["dry"], pair), _mesh_stats(results["TEHL"], pair)
        row = {
            "case": case.label,
            "speed_rpm": case.speed_rpm,
            "torque_nm": case.torque_nm,
            "tip_relief": case.tip_relief,
            "mesh": f"{pair}/1",
        }
        for key in ("peak_to_peak_n", "rms_n", "dynamic_factor"):
            row[f"dry_{key}"] = dry[key]
            row[f"tehl_{key}"] = lub[key]
        row["change_peak_to_peak"] = (lub["peak_to_peak_n"] - dry["peak_to_peak_n"]) / dry["peak_to_peak_n"]
        if "TEHL, no film" in results:
            bare = _mesh_stats(results["TEHL, no film"], pair)
            row["tehl_no_film_peak_to_peak_n"] = bare["peak_to_peak_n"]
            row["film_effect_peak_to_peak"] = (lub["peak_to_peak_n"] - bare["peak_to_peak_n"]) / bare["peak_to_peak_n"]
        report = results["TEHL"].out_of_box or {}
        worst = report.get("worst", {})
        row["tehl_out_of_box"] = float(worst.get("out_of_box", 0.0))  # share of pair-steps outside the w box
        row["tehl_out_of_box_mesh"] = worst.get("mesh")
        row["tehl_kinematic_out_of_box"] = float(worst.get("kinematic_fraction", 0.0))
        row["tehl_entering"] = max((m["entering"] for m in report.get("meshes", {}).values()), default=0.0)
        for sensor in SENSORS:
            row[f"dry_acc_pp_{sensor}"] = float(np.ptp(results["dry"].acceleration[sensor]))
            row[f"tehl_acc_pp_{sensor}"] = float(np.ptp(results["TEHL"].acceleration[sensor]))
        rows.append(row)
    return rows


def _finding(claim: str, holds: bool, evidence: str) -> dict:
    return {"finding": claim, "holds": bool(holds), "evidence": evidence}


def _findings(name: str, rows: list[dict], cases: list[Case]) -> list[dict]:
    """Compare the study's rows with the seed's stated findings (trend checks, numbers in the evidence)."""
    if name in ("speed", "torque"):
        return _trend_findings(name, rows, cases)
    if name == "modification":
        return _relief_findings(rows, cases)
    if name == "vibration":
        return _vibration_findings(rows, cases)
    return []


def _trend_findings(name: str, rows: list[dict], cases: list[Case]) -> list[dict]:
    """Speed and torque studies: the lubrication effect grows with speed / shrinks with torque; TEHL > dry."""
    out = []
    variable = "speed" if name == "speed" else "torque"
    wanted = "grows with speed" if name == "speed" else "shrinks with torque"
    for pair in FIGURE_PAIRS:
        mesh = f"{pair}/1"
        for key, what in (("change_peak_to_peak", "dry -> TEHL"), ("film_effect_peak_to_peak", "film alone")):
            values = [r[key] for r in rows if r["mesh"] == mesh and key in r]
            if len(values) != len(cases) or len(values) < 2:
                continue
            size = np.abs(values)
            steps = np.diff(size)
            trend = len(size) > 1 and bool(np.all(steps > 0) if name == "speed" else np.all(steps < 0))
            evidence = ", ".join(f"{c.label}: {v:+.1%}" for c, v in zip(cases, values, strict=True))
            out.append(_finding(f"{pair}: the lubrication effect ({what}) on the mesh-force fluctuation {wanted}",
                                trend, f"relative change of peak-to-peak ({what}) by {variable}: {evidence}"))
        lub_larger = [r["tehl_peak_to_peak_n"] > r["dry_peak_to_peak_n"] for r in rows if r["mesh"] == mesh]
        out.append(_finding(f"{pair}: TEHL fluctuates more than dry", all(lub_larger),
                            f"{sum(lub_larger)} of {len(lub_larger)} cases"))
    return out


def _relief_findings(rows: list[dict], cases: list[Case]) -> list[dict]:
    """Modification study: tip relief reduces the fluctuation at low torque more than at high torque."""
    out = []
    for lub in ("dry", "tehl"):
        gains = {}
        for torque in sorted({c.torque_nm for c in cases}):
            at = [r for r in rows if r["mesh"] == "sun-planet/1" and r["torque_nm"] == torque]
            none, mod = [r for r in at if not r["tip_relief"]], [r for r in at if r["tip_relief"]]
            if none and mod:
                a, b = none[0][f"{lub}_peak_to_peak_n"], mod[0][f"{lub}_peak_to_peak_n"]
                gains[torque] = (a - b) / a
        torques = sorted(gains)
        if len(torques) < 2:
            continue
        holds = gains[torques[0]] > 0 and gains[torques[0]] > gains[torques[-1]]
        evidence = ", ".join(f"{t:g} N m: {gains[t]:+.1%}" for t in torques)
        out.append(_finding(f"sun-planet ({lub}): tip relief reduces the fluctuation at low torque more than at "
                            "high torque", holds, "reduction of peak-to-peak by relief: " + evidence))
    return out


def _vibration_findings(rows: list[dict], cases: list[Case]) -> list[dict]:
    """Vibration study: bearing accelerations grow with speed and torque; lubricated ones exceed dry ones."""
    out = []
    # the speed sweep runs at one torque and the torque sweep at one speed (shared point included)
    # (untagged cases: the seed's layout, speeds swept at the lowest torque and torques at the highest speed)
    sweep_torque = next((c.torque_nm for c in cases if c.sweep == "speed"), min(c.torque_nm for c in cases))
    sweep_speed = next((c.speed_rpm for c in cases if c.sweep == "torque"), max(c.speed_rpm for c in cases))
    speed_rows = [r for r in rows if r["mesh"] == "sun-planet/1" and r["torque_nm"] == sweep_torque]
    torque_rows = sorted((r for r in rows if r["mesh"] == "sun-planet/1" and r["speed_rpm"] == sweep_speed),
                         key=lambda r: r["torque_nm"])
    for lub in ("dry", "tehl"):
        for sensor, place in SENSORS.items():
            by_speed = [r[f"{lub}_acc_pp_{sensor}"] for r in speed_rows]
            by_torque = [r[f"{lub}_acc_pp_{sensor}"] for r in torque_rows]
            for values, claim in ((by_speed, f"grows with speed at {sweep_torque:g} N m"),
                                  (by_torque, f"grows with torque at {sweep_speed:g} rpm")):
                if len(values) > 1:
                    out.append(_finding(f"{place} ({lub}): acceleration {claim}",
                                        values[-1] > values[0] and _mostly_increasing(values),
                                        "peak-to-peak [m/s^2]: " + ", ".join(f"{v:.3g}" for v in values)))
    lub_more = [r["tehl_acc_pp_carrier"] > r["dry_acc_pp_carrier"] for r in rows if r["mesh"] == "sun-planet/1"]
    out.append(_finding("output shaft bearing: lubricated accelerations exceed dry ones", all(lub_more),
                        f"{sum(lub_more)} of {len(lub_more)} cases"))
    return out


def _mostly_increasing(values) -> bool:
    d = np.diff(np.asarray(values, dtype=float))
    return bool(np.mean(d > 0) >= 0.75)


# ---------------------------------------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------------------------------------
