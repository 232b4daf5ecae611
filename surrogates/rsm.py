"""Response-surface (polynomial) surrogate: the seed's 23-term basis (Eq. 14) and complete polynomials.

Eq. (14) of Zheng et al. (2025) writes each output as

    c1 R + c2 SR + c3 V + c4 W + c5 R^2 + ... + c16 W^4          (powers 1-4 of each input)
    + c17 R SR + c18 R V + c19 R W + c20 SR V + c21 SR W + c22 V W  (the six pairwise products)
    + c23                                                        (constant)

with R the reduced radius, SR the slide-to-roll ratio, V the entrainment speed and W the load per width.
:func:`seed23_exponents` builds exactly these terms in this order. The fit is an ordinary least-squares solve
through LAPACK's SVD-based ``gelsd`` on inputs scaled to [-1, 1] (never a normal-equation inverse). Both bases
are closed under an affine change of each input, so scaling changes the conditioning and not the fitted
function, and :meth:`RSM.coefficients` maps the coefficients back to unscaled inputs.

References
----------
J. Zheng, Y. Xiang, C. Liu, Y. Wang, Z. Mou, "Tribo-Dynamics of Dual-Star Planetary Gear Systems: Modeling,
Analysis, and Experiments", Sensors 25 (2025) 4709, doi:10.3390/s25154709, section 2.3, Eq. (14).
"""

from __future__ import annotations

import itertools
from math import comb

import numpy as np
import scipy.linalg

from .protocol import Surrogate

__all__ = ["BASES", "MAX_DEGREE", "RSM", "basis_exponents", "complete_exponents", "design_matrix", "seed23_exponents",
           "term_names"]

BASES = {"seed23": None, "linear": 1, "quadratic": 2, "cubic": 3, "quartic": 4, "quintic": 5}
"""Named bases: the seed's Eq. (14) and complete polynomials of the given total degree."""

MAX_DEGREE = 12
"""Highest total degree of a complete polynomial (``poly<N>``): 1820 terms in 4 inputs, a design matrix that
needs some thousands of points to be determined; beyond it the term count (C(N + 4, 4)) grows without use."""


def seed23_exponents(n_features: int = 4) -> np.ndarray:
    """Exponent matrix of the seed's basis, Eq. (14), in the paper's term order.

    Returns
    -------
    ndarray of shape (4 n + n (n - 1) / 2 + 1, n)
        Row k holds the powers of each input in term k+1: powers 1..4 of every input (grouped by power, as
        c1..c16), then the pairwise products (c17..c22), then the constant (c23). 23 rows for 4 inputs.
    """
    rows = []
    for p in range(1, 5):
        for i in range(n_features):
            e = [0] * n_features
            e[i] = p
            rows.append(e)
    for i, j in itertools.combinations(range(n_features), 2):
        e = [0] * n_features
        e[i] = e[j] = 1
        rows.append(e)
    rows.append([0] * n_features)
    return np.array(rows, dtype=np.int64)


def complete_exponents(n_features: int, degree: int) -> np.ndarray:
    """Exponents of every monomial of total degree <= ``degree`` (constant first, then by degree)."""
    if degree < 0 or degree > MAX_DEGREE:
        raise ValueError(f"degree must be an integer in [0, {MAX_DEGREE}], {degree} was given")
    rows = [e for d in range(degree + 1)
            for e in sorted(_compositions(d, n_features), reverse=True)]
    return np.array(rows, dtype=np.int64).reshape(-1, n_features)


def _compositions(total: int, parts: int):
    if parts == 1:
        yield (total,)
        return
    for first in range(total, -1, -1):
        for rest in _compositions(total - first, parts - 1):
            yield (first, *rest)


def basis_exponents(basis: str, n_features: int) -> np.ndarray:
    """Exponent matrix of a named basis (see :data:`BASES`; also ``"poly<N>"`` for degree N <= MAX_DEGREE)."""
    if not isinstance(basis, str):
        raise ValueError(f"basis must be a string, {basis!r} was given")
    if basis == "seed23":
        return seed23_exponents(n_features)
    if basis in BASES:
        return complete_exponents(n_features, BASES[basis])
    if basis.startswith("poly") and basis[4:].isdigit():
        if int(basis[4:]) > MAX_DEGREE:
            raise ValueError(f"basis {basis!r}: the degree of a complete polynomial must be at most {MAX_DEGREE}")
        return complete_exponents(n_features, int(basis[4:]))
    raise ValueError(f"basis must be one of {sorted(BASES)} or 'poly<N>', {basis!r} was given")


