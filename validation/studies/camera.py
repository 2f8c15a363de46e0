"""The camera path measured on rendered frames (issue #31): calibration, dots, tracking, forces and the error budget.

Truth comes from outside the pipeline: the renderer's own camera (:func:`validation.studies.camera_render.true_camera`)
for the calibration, the projection of each dot's deformed centre for the centroids, the continuum reference
(``reference_fem``, quick mesh) for the deformation and the force: pads (``validation.studies.markers.solve_case``)
or a grasp (``validation.studies.grasp.reference_grasp``, a rigid cylinder pressed into the face).

A sequence runs from the unloaded finger through the reference's waypoints; frames between two waypoints
take the displacement field and the force interpolated linearly in the load (a stated approximation: the
reference's force-indentation curve is nearly linear between waypoints 0.5-2 mm apart). Scores are those
of the reference at the waypoints' frames ("held out": the pipeline never sees the reference's numbers).

The error budget of a frame: the dots' pixel error (detected against the true projection) [px]; their
plane error (camera⁻¹ of the detection against the reference's deformed material point) [mm]; the force
error of the pipeline [%]; beside it the estimator fed the reference's exact marker displacements, without
noise and with Gaussian noise of the camera's measured plane error per component (the same σ).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from corot.camera.calibrate import Board, calibrate, plane_axes, plane_pose
from corot.camera.pipeline import See
from corot.estimate import MarkerEstimator
from corot.spec import Finger
from validation.run.jobs import record_key
from validation.studies.camera_render import (NOISY, SceneMaker, board_in_plane, board_poses, occluder_disc,
                                             render_board,
                                             render_finger, true_camera)
from validation.studies.grasp import GraspCase, reference_grasp
from validation.studies.markers import StudyCase, solve_case

__all__ = ["BOARD", "evaluate_sequence", "calibration_views", "rendered_calibration", "pad_reference",
           "grasp_reference",
           "sequence", "hide_fraction", "run_stream", "exact_positions", "summarise"]

BOARD = Board(9, 6, 5.0)
PLANE_ORIGIN_MM = (-6.0, 45.0)  # where the plane view's board lies in the finger's frame (its first inner corner)
PLANE_AXES = "+x,-y"  # its x along the finger's x, its y down the finger (read from the side the camera sees)


def calibration_views(camera, board: Board = BOARD, n_views: int = 12, look=NOISY, seed: int = 0):
    """``n_views`` rendered views of the board through ``camera`` (deterministic poses) and the plane view (the
    board in the finger plane at :data:`PLANE_ORIGIN_MM`): (views, plane image)."""
    views = [render_board(camera, board, r, t, look, seed=seed + k)[0]
             for k, (r, t) in enumerate(board_poses(camera, board, n_views))]
    r, t = board_in_plane(camera, PLANE_ORIGIN_MM, plane_axes(PLANE_AXES))
    plane = render_board(camera, board, r, t, look, seed=seed + 1000)[0]
    return views, plane


def rendered_calibration(size=(640, 480), n_views: int = 12, look=NOISY, seed: int = 0):
    """Calibrate on rendered views of the true camera of ``size``: (true camera, calibrated camera with its plane,
    report dict: reprojection RMS [px], intrinsics' relative errors, the plane map's error over the face [mm])."""
    truth = true_camera(size)
    views, plane = calibration_views(truth, BOARD, n_views, look, seed)
    cal = calibrate(views, BOARD)
    if not cal.converged:
        raise RuntimeError(cal.message)
    cam = plane_pose(cal.camera, plane, BOARD, PLANE_ORIGIN_MM, PLANE_AXES)
    K, K0 = cam.K, truth.K
    face = np.stack(np.meshgrid(np.linspace(-5, 40, 10), np.linspace(0, 80, 17)), axis=-1).reshape(-1, 2)
    err = cam.to_plane(truth.project(face)) - face  # a pixel of the true camera mapped by the calibrated one
    rep = {"views": cal.n_views, "reprojection_rms_px": cal.reprojection_rms_px, "plane_rms_px": cam.plane_rms_px,
           "fx_rel": K[0, 0] / K0[0, 0] - 1, "fy_rel": K[1, 1] / K0[1, 1] - 1, "cx_rel": K[0, 2] / K0[0, 2] - 1,
           "cy_rel": K[1, 2] / K0[1, 2] - 1, "plane_map_rms_mm": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
           "plane_map_max_mm": float(np.abs(err).max())}
    return truth, cam, rep


def pad_reference(mesh, height_m: float, pushes_m, cache_dir=None) -> dict:
    """A pad at ``height_m`` pushed along ``pushes_m``: fields u (n_way, n_dof) [m], forces F (n_way,) [N],
    heights y (n_way,) [m] (the pad's centre)."""
    s = solve_case(mesh, StudyCase((float(height_m),), tuple(float(p) for p in pushes_m), f"pad {height_m}"),
                   cache_dir=cache_dir)
    ok = np.all(np.isfinite(s["forces"]), axis=1)
    return {"u": s["u"][ok], "F": s["forces"][ok, 0], "y": np.full(int(ok.sum()), float(height_m)),
            "label": f"pad at {height_m * 1e3:.4g} mm"}


def grasp_reference(design, mesh, case: GraspCase, cache_dir=None) -> dict:
    """The reference grasp's fields, normal forces and points of action (as :func:`pad_reference`), cached as
    npz under ``cache_dir`` (key: the case, the design, the mesh and the reference's code)."""
    key = record_key({"case": asdict(case), "design": design.to_dict(), "n": mesh.n_vertex, "v": 1}, 20)
    path = None if cache_dir is None else Path(cache_dir) / f"camera-grasp-{key}.npz"
    if path is not None and path.exists():
        with np.load(path) as z:
            return {"u": z["u"], "F": z["F"], "y": z["y"], "label": case.label}
    res = reference_grasp(design, case, mesh)
    ok = np.all(np.isfinite(res.force_N), axis=1)
    out = {"u": np.asarray(res.u)[ok], "F": np.asarray(res.force_N)[ok, 0], "y": np.asarray(res.action_s_m)[ok],
           "label": case.label}
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, u=out["u"], F=out["F"], y=out["y"])
    return out


