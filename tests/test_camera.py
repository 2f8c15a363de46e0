"""From camera images to contact forces (issue #31): the camera model against OpenCV, calibration on rendered targets
against the renderer's own camera, dot centroids against the projection of each dot's deformed centre, the assignment
by hand, and the pipeline end to end against the continuum reference's pad force.

Independent truths: OpenCV's ``projectPoints`` (the projection is written out in numpy), the renderer's camera
(its K is set, not estimated), the renderer's dots (drawn from the material points and the reference's field, not
from any detection), the reference's reaction force (the P2 continuum, not the beam model)."""

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from corot.camera import Camera, load_camera, save_camera  # noqa: E402
from corot.camera.detect import detect_dots, match  # noqa: E402
from corot.camera.pipeline import See  # noqa: E402
from corot.model import ModelError  # noqa: E402
from corot.spec import DEFAULT  # noqa: E402
from geometry import FinRayDesign  # noqa: E402
from reference_fem import build_mesh  # noqa: E402
from validation.studies.camera import (exact_positions, pad_reference, rendered_calibration, run_stream,  # noqa: E402
                                       sequence, summarise)
from validation.studies.camera_data import layout_of  # noqa: E402
from validation.studies.camera_render import (CLEAN, NOISY, SceneMaker, finger_scene, render_finger,  # noqa: E402
                                             true_camera)

DESIGN = FinRayDesign()


@pytest.fixture(scope="module")
def layout():
    return layout_of(DESIGN)


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(DESIGN, quick=True)


@pytest.fixture(scope="module")
def calibrated():
    return rendered_calibration((640, 480), n_views=12)


def test_projection_is_opencvs_and_to_plane_inverts_it():
    cam = true_camera((640, 480))
    X = np.random.default_rng(0).uniform([-10, -5], [45, 85], (200, 2))
    uv, _ = cv2.projectPoints(np.column_stack([X, np.zeros(len(X))]), cam.rvec, cam.tvec_mm, cam.K, cam.dist)
    # the same formula, two implementations: they agree to round-off of a few hundred pixels (1e-9 px)
    assert np.abs(cam.project(X) - uv.reshape(-1, 2)).max() < 1e-9
    # Newton's undistortion to 1e-13 in normalised units: far below a micrometre on the plane
    assert np.abs(cam.to_plane(cam.project(X)) - X).max() < 1e-8


def test_camera_file_round_trip_and_refusals(tmp_path):
    cam = true_camera((640, 480))
    save_camera(cam, tmp_path / "c.json")
    back = load_camera(tmp_path / "c.json")
    assert np.array_equal(back.K, cam.K) and np.array_equal(back.tvec_mm, cam.tvec_mm)
    with pytest.raises(ModelError, match="640x480"):
        back.check_image((480, 320), "frame 1")  # a 320x480 image for a 640x480 camera
    (tmp_path / "bad.json").write_text('{"K": 1}')
    with pytest.raises(ModelError, match="not a camera file"):
        load_camera(tmp_path / "bad.json")
    with pytest.raises(ModelError, match="finger plane"):
        Camera(K=cam.K, dist=cam.dist, image_size=(640, 480)).project([[0.0, 0.0]])


def test_calibration_recovers_the_renderers_camera(calibrated):
    truth, cam, rep = calibrated
    assert rep["views"] == 12
    assert rep["reprojection_rms_px"] <= 0.1  # issue #31's target
    assert abs(rep["fx_rel"]) <= 0.005 and abs(rep["fy_rel"]) <= 0.005  # issue #31: intrinsics within 0.5 %
    # the map that matters, pixel -> finger plane, over the whole face: within 0.02 mm (the budget for a
    # marker position); the principal point trades with the plane's pose (measured 0.5-0.6 % off, docs/camera.md)
    assert rep["plane_map_rms_mm"] <= 0.02


@pytest.mark.parametrize("look, rms_px", [(CLEAN, 0.05), (NOISY, 0.2)])
def test_dot_centroids_at_1280x960(mesh, layout, look, rms_px):
    cam = true_camera((1280, 960))
    img, truth = render_finger(cam, finger_scene(mesh, None, layout, DESIGN), look, seed=3)
    dots = detect_dots(img, kernel_px=19)
    idx = match(truth, dots.uv, 3.0)
    assert np.all(idx >= 0)  # every dot found within 3 px of its true centre
    err = dots.uv[idx] - truth
    assert np.sqrt(np.mean(np.sum(err**2, axis=1)) / 2) <= rms_px  # issue #31: 0.05 px clean, 0.2 px noisy (per axis)
    plane = cam.to_plane(dots.uv[idx]) - layout.material_points(DESIGN) * 1e3
    assert np.sqrt(np.mean(np.sum(plane**2, axis=1)) / 2) <= 0.02  # issue #31: 0.02 mm RMS in the finger plane


