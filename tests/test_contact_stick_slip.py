"""A block pressed by a rigid plate and then dragged along it: stick, then sliding at μ_f·N.

Coulomb's law on the whole face: the tangential reaction follows the drag while the face sticks and
can never exceed μ_f times the normal force; once every contact point slides it equals μ_f·N exactly
(the return mapping puts each point's traction on the cone). The block's back face is clamped.
"""

import numpy as np

from reference_fem.contact import GraspOptions, Plate, contact_boundary, place_against, solve_grasp
from reference_fem.contact.blocks import build_block_mesh

E, NU, B, W, D, MU = 20e6, 0.4, 0.02, 4e-3, 2e-3, 0.3


def test_tangential_reaction_saturates_at_mu_N():
    mesh = build_block_mesh(width=W, depth=D, E=E, nu=NU, b=B, size_near=0.4e-3)
    bd = contact_boundary(mesh)
    ob = Plate()
    dn = 20e-6
    drag = [0.5e-6, 1e-6, 10e-6, 40e-6]
    way = [[dn, 0.0]] + [[dn, t] for t in drag]
    res = solve_grasp(mesh, ob, place_against(bd, ob, W / 2, x_face=0.0), way, mu_f=MU, plane="strain",
                      boundary=bd, options=GraspOptions(max_step=10e-6))
    assert res.converged, res.message
    N, T = res.force_N[:, 0], res.force_N[:, 1]  # the plate drags +y: friction pulls the block along, +y
    ratio = T[1:] / (MU * N[1:])
    assert np.all(ratio <= 1 + 1e-9)  # never beyond the cone
    assert ratio[0] < 0.1  # first drag: sticking, the reaction follows the drag ...
    assert abs(ratio[1] / ratio[0] - 2) < 0.04  # ... in proportion (elastic stick; 2 % for edge micro-slip)
    assert np.all(np.diff(ratio) > -1e-9)  # the reaction grows with the drag until it slides
    assert abs(ratio[-1] - 1) < 1e-6  # gross slip: T = μ_f N
    last = res.steps[-1]
    assert last.n_stick == 0 and last.n_slip > 0
