"""The camera path's figures (issue #31), measured on rendered frames: calibration, centroids, forces, budget, speed.

1. calibration on rendered chessboard views (12 and 24 at 640x480, 12 at 1280x960; noise 2 grey levels, blur,
   gradient, JPEG): reprojection RMS, intrinsics against the renderer's, the pixel -> plane map's error;
2. dot centroids against the projection of each dot's deformed centre: the weighted centroid of
   ``corot.camera.detect`` beside an ellipse fit of the thresholded outline (``cv2.fitEllipse``), clean and noisy,
   at 640x480 and 1280x960;
3. end to end (calibrated camera, noisy frames): pads at nodes 3, 4.5 and 6 pushed 1..4 mm and a cylinder
   r = 15 mm pressed 1..6 mm at node 4, scored at the reference's waypoints; with 30 % of the dots hidden by an
   object in front; the grasp as 200 frames (identity); beside each the estimator fed the exact displacements;
4. throughput at 640x480 on one core (OpenCV and BLAS limited to one thread): detection, tracking and the
   warm-started estimator per frame over the 200-frame grasp.

Run: python benchmarks/bench_camera.py [--quick | --speed] (FINRAY_CACHE: where the reference solves are kept).
"""

from __future__ import annotations

import os
import sys
import time

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

from corot.camera.detect import detect_dots, match  # noqa: E402
from corot.camera.pipeline import See  # noqa: E402
from corot.spec import DEFAULT  # noqa: E402
from geometry import FinRayDesign  # noqa: E402
from reference_fem import build_mesh  # noqa: E402
from validation.run.cache import default_cache_dir  # noqa: E402
from validation.studies.camera import (evaluate_sequence, pad_reference, rendered_calibration,  # noqa: E402
                                       sequence)
from validation.studies.camera_data import layout_of, occluder_of, reference_of  # noqa: E402
from validation.studies.camera_render import CLEAN, NOISY, SceneMaker, render_finger, true_camera  # noqa: E402


