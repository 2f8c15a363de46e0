"""Mesh refinement moves the pad force monotonically toward its limit."""

import numpy as np
import pytest

from geometry import FinRayDesign
from reference_fem import mesh_convergence
from reference_fem.convergence import richardson


def test_richardson_recovers_a_known_power_law():
    h = np.array([0.5, 0.3, 0.2, 0.1])
    f = 2.0 + 0.3 * h**1.7
    p, f_inf = richardson(h, f)
    assert p == pytest.approx(1.7, rel=1e-8)
    assert f_inf == pytest.approx(2.0, rel=1e-12)


def test_refinement_is_monotone_toward_the_limit():
    # small push (one substep per mesh) on three coarse meshes
    study = mesh_convergence(FinRayDesign(), node=5, disp=2e-3, sizes=[0.6e-3, 0.45e-3, 0.34e-3])
    f = study.forces_N
    assert np.all(np.isfinite(f))
    # P2 is stiff on coarse meshes: the force decreases with h and the gaps shrink
    assert f[0] > f[1] > f[2]
    assert study.order > 0.5
    assert study.extrapolated_N < f[2]
    assert abs(study.rel_errors[-1]) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("node", [1, 5, 9])
def test_default_and_quick_meshes_meet_their_accuracy(node):
    study = mesh_convergence(FinRayDesign(), node=node, disp=10e-3)
    assert abs(study.default_rel_error) <= 0.005, study.table()
    assert abs(study.quick_rel_error) <= 0.02, study.table()
