"""Assembly of element forces and tangents into global vectors and reduced banded systems.

The free-DOF tangent is assembled straight into LAPACK band storage with a
precomputed scatter index (one ``np.bincount``), in a reverse Cuthill–McKee
ordering, and factored by LAPACK's banded Cholesky (pbtrf/pbtrs), with the
banded LU (gbsv) where the matrix is not positive definite or not symmetric
(the central-difference tangent of literal Eq. 6 cuts). A failed Cholesky
is a free stability signal: at an equilibrium, K_ff not positive definite
means the state is unstable under the given control. On the dense finger
(198 free DOFs, bandwidth 17) one assemble-and-solve took 210 µs through
``scipy.linalg.solve_banded`` and about 90 µs calling gbsv directly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from ._lapack import flapack

from .element import ElementState, element_state
from .model import FrameModel, dof_label

__all__ = ["evaluate", "assemble_vector", "assemble_sparse", "BandedSystem", "SingularTangent"]


class SingularTangent(RuntimeError):
    """The reduced tangent is singular (a mechanism, or a limit point)."""


def evaluate(model: FrameModel, u: np.ndarray, tangent: bool = True) -> ElementState:
    """Element state at global displacements ``u`` (n_dof,) (paper Algorithms 1 and 2).

    For a model with ``fd_tangent`` (literal Eq. 6 cuts, ``cut_tangent="exact"``)
    the element tangent is the central difference of the element internal
    force, all elements at once: steps of 1e-6·L0 in translation and 1e-6 rad
    in rotation (truncation error about 1e-12 relative, round-off about 1e-10).
    """
    p = u[model.dofs]
    if not (tangent and model.fd_tangent):
        return element_state(model.constants, p, tangent=tangent)
    ec = model.constants
    st = element_state(ec, p, tangent=False)
    K = np.empty((len(p), 6, 6))
    h_t = 1e-6 * ec.L0
    for j in range(6):
        h = h_t if j % 3 != 2 else np.full(len(p), 1e-6)
        dp = np.zeros_like(p)
        dp[:, j] = h
        Fp = element_state(ec, p + dp, tangent=False).F_int
        Fm = element_state(ec, p - dp, tangent=False).F_int
        K[:, :, j] = (Fp - Fm) / (2 * h[:, None])
    return dataclasses.replace(st, K_t=K)


def assemble_vector(model: FrameModel, F_e: np.ndarray) -> np.ndarray:
    """Sum element vectors (n_elem, 6) into a global vector (n_dof,)."""
    return np.bincount(model.dofs.ravel(), weights=F_e.ravel(), minlength=model.n_dof)


def assemble_sparse(model: FrameModel, K_e: np.ndarray):
    """Global sparse (CSR) matrix from element matrices (n_elem, 6, 6)."""
    from scipy.sparse import coo_matrix  # only here: scipy.sparse costs a one-shot call 0.1-0.4 s to import

    d = model.dofs
    rows = np.broadcast_to(d[:, :, None], K_e.shape).ravel()
    cols = np.broadcast_to(d[:, None, :], K_e.shape).ravel()
    return coo_matrix((K_e.ravel(), (rows, cols)), shape=(model.n_dof, model.n_dof)).tocsr()


def matvec_elements(model: FrameModel, K_e: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Global K·v computed element by element (no global matrix)."""
    return assemble_vector(model, np.einsum("eij,ej->ei", K_e, v[model.dofs]))


