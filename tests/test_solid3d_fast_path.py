"""The 3D solver's fast factorisation (supernodal LLᵀ, its success the stability verdict) and its exact-inertia
one (simplicial LDLᵀ) agree: the same forces and the same verdict; both count negative eigenvalues exactly."""

import numpy as np
import pytest

from reference_fem import build_strip_mesh
from reference_fem.solid3d import extrude, pad_problem, solve_solid3d
from reference_fem.solid3d.assembly import evaluate
from reference_fem.solid3d.linalg import SymmetricSolver

pytest.importorskip("sksparse.cholmod")


@pytest.fixture(scope="module")
def strip():
    """A 6 mm strip, 1 mm thick and 4 mm deep, two layers over the half depth (1 821 free unknowns)."""
    return extrude(build_strip_mesh(6e-3, 1e-3, 2e7, 0.4, 4e-3, mesh_size=0.5e-3), n_layer=2, grading=2.0)


def test_fast_and_exact_inertia_paths_give_the_same_forces_and_verdict(strip):
    path = [[0.2e-3], [1e-3], [2e-3]]  # tip push to a third of the length: rotations of ~0.4 rad
    res = {m: solve_solid3d(strip, [1], disp=path, problem=pad_problem(strip, [1], method=m), stability=True)
           for m in ("llt", "ldlt")}
    for r in res.values():
        assert r.converged, r.message
    # the same equations to the same tolerance (rtol 1e-8 on the residual): forces agree far below that
    assert np.allclose(res["llt"].forces_N, res["ldlt"].forces_N, rtol=1e-9, atol=0)
    # a clamped strip pushed at its tip is stable: both call it so
    assert res["llt"].stable is True and res["ldlt"].stable is True


@pytest.mark.parametrize("method", ["llt", "ldlt"])
def test_negative_pivots_count_the_negative_eigenvalues(strip, method):
    pb = pad_problem(strip, [1], method=method)
    pattern = pb.solver("disp").pattern
    data = pattern.data(evaluate(strip, np.zeros(strip.n_dof)).Ke)
    K = pattern.full(data).toarray()
    lam = np.linalg.eigvalsh(K)
    shift = 0.5 * (lam[5] + lam[6])  # between the 6th and 7th eigenvalue: exactly 6 negative after the shift
    diag = np.zeros_like(data)
    diag[pattern.indptr[:-1]] = 1.0  # the diagonal opens every lower-triangle column
    assert np.allclose(pattern.full(diag).toarray(), np.eye(len(K)))
    f = SymmetricSolver(pattern, method=method).factor(data - shift * diag)
    assert f.n_negative == 6
    f_pd = SymmetricSolver(pattern, method=method).factor(data)
    assert f_pd.n_negative == 0 and f_pd.positive_definite
    rhs = np.random.default_rng(1).standard_normal(len(K))
    assert np.linalg.norm((K - shift * np.eye(len(K))) @ f(rhs) - rhs) <= 1e-8 * np.linalg.norm(rhs)


def test_a_factor_overwritten_in_place_refuses_to_solve(strip):
    pb = pad_problem(strip, [1])
    Ke = evaluate(strip, np.zeros(strip.n_dof)).Ke
    first = pb.factor("disp", Ke)
    rhs = np.ones(pb.n_free("disp"))
    x = first(rhs)
    second = pb.factor("disp", 2 * Ke)
    # CHOLMOD refactorises in place: the first factor would silently solve with 2K; it must raise instead
    assert not first.current and second.current
    with pytest.raises(RuntimeError, match="overwritten"):
        first(rhs)
    assert np.allclose(second(rhs), x / 2, rtol=1e-10)
