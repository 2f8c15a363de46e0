"""A synthetic camera data set on disk (``finray camera render``): what a user with a real camera would have.

``write_dataset(out)`` writes into ``out``:

- ``calib/view_NN.png``: ``n_views`` views of the 9 × 6 chessboard (5 mm squares) through the renderer's camera
  (:func:`validation.studies.camera_render.true_camera`), and ``calib/plane.png``, the board lying in the
  finger plane at ``PLANE_ORIGIN_MM`` with axes ``+x,-y`` (``validation.studies.camera``);
- ``layout.csv``: 24 dots placed by the estimator's covariance (``corot.placement.place_markers``, σ = 0.05 mm);
- ``sequence.mp4`` (and ``frames/frame_NNNN.png``, lossless): the deformed finger with the dots through the
  unloaded finger and the reference's waypoints (``validation.studies.camera.sequence``), rendered with noise,
  blur, an illumination gradient and JPEG; with ``occlude`` > 0 an object in front hides that fraction of dots;
- ``truth.csv``: per frame the reference's normal force [N], its point of action [mm] and the waypoint
  (−1 between waypoints); ``camera_true.json``: the renderer's camera (to compare a calibration with).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from corot.camera import save_camera
from corot.markers import write_markers
from corot.placement import place_markers
from corot.spec import DEFAULT
from geometry import FinRayDesign
from reference_fem import build_mesh
from validation.run.cache import default_cache_dir
from validation.studies.camera import (PLANE_ORIGIN_MM, calibration_views, grasp_reference, hide_fraction,
                                       pad_reference, sequence)
from validation.studies.camera_render import NOISY, SceneMaker, occluder_disc, render_finger, true_camera
from validation.studies.grasp import GraspCase
from geometry.outputs import open_text

__all__ = ["write_dataset", "reference_of", "layout_of", "occluder_of"]

N_DOTS = 24
SIGMA_M = 0.05e-3


def layout_of(design):
    """The data set's dot layout: :data:`N_DOTS` markers placed by the estimator's covariance."""
    return place_markers(DEFAULT.build(design), design, N_DOTS, sigma=SIGMA_M).markers


def reference_of(design, mesh, case: str, cache_dir):
    """The reference sequence's waypoints: "grasp" a cylinder r = 15 mm at node 4 pressed 1..6 mm (frictionless),
    "pad" a pad at node 4.5 pushed 1..4 mm."""
    pitch = design.crossbeam_spacing
    if case == "grasp":
        g = GraspCase("cylinder", 15e-3, 4 * pitch, (1e-3, 2e-3, 3e-3, 4e-3, 5e-3, 6e-3), 0.0, quick=True)
        return grasp_reference(design, mesh, g, cache_dir)
    return pad_reference(mesh, 4.5 * pitch, (1e-3, 2e-3, 3e-3, 4e-3), cache_dir)


def occluder_of(markers, design, ref, fraction: float):
    """(centre_mm, radius_mm) of the object in front: a disc centred 3 mm outside the face at the contact's height,
    hiding ``fraction`` of the dots (:func:`validation.studies.camera.hide_fraction`); None for 0."""
    if fraction <= 0:
        return None
    c = np.array([-3.0, float(np.median(ref["y"])) * 1e3])
    return c, hide_fraction(markers, design, c, fraction)


def write_dataset(out, size=(640, 480), n_frames: int = 60, case: str = "grasp", occlude: float = 0.0,
                  n_views: int = 24, cache_dir=None) -> dict:
    """Write the data set of the module docstring into ``out``; returns its files and the case's label."""
    import cv2

    out = Path(out)
    (out / "calib").mkdir(parents=True, exist_ok=True)
    (out / "frames").mkdir(exist_ok=True)
    truth = true_camera(size)
    save_camera(truth, out / "camera_true.json")
    views, plane = calibration_views(truth, n_views=n_views)
    for k, im in enumerate(views):
        cv2.imwrite(str(out / "calib" / f"view_{k:02d}.png"), im)
    cv2.imwrite(str(out / "calib" / "plane.png"), plane)
    design = FinRayDesign()
    markers = layout_of(design)
    write_markers(markers, out / "layout.csv")
    mesh = build_mesh(design, quick=True)
    ref = reference_of(design, mesh, case, default_cache_dir() if cache_dir is None else cache_dir)
    occ = occluder_of(markers, design, ref, occlude)
    writer = cv2.VideoWriter(str(out / "sequence.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, tuple(size), False)
    rows = []
    maker = SceneMaker(mesh, markers, design)
    for k, (u, F, y, way) in enumerate(sequence(ref, n_frames)):
        scene = maker.scene(u, None if occ is None else occluder_disc(*occ))
        img, _ = render_finger(truth, scene, NOISY, seed=k)
        cv2.imwrite(str(out / "frames" / f"frame_{k:04d}.png"), img)
        writer.write(img)
        rows.append((k, f"{F:.6f}", f"{y * 1e3:.4f}", way))
    writer.release()
    with open_text(out / "truth.csv", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frame", "F_ref_N", "y_ref_mm", "waypoint"])
        w.writerows(rows)
    return {"dir": str(out), "views": len(views), "layout": "layout.csv", "video": "sequence.mp4",
            "truth": "truth.csv", "label": ref["label"], "plane_origin_mm": PLANE_ORIGIN_MM}
