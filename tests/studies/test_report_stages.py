"""The stage table of ``report.md`` lists every stage the main job runs, in the order it runs them."""

from __future__ import annotations

import ast
from pathlib import Path

from studies.main_job import WORKER_STAGES
from studies.report import STAGES, main_job_report

MAIN_JOB = Path(__file__).resolve().parents[2] / "studies" / "main_job.py"


def _stages_run() -> list[str]:
    """The names of the ``run_stage("name", ...)`` calls of the main job, in source order."""
    calls = [node for node in ast.walk(ast.parse(MAIN_JOB.read_text())) if isinstance(node, ast.Call)
             and isinstance(node.func, ast.Name) and node.func.id == "run_stage"]
    return [c.args[0].value for c in sorted(calls, key=lambda c: (c.lineno, c.col_offset))]


def test_the_report_lists_every_stage_in_order():
    # the stages that run whole on one of the job's workers beside the others; the rest in the report's order
    assert set(STAGES) == set(_stages_run()) | set(WORKER_STAGES)
    assert [s for s in STAGES if s not in WORKER_STAGES] == _stages_run()


def test_the_stage_table_shows_the_views_stage(default_gearbox, tmp_path):
    stages = {name: {"reused": False, "wall_time_s": 1.0} for name in STAGES}
    text = main_job_report(default_gearbox, tmp_path, stages, 7.0)
    assert "| views | ran | 1.0 |" in text
