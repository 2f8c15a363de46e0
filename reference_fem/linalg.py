"""Sparse symmetric factorisations of the reference tangent, with its inertia.

The reduced tangent of the pad problem is symmetric, and its sparsity
pattern is fixed by the mesh and the pads, so the fill-reducing ordering
and the symbolic factorisation are computed once per pattern and only the
numeric factorisation is repeated per Newton iteration.

Backends
--------
``"cholmod"``
    CHOLMOD's simplicial LDLᵀ (scikit-sparse, installed by ``install.sh``
    against the system SuiteSparse), AMD ordering. It factorises without
    pivoting, so it also succeeds on an indefinite tangent.
``"superlu"``
    scipy's SuperLU with a minimum-degree ordering on Kᵀ + K in symmetric
    mode with diagonal pivots (``diag_pivot_thresh=0``): the fallback when
    scikit-sparse is absent or CHOLMOD fails (a zero pivot).

Both report the **inertia** that matters for stability: ``n_negative``, the
number of negative pivots. A factorisation P K Pᵀ = L D Lᵀ with a symmetric
permutation is a congruence, so by Sylvester's law of inertia the count of
negative pivots is the count of negative eigenvalues of K. Under
displacement control the free tangent of a stable equilibrium is positive
definite (``n_negative == 0``); a state with a negative pivot lies past a
limit or bifurcation point. SuperLU gives the count only where it kept
every pivot on the diagonal (row and column permutations equal); otherwise
``n_negative`` is None (unknown).

``FINRAY_LINEAR_SOLVER=superlu`` (or ``cholmod``) in the environment selects
the backend of new solvers explicitly.
"""

from __future__ import annotations

import functools
import logging
import os
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from geometry.interrupts import deferred_signals

__all__ = ["BACKENDS", "Factor", "SymmetricSolver", "default_backend", "cholmod_available"]

log = logging.getLogger(__name__)

BACKENDS = ("cholmod", "superlu")
ENV_VAR = "FINRAY_LINEAR_SOLVER"


def cholmod_available() -> bool:
    """True if scikit-sparse's CHOLMOD imports."""
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


def default_backend() -> str:
    """The backend new solvers use: ``$FINRAY_LINEAR_SOLVER``, else CHOLMOD when present, else SuperLU."""
    env = os.environ.get(ENV_VAR, "").strip().lower()
    if env:
        if env not in BACKENDS:
            raise ValueError(f"{ENV_VAR} must be one of {BACKENDS}, got {env!r}")
        if env == "cholmod" and not cholmod_available():
            raise ValueError(f"{ENV_VAR}=cholmod, but scikit-sparse (sksparse.cholmod) is not installed")
        return env
    return "cholmod" if cholmod_available() else "superlu"


@dataclass(frozen=True, eq=False)
class Factor:
    """A factorised symmetric matrix.

    Attributes
    ----------
    solve : callable
        ``solve(rhs)`` for rhs of shape (n,) or (n, k).
    n_negative : int or None
        Negative pivots, equal to the negative eigenvalues of the matrix
        (None where the backend cannot tell).
    backend : str
        Which backend produced it.
    """

    solve: object
    n_negative: int | None
    backend: str

    @property
    def positive_definite(self) -> bool | None:
        return None if self.n_negative is None else self.n_negative == 0


def _deferred(solve, b):
    """``solve(b)`` with Ctrl-C held off until CHOLMOD returns (``geometry.interrupts``)."""
    with deferred_signals():
        return solve(b)


def _superlu(K: sp.spmatrix) -> Factor:
    import scipy.sparse.linalg as spla

    lu = spla.splu(
        sp.csc_matrix(K),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    n_neg = None
    if np.array_equal(lu.perm_r, lu.perm_c):
        n_neg = int(np.count_nonzero(lu.U.diagonal() < 0))
    return Factor(solve=lu.solve, n_negative=n_neg, backend="superlu")


class SymmetricSolver:
    """Factorises symmetric matrices of one sparsity pattern, analysing the pattern once.

    Parameters
    ----------
    backend : {"cholmod", "superlu"}, optional
        Default ``default_backend()``.

    The first ``factor`` call fixes the pattern (CHOLMOD's ordering and
    symbolic factorisation); later calls must pass matrices of the same
    pattern (same ``indptr`` and ``indices``), as the pad problem's fixed
    assembly pattern guarantees. Each call returns an independent ``Factor``
    (earlier ones stay valid).
    """

    def __init__(self, backend: str | None = None):
        backend = default_backend() if backend is None else backend
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        self._symbolic = None

    def factor(self, K: sp.spmatrix) -> Factor:
        """Factorise K (symmetric, the fixed pattern); see ``Factor``."""
        if self.backend == "cholmod":
            f = self._cholmod(K)
            if f is not None:
                return f
        return _superlu(K)

    def _cholmod(self, K: sp.spmatrix) -> Factor | None:
        from sksparse.cholmod import CholmodError, analyze

        # CSR of a symmetric matrix read as CSC is the same matrix: no transpose needed
        A = sp.csc_matrix((K.data, K.indices, K.indptr), shape=K.shape) if sp.isspmatrix_csr(K) else sp.csc_matrix(K)
        try:
            with warnings.catch_warnings(), deferred_signals():  # Ctrl-C never inside CHOLMOD's callbacks
                warnings.simplefilter("error")  # CHOLMOD warns on a zero pivot: treat it as a failure
                if self._symbolic is None:
                    self._symbolic = analyze(A, mode="simplicial", ordering_method="amd")
                f = self._symbolic.cholesky(A)
                D = f.D()
        except (CholmodError, Warning) as exc:
            log.info("CHOLMOD LDLᵀ failed (%s); SuperLU instead", exc)
            return None
        if not np.all(np.isfinite(D)) or np.any(D == 0):
            return None
        return Factor(solve=functools.partial(_deferred, f.solve_A), n_negative=int(np.count_nonzero(D < 0)),
                      backend="cholmod")
