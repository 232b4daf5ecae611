"""tehl_solver: the thermal EHL line-contact oracle (seed Zheng et al. 2025, Eqs. 5-13).

Public API (docs/CONTRACTS.md): :class:`Contact`, :func:`load_lubricant`, :func:`load_solid`, :func:`solve`,
:class:`TEHLResult`, :class:`ConvergenceError`, :class:`Lubricant`, :class:`Solid`; :func:`solve_many` (a batch,
warm-started point to point).
"""

from . import numba_cache  # noqa: F401  (first: a writable cache for numba before any kernel is defined)

# isort: split
from .batch import solve_many
from .contact import Contact
from .errors import ConvergenceError
from .properties import Lubricant, Solid, load_lubricant, load_solid
from .solve import TEHLResult, solve

__all__ = [
    "Contact",
    "ConvergenceError",
    "Lubricant",
    "Solid",
    "TEHLResult",
    "load_lubricant",
    "load_solid",
    "solve",
    "solve_many",
]
