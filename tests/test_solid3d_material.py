"""The 3D neo-Hookean law is the derivative of its strain energy and, in plane strain, the 2D reference's law."""

import numpy as np
import pytest

from reference_fem.material import lame, stress_and_tangent
from reference_fem.solid3d import neo_hookean_3d

E, NU = 2e7, 0.4


def _energy(F):
    """W = μ/2 (I₁ − 3) − μ ln J + λ/2 (ln J)², written out independently of the module."""
    lam, mu = lame(E, NU)
    J = np.linalg.det(F)
    return mu / 2 * (np.sum(F * F) - 3) - mu * np.log(J) + lam / 2 * np.log(J) ** 2


@pytest.fixture
def F():
    rng = np.random.default_rng(3)
    return np.eye(3) + 0.3 * rng.standard_normal((3, 3))  # stretches of ±30 %, det F > 0


def test_stress_is_the_energy_gradient(F):
    assert np.linalg.det(F) > 0
    eps = 1e-7
    P_fd = np.zeros((3, 3))
    for k in range(3):
        for L in range(3):
            dF = np.zeros((3, 3))
            dF[k, L] = eps
            P_fd[k, L] = (_energy(F + dF) - _energy(F - dF)) / (2 * eps)
    P = neo_hookean_3d(F, E, NU).P
    # central differences of W ~ 1e7 Pa with step 1e-7: truncation ~1e-7 relative, round-off ~1e-6
    assert np.allclose(P, P_fd, rtol=0, atol=1e-5 * np.abs(P).max())


def test_tangent_is_the_stress_derivative(F):
    eps = 1e-7
    A = neo_hookean_3d(F, E, NU).A
    for k in range(3):
        for L in range(3):
            dF = np.zeros((3, 3))
            dF[k, L] = eps
            dP = (neo_hookean_3d(F + dF, E, NU, tangent=False).P - neo_hookean_3d(F - dF, E, NU, tangent=False).P) / (2 * eps)
            # relative to the largest modulus: central differences are accurate to ~1e-8 here
            assert np.allclose(A[:, :, k, L], dP, rtol=0, atol=1e-6 * np.abs(A).max())


def test_plane_strain_restriction_is_the_2d_law():
    rng = np.random.default_rng(5)
    F2 = np.eye(2) + 0.3 * rng.standard_normal((4, 2, 2))
    F2 = F2[np.linalg.det(F2) > 0]
    F3 = np.zeros((len(F2), 3, 3))
    F3[:, :2, :2] = F2
    F3[:, 2, 2] = 1.0
    s3 = neo_hookean_3d(F3, E, NU)
    s2 = stress_and_tangent(F2, E, NU, "neo-hookean", "strain")
    # same closed form evaluated two ways: agreement to round-off
    assert np.allclose(s3.P[:, :2, :2], s2.P, rtol=1e-12, atol=1e-12 * E)
    assert np.allclose(s3.A[:, :2, :2, :2, :2], s2.A, rtol=1e-12, atol=1e-12 * E)
    assert np.allclose(s3.P[:, :2, 2], 0) and np.allclose(s3.P[:, 2, :2], 0)


def test_inverted_points_give_nan():
    F = np.diag([1.0, 1.0, -0.5])[None]
    assert np.all(np.isnan(neo_hookean_3d(F, E, NU).P))
