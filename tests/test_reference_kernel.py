"""The compiled neo-Hookean element kernel computes what the numpy path (the definition) computes.

The numpy path is itself checked against finite differences and against
skfem's weak forms (test_reference_tangent.py); here the two paths are
compared on the quick finger mesh at a large random-looking deformation, in
plane stress and plane strain, to round-off.
"""

import numpy as np
import pytest

from reference_fem import build_mesh, kernels
from reference_fem.assembly import discretise, evaluate

pytestmark = pytest.mark.skipif(not kernels.available(), reason="numba not installed")


@pytest.fixture(scope="module")
def disc():
    return discretise(build_mesh(quick=True))


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_kernel_matches_the_numpy_path(disc, plane):
    x, y = disc.doflocs[:, 0], disc.doflocs[:, 1]
    u = np.empty(disc.n_dof)
    # a smooth large deformation: rotation-like shear of up to ~15 % strain over the finger
    u[0::2] = 0.12 * y * np.sin(40 * x) + 0.05 * x
    u[1::2] = -0.08 * x * np.cos(30 * y) + 0.03 * y
    F0, s0, f0, K0 = evaluate(disc, u, 20e6, 0.4, "neo-hookean", plane, kernel="numpy")
    F1, s1, f1, K1 = evaluate(disc, u, 20e6, 0.4, "neo-hookean", plane, kernel="numba")
    assert np.all(np.isfinite(f0))
    # the same arithmetic in another order: relative to each quantity's scale, a few ulps × the sums' length
    np.testing.assert_allclose(s1.P, s0.P, rtol=0, atol=1e-12 * np.abs(s0.P).max())
    np.testing.assert_allclose(f1, f0, rtol=0, atol=1e-11 * np.abs(f0).max())
    np.testing.assert_allclose(K1, K0, rtol=0, atol=1e-11 * np.abs(K0).max())
    np.testing.assert_allclose(s1.J, s0.J, rtol=1e-13)
    np.testing.assert_allclose(s1.lam3, s0.lam3, rtol=1e-13)


def test_kernel_flags_an_inverted_element(disc):
    u = np.zeros(disc.n_dof)
    e = disc.edofs[0]
    u[e[0::2]] = -3 * disc.doflocs[e[0::2] // 2, 0] + 1.0  # mirror the first element in x: det F < 0
    _, s, _, _ = evaluate(disc, u, 20e6, 0.4, "neo-hookean", "stress", kernel="numba")
    assert np.isnan(s.P[0]).any()
