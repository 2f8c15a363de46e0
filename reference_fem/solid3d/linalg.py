"""Symmetric sparse solves: CHOLMOD (symbolic analysis once per pattern) with SuperLU as the fallback.

CHOLMOD (scikit-sparse) factorises the lower triangle of the SPD tangent;
the fill-reducing analysis is done once per sparsity pattern and reused
(``cholesky_inplace``) at every Newton iteration. When scikit-sparse is not
installed, or the tangent is not positive definite (past a limit point of
the load path under force control, or on an unstable branch), SuperLU
factorises the full symmetric matrix instead.
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse.linalg as spla

from .assembly import LowerPattern

__all__ = ["SymmetricSolver"]

log = logging.getLogger(__name__)

try:  # optional: built against SuiteSparse
    from sksparse.cholmod import CholmodNotPositiveDefiniteError, analyze
except ImportError:  # pragma: no cover - depends on the machine
    analyze = None
    CholmodNotPositiveDefiniteError = None


class SymmetricSolver:
    """Factorise Tᵀ K T from pattern data and solve; owns the CHOLMOD symbolic analysis of one pattern."""

    def __init__(self, pattern: LowerPattern, use_cholmod: bool = True):
        self.pattern = pattern
        self._symbolic = None
        self.use_cholmod = use_cholmod and analyze is not None
        self.last_backend = ""

    def factor(self, data: np.ndarray):
        """A callable rhs -> K⁻¹ rhs for the matrix with lower-triangle values ``data``."""
        if self.use_cholmod:
            Kl = self.pattern.lower(data)
            if self._symbolic is None:
                self._symbolic = analyze(Kl, mode="supernodal", ordering_method="default")
            try:
                self._symbolic.cholesky_inplace(Kl)
                self.last_backend = "cholmod"
                return self._symbolic.solve_A
            except CholmodNotPositiveDefiniteError:
                log.info("tangent not positive definite: SuperLU instead of CHOLMOD")
        lu = spla.splu(self.pattern.full(data), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        self.last_backend = "superlu"
        return lu.solve
