"""The design sub-app: design sample and design fit, their exit codes and one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from cli import app
from doe.design_file import load_design
from doe.design_runs import design_columns, write_design_dataset

runner = CliRunner()

DESIGN = """
[design]
name = "cli"
torques_nm = [100.0]
duration = 0.005

[[variables]]
key = "mesh.tip_relief_amount"
low = 0.0
high = 20.0e-6
unit = "m"

[objective]
response = "gearbox.peak_to_peak_n"
"""


def _error_line(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("Error: ")
    return lines[0]


def _design(tmp_path, text=DESIGN, name="design.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_design_sample_writes_a_dataset(tmp_path):
    out = tmp_path / "d.parquet"
    result = runner.invoke(app, ["design", "sample", str(_design(tmp_path)), "--n", "2", "--out", str(out),
                                 "--workers", "1", "--json"])
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["n_ok"] == 2 and report["scenarios"] == ["100Nm"] and out.is_file()


def test_design_bad_inputs_are_one_error_line(tmp_path):
    cases = [
        (["design", "sample", str(tmp_path / "none.toml"), "--n", "2", "--out", str(tmp_path / "d.parquet")],
         "does not exist"),
        (["design", "sample", str(_design(tmp_path, DESIGN.replace('unit = "m"', 'unit = "mm"'), "mm.toml")),
          "--n", "2", "--out", str(tmp_path / "d.parquet")], "unit must be 'm'"),
        (["design", "sample", str(_design(tmp_path)), "--n", "2", "--adaptive", "--out", str(tmp_path / "d.parquet")],
         "one of the two"),
        (["design", "fit", str(_design(tmp_path)), "--data", str(_design(tmp_path))], "both --data and --test"),
        (["design", "fit", str(_design(tmp_path))], "--out (a folder) is needed"),
    ]
    for args, message in cases:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.stderr)
        assert message in _error_line(result), args


def _dataset(space, path, n, seed):
    unit = np.random.default_rng(seed).random((n, 1))
    frame = pd.DataFrame({c: np.full(n, np.nan) for c in design_columns(space)})
    frame["index"] = np.arange(n)
    frame[list(space.names)] = space.from_unit(unit)
    frame["objective"] = 2000.0 - 800.0 * unit[:, 0] + 300.0 * unit[:, 0] ** 2
    frame["status"], frame["reason"] = "ok", ""
    write_design_dataset(path, frame, {"design_hash": space.content_hash(), "seed": seed})
    return path


def test_design_fit_on_given_datasets(tmp_path):
    design = _design(tmp_path)
    space = load_design(design)
    train, test = _dataset(space, tmp_path / "a.parquet", 12, 0), _dataset(space, tmp_path / "b.parquet", 8, 1)
    result = runner.invoke(app, ["design", "fit", str(design), "--data", str(train), "--test", str(test),
                                 "--family", "rsm:quadratic", "--output", "objective",
                                 "--n-base", "64", "--out", str(tmp_path / "fit")])
    assert result.exit_code == 0, result.stderr
    assert "best for objective: rsm:quadratic R2 1.0000" in result.stdout
    report = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert report["n_train"] == 12 and (tmp_path / "fit" / "design-registry.parquet").is_file()
