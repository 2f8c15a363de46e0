"""Guided force loading finds the equilibrium under the force next to the guide displacements."""

import numpy as np
import pytest

from reference_fem import build_mesh, solve_reference


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(quick=True, contact="point")


def test_guided_force_loading_inverts_displacement_loading(mesh):
    D = np.array([[4e-3], [10e-3]])
    by_disp = solve_reference(mesh, [5], disp=D, rtol=1e-9, keep_field=False)
    assert by_disp.converged, by_disp.message
    # guides deliberately off by a few percent: the force decides where the pad ends up
    guided = solve_reference(mesh, [5], force=by_disp.forces_N, guide_disp=D * [[1.05], [0.97]], rtol=1e-9,
                             keep_field=False)
    assert guided.converged, guided.message
    assert np.allclose(guided.displacements_m, D, rtol=1e-6)
    assert np.allclose(guided.forces_N, by_disp.forces_N, rtol=1e-9)


def test_guide_needs_force_loading_and_matching_shape(mesh):
    with pytest.raises(ValueError, match="force loading only"):
        solve_reference(mesh, [5], disp=[1e-3], guide_disp=[1e-3])
    with pytest.raises(ValueError, match="shape"):
        solve_reference(mesh, [5], force=[[0.1], [0.2]], guide_disp=[[1e-3]])
