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


def test_a_single_pad_force_beyond_the_folding_paths_largest_force_ends_at_once(mesh):
    from validation.runner import path_force_limit

    path = solve_reference(mesh, [9], disp=[[8e-3], [10e-3]], rtol=1e-6, keep_field=False, return_states=True)
    limit = path_force_limit(path)
    assert limit is not None and limit >= path.forces_N[0, 0]
    starts = path.states[:1]
    # just below the limit the force has an equilibrium on the path: the rule must not discard it
    below = solve_reference(mesh, [9], force=[[0.99 * limit]], start_states=starts, rtol=1e-6, keep_field=False,
                            force_limit=limit)
    assert below.converged, below.message
    assert 8e-3 < below.displacements_m[0, 0] < path.fold_m[0] + 0.2e-3
    above = solve_reference(mesh, [9], force=[[1.05 * limit]], start_states=starts, rtol=1e-6, keep_field=False,
                            force_limit=limit)
    assert not above.converged
    assert "no equilibrium on the connected path" in above.waypoint_messages[0]
    assert above.iterations == ()  # no search was made


def test_one_case_has_one_verdict_whichever_waypoints_reach_it():
    # the tip pushed 10 mm in one waypoint meets the same fold as the tables' 2 mm waypoints
    mesh = build_mesh(quick=True)
    one = solve_reference(mesh, [9], disp=[[10e-3]], rtol=1e-6, keep_field=False)
    steps = solve_reference(mesh, [9], disp=[[2e-3], [4e-3], [6e-3], [8e-3], [10e-3]], rtol=1e-6, keep_field=False)
    assert not one.converged and not steps.converged
    assert "folds back" in one.message and "folds back" in steps.message
    # the fold is located by arc length from wherever the substeps stopped, to a few hundredths of a mm
    assert one.fold_m[0] == pytest.approx(steps.fold_m[0], abs=0.05e-3)
