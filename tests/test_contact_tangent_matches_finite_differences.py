"""The contact's consistent tangent matches central finite differences of the residual, with friction
(points sticking and points slipping), and the obstacles' normal and curvature are the derivatives of
their signed distance."""

import numpy as np
import pytest

from reference_fem.contact import (BoxCorner, Cylinder, GraspOptions, GraspProblem, Plate, Pose, contact_boundary,
                                   place_against, spatial_gap)
from reference_fem.contact.blocks import build_block_mesh
from reference_fem.contact.forms import initial_state
from reference_fem.contact.grasp import _substep


@pytest.mark.parametrize("ob", [Cylinder(3e-3), Plate(), BoxCorner(0.5e-3)], ids=["cylinder", "plate", "box"])
def test_normal_and_curvature_are_derivatives_of_the_gap(ob):
    rng = np.random.default_rng(1)
    pose = Pose((0.1e-3, -0.2e-3), 0.3)
    x = pose.to_space(rng.uniform(-4e-3, 4e-3, (200, 2)))
    g, n, H = spatial_gap(ob, pose, x)
    h = 1e-9
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        gp, n_p, _ = spatial_gap(ob, pose, x + e)
        gm, n_m, _ = spatial_gap(ob, pose, x - e)
        smooth = np.abs((gp - g) - (g - gm)) < 1e-12  # away from the box's kinks (inside its core)
        assert np.allclose(((gp - gm) / (2 * h))[smooth], n[smooth, k], atol=1e-6)
        assert np.allclose(((n_p - n_m) / (2 * h))[smooth], H[smooth, :, k], rtol=1e-4, atol=1e-2)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)


def test_frictional_contact_tangent_matches_finite_differences():
    mesh = build_block_mesh(width=4e-3, depth=2e-3, E=20e6, nu=0.4, b=0.02, size_near=0.4e-3)
    ob = Cylinder(5e-3)
    pb = GraspProblem(mesh, ob, 0.4, "neo-hookean", "strain", GraspOptions(), contact_boundary(mesh))
    pose0 = place_against(pb.boundary, ob, 2e-3, x_face=0.0)
    u = np.zeros(pb.disc.n_dof)
    state = initial_state(pb.boundary, pose0)
    u, pt, state, *_ = _substep(pb, u, pose0.moved([40e-6, 0.0]), state)  # a pressed state: the history
    pose = pose0.moved([40e-6, 0.4e-6])  # dragged along: some points stick, the patch's edges slip
    rng = np.random.default_rng(0)
    u = u.copy()
    u[pb.free] += 1e-9 * rng.standard_normal(len(pb.free))
    _, K, pt, _ = pb.residual(u, pose, state)
    act = pt.p > 0
    assert np.count_nonzero(pt.stick) > 0 and np.count_nonzero(act & ~pt.stick) > 0
    v = rng.standard_normal(len(pb.free))
    h = 1e-11 / np.linalg.norm(v, np.inf)
    up, um = u.copy(), u.copy()
    up[pb.free] += h * v
    um[pb.free] -= h * v
    fd = (pb.residual(up, pose, state, tangent=False)[0] - pb.residual(um, pose, state, tangent=False)[0]) / (2 * h)
    Kv = K @ v
    assert np.linalg.norm(fd - Kv) < 1e-5 * np.linalg.norm(Kv)  # central differences, O(h²) and round-off
