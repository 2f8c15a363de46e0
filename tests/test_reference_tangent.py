"""The hand-written tangent is the derivative of the residual."""

import numpy as np
import pytest

from reference_fem import build_strip_mesh, stress_and_tangent
from reference_fem.assembly import discretise, evaluate
from reference_fem.forms import assemble_with_skfem_forms
from reference_fem.solver import pad_system


@pytest.fixture(scope="module")
def strip():
    return build_strip_mesh(4e-3, 1e-3, 2e7, 0.4, 20e-3, mesh_size=0.5e-3)


CASES = [("neo-hookean", "stress"), ("neo-hookean", "strain"), ("svk", "stress"), ("svk", "strain")]


@pytest.mark.parametrize("material,plane", CASES)
def test_material_tangent_matches_finite_differences(material, plane):
    rng = np.random.default_rng(1)
    F = np.eye(2) + 0.25 * rng.standard_normal((20, 2, 2))
    F = F[np.linalg.det(F) > 0.3]
    st = stress_and_tangent(F, 2e7, 0.4, material, plane)
    eps = 1e-7
    A_fd = np.zeros_like(st.A)
    for k in range(2):
        for L in range(2):
            dF = np.zeros((2, 2))
            dF[k, L] = eps
            Pp = stress_and_tangent(F + dF, 2e7, 0.4, material, plane, tangent=False).P
            Pm = stress_and_tangent(F - dF, 2e7, 0.4, material, plane, tangent=False).P
            A_fd[..., k, L] = (Pp - Pm) / (2 * eps)
    # central differences: O(eps²) truncation, ~1e-9 relative round-off
    assert np.abs(A_fd - st.A).max() <= 1e-6 * np.abs(st.A).max()


@pytest.mark.parametrize("material,plane", CASES)
def test_reduced_tangent_matches_finite_differences(strip, material, plane):
    """Tᵀ K T against central differences of Tᵀ f_int (pads included)."""
    ps = pad_system(strip, [1], "pad")
    disc = ps.disc
    rng = np.random.default_rng(2)
    # a finite deformation: bending-like field plus noise, pad tilted
    X = disc.doflocs
    u = np.zeros(disc.n_dof)
    u[0::2] = 0.2 * X[:, 1] ** 2 / 4e-3
    u[1::2] = -0.05 * X[:, 0] * X[:, 1] / 4e-3
    import scipy.sparse.linalg as spla

    q = spla.spsolve((ps.Tt @ ps.T).tocsc(), ps.Tt @ u)  # least-squares fit of u by T q
    q += 1e-5 * rng.standard_normal(ps.n_red)
    _, _, f, Ke = evaluate(disc, ps.T @ q, strip.E, strip.nu, material, plane)
    K = ps.pattern.matrix(Ke).toarray()
    eps = 1e-9  # [m], displacements are ~1e-4 m
    cols = rng.choice(ps.n_red, 25, replace=False)
    cols = np.union1d(cols, np.concatenate([ps.i_u0, ps.i_phi]))
    for j in cols:
        dq = np.zeros(ps.n_red)
        dq[j] = eps
        fp = ps.Tt @ evaluate(disc, ps.T @ (q + dq), strip.E, strip.nu, material, plane, tangent=False)[2]
        fm = ps.Tt @ evaluate(disc, ps.T @ (q - dq), strip.E, strip.nu, material, plane, tangent=False)[2]
        col_fd = (fp - fm) / (2 * eps)
        # relative to the column's scale: round-off in f_int (~1e-16·|f|/eps) dominates
        assert np.abs(col_fd - K[:, j]).max() <= 1e-5 * np.abs(K[:, j]).max()
    # a hyperelastic tangent is symmetric
    assert np.abs(K - K.T).max() <= 1e-10 * np.abs(K).max()


def test_batched_kernel_matches_skfem_forms(strip):
    disc = discretise(strip)
    X = disc.doflocs
    u = np.zeros(disc.n_dof)
    u[0::2] = 0.3 * X[:, 1] ** 2 / 4e-3
    u[1::2] = 0.02 * X[:, 0]
    _, _, f, Ke = evaluate(disc, u, strip.E, strip.nu, "neo-hookean", "stress")
    import scipy.sparse as sp

    rows = np.repeat(disc.edofs, 12, axis=1).ravel()
    cols = np.tile(disc.edofs, (1, 12)).ravel()
    K = sp.csr_matrix((Ke.ravel(), (rows, cols)), shape=(disc.n_dof, disc.n_dof))
    f_sk, K_sk = assemble_with_skfem_forms(strip, u, "neo-hookean", "stress")
    assert np.abs(f - f_sk).max() <= 1e-12 * np.abs(f).max()
    assert abs(K - K_sk).max() <= 1e-12 * abs(K).max()


def test_rigid_motion_gives_zero_internal_force(strip):
    disc = discretise(strip)
    X = disc.doflocs
    t = 0.7  # [rad] a large rotation plus a translation
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    u = (X @ R.T - X + np.array([1e-3, -2e-3])).ravel()
    for material in ("neo-hookean", "svk"):
        f = evaluate(disc, u, strip.E, strip.nu, material, "stress", tangent=False)[2]
        assert np.abs(f).max() < 1e-9 * strip.E * strip.b * 1e-3
