"""The element tangent K_t is the derivative of F_int (Crisfield's geometric terms included)."""

import numpy as np
import pytest

from corot import assemble_sparse, assemble_vector, evaluate, from_design
from corot import PathControls
from geometry import FinRayDesign


def fd_tangent(model, u, h=1e-7):
    K = np.zeros((model.n_dof, model.n_dof))
    for j in range(model.n_dof):
        e = np.zeros(model.n_dof)
        e[j] = h
        K[:, j] = (assemble_vector(model, evaluate(model, u + e, False).F_int)
                   - assemble_vector(model, evaluate(model, u - e, False).F_int)) / (2 * h)
    return K


@pytest.mark.parametrize(
    "length_model, shear, axial, contact_point",
    [("none", False, "linear", "centre"), ("rigid", False, "linear", "centre"), ("rigid", True, "linear", "centre"),
     ("none", True, "linear", "centre"), ("rigid", True, "neo-hookean", "centre"),
     ("rigid", True, "neo-hookean", "face")],  # face: rigid offsets at the contact nodes (Tᵀ·K·T − r·f)
)
def test_finger_tangent_matches_central_differences(length_model, shear, axial, contact_point):
    model = from_design(FinRayDesign(), mesh="sparse", length_model=length_model, mu=0.7, shear=shear, axial=axial,
                        contact_point=contact_point)
    rng = np.random.default_rng(3)
    # a large, smooth deformation: a few mm and ~0.3 rad
    u = np.zeros(model.n_dof)
    u[0::3] = 4e-3 * np.sin(model.X[:, 1] * 40)
    u[1::3] = 2e-3 * np.cos(model.X[:, 0] * 60)
    u[2::3] = 0.3 * np.sin(model.X[:, 1] * 30) + rng.normal(scale=0.01, size=model.n_node)
    u[model.fixed] = 0
    K = assemble_sparse(model, evaluate(model, u).K_t).toarray()
    K_fd = fd_tangent(model, u)
    scale = np.abs(K).max()
    assert np.abs(K - K_fd).max() < 1e-6 * scale
    # and the geometric part matters at this state: K differs from the tangent at u = 0
    K0 = assemble_sparse(model, evaluate(model, np.zeros_like(u)).K_t).toarray()
    assert np.abs(K - K0).max() > 1e-3 * scale


def test_paper_substitution_tangent_is_the_papers_not_the_exact_derivative():
    # Eq. (6) substitutes L - 2R_m into B; the paper's Algorithm 2 is then only
    # an approximation of dF_int/du. The deviation is of order R_m/L, which we
    # state rather than hide.
    model = from_design(FinRayDesign(), mesh="sparse", length_model="paper", mu=1.0, shear=False, axial="linear", contact_point="centre",
                        cut_tangent="paper")
    u = np.zeros(model.n_dof)
    u[0::3] = 3e-3 * np.sin(model.X[:, 1] * 40)
    u[model.fixed] = 0
    K = assemble_sparse(model, evaluate(model, u).K_t).toarray()
    K_fd = fd_tangent(model, u)
    rel = np.abs(K - K_fd).max() / np.abs(K).max()
    assert rel > 1e-3


@pytest.mark.parametrize("length_model", ["paper", "joint"])
def test_cut_models_take_the_exact_tangent_and_reach_the_same_equilibrium_quadratically(length_model):
    from corot import sense

    exact = from_design(FinRayDesign(), mesh="dense", length_model=length_model, mu=0.5, shear=False,
                        axial="linear", contact_point="centre")
    literal = from_design(FinRayDesign(), mesh="dense", length_model=length_model, mu=0.5, shear=False,
                          axial="linear", contact_point="centre",
                          cut_tangent="paper")
    assert exact.fd_tangent and not literal.fd_tangent
    u = np.zeros(exact.n_dof)
    u[0::3] = 3e-3 * np.sin(exact.X[:, 1] * 40)
    u[2::3] = 0.2 * np.cos(exact.X[:, 0] * 50)
    u[exact.fixed] = 0
    K = assemble_sparse(exact, evaluate(exact, u).K_t).toarray()
    K_fd = fd_tangent(exact, u)  # global differences, another step
    assert np.abs(K - K_fd).max() < 1e-5 * np.abs(K).max()
    assert np.abs(K - K.T).max() > 1e-4 * np.abs(K).max()  # Eq. 6 has no strain energy: K is not symmetric
    a = sense(exact, (5,), (6e-3,), controls=PathControls.of(n_inc=2, tol=1e-10))
    b = sense(literal, (5,), (6e-3,), controls=PathControls.of(n_inc=2, tol=1e-10, backend="numpy"))
    assert a.converged and b.converged
    assert a.forces_N[0] == pytest.approx(b.forces_N[0], rel=1e-8)  # the same equilibrium
    assert a.solve.n_iter.max() <= 5 < b.solve.n_iter.min()  # quadratic against linear convergence
