"""Symmetric sparse solves of the 3D tangent with its stability verdict: CHOLMOD, SuperLU as the fallback.

The symbolic analysis (fill-reducing ordering, elimination tree) is done
once per sparsity pattern and reused (``cholesky_inplace``) at every
factorisation. Two CHOLMOD methods, the same verdict:

``"llt"``
    Supernodal LLᵀ. It exists only for a positive definite matrix, so its
    success is the verdict (``n_negative == 0``); where it fails (past a
    limit point under force control, on an unstable branch), SuperLU in
    symmetric mode with diagonal pivots factorises instead and counts the
    negative pivots where it kept every pivot on the diagonal (else the
    count is None, unknown).
``"ldlt"``
    Simplicial LDLᵀ without pivoting: succeeds on an indefinite matrix too,
    and its negative pivots are the exact count of negative eigenvalues
    (Sylvester's law of inertia, the factorisation being a congruence). A
    zero pivot sends the matrix to SuperLU as above.

On the quick finger (130 570 free unknowns, 6.6 M lower-triangle entries,
20 M in the factor, 4 GFlop) with the reference BLAS that the system's
CHOLMOD links, the numeric LDLᵀ takes 1.9–2.1 s and the supernodal LLᵀ
2.3–2.4 s (one shared core; with OpenBLAS the supernodal one takes 1.2 s), so
``solver.py`` uses ``"ldlt"``: the exact inertia costs nothing there.
Without scikit-sparse, SuperLU does everything.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from .assembly import LowerPattern

__all__ = ["Factor", "SymmetricSolver", "METHODS"]

log = logging.getLogger(__name__)

METHODS = ("llt", "ldlt")

try:  # optional: built against SuiteSparse
    from sksparse.cholmod import CholmodError, CholmodNotPositiveDefiniteError, analyze
except ImportError:  # pragma: no cover - depends on the machine
    analyze = None
    CholmodError = CholmodNotPositiveDefiniteError = None


@dataclass(frozen=True, eq=False)
class Factor:
    """A factorised symmetric matrix: ``factor(rhs)`` solves, rhs of shape (n,) or (n, k).

    Attributes
    ----------
    n_negative : int or None
        Negative eigenvalues of the matrix (0: positive definite; None: unknown).
    backend : {"cholmod-llt", "cholmod-ldlt", "superlu"}
    """

    solve: object
    n_negative: int | None
    backend: str
    owner: object = None
    generation: int = 0

    @property
    def current(self) -> bool:
        """False once its solver has factorised again (CHOLMOD's factor is overwritten in place)."""
        return self.owner is None or self.owner.generation == self.generation

    def __call__(self, rhs: np.ndarray) -> np.ndarray:
        if not self.current:
            raise RuntimeError("this factor was overwritten by a later factorisation of its solver")
        return self.solve(rhs)

    @property
    def positive_definite(self) -> bool | None:
        return None if self.n_negative is None else self.n_negative == 0


class SymmetricSolver:
    """Factorise Tᵀ K T from pattern data; owns the CHOLMOD symbolic analysis of one pattern.

    Parameters
    ----------
    pattern : LowerPattern
    use_cholmod : bool
        False: SuperLU only.
    method : {"llt", "ldlt"}
        The CHOLMOD factorisation (module docstring).

    A CHOLMOD factorisation overwrites the previous one in place (no copy of the 20 M-entry
    factor): only the latest ``Factor`` solves, an earlier one raises (``Factor.current``).
    """

    def __init__(self, pattern: LowerPattern, use_cholmod: bool = True, method: str = "llt"):
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.pattern = pattern
        self.method = method
        self._symbolic = None
        self.use_cholmod = use_cholmod and analyze is not None
        self.last_backend = ""
        self.generation = 0

    def factor(self, data: np.ndarray) -> Factor:
        """The factor of the matrix with lower-triangle values ``data`` (nnz,) [N/m]."""
        f = self._cholmod(data) if self.use_cholmod else None
        if f is None:
            f = _superlu(self.pattern.full(data))
        self.last_backend = "cholmod" if f.backend.startswith("cholmod") else f.backend
        return f

    def _cholmod(self, data: np.ndarray) -> Factor | None:
        Kl = self.pattern.lower(data)
        if self._symbolic is None:
            mode, ordering = ("supernodal", "default") if self.method == "llt" else ("simplicial", "amd")
            self._symbolic = analyze(Kl, mode=mode, ordering_method=ordering)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # CHOLMOD warns on a zero pivot: treat it as a failure
                self._symbolic.cholesky_inplace(Kl)
                self.generation += 1
                if self.method == "llt":
                    return Factor(self._symbolic.solve_A, 0, "cholmod-llt", self, self.generation)
                D = self._symbolic.D()
        except CholmodNotPositiveDefiniteError:
            self.generation += 1
            log.info("tangent not positive definite: SuperLU instead of CHOLMOD LLᵀ")
            return None
        except (CholmodError, Warning) as exc:
            self.generation += 1
            log.info("CHOLMOD LDLᵀ failed (%s): SuperLU instead", exc)
            return None
        if not np.all(np.isfinite(D)) or np.any(D == 0):
            return None
        return Factor(self._symbolic.solve_A, int(np.count_nonzero(D < 0)), "cholmod-ldlt", self, self.generation)


def _superlu(K) -> Factor:
    lu = spla.splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    n_neg = int(np.count_nonzero(lu.U.diagonal() < 0)) if np.array_equal(lu.perm_r, lu.perm_c) else None
    return Factor(solve=lu.solve, n_negative=n_neg, backend="superlu")
