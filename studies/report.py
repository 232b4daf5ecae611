"""``report.md`` of the main job: one page linking every table and plot of the stage folders."""

from __future__ import annotations

from pathlib import Path

from studies.efficiency_map import EFFICIENCY_MAP_HEADING, efficiency_map_section
from studies.html_report import heading_slug
from studies.table1 import PAPER_TABLE1

__all__ = ["STAGES", "main_job_report"]

STAGES = ("gearbox", "table1", "lubrication_map", "modes", "coupling_check", "studies", "views", "load_sharing",
          "efficiency_map")
"""The main job's stages in the order they run."""


def _rel(path, base: Path) -> str:
    return str(Path(path).resolve().relative_to(base.resolve()))


def _stage_table(stages: dict) -> list[str]:
    lines = ["| stage | status | wall time [s] |", "|---|---|---|"]
    for name in STAGES:
        s = stages.get(name)
        if s is not None:
            lines.append(f"| {name} | {'reused' if s['reused'] else 'ran'} | {s.get('wall_time_s', 0.0):.1f} |")
    return lines


def _studies_section(stages: dict) -> list[str]:
    lines = ["", "## Studies (seed section 4.2 and 5)", ""]
    for name, findings in stages.get("studies", {}).get("findings", {}).items():
        lines += [f"### {name}", "", f"[table and plots](studies/{name}/{name}.md)", ""]
        w = stages["studies"].get("out_of_box", {}).get(name)
        if w is not None:
            lines += [f"Outside the surrogates' box: at most {w['out_of_box']:.2%} of a mesh's pair-steps (worst: "
                      f"{w['case']}, {w['mesh']}); R, srr or u_e outside it at {w['kinematic']:.1%} of the positions; "
                      f"entering pairs {w['entering']:.2%}.", ""]
        for f in findings:
            lines.append(f"- {'holds' if f['holds'] else 'does not hold'}: {f['finding']} ({f['evidence']})")
        lines.append("")
    return lines


def _learning_curve_lines(out: Path, t1: dict) -> list[str]:
    """Links to the learning curves of the Table 1 folder and, for adaptive designs, their size and stop."""
    lines = []
    if (out / "table1" / "learning_curves.csv").exists():
        pngs = sorted((out / "table1").glob("learning_curves_*.png"))
        lines.append("- learning curves (test accuracy against oracle points): [csv](table1/learning_curves.csv), "
                     + ", ".join(f"[{png.stem.removeprefix('learning_curves_')}]({_rel(png, out)})" for png in pngs))
    for pair, a in (t1.get("adaptive") or {}).items():
        est = ", ".join(f"{k} {v['r2']:.5f}" for k, v in a["estimate"].items())
        test = ", ".join(f"{k} {v:.5f}" for k, v in a["test_r2"].get("gp", {}).items())
        lines.append(f"- adaptive design, {pair}: {a['n_points']} oracle points (stopped by {a['stopped']}); "
                     f"estimated R2 {est}; test R2 of the GP {test}")
    return lines


def _r2_cell(t1: dict, key: str | None) -> str:
    """``pair family R2`` of the best family of each pair in one setting of Table 1 (``key`` None: dynamic)."""
    part = t1 if key is None else (t1.get(key) or {})
    best, r2 = part.get("best") or {}, part.get("best_r2") or {}
    if not best:
        return "not in this run"
    return "; ".join(f"{pair} {fam} {r2[pair]:.5f}" if pair in r2 else f"{pair} {fam}" for pair, fam in best.items())


def _seed_cell(t1: dict) -> str:
    """The seed polynomial's R2 per pair and output in the paper's setting, beside the paper's figure."""
    rsm = (t1.get("paper") or {}).get("rsm_r2") or {}
    if not rsm:
        return "not in this run"
    return "; ".join(f"{pair} h_c {r['h_c']:.4f}, friction {r['friction']:.4f} (paper "
                     f"{PAPER_TABLE1.get(pair, {}).get('r2', float('nan')):.4f})" for pair, r in rsm.items())


def _answers(stages: dict, wall: float) -> list[str]:
    """The report's first screen: the run's answers, each from its stage's record (n/a where a stage is absent)."""
    t1, check = stages.get("table1", {}), stages.get("coupling_check", {})
    found = [f for fs in stages.get("studies", {}).get("findings", {}).values() for f in fs]
    boxes = stages.get("studies", {}).get("out_of_box", {})
    worst = max(boxes.items(), key=lambda kv: kv[1]["out_of_box"], default=None)
    if "worst_rms_rel_diff" in check:
        coupling = (f"surrogate against oracle in the loop: worst RMS difference {check['worst_rms_rel_diff']:.2%}, "
                    f"peak-to-peak {check['worst_pp_rel_diff']:.2%} (2 % target "
                    f"{'met' if check['within_2_percent'] else 'NOT met'}); {check['speedup']:.0f} times faster")
    else:
        coupling = "n/a" if not check else f"2 % target {'met' if check.get('within_2_percent') else 'NOT met'}"
    rows = [
        ("Table 1, loop's dynamic box: best family, worst-output R2", _r2_cell(t1, None)),
        ("Table 1, paper's own setting: best family, worst-output R2", _r2_cell(t1, "paper")),
        ("Seed's polynomial in the paper's setting: R2", _seed_cell(t1)),
        ("Coupling check", coupling),
        ("Seed's findings that hold", f"{sum(bool(f['holds']) for f in found)} of {len(found)}" if found else "n/a"),
        ("Largest share of a mesh's pair-steps outside the surrogate's box",
         "n/a" if worst is None else f"{worst[1]['out_of_box']:.2%} ({worst[0]} study: {worst[1]['case']}, "
                                     f"{worst[1]['mesh']})"),
        ("Load-sharing factor K_gamma at the nominal point, 25 um tangential pin error on set 1",
         _load_sharing_cell(stages.get("load_sharing"))),
        ("Gearbox efficiency over the operating ranges (tooth friction only)",
         _efficiency_cell(stages.get("efficiency_map"))),
        ("Run time", f"{wall:.1f} s (stages reused from an earlier run count as 0)"),
    ]
    lines = ["## Answers", "", "| question | answer |", "|---|---|", *(f"| {q} | {a} |" for q, a in rows), ""]
    sections = ["Answers", "Stages", "Gearbox", "Surrogates (Table 1)", "Lubrication map", "Modes",
                "Surrogate in the loop against the oracle", "Studies (seed section 4.2 and 5)"]
    if "views" in stages:
        sections.append("The engineer's views")
    if "load_sharing" in stages:
        sections.append(LOAD_SHARING_HEADING)
    if "efficiency_map" in stages:
        sections.append(EFFICIENCY_MAP_HEADING)
    return lines + ["**Contents:** " + " · ".join(f"[{name}](#{heading_slug(name)})" for name in sections), ""]


