"""CLI test of the frequency-response command (periodic orbits, run-up and run-down)."""

import json

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from cli import app
from tests.test_cli_coupling import table1_dir  # noqa: F401  (the fixture: stand-in surrogates of each pair)

runner = CliRunner()
SIMPLE = "examples/simple_planetary.toml"


def test_response_sweep_writes_json_parquet_and_plot(tmp_path):
    result = runner.invoke(app, ["response", "--gearbox", SIMPLE, "--torque-nm", "100", "--from", "3000", "--to",
                                 "3100", "--n-speeds", "2", "--mode", "sweep", "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert set(report["curves"]) == {"run-up", "run-down"}
    assert report["settings"]["gearbox_hash"] and report["settings"]["steps_per_mesh_period"] > 8
    table = pd.read_parquet(tmp_path / "response.parquet")
    assert len(table) == 4 and table["stable"].all()
    assert {"K_v sun-planet/1", "K_v planet-ring/3", "spectral_radius", "jump"} <= set(table.columns)
    assert (table["K_v sun-planet/1"] > 1.0).all()
    # run-up and run-down meet the same stable orbit at each speed (no hysteresis here)
    up = table[table["curve"] == "run-up"].set_index("speed_rpm")["K_v sun-planet/1"]
    down = table[table["curve"] == "run-down"].set_index("speed_rpm")["K_v sun-planet/1"]
    assert (abs(up - down.loc[up.index]) < 1e-6).all()
    assert (tmp_path / "response.png").stat().st_size > 1000


def test_response_bad_range_is_one_error_line():
    result = runner.invoke(app, ["response", "--torque-nm", "100", "--from", "3000", "--to", "2000"])
    assert result.exit_code != 0
    assert "speed_from must be below speed_to" in result.output


def test_response_with_the_surrogates_of_a_table1_folder(table1_dir, tmp_path):  # noqa: F811
    args = ["response", "--torque-nm", "100", "--from", "3000", "--to", "3100", "--n-speeds", "2", "--mode", "sweep",
            "--json"]
    lub = runner.invoke(app, [*args, "--lubrication", "tehl", "--models", str(table1_dir), "--out", str(tmp_path)])
    assert lub.exit_code == 0, lub.output
    report = json.loads(lub.output)
    assert report["settings"]["lubrication"] == "TabulatedLubrication"
    assert report["settings"]["lubrication_source"] and report["settings"]["foreign_models"] == []
    assert report["settings"]["monodromy"] == "finite differences of the flow"
    table = pd.read_parquet(tmp_path / "response.parquet")
    dry = runner.invoke(app, [*args, "--out", str(tmp_path / "dry")])
    assert dry.exit_code == 0, dry.output
    assert json.loads(dry.output)["settings"]["monodromy"].startswith("variational")
    dry_table = pd.read_parquet(tmp_path / "dry" / "response.parquet")
    # the film changes the response (its gap and compliance), not beyond recognition
    a, b = table["K_v sun-planet/1"].to_numpy(), dry_table["K_v sun-planet/1"].to_numpy()
    assert np.all(a != b) and np.all(np.abs(a - b) < 0.5 * b) and table["stable"].all()


def test_response_tehl_needs_models():
    result = runner.invoke(app, ["response", "--torque-nm", "100", "--from", "3000", "--to", "3100",
                                 "--lubrication", "tehl"])
    assert result.exit_code == 2
    assert "--lubrication tehl needs --models" in result.output
