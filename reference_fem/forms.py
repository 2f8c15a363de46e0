"""The weak forms as scikit-fem ``LinearForm``/``BilinearForm`` (hand-written stress and tangent).

skfem's ``NonlinearForm`` needs JAX, so the residual and the tangent are
written out by hand. The deformation gradient is evaluated once per Newton
iteration (``Basis.interpolate``) and the stress P and tangent A = ∂P/∂F
(material.py) are passed in as fields ``w["P"]``, ``w["A"]``; a form body is
evaluated once per pair of basis functions, so it does nothing but the
contraction:

    f_int(v) = ∫ b P : ∇v dX,      K(u, v) = ∫ b ∇v : A : ∇u dX.

These forms are the readable statement of the discretisation. The solver
uses the numerically identical batched kernel in ``assembly.py`` (one set of
12×12 element matrices per iteration and a fixed sparsity pattern), which is
several times faster on the default mesh (skfem form 0.35 s vs batched
0.1 s per tangent); ``tests/test_reference_tangent.py`` checks that the two
agree to round-off.
"""

from __future__ import annotations

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import ddot, grad

from .assembly import INTORDER
from .material import stress_and_tangent
from .mesh import ReferenceMesh

__all__ = ["internal_force_form", "tangent_form", "assemble_with_skfem_forms", "vector_basis"]


@LinearForm
def internal_force_form(v, w):
    """∫ P : ∇v (per unit thickness); P passed as field ``w["P"]`` (2, 2, n_elem, n_qp)."""
    return ddot(w["P"], grad(v))


@BilinearForm
def tangent_form(u, v, w):
    """∫ ∇v : A : ∇u (per unit thickness); A passed as field ``w["A"]`` (2, 2, 2, 2, n_elem, n_qp)."""
    return np.einsum("iJkL...,kL...,iJ...->...", w["A"], grad(u), grad(v))


def vector_basis(mesh: ReferenceMesh):
    """skfem ``Basis`` of ``ElementVector(ElementTriP2())`` on the mesh (DOF 2·s + i)."""
    from skfem import Basis, ElementTriP2, ElementVector

    return Basis(mesh.skfem_mesh(), ElementVector(ElementTriP2()), intorder=INTORDER)


def assemble_with_skfem_forms(
    mesh: ReferenceMesh, u: np.ndarray, material: str = "neo-hookean", plane: str = "stress", basis=None,
    f: float | None = None,
):
    """Internal force [N] and tangent [N/m] at displacement u [m] through skfem forms.

    ``plane``/``f``: the idealisation and its plane-strain weight (``material.stress_and_tangent``).

    Returns
    -------
    f_int : (n_dof,) ndarray
    K : (n_dof, n_dof) scipy.sparse.csr_matrix
    """
    vb = vector_basis(mesh) if basis is None else basis
    gradu = vb.interpolate(u).grad  # (2, 2, n_elem, n_qp), computed once
    F = np.moveaxis(gradu, (0, 1), (-2, -1)) + np.eye(2)
    state = stress_and_tangent(F, mesh.E, mesh.nu, material, plane, f=f)
    P = np.moveaxis(state.P, (-2, -1), (0, 1))
    A = np.moveaxis(state.A, (-4, -3, -2, -1), (0, 1, 2, 3))
    f = mesh.b * internal_force_form.assemble(vb, P=P)
    K = mesh.b * tangent_form.assemble(vb, A=A)
    return f, K.tocsr()
