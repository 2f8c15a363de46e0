"""The 3D solid on a straight strip clamped at its base and pushed by its end pad.

Independent solutions: the 2D reference in plane strain (exact for the
solid whose free face is also a symmetry plane, u_z = 0 through the depth),
Timoshenko beam theory with Young's modulus E for a narrow strip (b = h,
free to contract across its depth), the bounds plane stress < 3D < plane
strain for a wide one, and force loading as the inverse of displacement
loading.
"""

import numpy as np
import pytest

from reference_fem import build_strip_mesh, solve_reference
from reference_fem.solid3d import extrude, solve_solid3d

h, E, nu = 1e-3, 2e7, 0.4
G = E / (2 * (1 + nu))


@pytest.fixture(scope="module")
def wide():
    """L = 20 mm, b = 20 mm strip, in-plane size h/2, with its 3D extrusions."""
    m2 = build_strip_mesh(20e-3, h, E, nu, 20e-3, mesh_size=h / 2)
    return m2, extrude(m2, n_layer=3, grading=3.0), extrude(m2, n_layer=2, grading=1.0, outer_face="slide")


def test_depth_constrained_solid_is_plane_strain(wide):
    m2, _, slide = wide
    path = [[0.1e-3], [3e-3]]  # linear regime and a rotation of ~0.2 rad
    r3 = solve_solid3d(slide, [1], disp=path)
    r2 = solve_reference(m2, [1], disp=path, plane="strain")
    assert r3.converged and r2.converged, (r3.message, r2.message)
    # the z-constant field is in the 3D space and the 2D in-plane discretisation is the same:
    # equal up to the Newton tolerances (rtol 1e-8, 1e-9)
    assert np.allclose(r3.forces_N, r2.forces_N, rtol=1e-6)
    assert np.allclose(r3.tilts_rad, r2.tilts_rad, rtol=1e-5)


def test_wide_strip_lies_between_plane_stress_and_plane_strain(wide):
    m2, free, _ = wide
    path = [[0.1e-3], [3e-3]]
    r3 = solve_solid3d(free, [1], disp=path)
    assert r3.converged, r3.message
    fs = solve_reference(m2, [1], disp=path, plane="stress").forces_N
    fe = solve_reference(m2, [1], disp=path, plane="strain").forces_N
    # the depth's contraction is partly suppressed (by the clamp across the depth): strictly between
    assert np.all(fs < r3.forces_N) and np.all(r3.forces_N < fe)
    # the whole finger's reaction balances the pad (half model doubled consistently)
    assert np.allclose(r3.base_reaction_N[:, 0], -r3.forces_N[:, 0], rtol=1e-7)


def test_narrow_strip_matches_timoshenko_with_E():
    L, b = 30e-3, h  # square section: free to contract across its depth, beam modulus E
    m2 = build_strip_mesh(L, h, E, nu, b, mesh_size=h / 2)
    P = 1e-5  # [N]: tip deflection ~1e-4 m = 3e-3 L, linear regime
    res = solve_solid3d(extrude(m2, n_layer=2, grading=1.0), [1], force=[P])
    assert res.converged, res.message
    a = m2.pad_y[0]
    EI = E * b * h**3 / 12
    delta = P * a**3 / (3 * EI) + P * a / (5 / 6 * G * b * h)
    # 1 %: the continuum's fully fixed base and the pad's local flexibility differ from the
    # beam's clamp by O(h/L) = 3 %·(small constant); with E/(1-ν²) it would be 16 % stiffer
    assert res.displacements_m[0, 0] == pytest.approx(delta, rel=1e-2)


def test_force_loading_inverts_displacement_loading(wide):
    _, free, _ = wide
    rd = solve_solid3d(free, [1], disp=[[2e-3]])
    rf = solve_solid3d(free, [1], force=rd.forces_N)
    assert rd.converged and rf.converged, (rd.message, rf.message)
    # the same equations with u0 or its reaction prescribed: the same state to the Newton tolerance
    assert rf.displacements_m[0, 0] == pytest.approx(2e-3, rel=1e-6)
    assert rf.tilts_rad[0, 0] == pytest.approx(rd.tilts_rad[0, 0], rel=1e-5)
