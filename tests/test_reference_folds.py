"""The reference does not step over a fold of its displacement-controlled path: it follows it.

Pushing the tip (node 9) folds the finger's path a little past 9 mm: the
lowest crossbeam and the back beam's base segment buckle. With 2 mm
substeps Newton can converge from the 8 mm state straight onto a distant
equilibrium at 10 mm. The stability guard (the tangent's negative pivots,
``inertia_guard``) must reject that step, on its own as well as with the
secondary correction guard (``max_correction``), and hand the fold to arc
length, which follows the path through it and reports it; without either
guard the same solve lands on the distant state silently, with no
critical point reported (so these tests can fail).
"""

import numpy as np
import pytest

from reference_fem import build_mesh, solve_reference

#: The case the guards are shown on, in plane stress: there its unguarded Newton lands on the distant
#: state silently from 8 mm (under the depth law it happens to stop at a critical point instead, so the
#: unguarded test could not fail there).
PLANE = "stress"


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(quick=True, contact="point")


@pytest.fixture(scope="module")
def tip_path(mesh):
    return solve_reference(mesh, [9], plane=PLANE, disp=[[8e-3], [10e-3]], rtol=1e-6, keep_field=False, return_states=True)


def test_the_tip_path_passes_its_fold_by_arc_length_and_says_so(tip_path):
    r = tip_path
    assert r.converged, r.message
    assert r.n_reached == 2 and r.stable
    assert "critical point" in r.message and "snapped at" in r.message, r.message
    # the fold: where the path turns back, between 8.5 and 9.5 mm, not stepped over
    assert 8.5e-3 < r.passed_folds_m[0][0] < 9.5e-3
    assert r.fold_m == ()  # no fold left unpassed
    # the path really turns back there: after the substeps reach the fold, later ones lie well below it
    loads, fold = r.substep_loads[:, 0], r.passed_folds_m[0][0]
    i_fold = int(np.argmax(loads > fold - 1e-5))
    assert loads[i_fold:].min() < fold - 0.5e-3


@pytest.mark.slow  # a second arc-length path round the tip's four critical points (~20 s)
def test_the_tangents_inertia_alone_finds_the_fold(mesh, tip_path):
    r = solve_reference(mesh, [9], plane=PLANE, disp=[[8e-3], [10e-3]], rtol=1e-6, keep_field=False, max_correction=np.inf)
    assert r.converged, r.message
    first = r.critical_points[0]
    assert first.kind == "limit" and 8.5e-3 < first.disp_m[0] < 9.5e-3
    # the same path as with both guards: the same fold and the same state at 10 mm
    assert first.disp_m[0] == pytest.approx(tip_path.critical_points[0].disp_m[0], abs=1e-6)
    # both land at 10 mm converged to rtol = 1e-6 on the same state
    assert r.forces_N[1, 0] == pytest.approx(tip_path.forces_N[1, 0], rel=1e-5)


@pytest.mark.parametrize("backend", ["cholmod", "superlu"])
def test_without_the_guards_newton_lands_on_a_distant_state_silently(mesh, tip_path, backend):
    if backend == "cholmod":
        pytest.importorskip("sksparse.cholmod")
    r = solve_reference(mesh, [9], plane=PLANE, disp=[[8e-3], [10e-3]], rtol=1e-6, keep_field=False, max_correction=np.inf,
                        inertia_guard=False, backend=backend)
    assert r.converged, r.message
    assert r.critical_points == () and r.snaps == ()  # the jump is silent
    # and it is not the state the connected path reaches
    assert abs(r.forces_N[1, 0] - tip_path.forces_N[1, 0]) > 0.1


def test_a_single_pad_force_beyond_the_folding_paths_largest_force_ends_at_once(mesh, tip_path):
    from validation.run.reference import path_force_limit

    path = tip_path
    limit = path_force_limit(path)
    assert limit is not None and limit >= path.forces_N[0, 0]
    # the largest force up to the fold is the force at the fold or one before it, not one of the path
    # beyond it
    assert limit >= path.critical_points[0].force_N[0] - 1e-6
    starts = path.states[:1]
    # just below the limit the force has an equilibrium on the path: the rule must not discard it
    below = solve_reference(mesh, [9], plane=PLANE, force=[[0.99 * limit]], start_states=starts, rtol=1e-6, keep_field=False,
                            force_limit=limit)
    assert below.converged, below.message
    assert 8e-3 < below.displacements_m[0, 0] < path.passed_folds_m[0][0] + 0.2e-3
    above = solve_reference(mesh, [9], plane=PLANE, force=[[1.05 * limit]], start_states=starts, rtol=1e-6, keep_field=False,
                            force_limit=limit)
    assert not above.converged
    assert "no equilibrium on the connected path" in above.waypoint_messages[0]
    assert above.iterations == ()  # no search was made
