"""The 3D solid's reduced tangent Tᵀ K T is the derivative of its reduced residual Tᵀ f_int."""

import numpy as np
import pytest

from reference_fem import build_strip_mesh
from reference_fem.solid3d import extrude, pad_problem
from reference_fem.solid3d import neo_hookean_3d
from reference_fem.solid3d.assembly import element_matvec, evaluate, generic_tangent


@pytest.fixture(scope="module")
def problem():
    m2 = build_strip_mesh(6e-3, 1e-3, 2e7, 0.4, 4e-3, mesh_size=0.5e-3)
    return pad_problem(extrude(m2, n_layer=2, grading=2.0), [1])


def test_reduced_tangent_matches_central_differences(problem):
    pb = problem
    rng = np.random.default_rng(11)
    # a large-deformation state: the linear response to a tip force scaled to a 2 mm push
    # (rotations of ~0.5 rad, where the geometric stiffness matters), plus 2 µm noise
    ev0 = evaluate(pb.mesh, np.zeros(pb.mesh.n_dof))
    rhs = np.zeros(pb.n_red)
    rhs[pb.i_u0] = 1.0
    q = pb.factor("force", ev0.Ke)(rhs)
    q = q * 2e-3 / q[pb.i_u0[0]] + 2e-6 * rng.standard_normal(pb.n_red)
    ev = evaluate(pb.mesh, pb.T @ q)
    assert ev.state.J.min() > 0.5 and np.abs(ev.F - np.eye(3)).max() > 0.2
    K = pb.solver("force").pattern.full(pb.solver("force").pattern.data(ev.Ke))
    for _ in range(3):
        v = rng.standard_normal(pb.n_red) * 1e-4
        eps = 1e-4  # relative step on v: truncation O(eps²) ~ 1e-8
        rp = pb.Tt @ evaluate(pb.mesh, pb.T @ (q + eps * v), tangent=False).f
        rm = pb.Tt @ evaluate(pb.mesh, pb.T @ (q - eps * v), tangent=False).f
        fd = (rp - rm) / (2 * eps)
        Kv = K @ v
        assert np.linalg.norm(Kv - fd) <= 1e-6 * np.linalg.norm(fd)
        # the element-wise product used by the predictor is the same operator
        assert np.allclose(pb.Tt @ element_matvec(pb.mesh, ev.Ke, pb.T @ v), Kv, rtol=0, atol=1e-10 * np.abs(Kv).max())


def test_rigid_translation_gives_no_internal_force(problem):
    pb = problem
    u = np.tile([1e-3, -2e-3, 0.0], pb.mesh.n_dof // 3)
    f = evaluate(pb.mesh, u, tangent=False).f
    assert np.abs(f).max() < 1e-12


def test_closed_form_element_tangent_equals_the_generic_contraction(problem):
    pb = problem
    rng = np.random.default_rng(2)
    ev0 = evaluate(pb.mesh, np.zeros(pb.mesh.n_dof))
    rhs = np.zeros(pb.n_red)
    rhs[pb.i_u0] = 1.0
    q = pb.factor("force", ev0.Ke)(rhs)
    q = q * 2e-3 / q[pb.i_u0[0]] + 2e-6 * rng.standard_normal(pb.n_red)
    ev = evaluate(pb.mesh, pb.T @ q)
    A = neo_hookean_3d(ev.F, pb.mesh.base.E, pb.mesh.base.nu).A
    Kg = generic_tangent(pb.mesh, A)
    # the same sums in another order: round-off only
    assert np.allclose(ev.Ke, Kg, rtol=0, atol=1e-11 * np.abs(Kg).max())


def test_superlu_fallback_solves_the_same_system(problem):
    from reference_fem.solid3d.linalg import SymmetricSolver

    pb = problem
    ev = evaluate(pb.mesh, np.zeros(pb.mesh.n_dof))
    pattern = pb.solver("force").pattern
    data = pattern.data(ev.Ke)
    K = pattern.full(data)
    rhs = np.random.default_rng(4).standard_normal(pb.n_red)
    for use_cholmod, sign in ((True, 1.0), (False, 1.0), (True, -1.0)):
        s = SymmetricSolver(pattern, use_cholmod=use_cholmod)
        x = s.factor(sign * data)(rhs)
        # a negative definite matrix is not for CHOLMOD: SuperLU takes it
        assert s.last_backend == ("cholmod" if use_cholmod and sign > 0 and s.use_cholmod else "superlu")
        assert np.linalg.norm(sign * (K @ x) - rhs) <= 1e-8 * np.linalg.norm(rhs)
