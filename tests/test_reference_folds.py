"""The reference does not step over a fold of its displacement-controlled path.

Pushing the tip (node 9) folds the finger's path a little past 9 mm: the
lowest crossbeam and the back beam's base segment buckle. With 2 mm
substeps Newton can converge from the 8 mm state straight onto a distant
equilibrium at 10 mm. The stability guard (the tangent's negative pivots,
``inertia_guard``) must reject that step and report the fold, on its own as
well as with the secondary correction guard (``max_correction``); without
either guard the same solve must land there (so these tests can fail).
"""

import numpy as np
import pytest

from reference_fem import build_mesh, solve_reference


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(quick=True, contact="point")


def test_the_tip_path_stops_at_its_fold_and_says_so(mesh):
    r = solve_reference(mesh, [9], disp=[[8e-3], [10e-3]], rtol=1e-6, keep_field=False)
    assert not r.converged
    assert r.n_reached == 1
    assert "folds back" in r.message, r.message
    farthest = float(np.abs(r.substep_loads).max())
    assert 8.5e-3 < farthest < 9.5e-3


def test_the_tangents_inertia_alone_finds_the_fold(mesh):
    r = solve_reference(mesh, [9], disp=[[8e-3], [10e-3]], rtol=1e-6, keep_field=False, max_correction=np.inf)
    assert not r.converged
    assert "folds back" in r.message, r.message
    assert 8.5e-3 < r.fold_m[0] < 9.5e-3


@pytest.mark.parametrize("backend", ["cholmod", "superlu"])
def test_without_the_guards_newton_lands_on_a_distant_state(mesh, backend):
    if backend == "cholmod":
        pytest.importorskip("sksparse.cholmod")
    r = solve_reference(mesh, [9], disp=[[8e-3], [10e-3]], rtol=1e-6, keep_field=False, max_correction=np.inf,
                        inertia_guard=False, backend=backend)
    assert r.converged, r.message
