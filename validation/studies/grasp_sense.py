"""The grip force read from markers on reference grasps (issue #30, item 3b): :class:`corot.grasp_reading.GraspReader`
against the continuum reference, beside the paper's way with the bracketing nodes.

Per case (:func:`held_out_cases` and any ``GraspCase``) and waypoint: one friction-aware layout of 24 side-face
markers (the same for every case: a sensor does not know μ_f), ``n_frames`` frames of the reference marker
displacements with Gaussian noise σ = 0.05 mm (seeded), read one after another by one reader per friction mode
("auto": chosen by the data; "none": a contact known frictionless). Scores over the frames that are ok:

- error e = F_grip / F_x,ref − 1; bias (mean), RMS;
- the reader's own bound: RMS of its reported 1σ (the Cramér–Rao bound at the estimate), and RMS / bound;
- 1σ coverage: the share of frames with |e| <= σ_reported / F_x,ref (68 % for an unbiased Gaussian estimate);
- the models chosen and the flags raised.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from corot.grasp_reading import GraspReader
from validation.studies.grasp import GraspCase, evaluate_case
from validation.studies.grasp_markers import N_MARKERS, SIGMA_M, grasp_layouts
from geometry.outputs import write_json, write_text

__all__ = ["held_out_cases", "sense_rows", "run_sense_study"]


def held_out_cases(design, quick: bool = True) -> list:
    """Issue #30's held-out grasps: cylinder r 25 at node 4.5 (3, 6 mm), r 8 at node 6.3 (4 mm), a box corner
    (edge r 2) at node 3.6 (3 mm), r 20 at node 5.5 (5 mm, μ_f 0.3); and from the grasp study r 40 at node 3
    (2, 4 mm: a 7 mm patch) and r 15 at node 4 with μ_f 0.5 (4, 8 mm)."""
    p = design.crossbeam_spacing
    return [GraspCase("cylinder", 25e-3, 4.5 * p, (3e-3, 6e-3), 0.0, quick),
            GraspCase("cylinder", 8e-3, 6.3 * p, (4e-3,), 0.0, quick),
            GraspCase("box", 2e-3, 3.6 * p, (3e-3,), 0.0, quick),
            GraspCase("cylinder", 20e-3, 5.5 * p, (5e-3,), 0.3, quick),
            GraspCase("cylinder", 40e-3, 3 * p, (2e-3, 4e-3), 0.0, quick),
            GraspCase("cylinder", 15e-3, 4 * p, (4e-3, 8e-3), 0.5, quick)]


def _scores(readings: list, F_ref: float) -> dict:
    ok = [r for r in readings if r.ok]
    out = {"frames": len(readings), "frames_ok": len(ok)}
    if not ok:
        return out
    e = np.array([r.grip_force_N / F_ref - 1 for r in ok])
    s = np.array([r.grip_sigma_N / F_ref for r in ok])
    models = [r.model + ("+friction" if r.frictional else "") for r in ok]
    flags = [f.split(":")[0].split(" (")[0] for r in ok for f in r.flags]
    out.update(bias=float(e.mean()), rms=float(np.sqrt(np.mean(e**2))), bound=float(np.sqrt(np.mean(s**2))),
               coverage=float(np.mean(np.abs(e) <= s)), models={m: models.count(m) for m in sorted(set(models))},
               flags={f: flags.count(f) for f in sorted(set(flags))})
    out["ratio"] = out["rms"] / out["bound"]
    return out


def sense_rows(model, design, markers, rec: dict, n_frames: int = 20, seed: int = 0) -> list:
    """Per waypoint of ``rec`` (with ``points_disp_m`` at ``markers``), {mode: scores} for "auto" and "none"."""
    rows = []
    sig = np.full((markers.n, 2), SIGMA_M)
    for mode in ("auto", "none"):
        reader = GraspReader(model, markers, design, friction=mode)
        rng = np.random.default_rng(seed)
        for j, way in enumerate(rec["waypoints"]):
            if j >= len(rows):
                rows.append({"indent_m": way["indent_m"], "F_ref_N": way["F_ref_N"], "patch_m": way["patch_m"]})
            if way.get("points_disp_m") is None:
                rows[j]["reason"] = "reference waypoint not reached"
                continue
            clean = np.asarray(way["points_disp_m"], float)
            reads = [reader.update(clean + rng.normal(0.0, SIGMA_M, clean.shape), sig) for _ in range(n_frames)]
            rows[j][mode] = _scores(reads, float(way["F_ref_N"][0]))
    return rows


def _line(rec: dict, r: dict, paper: dict) -> str:
    c = rec["case"]
    rad = "" if c["radius_m"] is None else f" r {c['radius_m'] * 1e3:g}"
    head = (f"| {c['shape']}{rad} at {c['height_m'] * 1e3:.4g} mm, μ_f {c['mu_f']:g} | {r['indent_m'] * 1e3:g} | "
            f"{r['F_ref_N'][0]:.4f} | {(r['patch_m'][1] - r['patch_m'][0]) * 1e3:.2f} | ")
    pw = (f"{','.join(map(str, paper['nodes']))}: {100 * paper['normal_err']:+.2f} / {paper['action_err_mm']:+.2f} | "
          if "normal_err" in paper else f"{paper.get('reason', '–')} | ")
    cells = []
    for mode in ("auto", "none"):
        m = r.get(mode, {})
        if not m.get("frames_ok"):
            cells.append(f"{r.get('reason', 'no frame ok')} | | | |")
            continue
        cells.append(f"{100 * m['bias']:+.2f} / {100 * m['rms']:.2f} | {100 * m['bound']:.2f} ({m['ratio']:.2f}) | "
                     f"{100 * m['coverage']:.0f} % | {', '.join(f'{k} {v}' for k, v in m['models'].items())}; "
                     f"{', '.join(f'{k} {v}' for k, v in m['flags'].items()) or 'no flag'} |")
    return head + pw + " ".join(cells)


def run_sense_study(out, design, model, cases=None, n_frames: int = 20, cache_dir=None) -> Path:
    """The study on ``cases`` (default :func:`held_out_cases`): ``grasp_sense.md`` and ``grasp_sense.json`` in
    ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    markers = grasp_layouts(model, design, (True,))[True]
    records = []
    for i, case in enumerate(held_out_cases(design) if cases is None else cases):
        rec = evaluate_case(design, case, model=model, cache_dir=cache_dir, points=markers.material_points(design))
        rec["sense"] = sense_rows(model, design, markers, rec, n_frames, seed=i)
        records.append(rec)
    head = ["# The grip force from markers on reference grasps", "",
            f"{N_MARKERS} friction-aware side-face markers, σ = {SIGMA_M * 1e3:g} mm, {n_frames} frames per waypoint. "
            "Paper's way: bracketing nodes, normal error [%] / height error [mm]. Markers: bias / RMS of the grip "
            "force [%], the reader's bound [%] (RMS / bound), 1σ coverage, models chosen and flags; 'auto' chooses "
            "friction by the data, 'none' reads a contact known frictionless.", "",
            "| case | indent [mm] | F_n ref [N] | patch [mm] | paper's way | auto: bias / RMS | auto: bound | "
            "auto: coverage | auto: models; flags | none: bias / RMS | none: bound | none: coverage | "
            "none: models; flags |", "|" + "---|" * 13]
    lines = [_line(rec, r, p) for rec in records for r, p in zip(rec["sense"], rec["rows"])]
    write_text(out / "grasp_sense.md", "\n".join(head + lines) + "\n")
    write_json(out / "grasp_sense.json", records, indent=1, default=float)
    return out / "grasp_sense.md"
