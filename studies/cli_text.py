"""The text renderers of the command line: one function per command, a result in, the lines it prints out.

Each renderer takes what the command's library call returned (a dict in SI units or a result object) and returns
the text ``tribodyn`` prints without ``--json``; the command line chooses between this text and the JSON object
(``cli.emit``). Renderers only format: they compute nothing, read no file and print nothing. Units are converted
for reading here (um, kN/m, GPa) and named beside every number.
"""

from __future__ import annotations

import errno

__all__ = [
    "campbell_text", "compare_text", "evaluate_text", "film_path_text", "fit_text", "kinematics_text", "modes_text",
    "load_sharing_text", "os_error_text", "predict_text", "response_text",
    "sample_text", "score_lines", "sensitivity_text", "simulate_text", "solve_text",
    "squeeze_text", "study_text", "table1_text", "sweep_text", "design_sample_text", "design_fit_text",
    "efficiency_map_text",
]

_KIN_UNITS = {"R": (1e3, "mm"), "u_e": (1.0, "m/s"), "srr": (1.0, "-"), "w": (1e-3, "kN/m")}
_SCORE_SCALE = {"h_c": (1e6, "um"), "friction": (1.0, "N/m")}


def _files(paths) -> list[str]:
    return [f"wrote {path}" for path in paths]


def kinematics_text(kin, pair: str, speed_rpm: float, torque_nm: float, plot=None) -> str:
    """Mesh frequency, static force, contact ratio and the range of R, u_e, srr and w along the path."""
    lines = [f"{pair} at {speed_rpm:g} rpm, {torque_nm:g} N m: mesh frequency {kin.mesh_frequency:.1f} Hz, "
             f"static mesh force {kin.static_mesh_force:.1f} N, contact ratio {kin.contact_ratio:.3f}"]
    for name, extreme in kin.extremes().items():
        scale, unit = _KIN_UNITS[name]
        lines.append(f"  {name:<4} {extreme['min'] * scale:10.4f} .. {extreme['max'] * scale:<10.4f} [{unit}]")
    if plot is not None:
        lines.append(f"plot written to {plot}")
    return "\n".join(lines)


def solve_text(result) -> str:
    """Film, pressures, friction, temperature rises and the iterations of one TEHL solve."""
    return (f"h_c = {result.h_c * 1e6:.4f} um, h_min = {result.h_min * 1e6:.4f} um, p_c = {result.p_c / 1e9:.4f} "
            f"GPa, p_max = {result.p_max / 1e9:.4f} GPa\nfriction = {result.friction:.4g} N/m, mu = {result.mu:.4f}, "
            f"max oil rise = {result.dT_oil_max:.2f} K, max surface rise = {result.dT_surface_max:.2f} K\n"
            f"converged after {result.iterations} iterations in {result.wall_time * 1e3:.0f} ms")


def sample_text(summary: dict, adaptive=None) -> str:
    """What ``sample`` wrote (and, for an adaptive design, its rounds and estimated accuracy)."""
    lines = [f"wrote {summary['path']}: {summary['n_rows']} points of {summary['pair']} ({summary['n_ok']} ok, "
             f"{summary['n_failed']} failed), content hash {summary['content_hash'][:16]}"]
    if adaptive is not None:
        est = ", ".join(f"{k} R2 {e['r2']:.6f} NRMSE {e['nrmse']:.2e}" for k, e in adaptive.estimate.items())
        lines.append(f"adaptive: {len(adaptive.history)} rounds, stopped by the {adaptive.stopped}; "
                     f"estimated accuracy {est}")
    return "\n".join(lines)


def score_lines(scores: list[dict]) -> list[str]:
    """One line per output: R2, RMSE, NRMSE and the largest error (h_c in um, friction in N/m)."""
    lines = []
    for s in scores:
        scale, unit = _SCORE_SCALE.get(s["output"], (1.0, ""))
        lines.append(f"  {s['output']:<9} R2 {s['r2']:.6f}  RMSE {s['rmse'] * scale:.4g} {unit}  NRMSE "
                     f"{s['nrmse']:.3e}  max|err| {s['max_abs_error'] * scale:.4g} {unit}")
    return lines


