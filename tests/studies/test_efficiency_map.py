"""The efficiency map over the operating ranges (studies.efficiency_map)."""

import math

import numpy as np
import pytest

from dynamics.gearbox import load_gearbox, with_values
from dynamics.geometry import cached_geometry
from dynamics.lubrication import TabulatedLubrication
from dynamics.power_loss import mesh_loss_factor
from studies import main_job
from studies.efficiency_map import (
    EXAMPLE_GEARBOX,
    efficiency_map,
    efficiency_map_report,
    efficiency_map_section,
    operating_grid,
    shipped_counterpart,
)
from studies.report import main_job_report
from tehl_solver.variables import INPUTS


class Traction:
    """Stand-in film model (SI): a Dowson-Higginson-like film and a traction coefficient falling with u_e."""

    box_ = np.array([[1e-4, -10.0, 1e-3, 1.0], [1.0, 10.0, 1e3, 1e8]])
    name = "stand-in traction"

    def predict(self, X):
        X = np.asarray(X, dtype=float)
        R, u_e, w = (X[:, INPUTS.index(name)] for name in ("R", "u_e", "w"))
        h = 1e-7 * (u_e / 5.0) ** 0.7 * (w / 1e5) ** -0.13 * (R / 0.01) ** 0.43
        return np.column_stack([h, 0.05 * w / (1.0 + u_e / 5.0)])


@pytest.fixture(scope="module")
def small_gearbox():
    # a narrow operating box keeps the runs short
    return with_values(load_gearbox(), "operating", speed_range_rpm=[2000.0, 4000.0], torque_range_nm=[50.0, 200.0])


@pytest.fixture(scope="module")
def emap(small_gearbox):
    return efficiency_map(small_gearbox, {"dry": None, "tehl": TabulatedLubrication(Traction(), out_of_box="clip")},
                          n_speed=2, n_torque=2, cycles=5, transient_cycles=15)


def test_grid_spans_the_operating_ranges(small_gearbox):
    speeds, torques = operating_grid(small_gearbox, 3, 4)
    assert speeds.tolist() == [2000.0, 3000.0, 4000.0]
    assert torques[0] == 50.0 and torques[-1] == 200.0 and torques.size == 4
    with pytest.raises(ValueError, match="n_speed must be a whole number >= 2, 1 was given"):
        operating_grid(small_gearbox, 1, 4)


def test_dry_efficiency_is_near_ohlendorfs_and_flat(emap, small_gearbox):
    eta = emap.grid("dry")
    assert eta.shape == (2, 2) and np.all(np.isfinite(eta))
    # Coulomb friction: the loss is proportional to the power, so the dry map is flat (within 0.1 %)
    assert np.ptp(eta) < 1e-3
    # Ohlendorf per mesh, with the power through every mesh in the carrier frame T_sun (w_sun - w_carrier):
    # 1 - eta = mu (H_sp + H_pp + H_pr) (1 - w_c / w_s); the runner shares the loads by stiffness (a few per
    # cent lower loss per mesh, docs/power_loss.md)
    geo = cached_geometry(small_gearbox)
    h = sum(mesh_loss_factor(m) for m in geo.meshes.values())
    closed = 1 - 0.1 * h * (1 - 1 / geo.ratio)
    assert 1 - eta.mean() == pytest.approx(1 - closed, rel=0.08)
    assert 1 - eta.mean() < 1 - closed


def test_lubricated_map_follows_the_traction(emap):
    dry, lub = emap.grid("dry"), emap.grid("tehl")
    assert np.all(lub > dry)  # the stand-in's traction coefficient is below 0.05, the dry mu is 0.1
    # the traction coefficient falls with the entrainment speed: the efficiency rises with speed
    assert np.all(lub[1] > lub[0])
    assert np.all(np.isfinite(emap.grid("tehl", "min_lambda")))
    assert np.all(np.isnan(emap.grid("dry", "min_lambda")))


def test_report_writes_table_plot_and_section(small_gearbox, tmp_path):
    report = efficiency_map_report(small_gearbox, {"dry": None}, n_speed=2, n_torque=2, cycles=3,
                                   transient_cycles=10, out_dir=tmp_path / "efficiency_map")
    names = sorted(p.rsplit("/", 1)[-1] for p in report["files"])
    assert names == ["efficiency_map.csv", "efficiency_map.md", "efficiency_map.png"]
    m = report["maps"]["dry"]
    assert 0.9 < m["efficiency_min"] <= m["efficiency_max"] < 1 and m["failed"] == 0
    lines = efficiency_map_section(tmp_path, report)
    assert lines[1] == "## Efficiency map" and any("efficiency_map.png" in line for line in lines)
    assert efficiency_map_section(tmp_path / "missing", report) == []
    assert not math.isnan(report["efficiency"]["dry"][0][0])


def test_the_shipped_counterpart(small_gearbox):
    default, example = load_gearbox(), load_gearbox(EXAMPLE_GEARBOX)
    assert shipped_counterpart(default).content_hash() == example.content_hash()
    assert shipped_counterpart(example).content_hash() == default.content_hash()
    assert shipped_counterpart(small_gearbox) is None  # a changed gearbox is not a shipped one


def test_the_main_job_stage_and_its_report_rows(tmp_path, monkeypatch):
    tiny = {"n_speed": 2, "n_torque": 2, "cycles": 3, "transient_cycles": 10}
    monkeypatch.setattr(main_job, "EFFICIENCY_MAP_GRID", tiny)
    monkeypatch.setattr(main_job, "EFFICIENCY_MAP_OTHER_GRID", tiny)
    gearbox = load_gearbox()
    d = tmp_path / "efficiency_map"
    stage = main_job._stage_efficiency_map(gearbox, d, Traction(), main_job.MainJobSettings(workers=1))
    assert set(stage["maps"]) == {"dry", "tehl"} and (d / "efficiency_map.png").exists()
    assert stage["other"]["gearbox"] == load_gearbox(EXAMPLE_GEARBOX).name
    assert (d / "other" / "efficiency_map.png").exists()
    text = main_job_report(gearbox, tmp_path, {"efficiency_map": {**stage, "reused": False}}, 1.0)
    m = stage["maps"]["tehl"]
    assert f"tehl {100 * m['efficiency_min']:.2f} to {100 * m['efficiency_max']:.2f} %" in text
    assert "## Efficiency map" in text and "(#efficiency-map)" in text
    assert "efficiency_map/other/efficiency_map.png" in text
