"""finray see and finray camera calibrate: the quickest real path of each, and bad input as one line (exit 2), a frame
without enough dots as a status (exit 1), no partial output."""

import json

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from corot.camera import save_camera  # noqa: E402
from corot.markers import write_markers  # noqa: E402
from geometry import FinRayDesign  # noqa: E402
from reference_fem import build_mesh  # noqa: E402
from validation.cli import main  # noqa: E402
from validation.studies.camera import BOARD, PLANE_ORIGIN_MM, calibration_views  # noqa: E402
from validation.studies.camera_data import layout_of  # noqa: E402
from validation.studies.camera_render import NOISY, finger_scene, render_finger, true_camera  # noqa: E402

DESIGN = FinRayDesign()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("see")
    cam = true_camera((640, 480))
    save_camera(cam, d / "cam.json")
    layout = layout_of(DESIGN)
    write_markers(layout, d / "layout.csv")
    img, _ = render_finger(cam, finger_scene(build_mesh(DESIGN, quick=True), None, layout, DESIGN), NOISY, seed=0)
    cv2.imwrite(str(d / "f0.png"), img)
    cv2.imwrite(str(d / "f1.jpg"), img)
    cv2.imwrite(str(d / "small.png"), img[::2, ::2])
    cv2.imwrite(str(d / "blank.png"), np.full_like(img, 200))
    (d / "text.mp4").write_text("not a video\n")
    (d / "empty.mp4").write_bytes(b"")
    (d / "bad_cam.json").write_text('{"format": "something else"}')
    return d


def run(capsys, argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def see(files, *sources, camera="cam.json", extra=()):
    return ["see", *[files / s for s in sources], "--camera", files / camera, "--layout", files / "layout.csv",
            "--backend", "numpy", *extra]


def test_see_images_one_json_line_per_frame_and_an_annotated_video(capsys, files):
    code, out, err = run(capsys, see(files, "f0.png", "f1.jpg", extra=["--annotate", files / "a.mp4"]))
    assert code == 0, err
    lines = [json.loads(s) for s in out.splitlines()]
    assert [d["frame"] for d in lines] == [1, 2]
    for d in lines:
        # the unloaded finger: no contact, and the dots all but the ones the detection cannot separate
        assert d["status"] == "ok" and d["n_contacts"] == 0 and d["dots_used"] >= 20
        assert d["dots_used"] + d["dots_hidden"] + d["dots_rejected"] == 24
        assert len(d["pos_mm"]) == 24 and sum(p is not None for p in d["pos_mm"]) == d["dots_used"]
    cap = cv2.VideoCapture(str(files / "a.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 2 and not (files / "a.partial.mp4").exists()


@pytest.mark.parametrize("source, camera, word", [
    ("text.mp4", "cam.json", "cannot be opened"),
    ("empty.mp4", "cam.json", "video"),
    ("missing.png", "cam.json", "does not exist"),
    ("small.png", "cam.json", "640x480"),
    ("f0.png", "bad_cam.json", "not a camera file"),
])
def test_bad_input_is_one_line_exit_2_and_no_output(capsys, files, source, camera, word):
    code, out, err = run(capsys, see(files, source, camera=camera, extra=["--annotate", files / "b.mp4"]))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and word in err, err
    assert not (files / "b.mp4").exists() and not (files / "b.partial.mp4").exists()


def test_a_frame_without_enough_dots_is_a_status_and_exit_1(capsys, files):
    code, out, err = run(capsys, see(files, "blank.png", "f0.png"))
    assert code == 1
    a, b = (json.loads(s) for s in out.splitlines())
    assert a["status"] == "too few dots" and a["forces_N"] is None and "--min-dots" in a["message"]
    assert b["status"] == "ok"  # the next frame is found again from the layout


def test_camera_calibrate_writes_a_camera_file(capsys, files):
    cam = true_camera((640, 480))
    views, plane = calibration_views(cam, n_views=4)
    for k, im in enumerate(views):
        cv2.imwrite(str(files / f"v{k}.png"), im)
    cv2.imwrite(str(files / "plane.png"), plane)
    argv = ["camera", "calibrate", *[files / f"v{k}.png" for k in range(4)], "--board", f"{BOARD.cols}x{BOARD.rows}",
            "--square", f"{BOARD.square_mm}mm", "--plane-image", files / "plane.png",
            f"--plane-origin={PLANE_ORIGIN_MM[0]},{PLANE_ORIGIN_MM[1]}", "--write", files / "cal.json"]
    code, out, err = run(capsys, argv)
    assert code == 0, err
    d = json.loads((files / "cal.json").read_text())
    assert d["format"] == "finray-camera" and d["image_size"] == [640, 480] and d["plane"] is not None
    # four views: the focal length within 1 % of the renderer's (twelve give 0.03 %, tests/test_camera.py)
    assert d["K"][0][0] == pytest.approx(cam.K[0, 0], rel=0.01)
    code, out, err = run(capsys, ["camera", "calibrate", files / "blank.png", "--write", files / "cal2.json"])
    assert code == 1 and "NOT CALIBRATED" in out and "at least 3 views" in out
    assert not (files / "cal2.json").exists()
