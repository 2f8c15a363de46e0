"""CI gate: the default 2D idealisation (the depth law) stays within 2 % of the 3D solid.

One cell on a coarse in-plane mesh (1 mm, one element through the walls),
shared by the 2D reference and the extruded 3D solid (2 graded quadratic-wedge
layers over the half depth, the dataset's through-depth resolution, within
0.3 % of 4 layers): node 5 of the default 20 mm-deep finger pushed 4 mm, a
push the depth law's fit never saw (validation/data/depth_3d.json). Sharing
the in-plane mesh cancels its discretisation error, so the gap measures the
idealisation. The gate must discriminate: plane stress, the former default,
is more than 10 % softer than the 3D solid on the same cell.
"""

import numpy as np
import pytest

from geometry import FinRayDesign
from reference_fem import build_mesh, solve_reference
from reference_fem.solid3d import extrude, solve_solid3d

GATE = 0.02  # the gate: the 2D default within 2 % of 3D (3D mesh error about 0.3 %)


@pytest.fixture(scope="module")
def cell():
    mesh = build_mesh(FinRayDesign(), mesh_size=1e-3)
    path = [[4e-3]]
    r3 = solve_solid3d(extrude(mesh, n_layer=2), [5], disp=path, keep_field=False)
    assert r3.converged, r3.message
    r2 = {p: solve_reference(mesh, [5], disp=path, plane=p, keep_field=False) for p in ("depth", "stress")}
    assert all(r.converged for r in r2.values())
    return r3.forces_N[0, 0], {p: r.forces_N[0, 0] for p, r in r2.items()}


def test_the_depth_law_is_within_two_percent_of_the_3d_solid(cell):
    F3, F2 = cell
    assert abs(F2["depth"] / F3 - 1) <= GATE, (F2["depth"], F3)


def test_plane_stress_fails_the_gate(cell):
    F3, F2 = cell
    assert F2["stress"] / F3 - 1 < -0.10, (F2["stress"], F3)
    assert np.isfinite(F3) and F3 > 0
