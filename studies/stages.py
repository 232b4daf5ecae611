"""Skip-if-done bookkeeping of the main job's stage folders.

Each stage writes into its own folder and, when it has finished, a ``stage.json`` with a fingerprint of the
stage name, the gearbox's content hash, the stage's settings and the hash of the code that computed it. A later run
with the same fingerprint reuses the stage instead of running it again; any change of gearbox, settings or code
runs it anew (a stage computed by another version of the solver or the dynamics is never passed off as this one's).
"""

from __future__ import annotations

import json
import os
import tempfile
from functools import lru_cache
from pathlib import Path

from tehl_solver.provenance import PROJECT_ROOT, content_hash, json_default, source_hash

__all__ = ["StageFolder", "stage_fingerprint", "code_hash", "CODE_PACKAGES"]

CODE_PACKAGES = ("tehl_solver", "dynamics", "doe", "surrogates", "studies")
"""The packages whose source a stage's result depends on."""


@lru_cache(maxsize=1)
def code_hash() -> str:
    """:func:`tehl_solver.provenance.source_hash` of this installation's :data:`CODE_PACKAGES` (once per process)."""
    return source_hash(PROJECT_ROOT, CODE_PACKAGES)


def stage_fingerprint(stage: str, gearbox, settings: dict) -> str:
    """SHA-256 of what a stage's result depends on: its name, the gearbox, its settings and the code."""
    return content_hash({"stage": stage, "gearbox": gearbox.content_hash(), "settings": settings,
                         "code": code_hash()}, tag="stage")


class StageFolder:
    """One stage's folder and its ``stage.json`` marker."""

    def __init__(self, out_dir: Path, name: str, gearbox, settings: dict):
        self.name = name
        self.dir = Path(out_dir) / name
        self.marker = self.dir / "stage.json"
        self.fingerprint = stage_fingerprint(name, gearbox, settings)
        self.settings = settings

    def done(self) -> dict | None:
        """The marker's content when the stage finished earlier with the same fingerprint, else None."""
        if not self.marker.is_file():
            return None
        try:
            data = json.loads(self.marker.read_text())
        except (OSError, json.JSONDecodeError):
            return None
        return data if data.get("fingerprint") == self.fingerprint else None

    def finish(self, payload: dict) -> dict:
        """Write the marker atomically (a unique temporary file in the folder, then a rename)."""
        data = {"fingerprint": self.fingerprint, "settings": self.settings, **payload}
        self.dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".stage-", suffix=".tmp", dir=self.dir)
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(json.dumps(data, indent=2, default=json_default))
            os.replace(tmp, self.marker)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return data
