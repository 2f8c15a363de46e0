"""Contact patch test: a flat rigid plate pressing a block uniformly gives a uniform pressure.

The block (back face on rollers u_x = 0, bottom face on rollers u_y = 0, top free) under a plate parallel
to its front face is in homogeneous uniaxial stress, which the P2 field represents exactly: the pressure
at every Gauss point of the face is the same to solver tolerance, and at small strain it is the
plane-strain uniaxial stress σ = E ε / (1 − ν²) with ε = (indentation − penetration) / depth.
"""

import numpy as np

from reference_fem.contact import GraspOptions, Plate, contact_boundary, place_against, solve_grasp
from reference_fem.contact.blocks import build_block_mesh

E, NU, B, W, D = 20e6, 0.4, 0.02, 4e-3, 2e-3


def test_flat_plate_gives_uniform_pressure():
    mesh = build_block_mesh(width=W, depth=D, E=E, nu=NU, b=B, size_near=0.25e-3)
    bd = contact_boundary(mesh)
    ob = Plate()
    delta = 1e-4 * D  # ε = 1e-4: the linear closed form holds to O(ε)
    res = solve_grasp(mesh, ob, place_against(bd, ob, W / 2, x_face=0.0), [[delta, 0.0]], plane="strain",
                      boundary=bd, fixed={"base": (0,), "bottom": (1,)}, options=GraspOptions(rtol=1e-11))
    assert res.converged, res.message
    p = res.pressure_Pa[0]
    assert np.all(p > 0)  # the whole face is in contact
    assert np.ptp(p) / p.mean() < 1e-6  # uniform to the solver's tolerance (rtol 1e-11 on the forces)
    pen = res.steps[-1].max_penetration_m
    sigma = E / (1 - NU ** 2) * (delta - pen) / D
    assert abs(p.mean() / sigma - 1) < 1e-3  # O(ε) = 1e-4 nonlinearity, with margin
    assert abs(res.force_N[0, 0] / (sigma * W * B) - 1) < 1e-3
