"""Test helper: the thermal passes that :func:`tehl_solver.solve` runs (a module of its own, shared by the tests of
the thermal loop's rules)."""

from __future__ import annotations

import importlib


def count_thermal_passes(monkeypatch, coarse: bool = False) -> list:
    """Record (robust, iterations, converged) of every thermal pass that :func:`tehl_solver.solve` runs; unless
    ``coarse``, with the coarse-grid thermal start switched off (the passes of a cold start from the isothermal
    solution, whose rules the tests measure)."""
    solve_mod = importlib.import_module("tehl_solver.solve")
    if not coarse:
        monkeypatch.setattr(solve_mod, "_COARSE_THERMAL_MIN", 10**9)
    passes, inner = [], solve_mod._thermal

    def counted(*args, **kwargs):
        out = inner(*args, **kwargs)
        passes.append((args[2], out[3], out[5]))
        return out

    monkeypatch.setattr(solve_mod, "_thermal", counted)
    return passes
