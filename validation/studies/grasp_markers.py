"""The sensor on a grasp, the second way (issue #24, deliverables 3 and 4): the marker estimator on the side face.

For a reference grasp record (``validation.studies.grasp.reference_record`` with ``points`` = the markers'
material points, so that each waypoint holds the reference displacement at the markers, ``points_disp_m``):

1. the layout: :data:`N_MARKERS` side-face markers placed once per design by the estimator's covariance
   (:func:`corot.placement.place_markers`), friction-aware when μ_f > 0 (:func:`grasp_layouts`);
2. per waypoint, :data:`N_FRAMES` frames of the reference marker displacements with Gaussian noise σ =
   :data:`SIGMA_M` per component (seeded), estimated one after another by one :class:`corot.estimate.MarkerEstimator`
   per case (warm-started from the previous frame, as a camera's stream would be; ``friction=True`` when μ_f > 0);
3. the scores of each frame, defined as the paper's way's (``validation.studies.grasp._row``), in the same frame:
   forces are those the object exerts on the finger, x (the undeformed front face's normal, into the finger)
   and y (along it, up), heights are material heights on the front face:

   - total normal force error  Σ F_k / F_x,ref − 1,
   - resultant height error    Σ F_k y_k / Σ F_k − Y_ref [mm] (Y_ref the reference's point of action),
   - tangential force error    (Σ T_k − F_y,ref) / F_x,ref (T_k = 0 without friction).

A frame whose estimate is not "ok" counts as failed (its message is kept); the RMS and largest errors are over
the frames that are ok.
"""

from __future__ import annotations

import numpy as np

from corot.estimate import MarkerEstimator
from corot.spec import Finger
from corot.placement import place_markers

__all__ = ["N_MARKERS", "SIGMA_M", "N_FRAMES", "grasp_layouts", "wants_markers", "marker_rows", "marker_summary",
           "MARKER_HEADER", "fmt_marker_cells"]

#: the issue's marker budget, noise per component [m] and frames per waypoint
N_MARKERS = 24
SIGMA_M = 0.05e-3
N_FRAMES = 10

#: table columns of the marker way (one cell each, :func:`fmt_marker_cells`)
MARKER_HEADER = ("markers (24, σ = 0.05 mm): ok frames", "normal err RMS [%]", "normal err max [%]",
                 "height err max [mm]", "tangential err max [% of F_n]",
                 "noise-free frame: normal [%] / height [mm] / tangential [% of F_n] err", "reported 1σ of T [% of F_n]")


def grasp_layouts(model, design, frictions=(False, True)) -> dict:
    """{friction: MarkerSet} of :data:`N_MARKERS` side-face markers at σ = :data:`SIGMA_M`, placed once per design
    (frictionless and friction-aware)."""
    return {bool(f): place_markers(model, design, N_MARKERS, sigma=SIGMA_M, friction=bool(f)).markers
            for f in frictions}


def wants_markers(case: dict, pitch: float) -> bool:
    """Whether the study runs the marker way on ``case`` (a GraspCase as a dict): the issue's targets' cases, the
    cylinder r = 15 mm frictionless at nodes 3–7 and between, and at μ_f = 0.5 (``pitch``: crossbeam spacing [m])."""
    if case["shape"] != "cylinder" or case["radius_m"] != 15e-3:
        return False
    if case["mu_f"] == 0.5:
        return True
    return case["mu_f"] == 0 and 3 * pitch - 1e-9 <= case["height_m"] <= 7 * pitch + 1e-9


def _score(e, F_ref: np.ndarray, y_ref: float) -> dict:
    """The three errors of one estimate against the reference resultant (module docstring)."""
    tot = float(np.sum(e.forces_N))
    return {"normal": tot / F_ref[0] - 1.0,
            "height_mm": (float(np.sum(e.forces_N * e.heights_m)) / tot - y_ref) * 1e3,
            "tangential": (float(np.sum(e.tangential_N)) - F_ref[1]) / F_ref[0],
            "n_contacts": int(e.n_contacts)}


def _aggregate(frames: list, n: int) -> dict:
    out = {"frames": n, "frames_ok": len(frames)}
    if not frames:
        return out
    for k in ("normal", "height_mm", "tangential"):
        v = np.array([f[k] for f in frames])
        out[k + "_rms"] = float(np.sqrt(np.mean(v**2)))
        out[k + "_max"] = float(np.abs(v).max())
    out["n_contacts"] = sorted({f["n_contacts"] for f in frames})
    return out


