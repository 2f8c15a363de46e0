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


def test_force_from_start_states_inverts_displacement_loading_and_matches_the_guided_solve(mesh):
    # two pads, forces off the displacement path's own by a few percent: started from the
    # displacement path's states, each waypoint lands where the guided solve lands
    D = np.array([[3e-3, 3e-3], [6e-3, 5e-3]])
    by_disp = solve_reference(mesh, [4, 5], disp=D, rtol=1e-9, keep_field=False, return_states=True)
    assert by_disp.converged, by_disp.message
    assert by_disp.states.shape[0] == 2 and np.all(np.isfinite(by_disp.states))
    same = solve_reference(mesh, [4, 5], force=by_disp.forces_N, start_states=by_disp.states, rtol=1e-9,
                           keep_field=False)
    assert same.converged, same.message
    assert np.allclose(same.displacements_m, D, rtol=1e-7)
    F = by_disp.forces_N * [[1.03, 0.98], [0.97, 1.04]]
    started = solve_reference(mesh, [4, 5], force=F, start_states=by_disp.states, rtol=1e-9, keep_field=False)
    guided = solve_reference(mesh, [4, 5], force=F, guide_disp=D, rtol=1e-9, keep_field=False)
    assert started.converged and guided.converged, (started.message, guided.message)
    assert not np.allclose(started.displacements_m, D, rtol=1e-3)  # the force moved the pads
    assert np.allclose(started.displacements_m, guided.displacements_m, rtol=1e-7, atol=1e-12)
    assert np.allclose(started.forces_N, F, rtol=1e-7)
    assert started.waypoint_messages == ("", "")


def test_start_states_fail_per_waypoint_with_a_reason(mesh):
    D = np.array([[2e-3], [4e-3]])
    by_disp = solve_reference(mesh, [5], disp=D, rtol=1e-6, keep_field=False, return_states=True)
    states = by_disp.states.copy()
    states[0] = np.nan  # no start state for the first waypoint: the second is still solved
    res = solve_reference(mesh, [5], force=by_disp.forces_N, start_states=states, rtol=1e-6, keep_field=False)
    assert not res.converged and "no start state" in res.message
    assert np.isnan(res.displacements_m[0, 0]) and res.displacements_m[1, 0] == pytest.approx(4e-3, rel=1e-5)
    assert "no start state" in res.waypoint_messages[0] and res.waypoint_messages[1] == ""
    with pytest.raises(ValueError, match="start_states must have shape"):
        solve_reference(mesh, [5], force=by_disp.forces_N, start_states=states[:, :10])
    with pytest.raises(ValueError, match="force loading without guide_disp"):
        solve_reference(mesh, [5], disp=D, start_states=states)


def test_a_far_force_is_found_from_the_displacement_path_and_factorisations_are_shared(mesh):
    D = np.array([[2e-3], [5e-3]])
    by_disp = solve_reference(mesh, [5], disp=D, rtol=1e-9, keep_field=False, return_states=True)
    cache = {}
    near = solve_reference(mesh, [5], force=by_disp.forces_N * 1.01, start_states=by_disp.states, rtol=1e-9,
                           keep_field=False, start_cache=cache)
    assert set(cache) == {0, 1}  # both start states factorised once, kept for the next force path
    far = solve_reference(mesh, [5], force=by_disp.forces_N * 1.6, start_states=by_disp.states, rtol=1e-9,
                          keep_field=False, start_cache=cache)
    guided = solve_reference(mesh, [5], force=by_disp.forces_N * 1.6, guide_disp=D, rtol=1e-9, keep_field=False)
    assert near.converged and far.converged and guided.converged
    assert np.allclose(far.displacements_m, guided.displacements_m, rtol=1e-7)
    assert np.all(far.displacements_m > 1.5 * D)
