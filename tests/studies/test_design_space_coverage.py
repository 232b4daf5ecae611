"""The default design spaces cover the loads the dynamics produces in the main job's study cases.

Each pair's box (doe.space.design_space with its default margins) is handed to the lubrication tables through a
stand-in film model, every study case of the gearbox (studies.cases.cases_from_operating, run as the main job
runs them) is simulated, and the integrator's load counters (dynamics.integrate) give the share of pair-steps
whose load per width fell below or above the box. The goal is at most 1 % in every mesh of every case: the
light-torque runs near a resonance (2500 rpm, 25 N m on the default gearbox) swing their pair loads far below the
quasi-static ones; at 4000 rpm / 400 N m the dynamic overload reaches 1.34 times the heaviest quasi-static load.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from doe.space import design_space
from dynamics.gearbox import load_gearbox
from dynamics.kinematics import pairs_of
from dynamics.lubrication import TabulatedLubrication
from dynamics.simulate import simulate
from studies.cases import STUDIES, cases_from_operating
from studies.seed_studies import tip_relief_design
from tehl_solver.variables import INPUTS
from tests.dynamics.test_out_of_box import FilmModel

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "simple_planetary.toml"
GOAL = 0.01  # at most 1 % of a mesh's pair-steps outside the box


def _shares(gearbox) -> dict[str, float]:
    """Per study case, the largest share of a mesh's pair-steps whose load lies outside the w box."""
    boxes = {p: design_space(gearbox, p).box(INPUTS) for p in pairs_of(gearbox)}
    films = {p: FilmModel(**dict(zip(INPUTS, box.T, strict=True))) for p, box in boxes.items()}
    lubrication = TabulatedLubrication(films, name="film on the default boxes", out_of_box="clip")
    cases = cases_from_operating(gearbox)
    relieved = tip_relief_design(gearbox, cases.relief_design_torque_nm)[0]
    shares = {}
    for study in STUDIES:
        for case in cases.of(study):
            box = relieved if case.tip_relief else gearbox
            run = simulate(box, case.speed_rpm, case.torque_nm, duration=0.05, transient=0.08,
                           lubrication=lubrication)
            for mesh, row in run.out_of_box["meshes"].items():
                assert row["kinematic_fraction"] == 0.0, (study, case.label, mesh)  # R, srr, u_e: geometry only
            shares[f"{study}: {case.label}"] = max(r["below"] + r["above"] for r in run.out_of_box["meshes"].values())
    return shares


GEARBOXES = {"default dual-star": None, "example simple planetary": EXAMPLE}


@pytest.mark.parametrize("name", list(GEARBOXES))
def test_no_study_case_puts_more_than_one_percent_of_pair_steps_outside_the_box(name):
    # measured: default 0.61 % (vibration, 2500 rpm / 25 N m; 3.7 % with a floor of 0.2 instead of 0.02),
    # example 0 %
    shares = _shares(load_gearbox(GEARBOXES[name]))
    assert len(shares) >= 15  # all four studies ran
    over = {case: f"{share:.2%}" for case, share in shares.items() if share > GOAL}
    assert not over, f"pair-steps outside the w box: {over}"