def marker_rows(model, design, markers, rec: dict, seed=0) -> list[dict]:
    """Per waypoint of the reference record ``rec`` (with ``points_disp_m`` at ``markers``' material points), the
    marker way's scores over :data:`N_FRAMES` noisy frames (:func:`_aggregate` keys: frames, frames_ok, normal_rms,
    normal_max, height_mm_rms, height_mm_max, tangential_rms, tangential_max, n_contacts; the frames' messages
    where a frame failed, ``failed``; with friction the mean reported 1σ of ΣT over F_x,ref, ``tangential_sigma``;
    and the scores of the noise-free frame by a separate estimator, ``noise_free``: the bias without the noise)."""
    friction = rec["case"]["mu_f"] > 0
    est = MarkerEstimator(Finger.of(model), markers, friction=friction)
    clean_est = MarkerEstimator(Finger.of(model), markers, friction=friction)
    rng = np.random.default_rng(seed)
    sig = np.full((markers.n, 2), SIGMA_M)
    rows = []
    for way in rec["waypoints"]:
        d = way.get("points_disp_m")
        if d is None:
            rows.append({"reason": "reference waypoint not reached" if "points_disp_m" in way
                         else "the record holds no marker displacements"})
            continue
        clean = np.asarray(d, float)
        if clean.shape != (markers.n, 2):
            raise ValueError(f"the record's marker displacements have shape {clean.shape}, the layout {markers.n} "
                             f"markers: the record was sampled at other points")
        F_ref, frames, failed, sig_t = np.asarray(way["F_ref_N"], float), [], [], []
        for _ in range(N_FRAMES):
            e = est.update(clean + rng.normal(0.0, SIGMA_M, clean.shape), sig)
            if e.ok and e.n_contacts > 0:
                frames.append(_score(e, F_ref, way["action_ref_m"]))
                sig_t.append(float(np.sqrt(np.sum(e.tangential_sigma_N**2))) / F_ref[0])
            else:
                failed.append(e.message)
        row = _aggregate(frames, N_FRAMES)
        if friction and sig_t:
            row["tangential_sigma"] = float(np.mean(sig_t))
        e0 = clean_est.update(clean, sig)  # its own estimator: the noisy stream is not warm-started from it
        if e0.ok and e0.n_contacts > 0:
            row["noise_free"] = _score(e0, F_ref, way["action_ref_m"])
        if failed:
            row["failed"] = failed
        rows.append(row)
    return rows


def fmt_marker_cells(m: dict | None) -> str:
    """The marker way's cells of one table row (blank where the study did not run it)."""
    if m is None:
        return " |" * len(MARKER_HEADER)
    if "frames_ok" not in m or m["frames_ok"] == 0:
        return f" {m.get('reason', 'no frame ok')} |" + " |" * (len(MARKER_HEADER) - 1)
    c = m.get("noise_free")
    clean = "–" if c is None else f"{100 * c['normal']:+.2f} / {c['height_mm']:+.2f} / {100 * c['tangential']:+.2f}"
    sig_t = f"{100 * m['tangential_sigma']:.1f}" if "tangential_sigma" in m else "–"
    return (f" {m['frames_ok']}/{m['frames']} | {100 * m['normal_rms']:.2f} | {100 * m['normal_max']:.2f} | "
            f"{m['height_mm_max']:.2f} | {100 * m['tangential_max']:.2f} | {clean} | {sig_t} |")


def marker_summary(records: list) -> list[str]:
    """The issue's marker targets over the records' marker rows, one line each."""
    def rows(mu_pick):
        return [(r, m) for rec in records if mu_pick(rec["case"]["mu_f"])
                for r, m in zip(rec["rows"], rec.get("markers", ())) if m.get("frames_ok")
                and r["indent_m"] <= 8e-3 + 1e-12]

    out = []
    sel = rows(lambda mu: mu == 0)
    if sel:
        n = np.array([m["normal_rms"] for _, m in sel])
        h = np.array([m["height_mm_max"] for _, m in sel])
        ok = sum(m["frames_ok"] for _, m in sel)
        out.append(f"Markers (24, σ = 0.05 mm, 10 frames), frictionless r = 15 mm, 2–8 mm: normal force RMS largest "
                   f"{100 * n.max():.2f} %, {np.count_nonzero(n <= 0.03)} of {len(n)} waypoints within 3 % RMS; "
                   f"|height error| largest {h.max():.2f} mm, {np.count_nonzero(h <= 1.0)} of {len(h)} within 1 mm "
                   f"in every frame; {ok} of {sum(m['frames'] for _, m in sel)} frames ok (target: all).")
    sel = rows(lambda mu: mu == 0.5)
    if sel:
        t = np.array([m["tangential_max"] for _, m in sel])
        c = np.array([abs(m["noise_free"]["tangential"]) for _, m in sel if "noise_free" in m])
        s = np.array([m.get("tangential_sigma", np.nan) for _, m in sel])
        out.append(f"Markers with friction, mu_f = 0.5: |tangential error| largest {t.max():.3f} x F_n, "
                   f"{np.count_nonzero(t <= 0.1)} of {len(t)} waypoints within 0.1 x F_n in every frame "
                   f"(target: all); on the noise-free frames largest {c.max() if len(c) else np.nan:.3f} x F_n; "
                   f"the estimator's reported 1σ of T {np.nanmin(s):.3f}..{np.nanmax(s):.3f} x F_n.")
    return out