LOAD_SHARING_HEADING = "Load sharing under a pin position error"


def _efficiency_cell(stage: dict | None) -> str:
    maps = (stage or {}).get("maps") or {}
    if not maps:
        return "n/a"
    return "; ".join(f"{label} {100 * m['efficiency_min']:.2f} to {100 * m['efficiency_max']:.2f} %"
                     for label, m in maps.items())


def _load_sharing_cell(ls: dict | None) -> str:
    if not ls or "k_gamma_25um" not in ls:
        return "n/a"
    return (f"quasi-static {ls['k_gamma_25um']:.3f} (floating sun {ls['floating_sun_k_gamma_25um']:.3f}); dynamic, "
            f"mean loads {ls['dynamic_k_gamma_25um']:.3f}, largest instantaneous {ls['dynamic_k_gamma_peak_25um']:.3f}")


def main_job_report(gb, out: Path, stages: dict, wall: float) -> str:
    """The Markdown text of ``report.md`` for the stages found in ``out`` [wall: s]: first the answers and a
    contents line, then the stages and a section per stage."""
    lines = [
        f"# tribodyn main job: {gb.name}",
        "",
        *_answers(stages, wall),
        "## Stages",
        "",
        f"Gearbox hash `{gb.content_hash()[:16]}`; total wall time of this run {wall:.1f} s "
        "(stages reused from an earlier run count as 0).",
        "",
        *_stage_table(stages),
        "",
        "## Gearbox",
        "",
        "- [derived geometry](gearbox/geometry.txt)",
    ]
    lines += [
        f"- [kinematics, {p}](gearbox/kinematics_{p}.png)"
        for p in ("sun-planet", "planet-planet", "planet-ring")
        if (out / "gearbox" / f"kinematics_{p}.png").exists()
    ]
    t1 = stages.get("table1", {})
    lines += [
        "",
        "## Surrogates (Table 1)",
        "",
        "- [Table 1](table1/table1.md), [csv](table1/table1.csv), [json](table1/table1.json)",
        f"- best family per pair: {t1.get('best')}; R2 >= 0.999 met: {t1.get('meets_target')}",
        "- models used in the loop (registry ids): "
        + ", ".join(f"{pair} `{mid}`" for pair, mid in stages.get("models", {}).get("ids", {}).items()),
    ]
    lines += [f"- **used although foreign**: {note}" for note in stages.get("models", {}).get("foreign", [])]
    lines += [f"- [{png.stem}]({_rel(png, out)})" for png in sorted((out / "table1").glob("parity_*.png"))]
    lines += _learning_curve_lines(out, t1)
    lines += ["", "## Lubrication map", ""]
    lines += [
        f"- [gearbox's envelope: {f.name}]({_rel(f, out)})"
        for f in sorted((out / "lubrication_map" / "gearbox").glob("*"))
        if f.suffix in (".md", ".png", ".csv")
    ]
    lines += [
        f"- [seed section 4.1: {f.name}]({_rel(f, out)})"
        for f in sorted((out / "lubrication_map").glob("*"))
        if f.suffix in (".md", ".png", ".csv")
    ]
    lines += [
        "",
        "## Modes",
        "",
        "- [natural frequencies](modes/modes.md)",
        "",
        "## Surrogate in the loop against the oracle",
        "",
        "- [coupling check](coupling_check/coupling_check.md)",
    ]
    lines += _studies_section(stages)
    if (out / "views" / "views.md").exists():
        lines += ["", "## The engineer's views", "",
                  "- [film along the path (ISO/TS 6336-22 beside), Campbell diagram and speed sweep, Sobol' indices, "
                  "uncertainty bands](views/views.md)",
                  "- the same report as one self-contained page: `report.html` (beside this file)"]
    if (out / "load_sharing" / "load_sharing.md").exists():
        lines += ["", f"## {LOAD_SHARING_HEADING}", "",
                  "- [K_gamma against torque for 10, 25 and 50 um on set 1's pin, held and floating sun; the nominal "
                  "point's dynamic sharing](load_sharing/load_sharing.md)",
                  "- [plot](load_sharing/k_gamma_gearbox.png)"]
    lines += efficiency_map_section(out, stages.get("efficiency_map"))
    return "\n".join(lines) + "\n"
