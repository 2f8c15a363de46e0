"""The element tangent K_t is the derivative of F_int (Crisfield's geometric terms included)."""

import numpy as np
import pytest

from corot import assemble_sparse, assemble_vector, evaluate, from_design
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
    "length_model, shear, axial",
    [("none", False, "linear"), ("rigid", False, "linear"), ("rigid", True, "linear"), ("none", True, "linear"),
     ("rigid", True, "neo-hookean")],
)
def test_finger_tangent_matches_central_differences(length_model, shear, axial):
    model = from_design(FinRayDesign(), mesh="sparse", length_model=length_model, mu=0.7, shear=shear, axial=axial)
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
    model = from_design(FinRayDesign(), mesh="sparse", length_model="paper", mu=1.0, shear=False)
    u = np.zeros(model.n_dof)
    u[0::3] = 3e-3 * np.sin(model.X[:, 1] * 40)
    u[model.fixed] = 0
    K = assemble_sparse(model, evaluate(model, u).K_t).toarray()
    K_fd = fd_tangent(model, u)
    rel = np.abs(K - K_fd).max() / np.abs(K).max()
    assert rel > 1e-3