def sequence(ref: dict, n_frames: int):
    """``n_frames`` frames from the unloaded finger through the waypoints (module docstring), every waypoint a frame
    ((n_frames − 1) // n_way frames apart), the frames left over holding the last waypoint: a list of
    (u (n_dof,) or None, F_ref [N], y_ref [m], waypoint index or -1 between waypoints)."""
    n_way = len(ref["F"])
    k = max(1, (n_frames - 1) // n_way)  # frames per waypoint: each waypoint is a frame, the rest hold the last
    t = np.minimum(np.arange(n_frames) / k, n_way)  # 0: unloaded, j + 1: waypoint j
    out = []
    for tk in t:
        j = int(np.floor(tk))
        a = tk - j
        if j >= n_way:
            j, a = n_way - 1, 1.0
        u0 = np.zeros_like(ref["u"][0]) if j == 0 else ref["u"][j - 1]
        F0, y0 = (0.0, ref["y"][0]) if j == 0 else (ref["F"][j - 1], ref["y"][j - 1])
        u = (1 - a) * u0 + a * ref["u"][j]
        way = j if abs(a - 1.0) < 1e-9 else (j - 1 if abs(a) < 1e-9 and j > 0 else -1)
        out.append((u, (1 - a) * F0 + a * ref["F"][j], (1 - a) * y0 + a * ref["y"][j], way))
    return out


def hide_fraction(markers, design, centre_mm, fraction: float) -> float:
    """The radius [mm] of an occluder disc at ``centre_mm`` that hides the ceil(fraction·n) dots nearest to it
    (its rim midway between the last hidden dot and the next)."""
    X = markers.material_points(design) * 1e3
    d = np.sort(np.linalg.norm(X - np.asarray(centre_mm, float), axis=1))
    k = int(np.ceil(fraction * len(d)))
    return float(0.5 * (d[k - 1] + d[k]))


def run_stream(see, truth_camera, mesh, markers, design, frames, look=NOISY, occluder=None, seed: int = 0,
               keep_images: bool = False):
    """Render each frame of ``frames`` (:func:`sequence`) through ``truth_camera`` and feed it to ``see``: per frame a
    dict (reference, estimate, dots used, identity errors: matched detections nearer another dot's true centre than
    their own, pixel and plane errors of the dots used) and, with ``keep_images``, the
    images. ``occluder``: None or (centre_mm (2,), radius_mm) of a disc in front of the face."""
    rows, images = [], []
    X = markers.material_points(design) * 1e3
    maker = SceneMaker(mesh, markers, design)
    occ = None if occluder is None else occluder_disc(occluder[0], occluder[1])
    for k, (u, F, y, way) in enumerate(frames):
        scene = maker.scene(u, occ)
        img, uv_true = render_finger(truth_camera, scene, look, seed=seed + k)
        r = see.update(img)
        vis = np.isfinite(r.uv[:, 0])
        used = np.isfinite(r.x_mm[:, 0])
        # identity: each matched detection is nearest to its own dot's true centre among all the dots' centres
        near = np.argmin(np.linalg.norm(r.uv[vis, None, :] - uv_true[None, :, :], axis=2), axis=1)
        px = r.uv[used] - uv_true[used]
        mm = r.x_mm[used] - scene.dots[used]
        row = {"frame": k, "waypoint": way, "F_ref": float(F), "y_ref": float(y), "status": r.status,
               "dots": r.n_dots, "hidden": r.n_hidden, "rejected": r.n_rejected, "time_s": r.wall_time_s,
               "identity_errors": int(np.count_nonzero(near != np.flatnonzero(vis))),
               "px_err": px, "mm_err": mm, "disp_mm": scene.dots - X, "used": used}
        if r.ok and r.estimate.n_contacts == 1:
            row.update(F=float(r.estimate.forces_N[0]), y=float(r.estimate.heights_m[0]),
                       F_sigma=float(r.estimate.force_sigma_N[0]))
        rows.append(row)
        if keep_images:
            images.append(img)
    return rows, images


def exact_positions(model, markers, design, rows, sigma_mm: float, seed: int = 0) -> list:
    """The estimator fed the reference's exact marker displacements of each scored row: noise-free, and with
    Gaussian noise of ``sigma_mm`` per component (seeded); the force errors [-] and height errors [m] of both."""
    clean = MarkerEstimator(Finger.of(model), markers, max_contacts=1)
    noisy = MarkerEstimator(Finger.of(model), markers, max_contacts=1)
    rng = np.random.default_rng(seed)
    out = []
    for r in rows:
        d = r["disp_mm"] * 1e-3
        e0 = clean.update(d)
        e1 = noisy.update(d + rng.normal(0.0, sigma_mm * 1e-3, d.shape))
        rec = {}
        for name, e in (("exact", e0), ("exact_noisy", e1)):
            if e.ok and e.n_contacts == 1 and r["F_ref"] > 0:
                rec[name] = (float(e.forces_N[0]) / r["F_ref"] - 1, float(e.heights_m[0]) - r["y_ref"])
        out.append(rec)
    return out


def summarise(rows: list, min_force_N: float = 0.05) -> dict:
    """The targets' figures over the rows at waypoints with F_ref >= ``min_force_N``: force error RMS and largest
    [-], height error largest [mm], frames ok, identity errors over every frame, pixel and plane error RMS, time."""
    scored = [r for r in rows if r["waypoint"] >= 0 and r["F_ref"] >= min_force_N]
    ok = [r for r in scored if "F" in r]
    f = np.array([r["F"] / r["F_ref"] - 1 for r in ok])
    h = np.array([(r["y"] - r["y_ref"]) * 1e3 for r in ok])
    px = np.concatenate([r["px_err"] for r in rows]) if rows else np.zeros((0, 2))
    mm = np.concatenate([r["mm_err"] for r in rows]) if rows else np.zeros((0, 2))
    t = np.array([r["time_s"] for r in rows[1:]]) if len(rows) > 1 else np.zeros(0)
    return {"frames": len(rows), "scored": len(scored), "scored_ok": len(ok),
            "force_rms": float(np.sqrt(np.mean(f**2))) if len(f) else None,
            "force_max": float(np.abs(f).max()) if len(f) else None,
            "height_max_mm": float(np.abs(h).max()) if len(h) else None,
            "identity_errors": int(sum(r["identity_errors"] for r in rows)),
            "px_rms": float(np.sqrt(np.mean(np.sum(px**2, axis=1)) / 2)) if len(px) else None,
            "mm_rms": float(np.sqrt(np.mean(np.sum(mm**2, axis=1)) / 2)) if len(mm) else None,
            "dots_min": int(min(r["dots"] for r in rows)) if rows else 0,
            "hidden_max": int(max(r["hidden"] for r in rows)) if rows else 0,
            "frame_time_median_s": float(np.median(t)) if len(t) else None}


def evaluate_sequence(truth, camera, mesh, markers, design, model, ref: dict, n_frames: int, occluder=None,
                      look=NOISY, seed: int = 0, backend: str = "auto") -> dict:
    """One reference sequence through the pipeline (a fresh :class:`corot.camera.pipeline.See` on ``camera``, the
    frames rendered by ``truth``): :func:`summarise`'s figures, and the error budget's other column, the estimator
    fed the exact marker displacements of the scored frames (noise-free and with the camera's measured σ)."""
    see = See(camera, markers, model, design, backend=backend)
    rows, _ = run_stream(see, truth, mesh, markers, design, sequence(ref, n_frames), look, occluder, seed)
    s = summarise(rows)
    scored = [r for r in rows if r["waypoint"] >= 0 and r["F_ref"] >= 0.05]
    ex = exact_positions(model, markers, design, scored, s["mm_rms"] or 0.01, seed)
    for name in ("exact", "exact_noisy"):
        f = np.array([e[name][0] for e in ex if name in e])
        h = np.array([e[name][1] for e in ex if name in e]) * 1e3
        s[name + "_force_rms"] = float(np.sqrt(np.mean(f**2))) if len(f) else None
        s[name + "_height_max_mm"] = float(np.abs(h).max()) if len(h) else None
    s["label"] = ref["label"]
    s["force_sigma_rel"] = float(np.mean([r["F_sigma"] / r["F"] for r in scored if "F" in r and r["F"] > 0])) \
        if any("F" in r for r in scored) else None
    return s
