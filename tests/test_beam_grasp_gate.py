"""Gate of the beam model's grasp against the continuum reference (issue 30, deliver 2): one finger, the
reference's own path (``reference_fem.contact.solve_grasp``, quick mesh): a cylinder r 8 mm placed at
node 6.3 and pressed 4 mm into the face, frictionless. The beam model (``corot.grasp.solve_beam_push``,
the packaged default model, the same pose and path) gives the resultant normal force within 3 % (the
issue's grip-force target) and its point of action within 0.2 mm (its pose target).

Measured on main's quick mesh: reference 0.5431 N at 50.91 mm; beam −0.32 %, −0.10 mm.
"""

import numpy as np
import pytest

from corot.grasp import solve_beam_push
from geometry.design import FinRayDesign
from reference_fem.contact import Cylinder, place_against, solve_grasp
from reference_fem.contact.grasp import GraspOptions, GraspProblem
from reference_fem.mesh import build_mesh


@pytest.fixture(scope="module")
def pair():
    design = FinRayDesign()
    mesh = build_mesh(design, quick=True)
    ob = Cylinder(8e-3)
    boundary = GraspProblem(mesh, ob, 0.0, "neo-hookean", "depth", GraspOptions()).boundary
    pose0 = place_against(boundary, ob, 6.3 * design.crossbeam_spacing, 0.0, x_face=mesh.x_face)
    way = [[4e-3, 0.0]]
    ref = solve_grasp(mesh, ob, pose0, way, mu_f=0.0, boundary=boundary, keep_fields=False)
    beam = solve_beam_push(design, ob, pose0, way, 0.0)
    return ref, beam


def test_reference_and_beam_converge(pair):
    ref, beam = pair
    assert ref.converged, ref.message
    assert beam.converged, beam.message


def test_beam_normal_force_within_3_percent(pair):
    ref, beam = pair
    F_ref = float(ref.force_N[-1][0])
    F_beam = beam.contacts[-1].force_local_N[0]
    assert abs(F_beam / F_ref - 1.0) < 0.03  # issue 30 target for the grip force


def test_beam_point_of_action_within_0_2_mm(pair):
    ref, beam = pair
    assert abs(beam.contacts[-1].action_s_m - float(ref.action_s_m[-1])) < 0.2e-3  # issue 30 pose target
    assert np.isfinite(beam.contacts[-1].action_s_m)