def design_matrix(Z: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """Columns ``prod_i Z[:, i] ** exponents[k, i]`` for every term k, shape (n_samples, n_terms)."""
    max_p = int(exponents.max(initial=0))
    powers = np.ones((max_p + 1, *Z.shape))
    for p in range(1, max_p + 1):
        powers[p] = powers[p - 1] * Z
    A = np.ones((Z.shape[0], exponents.shape[0]))
    for i in range(Z.shape[1]):
        A *= powers[exponents[:, i], :, i].T
    return A


def term_names(exponents: np.ndarray, names) -> list[str]:
    """Readable term names, e.g. ``"R^2"``, ``"srr*w"``, ``"1"``."""
    out = []
    for e in exponents:
        parts = [n if p == 1 else f"{n}^{p}" for n, p in zip(names, e, strict=True) if p > 0]
        out.append("*".join(parts) if parts else "1")
    return out


class RSM(Surrogate):
    """Polynomial response surface fitted by least squares (the seed's surrogate, Eq. 14).

    Parameters
    ----------
    basis : str
        ``"seed23"`` (Eq. 14 exactly), ``"linear"``, ``"quadratic"``, ``"cubic"``, ``"quartic"``,
        ``"quintic"`` or ``"poly<N>"`` (complete polynomial of total degree N).
    ridge : float
        Tikhonov regularisation on the scaled problem (0 = plain least squares) [-].
    log_inputs, asinh_inputs, log_outputs, per_load_outputs, mirror_input, odd_outputs, extrapolation, box, box_tol
        Shared parameters, as are ``input_names`` and ``output_names``: see
        :class:`surrogates.protocol.Surrogate`. The paper's model is the default: no transforms.
    """

    supports = {"return_std": False}
    family = "rsm"

    def __init__(self, basis="seed23", ridge=0.0, log_inputs=None, asinh_inputs=None, log_outputs=None,
                 per_load_outputs=None, mirror_input=None, odd_outputs=("friction",),
                 extrapolation="warn", box=None, box_tol=1e-6, input_names=None, output_names=None):
        self._store_params(locals())

    def _fit(self, Z, T):
        if not (np.isfinite(self.ridge) and self.ridge >= 0.0):
            raise ValueError(f"ridge must be non-negative and finite, {self.ridge!r} was given")
        self.exponents_ = basis_exponents(self.basis, Z.shape[1])
        A = design_matrix(Z, self.exponents_)
        n_terms = A.shape[1]
        if A.shape[0] < n_terms and self.ridge == 0.0:
            raise ValueError(f"the {self.basis!r} basis has {n_terms} terms and needs at least as many "
                             f"training points, n_samples = {A.shape[0]} were given")
        rhs = T
        if self.ridge > 0.0:
            A = np.vstack([A, np.sqrt(self.ridge) * np.eye(n_terms)])
            rhs = np.vstack([T, np.zeros((n_terms, T.shape[1]))])
        coef, _, rank, sv = scipy.linalg.lstsq(A, rhs, lapack_driver="gelsd")
        self.coef_ = np.ascontiguousarray(coef)
        self.rank_ = int(rank)
        self.condition_number_ = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")

    def _predict(self, Z, return_std):
        return design_matrix(Z, self.exponents_) @ self.coef_, None

    def _get_state(self):
        return {"exponents": self.exponents_, "coef": self.coef_}

    def _set_state(self, arrays):
        self.exponents_ = np.asarray(arrays["exponents"], dtype=np.int64)
        self.coef_ = np.asarray(arrays["coef"], dtype=float)

    @property
    def terms_(self) -> list[str]:
        """Names of the fitted terms in coefficient order."""
        self._check_fitted()
        return term_names(self.exponents_, self.input_names_)

    def coefficients(self) -> np.ndarray:
        """Coefficients of the fitted polynomial in the unscaled (but possibly log-transformed) inputs and
        the (possibly log-transformed) outputs, shape (n_terms, n_outputs), rows in :attr:`terms_` order.

        The scaled polynomial in ``z_i = (u_i - c_i) / h_i`` is expanded binomially; both bases contain every
        monomial dividing one of their terms, so the expansion stays in the basis.
        """
        self._check_fitted()
        E = self.exponents_
        index = {tuple(e): k for k, e in enumerate(E)}
        C = self.coef_ * self.y_std_
        out = np.zeros_like(C)
        c, h = self.x_center_, self.x_half_range_
        for k, e in enumerate(E):
            # prod_i ((u_i - c_i)/h_i)^e_i = prod_i sum_j comb(e_i, j) u_i^j (-c_i)^(e_i-j) / h_i^e_i
            ranges = [range(p + 1) for p in e]
            for js in itertools.product(*ranges):
                factor = 1.0
                for p, j, ci, hi in zip(e, js, c, h, strict=True):
                    factor *= comb(int(p), j) * (-ci) ** (int(p) - j) / hi ** int(p)
                out[index[tuple(js)]] += factor * C[k]
        out[index[tuple([0] * E.shape[1])]] += self.y_mean_
        return out