def fit_text(report) -> str:
    """The model id, the fit and its in-sample scores."""
    return "\n".join([f"model {report.model_id} ({report.family}, pair {report.pair or '?'}) fitted on "
                      f"{report.n_train} points in {report.fit_time:.2f} s, registered in {report.registry}",
                      "in-sample scores (use `tribodyn evaluate` on an independent test design):",
                      *score_lines(report.train_scores.as_dict()["scores"])])


def evaluate_text(report) -> str:
    """A registered model's scores on a dataset."""
    ev = report.evaluation
    return "\n".join([f"model {report.model_id} ({report.family}, pair {report.pair or '?'}) on {report.dataset}: "
                      f"{report.n_test} points, predict {1e3 * ev.predict_time:.2f} ms, "
                      f"{ev.n_outside_box} outside the training box", *score_lines(ev.as_dict()["scores"])])


def compare_text(result) -> str:
    """The notes of skipped families and one table of family x output x metrics x times."""
    cols = ["family", "output", "r2", "rmse", "nrmse", "mae", "max_abs_error", "fit_time_s", "predict_time_s"]
    notes = [f"Note: {note}" for note in result.skipped.values()]
    table = result.table[cols].to_string(index=False, float_format=lambda v: f"{v:.6g}")
    return "\n".join([*notes, table])


def table1_text(result) -> str:
    """Each pair's adaptive design (if any), best family and R2, the target and the files written."""
    lines = []
    for pair, a in result.adaptive.items():
        est = ", ".join(f"{k} {e['r2']:.6f}" for k, e in a["estimate"].items())
        test = ", ".join(f"{k} {r:.6f}" for k, r in a["test_r2"].get("gp", {}).items())
        lines.append(f"{pair}: adaptive design of {a['n_points']} points, stopped by the {a['stopped']}; "
                     f"estimated R2 {est}; test R2 of the GP {test}")
    for pair, fam in result.best.items():
        rows = result.table[(result.table["pair"] == pair) & (result.table["family"] == fam)]
        r2 = ", ".join(f"{r.output} R2 {r.r2:.6f}" for r in rows.itertuples())
        lines.append(f"{pair}: best {fam} ({r2}), model {result.best_model_ids[pair]}")
    lines.append(f"R2 >= 0.999 on both outputs of every pair: {'met' if result.meets_target else 'NOT met'}")
    lines.extend(f"{setting} setting: {sentence}" for setting, sentence in result.summary.items())
    lines.append(f"wrote {result.files['md']}, {result.files['csv'].name}, {result.files['json'].name} and "
                 f"{sum(k.startswith('parity_') for k in result.files)} parity plots in {result.wall_time:.0f} s")
    return "\n".join(lines)


def simulate_text(summary: dict) -> str:
    """Mesh forces and dynamic factors, accelerations, the out-of-box fractions and the files of a dynamic run."""
    lines = [f"mesh frequency {summary['mesh_frequency_hz']:.1f} Hz, time step {summary['time_step_s']:.3g} s, "
             f"wall time {summary['wall_time_s']:.2f} s",
             f"{'mesh':<18}{'static [N]':>12}{'mean [N]':>12}{'p-p [N]':>12}{'RMS [N]':>12}{'K_v':>8}"]
    for name, row in summary["meshes"].items():
        lines.append(f"{name:<18}{row['static_n']:>12.1f}{row['mean_n']:>12.1f}{row['peak_to_peak_n']:>12.1f}"
                     f"{row['rms_n']:>12.1f}{row['dynamic_factor']:>8.3f}")
    for body, value in summary["acceleration_peak_to_peak_m_s2"].items():
        lines.append(f"acceleration p-p at the {body} ({body} centre): {value:.2f} m/s^2")
    report = summary.get("out_of_box")
    if report:
        for name, row in report["meshes"].items():
            lines.append(f"{name}: pair-steps with w outside the trained {row['w_range_n_m'][0] / 1e3:.4g}-"
                         f"{row['w_range_n_m'][1] / 1e3:.4g} kN/m: below {row['below']:.2%}, above "
                         f"{row['above']:.2%}, entering {row['entering']:.2%}; positions outside the box in R, srr, "
                         f"u_e: {row['kinematic_fraction']:.1%}")
        models = summary["settings"].get("lubrication_model", {}).get("models", {})
        lines.append("models: " + ", ".join(f"{pair} {m.get('model_id', m['class'])} ({m.get('family', '?')})"
                                            for pair, m in models.items()))
    return "\n".join(lines + _files(summary["files"]))


