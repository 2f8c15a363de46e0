"""The reference's sparse factorisations solve, and count negative eigenvalues, on either backend.

The matrices are built with a known spectrum (Q diag(λ) Qᵀ with a sparse
orthogonal Q: Givens rotations on disjoint index pairs), so both the solution
and the inertia are known independently of the factorisation.
"""

import numpy as np
import pytest
import scipy.sparse as sp

from reference_fem import linalg
from reference_fem.linalg import SymmetricSolver

BACKENDS = ["superlu", pytest.param("cholmod", marks=pytest.mark.skipif(
    not linalg.cholmod_available(), reason="scikit-sparse not installed"))]


def _known_spectrum(eigs, seed=0):
    """Sparse symmetric K = Q diag(eigs) Qᵀ; Q rotates disjoint pairs of coordinates by random angles."""
    n = len(eigs)
    rng = np.random.default_rng(seed)
    perm = rng.permutation(n)
    Q = sp.lil_matrix((n, n))
    for a, b in zip(perm[0::2], perm[1::2]):
        c, s = np.cos(th := rng.uniform(0, np.pi)), np.sin(th)
        Q[a, a], Q[a, b], Q[b, a], Q[b, b] = c, -s, s, c
    if n % 2:
        Q[perm[-1], perm[-1]] = 1.0
    Q = sp.csr_matrix(Q)
    return sp.csr_matrix(Q @ sp.diags(eigs) @ Q.T), Q


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n_neg", [0, 1, 3])
def test_solution_and_inertia_match_the_known_spectrum(backend, n_neg):
    rng = np.random.default_rng(1)
    eigs = rng.uniform(1.0, 10.0, 41)
    eigs[:n_neg] *= -1
    K, Q = _known_spectrum(eigs)
    b = rng.standard_normal(41)
    x_exact = Q @ ((Q.T @ b) / eigs)
    f = SymmetricSolver(backend).factor(K)
    np.testing.assert_allclose(f.solve(b), x_exact, rtol=1e-10, atol=1e-12)  # well conditioned: round-off
    assert f.n_negative == n_neg
    assert f.positive_definite == (n_neg == 0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_refactorisation_reuses_the_pattern_and_earlier_factors_stay_valid(backend):
    eigs = np.linspace(1.0, 5.0, 30)
    K1, _ = _known_spectrum(eigs)
    K2 = K1.copy()
    K2.data *= 2.0  # same pattern, other values
    solver = SymmetricSolver(backend)
    f1, f2 = solver.factor(K1), solver.factor(K2)
    b = np.arange(1.0, 31.0)
    np.testing.assert_allclose(K1 @ f1.solve(b), b, rtol=1e-10)
    np.testing.assert_allclose(K2 @ f2.solve(b), b, rtol=1e-10)


def test_the_environment_selects_the_backend_and_a_missing_cholmod_falls_back(monkeypatch):
    monkeypatch.setenv(linalg.ENV_VAR, "superlu")
    assert linalg.default_backend() == "superlu"
    monkeypatch.setenv(linalg.ENV_VAR, "umfpack")
    with pytest.raises(ValueError, match=linalg.ENV_VAR):
        linalg.default_backend()
    monkeypatch.delenv(linalg.ENV_VAR)
    monkeypatch.setattr(linalg, "cholmod_available", lambda: False)
    assert linalg.default_backend() == "superlu"
    with pytest.raises(ValueError, match="backend"):
        SymmetricSolver("mumps")


@pytest.mark.skipif(not linalg.cholmod_available(), reason="scikit-sparse not installed")
def test_a_reference_solve_gives_the_same_force_with_either_backend():
    from reference_fem import build_strip_mesh, solve_reference

    mesh = build_strip_mesh(20e-3, 1e-3, 20e6, 0.4, 20e-3, mesh_size=0.5e-3)
    forces = [solve_reference(mesh, [1], disp=[[2e-3]], backend=b, keep_field=False).forces_N[0, 0]
              for b in ("cholmod", "superlu")]
    # both converge to rtol = 1e-9 of the internal force scale: the forces agree far below that
    assert forces[0] == pytest.approx(forces[1], rel=1e-7)