def ellipse_centres(img, kernel_px, uv_near):
    """Centres of cv2.fitEllipse on the outlines of the thresholded dots (the same threshold as detect_dots)."""
    import cv2

    g = img.astype(np.float32)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (kernel_px, kernel_px))
    d = cv2.morphologyEx(g, cv2.MORPH_CLOSE, disc) - g
    T = 0.35 * float(cv2.blur(d, (3, 3)).max())
    cnts, _ = cv2.findContours((d > T).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = np.array([cv2.fitEllipse(k)[0] for k in cnts if len(k) >= 5], float).reshape(-1, 2)
    return c[match(uv_near, c, 3.0)] if len(c) else np.full_like(uv_near, np.nan)


def centroids(mesh, layout, design, ref):
    print("\n2. dot centroids [px RMS per axis] (weighted centroid | ellipse fit), 24 dots, unloaded and at 4 mm")
    for size, k in (((640, 480), 13), ((1280, 960), 19)):
        cam = true_camera(size)
        maker = SceneMaker(mesh, layout, design)
        for look, name in ((CLEAN, "clean"), (NOISY, "noisy σ=2, blur 0.8 px, JPEG 92")):
            for u, lab in ((None, "unloaded"), (ref["u"][-1], "pad 4 mm")):
                img, truth = render_finger(cam, maker.scene(u), look, seed=7)
                dots = detect_dots(img, kernel_px=k)
                idx = match(truth, dots.uv, 3.0)
                ok = idx >= 0
                e = dots.uv[idx[ok]] - truth[ok]
                el = ellipse_centres(img, k, truth) - truth
                el = el[np.all(np.isfinite(el), axis=1)]
                plane = cam.to_plane(dots.uv[idx[ok]]) - maker.scene(u).dots[ok]
                print(f"   {size[0]}x{size[1]} {name:>31} {lab:>9}: {ok.sum()}/24 found, centroid "
                      f"{np.sqrt(np.mean(e**2)):.4f} | ellipse {np.sqrt(np.mean(el**2)):.4f} px; plane "
                      f"{np.sqrt(np.mean(plane**2)):.4f} mm RMS (true camera)")


def calibration(quick):
    print("1. calibration on rendered views (noisy)")
    cams = {}
    for size, n in ([((640, 480), 12)] if quick else [((640, 480), 12), ((640, 480), 24), ((1280, 960), 12)]):
        t = time.perf_counter()
        truth, cam, rep = rendered_calibration(size, n_views=n)
        cams.setdefault(size, (truth, cam))
        print(f"   {size[0]}x{size[1]}, {n} views: reprojection {rep['reprojection_rms_px']:.4f} px RMS (plane view "
              f"{rep['plane_rms_px']:.4f}); fx {100 * rep['fx_rel']:+.3f} %, fy {100 * rep['fy_rel']:+.3f} %, cx "
              f"{100 * rep['cx_rel']:+.3f} %, cy {100 * rep['cy_rel']:+.3f} %; pixel -> plane "
              f"{rep['plane_map_rms_mm']:.4f} mm RMS, {rep['plane_map_max_mm']:.4f} max "
              f"({time.perf_counter() - t:.0f} s)")
    return cams


def fmt(s):
    def p(v, scale=100, f=".2f"):
        return "–" if v is None else f"{scale * v:{f}}"
    return (f"{s['scored_ok']}/{s['scored']} ok; force {p(s['force_rms'])} % RMS (max {p(s['force_max'])}), height "
            f"max {p(s['height_max_mm'], 1)} mm; dots >= {s['dots_min']}, hidden <= {s['hidden_max']}; identity "
            f"errors {s['identity_errors']}/{s['frames']} frames; pixel {p(s['px_rms'], 1, '.3f')} px, plane "
            f"{p(s['mm_rms'], 1, '.4f')} mm RMS | exact positions: {p(s['exact_force_rms'])} %, with the same σ "
            f"{p(s['exact_noisy_force_rms'])} %; reported 1σ of F {p(s['force_sigma_rel'])} %")


def end_to_end(cams, mesh, layout, design, model, quick, cache):
    print("\n3. end to end (calibrated camera, noisy frames), scored at the waypoints | the estimator fed exact "
          "displacements")
    pitch = design.crossbeam_spacing
    refs = [pad_reference(mesh, h * pitch, (1e-3, 2e-3, 3e-3, 4e-3), cache) for h in ((4.5,) if quick else
                                                                                       (3, 4.5, 6))]
    grasp = reference_of(design, mesh, "grasp", cache)
    for size, (truth, cam) in cams.items():
        for ref in refs + [grasp]:
            s = evaluate_sequence(truth, cam, mesh, layout, design, model, ref, 5 * len(ref["F"]) + 1)
            print(f"   {size[0]}x{size[1]} {ref['label']}: {fmt(s)}")
            occ = occluder_of(layout, design, ref, 0.3)
            s = evaluate_sequence(truth, cam, mesh, layout, design, model, ref, 5 * len(ref["F"]) + 1, occ)
            print(f"   {size[0]}x{size[1]} {ref['label']}, 30 % hidden (disc r = {occ[1]:.1f} mm): {fmt(s)}")
    truth, cam = cams[(640, 480)]
    s = evaluate_sequence(truth, cam, mesh, layout, design, model, grasp, 200 if not quick else 60,
                          occluder_of(layout, design, grasp, 0.3))
    print(f"   640x480 {grasp['label']}, {s['frames']} frames, 30 % hidden: {fmt(s)}")
    return grasp


def throughput(cams, mesh, layout, design, model, grasp, n_frames):
    import cv2

    cv2.setNumThreads(1)
    truth, cam = cams[(640, 480)]
    maker = SceneMaker(mesh, layout, design)
    frames = [render_finger(truth, maker.scene(u), NOISY, seed=k)[0] for k, (u, *_) in
              enumerate(sequence(grasp, n_frames))]
    see = See(cam, layout, model, design, backend="auto")
    see.update(frames[0])  # the first frame: cold start, and numba's compiled kernels loaded
    print(f"\n4. throughput at 640x480, one thread (OpenCV, BLAS, numba), {len(frames) - 1} warm frames of the grasp:")
    t_det, t_all, c_det, c_all = [], [], [], []
    for im in frames[1:]:
        t0, c0 = time.perf_counter(), time.process_time()
        detect_dots(im, kernel_px=see.kernel_px, max_area_px=see.max_area_px)
        t1, c1 = time.perf_counter(), time.process_time()
        see.update(im)
        t2, c2 = time.perf_counter(), time.process_time()
        t_det.append(t1 - t0)
        t_all.append(t2 - t1)
        c_det.append(c1 - c0)
        c_all.append(c2 - c1)
    for name, det, whole in (("wall clock", t_det, t_all), ("CPU time of the process", c_det, c_all)):
        det, whole = np.array(det), np.array(whole)
        print(f"   {name}: a whole frame median {1e3 * np.median(whole):.1f} ms ({1 / np.median(whole):.1f} frames/s), "
              f"95th percentile {1e3 * np.percentile(whole, 95):.1f} ms; of it detection {1e3 * np.median(det):.1f} ms")


def main():
    quick = "--quick" in sys.argv
    if "--speed" in sys.argv:  # only the throughput (section 4), on the true camera
        design = FinRayDesign()
        mesh = build_mesh(design, quick=True)
        cam = true_camera((640, 480))
        throughput({(640, 480): (cam, cam)}, mesh, layout_of(design), design, DEFAULT.build(design),
                   reference_of(design, mesh, "grasp", default_cache_dir()), 200)
        return
    design = FinRayDesign()
    model = DEFAULT.build(design)
    mesh = build_mesh(design, quick=True)
    layout = layout_of(design)
    cache = default_cache_dir()
    print("Timings on a shared machine under load: wall clock, one process.")
    cams = calibration(quick)
    centroids(mesh, layout, design, pad_reference(mesh, 4.5 * design.crossbeam_spacing, (1e-3, 2e-3, 3e-3, 4e-3),
                                                  cache))
    grasp = end_to_end(cams, mesh, layout, design, model, quick, cache)
    throughput(cams, mesh, layout, design, model, grasp, 60 if quick else 200)


if __name__ == "__main__":
    main()
