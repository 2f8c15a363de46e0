"""The obstacle loaded by force: the inverse of displacement loading, and the patch test by force.

(1) A flat plate pushed with force F onto a block on rollers gives the uniform pressure F / (W b) (the
block's equilibrium, exact). (2) A cylinder pushed onto a block by the force that a displacement-controlled
solve found at indentation δ comes to rest at δ (the same equations solved for the other unknown), with
friction (μ_f = 0.3) as well as without. Frictionless, the tangential force is the same too; with friction
it depends on the substeps' history (force substeps vs displacement substeps: measured 2.9 % of F_t,
0.29 % of F_n apart), so only the rest position is compared there.
"""

import numpy as np
import pytest

from reference_fem.contact import Cylinder, GraspOptions, Plate, contact_boundary, place_against, solve_grasp
from reference_fem.contact.blocks import build_block_mesh
from reference_fem.contact.force import solve_grasp_force

E, NU, B, W, D = 20e6, 0.4, 0.02, 4e-3, 2e-3


@pytest.fixture(scope="module")
def mesh():
    return build_block_mesh(width=W, depth=D, E=E, nu=NU, b=B, size_near=0.25e-3)


def test_plate_pushed_by_force_gives_F_over_area(mesh):
    bd = contact_boundary(mesh)
    F = 2.0  # [N]: ε ≈ 1e-3
    res = solve_grasp_force(mesh, Plate(), place_against(bd, Plate(), W / 2, x_face=0.0), [F], plane="strain",
                            boundary=bd, fixed={"base": (0,), "bottom": (1,)})
    assert res.converged, res.message
    p = res.pressure_Pa[0]
    assert abs(res.force_N[0, 0] / F - 1) < 1e-8  # the force reached
    assert np.ptp(p) / p.mean() < 1e-6 and abs(p.mean() / (F / (W * B)) - 1) < 1e-6


@pytest.mark.parametrize("mu_f", [0.0, 0.3])
def test_force_loading_inverts_displacement_loading(mesh, mu_f):
    bd = contact_boundary(mesh)
    ob = Cylinder(5e-3)
    pose0 = place_against(bd, ob, 1.3e-3, x_face=0.0)  # off-centre: friction carries a tangential force
    delta = 30e-6
    ref = solve_grasp(mesh, ob, pose0, [[delta, 0.0]], mu_f=mu_f, plane="strain", boundary=bd)
    assert ref.converged, ref.message
    res = solve_grasp_force(mesh, ob, pose0, [ref.force_N[0, 0]], mu_f=mu_f, plane="strain", boundary=bd)
    assert res.converged, res.message
    assert abs(res.waypoints[0, 0] / delta - 1) < 1e-3  # the same rest position (substep paths differ slightly)
    if mu_f == 0.0:
        # frictionless and without Uzawa (whose stopping point, a penetration below 1e-4 of a facet, ends
        # the two solves at multipliers 5e-4 δ apart) the problem is elastic: the very same state
        opts = GraspOptions(max_uzawa=0)
        ref = solve_grasp(mesh, ob, pose0, [[delta, 0.0]], plane="strain", boundary=bd, options=opts)
        res = solve_grasp_force(mesh, ob, pose0, [ref.force_N[0, 0]], plane="strain", boundary=bd, options=opts)
        assert abs(res.waypoints[0, 0] / delta - 1) < 1e-6
        assert abs(res.force_N[0, 1] - ref.force_N[0, 1]) < 1e-6 * abs(ref.force_N[0, 0])