def modes_text(table: dict, speed_rpm: float) -> str:
    """The natural frequencies with their mode types and multiplicities."""
    lines = [f"{table['n_dof']} modes at {speed_rpm:g} rpm (sun):"]
    lines += [f"{i:>4} {row['frequency_hz']:>12.1f} Hz  {row['type']:<14} x{row['multiplicity']}"
              for i, row in enumerate(table["modes"], start=1)]
    return "\n".join(lines)


def study_text(result: dict) -> str:
    """Whether each of the seed's findings holds, with its evidence, and the table written."""
    lines = [f"{'holds' if f['holds'] else 'does not hold'}: {f['finding']} ({f['evidence']})"
             for f in result["findings"]]
    return "\n".join([*lines, f"table: {result['files']['md']}"])


def squeeze_text(job: dict) -> str:
    """How many of the seed's findings hold with and without squeeze-film damping, and the report written."""
    lines = []
    for name, by_variant in job["study"].studies.items():
        for label, res in by_variant.items():
            held = sum(f["holds"] for f in res["findings"])
            lines.append(f"{name} [{label}]: {held} of {len(res['findings'])} of the seed's findings hold")
    return "\n".join([*lines, f"report: {job['paths']['markdown']}"])


def film_path_text(report: dict, pair: str, speed_rpm: float, torque_nm: float) -> str:
    """The smallest lambda by the oracle and by ISO/TS 6336-22 method B, and their film ratio."""
    ratio = report["h_min_over_h_iso"]
    head = (f"{pair} at {speed_rpm:g} rpm, {torque_nm:g} N m, Ra {report['Ra'][0] * 1e6:.2f} / "
            f"{report['Ra'][1] * 1e6:.2f} um: smallest lambda oracle {report['lambda_min_oracle']:.3f}, ISO "
            f"{report['lambda_min_iso']:.3f}; oracle h_min / ISO h_Y median {ratio['median']:.3f} "
            f"({ratio['min']:.3f}-{ratio['max']:.3f})")
    return "\n".join([head, *_files(report["files"])])


def campbell_text(report: dict) -> str:
    """The crossings of the mesh-order lines with the natural frequencies."""
    lines = [f"{'speed [rpm]':>12} {'order':>5} {'mode':>5} {'f [Hz]':>10}  type           excited"]
    lines += [f"{c['speed_rpm']:>12.0f} {c['order']:>5} {c['mode']:>5} {c['frequency_hz']:>10.1f}  "
              f"{c['type']:<14} {'yes' if c['excited'] else 'no'}" for c in report["crossings"]]
    return "\n".join(lines + _files(report["files"]))


def sweep_text(report: dict) -> str:
    """The resonance peaks of each sweep beside the nearest excited Campbell crossing."""
    lines = []
    for label, checks in report["checks"].items():
        lines.append(f"{label}: {len(checks)} resonance peaks")
        lines += [f"  {c['speed_rpm']:8.0f} rpm  K_v {c['dynamic_factor']:.3f} ({c['pair']})  nearest excited "
                  f"crossing {c.get('crossing_speed_rpm', float('nan')):.0f} rpm (order {c.get('order', '-')}, "
                  f"{c.get('mode_type', '-')}): {c['verdict']}" for c in checks]
    return "\n".join(lines + _files(report["files"]))


