"""Skip-if-done stage folders: a finished stage is reused only for the same gearbox, settings and code."""

from __future__ import annotations

import studies.stages as stages
from studies.stages import StageFolder, code_hash
from tehl_solver.provenance import source_hash


def test_a_stage_is_reused_only_by_the_same_gearbox_settings_and_code(tmp_path, default_gearbox, simple_gearbox,
                                                                       monkeypatch):
    first = StageFolder(tmp_path, "demo", default_gearbox, {"n": 1})
    assert first.done() is None
    first.finish({"result": 42})
    assert StageFolder(tmp_path, "demo", default_gearbox, {"n": 1}).done()["result"] == 42
    assert StageFolder(tmp_path, "demo", default_gearbox, {"n": 2}).done() is None
    assert StageFolder(tmp_path, "demo", simple_gearbox, {"n": 1}).done() is None
    # another version of the code (a changed solver, kernel or surrogate) runs the stage anew
    monkeypatch.setattr(stages, "code_hash", lambda: "0" * 64)
    assert StageFolder(tmp_path, "demo", default_gearbox, {"n": 1}).done() is None


def test_the_source_hash_changes_with_any_source_file_and_only_with_source(tmp_path):
    for package in ("tehl_solver", "dynamics"):
        (tmp_path / package).mkdir()
        (tmp_path / package / "a.py").write_text("X = 1\n")
    packages = ("tehl_solver", "dynamics")
    before = source_hash(tmp_path, packages)
    (tmp_path / "dynamics" / "notes.txt").write_text("not code")
    assert source_hash(tmp_path, packages) == before
    (tmp_path / "dynamics" / "a.py").write_text("X = 2\n")
    assert source_hash(tmp_path, packages) != before
    assert len(code_hash()) == 64 and code_hash() == code_hash()
