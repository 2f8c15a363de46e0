"""From camera images to contact forces, end to end on synthetic data (docs/camera.md).

1. ``finray camera render``: a rendered data set, as a user's camera would give it: 24 views of a 9 x 6
   chessboard (5 mm squares), the board lying in the finger's side plane, a 24-dot layout and a video of a
   cylinder (r = 15 mm) pressed 1..6 mm into the continuum reference finger at node 4 (noise, blur, an
   illumination gradient, JPEG), with the reference's forces in truth.csv;
2. ``finray camera calibrate``: the camera file from the views and the plane view;
3. ``finray see``: the video in, one JSON line of forces per frame out, and an annotated video.

Run: python examples/camera_grasp.py [OUT_DIR]  (the reference grasp is solved once, then cached in
$FINRAY_CACHE or ~/.cache/finray).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import sys
from pathlib import Path

from validation.cli import main as finray
from validation.studies.camera import BOARD, PLANE_ORIGIN_MM


def main(out="camera-example", frames: int = 40, size: str = "640x480"):
    out = Path(out)
    assert finray(["camera", "render", "--out", str(out), "--frames", str(frames), "--size", size]) == 0
    views = sorted(str(p) for p in (out / "calib").glob("view_*.png"))
    assert finray(["camera", "calibrate", *views, "--board", f"{BOARD.cols}x{BOARD.rows}", "--square",
                   f"{BOARD.square_mm}mm", "--plane-image", str(out / "calib" / "plane.png"),
                   f"--plane-origin={PLANE_ORIGIN_MM[0]},{PLANE_ORIGIN_MM[1]}", "--write", str(out / "cam.json")]) == 0
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = finray(["see", str(out / "sequence.mp4"), "--camera", str(out / "cam.json"), "--layout",
                       str(out / "layout.csv"), "--annotate", str(out / "annotated.mp4")])
    readings = [json.loads(line) for line in buf.getvalue().splitlines()]
    truth = list(csv.DictReader(open(out / "truth.csv", encoding="utf-8")))
    errors = []
    for r, t in zip(readings, truth):
        if int(t["waypoint"]) >= 0:  # the reference's own waypoints: the held-out frames
            F_ref = float(t["F_ref_N"])
            F = sum(r["forces_N"]) if r["status"] == "ok" and r["forces_N"] else float("nan")
            y = r["heights_m"][0] * 1e3 if r["status"] == "ok" and r["heights_m"] else float("nan")
            errors.append((F / F_ref - 1, y - float(t["y_ref_mm"])))
            print(f"frame {r['frame']:>3}: {F:.4f} N (reference {F_ref:.4f} N, {100 * errors[-1][0]:+.2f} %), "
                  f"height {y:.2f} mm (reference {float(t['y_ref_mm']):.2f} mm), {r['dots_used']} dots")
    print(f"finray see exit code {code}; annotated video: {out / 'annotated.mp4'}")
    return errors, readings, out / "annotated.mp4"


if __name__ == "__main__":
    main(*sys.argv[1:2])
