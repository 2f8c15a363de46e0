"""The camera path's targets on the long sequences (issue #31), behind --runslow: a grasp as 200 rendered frames with an
object in front hiding 30 % of the dots (identity never lost, force within 3 %), and without it (within 1.5 % RMS,
height within 0.5 mm), on the camera calibrated from rendered targets. Truth: the continuum reference's contact
resultant (penalty + Uzawa contact on the P2 solid) and the renderer's own dots."""

import pytest

pytest.importorskip("cv2")

from corot.spec import DEFAULT  # noqa: E402
from geometry import FinRayDesign  # noqa: E402
from reference_fem import build_mesh  # noqa: E402
from validation.studies.camera import evaluate_sequence, rendered_calibration  # noqa: E402
from validation.studies.camera_data import layout_of, occluder_of, reference_of  # noqa: E402

DESIGN = FinRayDesign()


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    truth, cam, _ = rendered_calibration((640, 480), n_views=12)
    mesh = build_mesh(DESIGN, quick=True)
    layout = layout_of(DESIGN)
    ref = reference_of(DESIGN, mesh, "grasp", tmp_path_factory.mktemp("camera-grasp"))
    return truth, cam, mesh, layout, ref


@pytest.mark.slow
def test_grasp_sequence_within_the_targets(setup):
    truth, cam, mesh, layout, ref = setup
    s = evaluate_sequence(truth, cam, mesh, layout, DESIGN, DEFAULT.build(DESIGN), ref, 31)
    assert s["scored_ok"] == s["scored"] == 6
    assert s["force_rms"] <= 0.015  # issue #31: one contact within 1.5 % RMS
    assert s["height_max_mm"] <= 0.5  # issue #31: height within 0.5 mm
    assert s["identity_errors"] == 0


@pytest.mark.slow
def test_200_frames_with_30_percent_hidden_keep_every_identity(setup):
    truth, cam, mesh, layout, ref = setup
    occ = occluder_of(layout, DESIGN, ref, 0.3)
    s = evaluate_sequence(truth, cam, mesh, layout, DESIGN, DEFAULT.build(DESIGN), ref, 200, occ)
    assert s["frames"] == 200 and s["hidden_max"] >= 8  # the object hides at least 8 of 24 dots (33 %)
    assert s["identity_errors"] == 0  # issue #31: identity never lost over a 200-frame grasp sequence
    assert s["scored_ok"] == s["scored"]
    assert s["force_max"] <= 0.03  # issue #31: with 30 % of the dots hidden, within 3 %


@pytest.mark.slow
def test_24_views_recover_every_intrinsic_within_half_a_percent():
    _, _, rep = rendered_calibration((640, 480), n_views=24)
    assert rep["reprojection_rms_px"] <= 0.1  # issue #31's targets
    assert max(abs(rep[k]) for k in ("fx_rel", "fy_rel", "cx_rel", "cy_rel")) <= 0.005
