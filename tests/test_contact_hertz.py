"""Hertz contact of a rigid cylinder on a thick elastic block in plane strain: half-width and peak pressure.

Closed form (Johnson 1985, Contact Mechanics, Eq. 4.43–4.45): for a load P' per unit thickness,
a = sqrt(4 R P' / (π E*)), p0 = 2 P' / (π a), E* = E / (1 − ν²), and the pressure is
p(s) = p0 sqrt(1 − s²/a²), whose second moment gives a = 2 sqrt(∫p s² / ∫p).

The block (24a wide, 12a deep, back face clamped) is meshed by gmsh, graded to a/15 within 1.3a of
the contact point (2361 triangles). The load level is small strain: a/R = 0.035, p0/E* = 1.8 %.
"""

import numpy as np
import pytest

from reference_fem.contact import Cylinder, GraspOptions, contact_boundary, place_against, solve_grasp
from reference_fem.contact.blocks import build_block_mesh

E, NU, B, R, A_T = 20e6, 0.4, 0.02, 10e-3, 0.3e-3
E_STAR = E / (1 - NU ** 2)


def _block(refine: float = 15.0):
    return build_block_mesh(width=24 * A_T, depth=12 * A_T, E=E, nu=NU, b=B, size_near=A_T / refine,
                            size_far=2 * A_T, near=1.3 * A_T, far=8 * A_T, y_lo=-12 * A_T, y_c=0.0)


def hertz_measure(mesh, options: GraspOptions, indent: float = 18e-6):
    """(a, p0, a_Hertz, p0_Hertz) [m, Pa] of the cylinder pressed ``indent`` into the block."""
    ob = Cylinder(R)
    bd = contact_boundary(mesh)
    res = solve_grasp(mesh, ob, place_against(bd, ob, 0.0, x_face=0.0), [[indent, 0.0]], plane="strain",
                      options=options, boundary=bd, keep_fields=False)
    assert res.converged, res.message
    P = res.force_N[0, 0] / B
    a_h = np.sqrt(4 * R * P / (np.pi * E_STAR))
    p0_h = 2 * P / (np.pi * a_h)
    p, s, w = res.pressure_Pa[0], res.s_m, bd.w.ravel()
    m0 = (w * p).sum()
    sc = (w * p * s).sum() / m0
    a = 2 * np.sqrt((w * p * (s - sc) ** 2).sum() / m0)
    return a, p.max(), a_h, p0_h


def test_hertz_half_width_and_peak_pressure():
    a, p0, a_h, p0_h = hertz_measure(_block(), GraspOptions(kappa=10, max_step=9e-6))
    assert 0.2 < a / R / 0.035 < 5  # the load level is the small-strain one the docstring states
    assert abs(a / a_h - 1) < 0.03  # issue #24 target: 3 %
    assert abs(p0 / p0_h - 1) < 0.03


@pytest.mark.slow
def test_hertz_converged_in_the_contact_parameter():
    """With Uzawa augmentations the answer does not depend on the penalty κ (1, 3 and 10 within 0.1 %); without
    them (pure penalty) the answer converges to that one as κ grows (measured: 2.1 % off at κ = 1, 0.24 % at 10).

    Not claimed: κ = 100 with Uzawa, where the pointwise multipliers at 4 Gauss points per P2 facet
    over-constrain the face and the Gauss-point peak pressure oscillates (+7 %; a and the force do not)."""
    mesh = _block()
    out = {k: hertz_measure(mesh, GraspOptions(kappa=k, max_step=9e-6)) for k in (1.0, 3.0, 10.0)}
    for k, (a, p0, a_h, p0_h) in out.items():
        assert abs(a / out[10.0][0] - 1) < 1e-3, k
        assert abs(p0 / out[10.0][1] - 1) < 1e-3, k
        assert abs(a / a_h - 1) < 0.03 and abs(p0 / p0_h - 1) < 0.03, k
    ref = out[10.0]
    pen = {k: hertz_measure(mesh, GraspOptions(kappa=k, max_uzawa=0, max_step=9e-6)) for k in (1.0, 10.0, 100.0)}
    dev = [abs(pen[k][0] / ref[0] - 1) + abs(pen[k][1] / ref[1] - 1) for k in (1.0, 10.0, 100.0)]
    assert dev[0] > dev[1] > dev[2]  # the penalty's effect vanishes as κ grows
    assert dev[2] < 1e-3