def test_assignment_by_hand():
    P = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    Q = np.array([[19.5, 0.2], [0.3, -0.1], [50.0, 50.0]])  # the first two shuffled, the third nowhere near
    assert match(P, Q, 2.0).tolist() == [1, -1, 0]
    # a detection between two predictions goes to the nearer one only, never to both
    assert match(P[:2], np.array([[4.0, 0.0]]), 5.0).tolist() == [0, -1]


@pytest.fixture(scope="module")
def pad(mesh, tmp_path_factory):
    return pad_reference(mesh, 0.036, (2e-3, 4e-3), cache_dir=tmp_path_factory.mktemp("pad"))


def test_pad_end_to_end_within_the_targets(calibrated, mesh, layout, pad):
    """A pad at 36 mm pushed 2 and 4 mm (the reference's forces 0.24 and 0.47 N), 9 noisy 640x480 frames from the
    unloaded finger on, seen by the camera calibrated on rendered targets."""
    truth, cam, _ = calibrated
    ref = pad
    see = See(cam, layout, DEFAULT.build(DESIGN), DESIGN, backend="numpy")
    rows, _ = run_stream(see, truth, mesh, layout, DESIGN, sequence(ref, 9), NOISY)
    s = summarise(rows)
    assert s["scored_ok"] == s["scored"] == 2
    assert s["force_rms"] <= 0.015  # issue #31: one contact within 1.5 % RMS
    assert s["height_max_mm"] <= 0.5  # issue #31: height within 0.5 mm
    assert s["identity_errors"] == 0  # every matched dot nearest its own true centre
    assert s["px_rms"] <= 0.2  # the dots used: the centroid target with noise and blur
    # beside it, the estimator fed the reference's exact marker displacements: the beam model's own error, which
    # the camera's cannot undercut by more than its noise (0.01 mm on a 0.05 mm sigma: a few tenths of a percent)
    ex = exact_positions(DEFAULT.build(DESIGN), layout, DESIGN, [r for r in rows if r["waypoint"] >= 0], s["mm_rms"])
    f_exact = np.sqrt(np.mean([e["exact"][0] ** 2 for e in ex]))
    assert abs(s["force_rms"] - f_exact) <= 0.005


def test_tare_removes_the_prints_misplacement(calibrated, mesh, layout, pad):
    """Dots printed up to 0.15 mm along and 0.1 mm across their members off the layout's points (seeded): measured
    from the layout, a dot's displacement is off by its misplacement; measured from a tare image of the unloaded
    finger, by the camera's noise only (the truth: the printed points' own displacements in the reference)."""
    from dataclasses import replace

    truth, cam, _ = calibrated
    rng = np.random.default_rng(5)
    printed = replace(layout, s_m=layout.s_m + rng.uniform(-0.15e-3, 0.15e-3, layout.n),
                      offset_m=layout.offset_m + rng.uniform(-0.1e-3, 0.1e-3, layout.n))
    maker = SceneMaker(mesh, printed, DESIGN)
    unloaded, _ = render_finger(truth, maker.scene(None), NOISY, seed=1)
    scene = maker.scene(pad["u"][-1])
    loaded, _ = render_finger(truth, scene, NOISY, seed=2)
    d_true = scene.dots - printed.material_points(DESIGN) * 1e3
    X = layout.material_points(DESIGN) * 1e3
    rms = []
    for tare in (False, True):
        see = See(cam, layout, DEFAULT.build(DESIGN), DESIGN, backend="numpy")
        if tare:
            assert see.tare(unloaded) >= 20
        r = see.update(loaded)
        assert r.ok and r.estimate.n_contacts == 1
        used = np.isfinite(r.x_mm[:, 0])
        e = (r.x_mm - X - see.offset_mm - d_true)[used]
        rms.append(np.sqrt(np.mean(e**2)))
        if tare:  # and the force, within issue #31's target
            assert abs(r.estimate.forces_N[0] / pad["F"][-1] - 1) <= 0.015
    assert rms[0] >= 0.04  # the misplacement (uniform: about 0.06 mm RMS per axis)
    assert rms[1] <= 0.02  # the camera's noise (0.01 mm measured) and its calibration, no misplacement