def sensitivity_text(report: dict) -> str:
    """Sobol' first-order and total indices with their confidence half-widths."""
    lines = [f"{'pair':<14}{'output':<10}{'input':<6}{'S1':>8}{'+-':>7}{'ST':>8}{'+-':>7}"]
    lines += [f"{r['pair']:<14}{r['output']:<10}{r['input']:<6}{r['S1']:>8.3f}{r['S1_conf']:>7.3f}"
              f"{r['ST']:>8.3f}{r['ST_conf']:>7.3f}" for r in report["rows"]]
    return "\n".join(lines + _files(report["files"]))


def predict_text(report: dict, pair: str) -> str:
    """A surrogate's h_c [um] and friction [kN/m] at one point, with a 95 % band where it has a std."""
    p, s = report["prediction"], report.get("std")

    def band(key: str, scale: float) -> str:
        return f" +- {1.96 * s[key] * scale:.4g} (95 %)" if s else ""

    return (f"{pair} model {report['model_id']} ({report['family']}): h_c {p['h_c'] * 1e6:.4g} um"
            f"{band('h_c', 1e6)}, friction {p['friction'] * 1e-3:.4g} kN/m{band('friction', 1e-3)}")


def load_sharing_text(report: dict) -> str:
    """K_gamma per torque: held sun, floating sun and, with --dynamic, the dynamic mean and peak."""
    lines = [f"{report['gearbox']}: errors {report['errors'] or 'none'}"]
    for row in report["rows"]:
        line = (f"{row['torque_nm']:10.1f} N m  K_gamma {row['quasi_static']['k_gamma']:.4f} (sun bearing "
                f"{report['sun_stiffness_n_per_m']:.0e} N/m), {row['floating_sun']['k_gamma']:.4f} (floating sun)")
        if "dynamic" in row:
            line += f", dynamic {row['dynamic']['k_gamma']:.4f} (peak {row['dynamic']['k_gamma_peak']:.4f})"
        lines.append(line)
    return "\n".join(lines + _files(report["files"]))


def response_text(report: dict) -> str:
    """Per curve of a frequency response: orbits, flows, the stability changes and the jump speeds."""
    lines = []
    for label, c in report["curves"].items():
        changes = ", ".join(f"{e['kind']} at {e['speed_rpm']:.0f} rpm" for e in c["stability_changes"]) or "none"
        jumps = ", ".join(f"{n:.0f}" for n in c["jump_speeds_rpm"]) or "none"
        lines.append(f"{label}: {c['orbits']} orbits, {c['flows']} flows; stability changes: {changes}; "
                     f"jumps at [rpm]: {jumps}")
    return "\n".join(lines + _files(report["files"]))


def os_error_text(exc: OSError) -> str:
    """One line for an OS error: what, which file, and the system's reason (ENOSPC, EACCES, EROFS, ...), then the
    library's notes on it (``add_note``: what was kept, how to go on)."""
    notes = "".join(f"; {note}" for note in getattr(exc, "__notes__", ()))
    if exc.errno is None and exc.args:  # raised by the library with a message of its own
        return str(exc.args[0]) + notes
    code = errno.errorcode.get(exc.errno, str(exc.errno))
    where = f" on {exc.filename!s}" if exc.filename is not None else ""
    if exc.filename2 is not None:
        where += f" -> {exc.filename2!s}"
    return f"file system error{where}: {exc.strerror or exc} ({code}){notes}"


def efficiency_map_text(report: dict) -> str:
    """The gearbox efficiency [%] per label: its range and the grid (speed rows, torque columns)."""
    lines = []
    for label, grid in report["efficiency"].items():
        m = report["maps"][label]
        lines.append(f"{label}: gearbox efficiency {100 * m['efficiency_min']:.3f} to "
                     f"{100 * m['efficiency_max']:.3f} % (tooth friction only; {m['failed']} failed runs)")
        lines.append("  " + "rpm \\ N m".rjust(10) + "".join(f"{t:>10g}" for t in report["torques_nm"]))
        lines += [f"  {n:>10g}" + "".join(f"{100 * e:>10.3f}" for e in row)
                  for n, row in zip(report["speeds_rpm"], grid, strict=True)]
    return "\n".join(lines + _files(report["files"]))


