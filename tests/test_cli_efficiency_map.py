"""``tribodyn efficiency-map``: a thin command over studies.efficiency_map (bad input exits 2 with one line)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from cli import app

runner = CliRunner()
SMALL = ["--n-speeds", "2", "--n-torques", "2", "--cycles", "3", "--transient-cycles", "10", "--workers", "1"]


@pytest.mark.parametrize("args, expect", [
    (["--n-speeds", "1"], "--n-speeds"),
    (["--cycles", "0"], "--cycles"),
    (["--workers", "0"], "--workers"),
    (["--lubrication", "wet"], "--lubrication"),
    (["--lubrication", "tehl"], "--models"),
])
def test_bad_options_are_one_error_line(args, expect):
    result = runner.invoke(app, ["efficiency-map", *args])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: ") and expect in lines[0], lines


def test_dry_map_of_the_example_gearbox(tmp_path):
    result = runner.invoke(app, ["--quiet", "efficiency-map", "--gearbox", "examples/simple_planetary.toml", *SMALL,
                                 "--out", str(tmp_path / "map"), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["speeds_rpm"] == [300.0, 3000.0] and report["torques_nm"] == [200.0, 2500.0]
    assert 0.9 < report["maps"]["dry"]["efficiency_min"] < 1
    assert (tmp_path / "map" / "efficiency_map.png").exists()
