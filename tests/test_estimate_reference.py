"""Pads at any height on the reference, its field sampled at markers, and the estimator against it.

One quick-mesh reference solve (about 1 s) is shared by the module: a pad centred at 36 mm, midway between
contact nodes 4 and 5, where the beam model has no node.
"""

import numpy as np
import pytest

import corot
from corot import Finger
from corot.estimate import MarkerEstimator
from geometry import DesignError, FinRayDesign
from validation.studies.markers import (
    StudyCase,
    front_markers,
    sample_field,
    solve_case,
)

DESIGN = FinRayDesign()


@pytest.fixture(scope="module")
def mesh():
    from reference_fem import build_mesh

    return build_mesh(DESIGN, quick=True)


@pytest.fixture(scope="module")
def between(mesh):
    return solve_case(mesh, StudyCase((36e-3,), (3e-3, 6e-3), "between 4 and 5"))


def test_a_pad_at_a_node_height_is_the_node_pad(mesh):
    from reference_fem import PadAt, solve_reference

    y4 = float(DESIGN.front_junctions()[3, 1])
    a = solve_reference(mesh, [4], disp=[1e-3])
    b = solve_reference(mesh, [PadAt(y4)], disp=[1e-3])
    # the same face DOFs and the same pad centre: the same equations, solved to the same tolerance
    assert b.forces_N[0, 0] == pytest.approx(a.forces_N[0, 0], rel=1e-10)
    assert b.to_json()["nodes"] == [{"y_m": y4}]


def test_a_pad_off_the_face_is_refused(mesh):
    from reference_fem import PadAt, solve_reference

    with pytest.raises(DesignError, match="off the straight front face"):
        solve_reference(mesh, [PadAt(79.9e-3)], disp=[1e-3])


def test_the_sampled_field_at_the_pad_centre_is_the_pad_displacement(mesh, between):
    # on the pad u_x = u0 + φ(Y − y0) exactly (the pad's constraint), so at its centre on the face the
    # interpolated P2 field is u0, whatever the tilt; sample_field moves a face point 1e-4 of the mesh size
    # (0.05 µm) into the wall, where u_x differs by that times its gradient across the wall (< 1e-2)
    d = sample_field(mesh, between["u"][1], np.array([[mesh.x_face, 36e-3]]))
    assert d[0, 0] == pytest.approx(6e-3, abs=1e-9)


def test_estimator_finds_the_reference_contact_between_nodes(mesh, between):
    model = corot.from_design(DESIGN)
    ms = front_markers(DESIGN, 12, 0.05e-3)
    est = MarkerEstimator(Finger.of(model), ms)
    for j in range(2):
        e = est.update(sample_field(mesh, between["u"][j], ms.material_points(DESIGN)))
        assert e.ok and e.n_contacts == 1
        # noise-free frames: what is left is the beam model's own error against the reference, the issue's
        # targets of 2 % in force and 1 mm in height (measured here: 0.4 % and 0.2 mm)
        assert e.forces_N[0] == pytest.approx(between["forces"][j, 0], rel=0.02)
        assert e.heights_m[0] == pytest.approx(36e-3, abs=1e-3)