# --------------------------------------------------------------------------- the design level (docs/design.md)
def design_sample_text(report: dict) -> str:
    """``design sample``: points run, failures, the objective's range, where the dataset went."""
    lines = [f"design {report['design']!r}: {report['n_points']} points x {len(report['scenarios'])} scenarios "
             f"({', '.join(report['scenarios'])}), {report['n_ok']} ok, {report['n_failed']} failed; "
             f"{report['wall_time_s']:.1f} s wall, median {report['median_point_wall_time_s']:.2f} s per point"]
    if report.get("stopped"):
        lines.append(f"adaptive: {report['rounds']} rounds, stopped at the {report['stopped']}")
    if report.get("objective") and report.get("objective_range"):
        low, high = report["objective_range"]
        lines.append(f"objective {report['objective']['over_scenarios']}({report['objective']['response']}): "
                     f"{low:.6g} to {high:.6g}")
    lines.append(f"wrote {report['out']} (content hash {report['content_hash'][:16]})")
    return "\n".join(lines)


def design_fit_text(report: dict) -> str:
    """``design fit``: hold-out R2 / RMSE per output and family, the best family, the total Sobol' indices."""
    lines = [f"design {report['design']!r}: {report['n_train']} training, {report['n_test']} test points "
             f"(independent design); hold-out scores:"]
    for s in report["scores"]:
        lines.append(f"  {s['family']:<14} {s['output']:<48} R2 {s['r2']:8.4f}  RMSE {s['rmse']:.4g}")
    for name, best in report["best"].items():
        note = f" ({best['note']})" if best["note"] else ""
        lines.append(f"best for {name}: {best['family']} R2 {best['r2']:.4f}{note}")
    for row in report["sobol"]:
        lines.append(f"  Sobol {row['output']} / {row['input']}: S1 {row['S1']:.3f}, ST {row['ST']:.3f}")
    for spec, model_id in report["model_ids"].items():
        lines.append(f"registered {spec} as {model_id} in {report['registry']}")
    if report.get("report"):
        lines.append(f"wrote {report['report']}")
    return "\n".join(lines)


def design_optimize_text(report: dict) -> str:
    """``design optimize``: baseline against the verified optimum, the runs used, the stop reason, the files."""
    def point(p: dict) -> str:
        xs = ", ".join(f"{k} = {val:.4g}" for k, val in p["x"].items())
        cons = "".join(f", {k} = {val:.4g}" for k, val in p["constraints"].items())
        return f"{xs}: objective {p['objective']:.6g}{cons} ({'feasible' if p['feasible'] else 'infeasible'})"

    lines = [f"design {report['design']!r}: {report['sense']} {report['objective']['over_scenarios']}"
             f"({report['objective']['response']}) over {', '.join(report['scenarios'])}"]
    if report["baseline"] is not None:
        lines.append(f"baseline  {point(report['baseline'])}")
    opt = report["optimum"]
    lines.append(f"optimum   {point(opt)} [verified by a true run; surrogate predicted "
                 f"{opt['predicted_objective']:.6g} +- {opt['predicted_objective_std']:.3g}]")
    if report["improvement"] == report["improvement"]:
        lines.append(f"improvement over the baseline {100 * report['improvement']:.1f} %")
    lines.append(f"{report['n_true_points']} true design points, {report['n_dynamic_runs']} dynamic runs, "
                 f"{report['optimizer_wall_time_s']:.1f} s; stop: {report['stop_reason']}")
    lines.append(f"wrote {report['files']['report']} and {report['files']['html']}")
    return "\n".join(lines)
