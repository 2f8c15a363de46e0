"""CI gate for the sensor on a grasp (issue #24): a rigid cylinder r = 15 mm pressed 4 mm into the reference
finger at node 4, frictionless, quick mesh; the beam model fed the reference displacement of the contact
node nearest the patch (the paper's way) gives the total normal force within 5 % (the issue's target).

The run goes through ``finray grasp --json`` (its quickest real path, cached in a temporary folder), and a
bad input exits 2 with one line."""

import io
import json
from contextlib import redirect_stdout

import pytest

from validation.cli import main


@pytest.fixture(scope="module")
def grasp_record(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("FINRAY_CACHE", str(tmp_path_factory.mktemp("grasp-cache")))
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main(["grasp", "--quick", "--node", "4", "--indent", "4mm", "--radius", "15mm", "--json"])
    mp.undo()
    return code, json.loads(buf.getvalue())


def test_grasp_cli_runs_and_converges(grasp_record):
    code, rec = grasp_record
    assert code == 0, rec["message"]
    assert rec["converged"]
    row = rec["rows"][0]
    assert row["nodes"] == [4]  # a 15 mm cylinder's patch at node 4 is narrower than the pitch: one contact
    assert row["F_ref_N"][0] > 0


def test_beam_model_from_node_displacements_within_5_percent(grasp_record):
    _, rec = grasp_record
    row = rec["rows"][0]
    assert abs(row["normal_err"]) < 0.05  # issue #24 target for frictionless cylinder grasps


def test_grasp_bad_input_exits_2(capsys):
    assert main(["grasp", "--quick", "--indent", "40mm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "indent" in err[0]


def test_displaced_finger_touches_the_cylinder(grasp_record):
    """``displaced_finger`` (markers sampled anywhere on the side face): at the contact's point of action the
    displaced front face lies on the cylinder's surface (within the contact's penetration tolerance, 1 µm),
    and at node 4 it agrees with the displacement the gate fed the beam model."""
    import numpy as np

    from geometry import FinRayDesign
    from reference_fem.contact import Cylinder, contact_boundary, place_against
    from validation.studies.grasp import GraspCase, displaced_finger

    _, rec = grasp_record
    design = FinRayDesign()
    case = GraspCase("cylinder", 15e-3, 4 * design.crossbeam_spacing, (4e-3,), 0.0, quick=True)
    fin = displaced_finger(design, case)
    y_c = fin.action_y_m
    X = np.array([[fin.mesh.x_face, y_c], [fin.mesh.x_face, 4 * design.crossbeam_spacing]])
    x = X + fin.sample(X)
    pose = place_against(contact_boundary(fin.mesh), Cylinder(15e-3), case.height_m, x_face=fin.mesh.x_face)
    centre = np.asarray(pose.c) + np.array([4e-3, 0.0])
    assert abs(np.linalg.norm(x[0] - centre) - 15e-3) < 1e-6
    assert np.allclose(x[1] - X[1], rec["rows"][0]["disp_m"][0], atol=1e-12)