class BandedSystem:
    """The tangent restricted to a set of free DOFs, in band storage.

    Parameters
    ----------
    model : FrameModel
    free : (n_dof,) bool mask of the unknown DOFs
    """

    def __init__(self, model: FrameModel, free: np.ndarray):
        order = model.dof_order
        free_ordered = order[free[order]]
        self.free_dofs = free_ordered  # global index of each reduced unknown
        nf = len(free_ordered)
        pos = np.full(model.n_dof, -1, dtype=np.int64)
        pos[free_ordered] = np.arange(nf)
        pe = pos[model.dofs]
        I = np.broadcast_to(pe[:, :, None], (model.n_elem, 6, 6))
        J = np.broadcast_to(pe[:, None, :], (model.n_elem, 6, 6))
        keep = ((I >= 0) & (J >= 0)).ravel()
        I, J = I.ravel()[keep], J.ravel()[keep]
        self.kl = self.ku = int(np.max(np.abs(I - J))) if len(I) else 0
        self.n = nf
        # LAPACK gbsv band storage: kl extra rows on top for the LU fill-in
        self._shape = (2 * self.kl + self.ku + 1, nf)
        self._index = (self.kl + self.ku + I - J) * nf + J
        self._keep = np.flatnonzero(keep)
        self._size = self._shape[0] * nf
        # the lower band for pbtrf: AB[i - j, j] = K[i, j], i >= j
        low = I >= J
        self._lkeep = self._keep[low]
        self._lindex = (I[low] - J[low]) * nf + J[low]
        self._lshape = (self.kl + 1, nf)
        self.symmetric = not model.fd_tangent  # the closed-form element tangent is symmetric

    def band(self, K_e: np.ndarray) -> np.ndarray:
        data = K_e.reshape(-1)[self._keep]
        return np.bincount(self._index, weights=data, minlength=self._size).reshape(self._shape)

    def lower_band(self, K_e: np.ndarray) -> np.ndarray:
        """The lower band of K_ff (kl + 1, n) in LAPACK storage, AB[i - j, j] = K[i, j] (symmetric tangents)."""
        data = K_e.reshape(-1)[self._lkeep]
        return np.bincount(self._lindex, weights=data, minlength=self._lshape[0] * self.n).reshape(self._lshape)

    def solve(self, K_e: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve K_ff x = rhs; ``rhs`` is (n_dof,) or (n_dof, k) in global numbering, result likewise."""
        return self.solve_info(K_e, rhs)[0]

    def solve_info(self, K_e: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`solve`, and the Cholesky factor (pbtrf storage) of K_ff, None if it was not positive definite."""
        b = rhs[self.free_dofs]
        spd = None
        x = None
        if self.symmetric:
            data = K_e.reshape(-1)[self._lkeep]
            ab = np.bincount(self._lindex, weights=data, minlength=self._lshape[0] * self.n).reshape(self._lshape)
            diag = ab[0].copy()
            c, info = flapack().dpbtrf(ab, lower=1, overwrite_ab=1)
            # a pivot L_kk² below 1e-12 of its diagonal entry counts as zero (as in corot.fast)
            if info == 0 and np.all(c[0] ** 2 > 1e-12 * np.abs(diag)):
                spd = c
                x, info = flapack().dpbtrs(c, b, lower=1)
        if x is None:
            _, _, x, info = flapack().dgbsv(self.kl, self.ku, self.band(K_e), b, overwrite_ab=1, overwrite_b=1)
        if info != 0:
            raise SingularTangent(self._where_singular(info))
        if not np.all(np.isfinite(x)):
            raise SingularTangent("the tangent stiffness is singular (non-finite solution)")
        out = np.zeros(rhs.shape)
        out[self.free_dofs] = x
        return out, spd

    def _where_singular(self, info: int) -> str:
        """The message of a zero LU pivot ``info`` (1-based, LAPACK gbsv): the node and DOF it belongs to."""
        if info < 0:  # an argument error of the LAPACK call: a defect, not a property of the frame
            return f"the banded solve was called wrongly (LAPACK gbsv info = {info})"
        g = int(self.free_dofs[info - 1])
        return (f"the tangent stiffness is singular at {dof_label(g)[:-1]}, LAPACK gbsv pivot {info}): "
                f"a mechanism there, or a critical point of the path")

    def solve_factor(self, factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve K_ff x = rhs with a Cholesky ``factor`` of :meth:`solve_info`."""
        x, info = flapack().dpbtrs(factor, rhs[self.free_dofs], lower=1)
        if info != 0 or not np.all(np.isfinite(x)):
            raise SingularTangent("the tangent stiffness is singular (non-finite solution)")
        out = np.zeros(rhs.shape)
        out[self.free_dofs] = x
        return out
