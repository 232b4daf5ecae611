"""No function of the packages or of ``cli.py`` is longer than :data:`LIMIT` lines, except the named ones.

A function's length is counted from its ``def`` line to its last line, docstring and comments included (what a
reader scrolls through). Each exception is named with the reason it is kept whole; an exception that has been
shortened below the limit must leave the list, so that the list stays true.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("tehl_solver", "dynamics", "doe", "surrogates", "studies")
LIMIT = 80

EXCEPTIONS: dict[str, str] = {}
"""``path::function`` -> why it is longer than :data:`LIMIT` lines."""


def _lengths_of_source(text: str, where: str) -> dict[str, int]:
    """``where::name`` -> lines of every function (nested ones too, by their own name) in ``text``."""
    found = {}
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            key = f"{where}::{node.name}"
            found[key] = max(found.get(key, 0), node.end_lineno - node.lineno + 1)
    return found


def _lengths() -> dict[str, int]:
    files = [ROOT / "cli.py", *sorted(p for name in PACKAGES for p in (ROOT / name).rglob("*.py"))]
    lengths = {}
    for path in files:
        lengths.update(_lengths_of_source(path.read_text(), path.relative_to(ROOT).as_posix()))
    return lengths


def _too_long(lengths: dict[str, int], exceptions) -> list[str]:
    return sorted(f"{key}: {n} lines (limit {LIMIT})" for key, n in lengths.items()
                  if n > LIMIT and key not in exceptions)


def test_no_function_is_longer_than_the_limit_unless_named():
    assert _too_long(_lengths(), EXCEPTIONS) == []


def test_every_exception_is_still_long_and_gives_its_reason():
    lengths = _lengths()
    stale = [f"{key} is {lengths.get(key, 0)} lines now: remove it from EXCEPTIONS" for key in EXCEPTIONS
             if lengths.get(key, 0) <= LIMIT]
    assert stale == []
    assert all(reason.strip() for reason in EXCEPTIONS.values())


def test_the_checker_sees_a_long_function():
    """The rule can fail: a made-up function of LIMIT + 1 lines is reported, one of LIMIT lines is not."""
    body = "".join(f"    x{i} = {i}\n" for i in range(LIMIT - 1))
    probe = f"def short():\n{body}\n\ndef long():\n{body}    y = 0\n"
    lengths = _lengths_of_source(probe, "probe.py")
    assert lengths == {"probe.py::short": LIMIT, "probe.py::long": LIMIT + 1}
    assert _too_long(lengths, {}) == [f"probe.py::long: {LIMIT + 1} lines (limit {LIMIT})"]
    assert _too_long(lengths, {"probe.py::long": "a reason"}) == []
