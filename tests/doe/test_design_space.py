"""The design file of the gear system (doe.design_file): checks against the gearbox schema and [operating]."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from doe.design_file import (
    TEHL_FIXED_KEYS,
    DesignError,
    load_design,
    objective_and_constraints,
    parse_design,
    scenario_column,
)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "tip_relief_design.toml"

BASE = """
[design]
name = "t"
torques_nm = [50.0, 150.0]
duration = 0.01
{design_extra}

[[variables]]
key = "{key}"
low = {low}
high = {high}
unit = "{unit}"

[objective]
response = "planet-ring.peak_to_peak_n"

[[constraints]]
response = "gearbox.contact_loss_share"
max = 0.0
"""


def _text(key="mesh.tip_relief_amount", low=0.0, high=2e-5, unit="m", design_extra=""):
    return BASE.format(key=key, low=low, high=high, unit=unit, design_extra=design_extra)


def test_example_loads_with_its_bounds_and_scenarios():
    space = load_design(EXAMPLE)
    assert space.names == ("mesh.tip_relief_amount", "mesh.tip_relief_length")
    np.testing.assert_array_equal(space.bounds, [[0.0, 0.0], [30e-6, 4e-3]])
    assert [s.label for s in space.scenarios] == ["50Nm", "150Nm"]
    assert space.objective.response == "planet-ring.peak_to_peak_n"
    assert space.constraints[0].name == "max(gearbox.contact_loss_share)"
    assert space.gearbox.kind == "dual-star" and space.gearbox_file is None


def test_gearbox_at_changes_the_gearbox_hash_and_keeps_the_base():
    space = load_design(EXAMPLE)
    gb = space.gearbox_at([10e-6, 2e-3])
    assert gb.raw["mesh"]["tip_relief_amount"] == 10e-6 and gb.raw["mesh"]["tip_relief_length"] == 2e-3
    assert gb.content_hash() != space.gearbox.content_hash()
    assert space.gearbox.raw["mesh"]["tip_relief_amount"] == 0.0


def test_content_hash_follows_the_file_text_and_the_bounds():
    a, b = parse_design(_text()), parse_design(_text())
    assert a.content_hash() == b.content_hash()
    assert parse_design(_text(high=3e-5)).content_hash() != a.content_hash()
    assert parse_design(_text() + "\n# a comment\n").content_hash() != a.content_hash()  # the file's own hash


@pytest.mark.parametrize("kwargs, words", [
    ({"key": "mesh.tip_relief_amount", "unit": "um"}, ["unit must be 'm'", "'um'"]),
    ({"key": "mesh.no_such_key"}, ["'mesh.no_such_key'", "not a gearbox key"]),
    ({"key": "teeth.sun", "low": 20, "high": 30, "unit": "-"}, ["teeth.sun", "type int"]),
    ({"key": "profile_shift.planet", "low": 0.0, "high": 0.1, "unit": "-"}, ["simple set", "dual-star"]),
    ({"key": "mesh.tip_relief_amount", "low": 1e-5, "high": 1e-6}, ["low must be below high"]),
    ({"key": "mesh.tip_relief_amount", "high": 2e-3}, ["tip_relief_amount", "physical bounds"]),
    ({"key": "operating.speed_rpm", "low": 100.0, "high": 3000.0, "unit": "rpm"}, ["envelope [500, 4000]"]),
    ({"key": "operating.torque_nm", "low": 50.0, "high": 100.0, "unit": "N m"}, ["torques_nm must be omitted"]),
    ({"design_extra": "lubrication = \"wet\""}, ["design.lubrication", "'wet'"]),
    ({"design_extra": "speed_rpm = 9000.0"}, ["design.speed_rpm", "envelope"]),
    ({"design_extra": "colour = 1"}, ["unknown key 'colour'"]),
    ({"design_extra": 'out_of_box = "ignore"'}, ["design.out_of_box must be one of warn, raise, clip"]),
])
def test_bad_variables_name_the_key_and_the_rule(kwargs, words):
    with pytest.raises(DesignError) as info:
        parse_design(_text(**kwargs))
    for word in words:
        assert word in str(info.value)


def test_tehl_refuses_a_variable_the_film_surrogates_were_trained_for():
    extra = 'lubrication = "tehl"\nmodels = "out/table1"'
    with pytest.raises(DesignError, match="oil_inlet_temperature.*trained for"):
        parse_design(_text(key="oil_inlet_temperature", low=313.15, high=353.15, unit="K", design_extra=extra))
    # dry, the oil temperature is a valid variable (it enters no film surrogate there)
    assert parse_design(_text(key="oil_inlet_temperature", low=313.15, high=353.15, unit="K")).d == 1
    assert "material.youngs_modulus" in TEHL_FIXED_KEYS and "lubricant" in TEHL_FIXED_KEYS
    with pytest.raises(DesignError, match="design.models is required"):
        parse_design(_text(design_extra='lubrication = "tehl"'))


def test_responses_are_checked_against_the_gearbox():
    with pytest.raises(DesignError, match="scope 'moon-planet'"):
        parse_design(_text().replace("planet-ring.peak_to_peak_n", "moon-planet.peak_to_peak_n"))
    with pytest.raises(DesignError, match="quantity 'wobble'"):
        parse_design(_text().replace("planet-ring.peak_to_peak_n", "planet-ring.wobble"))
    with pytest.raises(DesignError, match="min_lambda is NaN for a dry run"):
        parse_design(_text().replace("planet-ring.peak_to_peak_n", "gearbox.min_lambda"))
    assert parse_design(_text().replace("planet-ring.peak_to_peak_n", "planet-ring/4.rms_n")).objective


def test_objective_and_constraints_reduce_over_the_scenarios():
    space = parse_design(_text())
    row = {"planet-ring.peak_to_peak_n@50Nm": 700.0, "planet-ring.peak_to_peak_n@150Nm": 2100.0,
           "gearbox.contact_loss_share@50Nm": 0.0, "gearbox.contact_loss_share@150Nm": 0.25}
    objective, constraints = objective_and_constraints(space, row)
    assert objective == 2100.0
    assert constraints == {"max(gearbox.contact_loss_share)": 0.25}
    assert space.constraints[0].margin(0.25) == -0.25  # infeasible: above max = 0
    row["planet-ring.peak_to_peak_n@50Nm"] = math.nan  # a failed scenario: the objective is unknown
    assert math.isnan(objective_and_constraints(space, row)[0])
    assert scenario_column("x.rms_n", space.scenarios[1]) == "x.rms_n@150Nm"


def test_points_outside_the_bounds_are_refused():
    space = parse_design(_text())
    with pytest.raises(ValueError, match=r"X\[1, 0\].*outside the design's bounds"):
        space.check_points([[0.0], [5e-5]])
    np.testing.assert_allclose(space.from_unit(space.to_unit([[1e-5]])), [[1e-5]])


def test_missing_file_and_relative_gearbox(tmp_path):
    with pytest.raises(DesignError, match="does not exist"):
        load_design(tmp_path / "none.toml")
    example_gearbox = EXAMPLE.parent / "simple_planetary.toml"
    (tmp_path / "gb.toml").write_text(example_gearbox.read_text())
    (tmp_path / "d.toml").write_text(_text(design_extra='gearbox = "gb.toml"').replace(
        "torques_nm = [50.0, 150.0]", "torques_nm = [500.0]"))
    space = load_design(tmp_path / "d.toml")
    assert space.gearbox.kind == "simple" and space.gearbox_file == str(tmp_path / "gb.toml")
