"""Validation of the marker estimator against the continuum reference: synthetic camera frames.

Each case loads the reference finger (``reference_fem``) by pads centred at
given heights on the front face (at nodes or between them, ``PadAt``), pushed
along a displacement path; at every waypoint the reference's deformed P2
field is interpolated at the markers' material points (``basis.probes``, in
the mesh, not from the beam model), Gaussian noise of standard deviation σ is
added to each component, and :class:`corot.estimate.MarkerEstimator` (the
packaged calibrated beam model) estimates the contacts. Truth: the pads'
reactions (forces) and centres (heights). Trials of one case and noise level
follow each other as frames of a stream (warm-started), so the warm path is
what is measured.

Reported per noise level and marker count: force and height errors (RMS and
largest), how often the reported 1σ interval covers the true force and
height (a calibrated estimator: 68 %), and how often the contact count is
right. Reference solves are cached as npz files under ``<out>/cache``.

``finray estimate-validate --out DIR [--quick]`` writes ``DIR/estimate.md``,
``DIR/estimate.json`` and the figures.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import corot
from corot.estimate import MarkerEstimator
from corot.spec import Finger
from corot.placement import candidate_points
from geometry import FinRayDesign
from geometry.depth import DEFAULT_PLANE
from geometry.outputs import dumps_strict, write_text
from reference_fem import PadAt, build_mesh, solve_reference
from reference_fem.problem import pad_system
from validation.fit.depth_fit import idealisation_note
from validation.run.jobs import record_key
from validation.report.figures_markers import plot_error_vs_noise, plot_marker_case
from validation.report.marker_targets import (
    layouts_section,
    select,
    summarise,
    targets_section,
)
from validation.studies.marker_friction import beam_model_sampler
from validation.studies.marker_layouts import (
    calibration_cases,
    front_markers,
    marker_layouts,
    model_error_map,
    sample_field,
)

__all__ = ["StudyCase", "default_cases", "solve_case", "sample_field", "front_markers", "run_trials", "run_study"]

log = logging.getLogger(__name__)

CACHE_VERSION = 1


@dataclass(frozen=True)
class StudyCase:
    """Pads centred at ``heights_m`` (m,) loaded along ``load`` (n_way·m values, row by row).

    ``loading`` "disp": pad displacements [m]; "force": pad forces [N] (pairs: both pads push, as a
    real contact does; a displacement-controlled pair can pull at one pad).
    """

    heights_m: tuple
    load: tuple
    name: str
    loading: str = "disp"

    @property
    def path(self) -> np.ndarray:
        return np.asarray(self.load, float).reshape(-1, len(self.heights_m))


def default_cases(design, quick: bool = False) -> list[StudyCase]:
    """Single pads at nodes 2–8 and midway between them, pushed 2–10 mm; pairs at least 20 mm apart."""
    pitch = design.crossbeam_spacing
    if quick:
        heights = [3 * pitch, 4.5 * pitch, 6 * pitch]
        pushes = [4e-3, 8e-3]
        pairs = [(2 * pitch, 5 * pitch)]
    else:
        heights = [k * pitch for k in np.arange(2, 8.01, 0.5)]
        pushes = [2e-3, 4e-3, 6e-3, 8e-3, 10e-3]
        pairs = [(2 * pitch, 5 * pitch), (3 * pitch, 6.5 * pitch), (2.5 * pitch, 7 * pitch), (4 * pitch, 6.5 * pitch)]
    cases = [StudyCase((float(y),), tuple(pushes), f"single at {y * 1e3:.4g} mm") for y in heights]
    pair_path = [(0.2, 0.2), (0.4, 0.3), (0.6, 0.45)] + ([] if quick else [(0.8, 0.6)])  # N
    for a, b in pairs:
        cases.append(StudyCase((float(a), float(b)), tuple(v for row in pair_path for v in row),
                               f"pair at {a * 1e3:.4g} and {b * 1e3:.4g} mm", "force"))
    return cases


def _key(mesh, case: StudyCase) -> str:
    d = {"v": CACHE_VERSION, "n_vertex": mesh.n_vertex, "size": mesh.mesh_size, "design": mesh.design.to_dict(),
         "h": list(case.heights_m), "disp": list(case.load), "pts": float(np.round(mesh.points.sum(), 12))}
    if case.loading != "disp":
        d["loading"] = case.loading
    return record_key(d, 20)


def solve_case(mesh, case: StudyCase, cache_dir=None) -> dict:
    """The reference along the case's path: pad forces (n_way, m) [N], pad displacements (n_way, m) [m] and
    full fields (n_way, n_dof) [m].

    Cached as ``<cache_dir>/<key>.npz`` (key: mesh, design, heights, path). A
    waypoint not reached has NaN forces and fields; ``message`` says why.
    """

    path = None if cache_dir is None else Path(cache_dir) / f"{_key(mesh, case)}.npz"
    if path is not None and path.exists():
        with np.load(path, allow_pickle=False) as z:
            # a displacement-controlled case's pad displacements are its path
            disp = z["disp"] if "disp" in z.files else case.path
            return {"forces": z["forces"], "disp": disp, "u": z["u"], "message": str(z["message"]),
                    "wall": float(z["wall"])}
    pads = [PadAt(y) for y in case.heights_m]
    res = solve_reference(mesh, pads, return_states=True, **{case.loading: case.path})
    T = pad_system(mesh, pads, "pad").T
    u = np.array([T @ q if np.all(np.isfinite(q)) else np.full(T.shape[0], np.nan) for q in res.states])
    out = {"forces": res.forces_N, "disp": res.displacements_m, "u": u, "message": res.message,
           "wall": res.wall_time_s}
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, forces=out["forces"], disp=out["disp"], u=u, message=np.array(res.message),
                            wall=res.wall_time_s)
    return out


def run_trials(estimator, clean: np.ndarray, sigma: float, n_trials: int, rng) -> list:
    """``n_trials`` noisy frames of the clean marker displacements (n, 2) [m], one after another (warm)."""
    out = []
    sig = np.full(clean.shape, sigma)
    for _ in range(n_trials):
        e = estimator.update(clean + rng.normal(0.0, sigma, clean.shape), sig)
        out.append(e)
    return out


def _score(est, f_true, y_true) -> dict:
    """Errors of one estimate against the truth (contacts matched by height)."""
    m = len(f_true)
    rec = {"ok": est.ok, "k": est.n_contacts if est.ok else -1, "count_ok": est.ok and est.n_contacts == m,
           "time": est.wall_time_s, "consistent": bool(est.ok and est.consistent)}
    if not rec["count_ok"]:
        return rec
    order = np.argsort(est.heights_m)
    tr = np.argsort(y_true)
    f_e, y_e = est.forces_N[order], est.heights_m[order]
    sf, sy = est.force_sigma_N[order], est.height_sigma_m[order]
    ft, yt = np.asarray(f_true)[tr], np.asarray(y_true)[tr]
    rec.update(f_err=(f_e - ft) / ft, y_err=y_e - yt, f_cov=np.abs(f_e - ft) <= sf, y_cov=np.abs(y_e - yt) <= sy,
               f_sig=sf / ft, y_sig=sy)
    return rec


def _frames(mesh, design, cases, sol, layouts):
    """Clean marker frames per (case, waypoint) for each layout: dict (layout, n) -> list of (case, j, clean, F, y)."""
    out = {}
    for key, ms in layouts.items():
        X = ms.material_points(design)
        rows = []
        for c in cases:
            s = sol[c.name]
            for j in range(c.path.shape[0]):
                if not np.all(np.isfinite(s["forces"][j])):
                    continue
                rows.append((c, j, sample_field(mesh, s["u"][j], X), s["forces"][j], np.array(c.heights_m),
                             float(np.max(s["disp"][j]) * 1e3)))
        out[key] = rows
    return out


def _grid(model, design, frames, sigmas, n_trials, seed, layouts):
    """Every (layout, σ, case, waypoint): the scores of its trials."""

    results = []
    for (layout, n), rows in frames.items():
        for sigma in sigmas:
            ms = layouts[(layout, n)]
            ms = ms.with_observations(ms.disp_m, np.full((ms.n, 2), sigma))
            est = MarkerEstimator(Finger.of(model), ms)
            for i, (c, j, clean, F, y, push_mm) in enumerate(rows):
                # one noise stream per layout, noise level and frame: a part of the grid run alone draws the
                # same noise as the whole grid (the front layouts' streams are those of the front-only study)
                rng = np.random.default_rng([seed, n, round(sigma * 1e9), i] + ([] if layout == "front" else [1]))
                est.reset()
                clean_est = est.update(clean)  # the noise-free frame: the model's own error
                trials = run_trials(est, clean, sigma, n_trials, rng)
                results.append(dict(layout=layout, n=n, sigma=sigma, case=c.name, pairs=len(c.heights_m), way=j,
                                    push_mm=push_mm, F=F.tolist(), y=y.tolist(),
                                    clean=_score(clean_est, F, y), trials=[_score(t, F, y) for t in trials]))
    return results


def _table(results, sigmas, keys, pairs: int) -> list[str]:
    tol = "2 %" if pairs == 1 else "5 %"
    lines = ["| layout | markers | σ [mm] | frames | right count | force RMS [%] | force p95 / max [%] | height RMS [mm] | "
             f"height p95 / max [mm] | within {tol} and 1 mm | 1σ covers F | 1σ covers y | χ² consistent | "
             "noise-free max F [%] / y [mm] | frame median / p95 [ms] |", "|---|" + "---:|" * 14]
    for layout, n in keys:
        for s in sigmas:
            rows = select(results, (layout, n), s, pairs)
            if not rows:
                continue
            m = summarise(rows)
            if "f_rms" not in m:
                lines.append(f"| {layout} | {n} | {s * 1e3:g} | {m['n']} | 0 % | | | | | | | | | | |")
                continue
            lines.append(
                f"| {layout} | {n} | {s * 1e3:g} | {m['n']} | {100 * m['count_rate']:.1f} % | {100 * m['f_rms']:.2f} | "
                f"{100 * m['f_p95']:.2f} / {100 * m['f_max']:.2f} | {m['y_rms'] * 1e3:.3f} | "
                f"{m['y_p95'] * 1e3:.3f} / {m['y_max'] * 1e3:.3f} | {100 * m['within']:.1f} % | {100 * m['f_cov']:.1f} % | "
                f"{100 * m['y_cov']:.1f} % | {100 * m['consistent']:.1f} % | {100 * m['clean_f_max']:.2f} / "
                f"{m['clean_y_max'] * 1e3:.3f} | {m['t_median_ms']:.1f} / {m['t_p95_ms']:.1f} |")
    return lines


def _target_table(results, key, sigma) -> list[str]:
    """Per case at the target's markers and noise: largest force and height errors over pushes 4-10 mm."""
    lines = ["| case | pushes [mm] | frames | right count | force RMS / max [%] | height RMS / max [mm] | "
             "within target | 1σ covers F | 1σ covers y | noise-free max F [%] / y [mm] |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    sel = [r for r in select(results, key, sigma) if r["push_mm"] >= 4 - 1e-6]
    for case in dict.fromkeys(r["case"] for r in sel):
        rows = [r for r in sel if r["case"] == case]
        m = summarise(rows)
        pushes = ", ".join(f"{r['push_mm']:.3g}" for r in rows)
        if "f_rms" not in m:
            lines.append(f"| {case} | {pushes} | {m['n']} | 0 % | | | | | | |")
            continue
        lines.append(f"| {case} | {pushes} | {m['n']} | {100 * m['count_rate']:.1f} % | {100 * m['f_rms']:.2f} / "
                     f"{100 * m['f_max']:.2f} | {m['y_rms'] * 1e3:.3f} / {m['y_max'] * 1e3:.3f} | "
                     f"{100 * m['within']:.1f} % | {100 * m['f_cov']:.1f} % | {100 * m['y_cov']:.1f} % | "
                     f"{100 * m['clean_f_max']:.2f} / {m['clean_y_max'] * 1e3:.3f} |")
    return lines


SIGMAS = (0.02e-3, 0.05e-3, 0.1e-3)  # marker noise levels [m]
COUNTS = (6, 12, 24)  # markers on the front beam
SIDE_COUNTS = (12, 24)  # markers placed on the whole side face by the estimator's covariance
ME_COUNTS = ()  # the same, weighed by the beam model's error against the reference (validation/studies/marker_layouts.py): no
# better than "side" (pairs, 24 markers, 640 frames: 71.7 % of frames with each force within 5 %, side 74.1 %)


def run_study(out, quick: bool = False, n_trials: int | None = None, seed: int = 0, mesh=None, sigmas=None,
              counts=None, side_counts=None, me_counts=None, cases=None) -> dict:
    """Solve the cases, run the trials, write ``estimate.md``, ``estimate.json`` and figures into ``out``.

    ``sigmas`` [m], ``counts`` (front layouts), ``side_counts`` and ``me_counts`` (placed side-face layouts,
    :mod:`validation.studies.marker_layouts`) default to ``SIGMAS``, ``COUNTS``, ``SIDE_COUNTS`` and ``ME_COUNTS``
    (quick: front 6 and 12, side 12, no side-me); ``cases`` to
    :func:`default_cases`. Each (layout, σ, frame) draws its own noise stream, so a part of the grid gives
    the numbers of the whole.
    """

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    design = FinRayDesign()
    mesh = build_mesh(design, quick=quick) if mesh is None else mesh
    model = corot.from_design(design)
    cases = default_cases(design, quick) if cases is None else list(cases)
    t0 = time.perf_counter()
    sol = {c.name: solve_case(mesh, c, out / "cache") for c in cases}
    t_ref = time.perf_counter() - t0
    sigmas = list(SIGMAS if sigmas is None else sigmas)
    counts = list((COUNTS[:2] if quick else COUNTS) if counts is None else counts)
    side_counts = list((SIDE_COUNTS[:1] if quick else SIDE_COUNTS) if side_counts is None else side_counts)
    me_counts = list((() if quick else ME_COUNTS) if me_counts is None else me_counts)
    n_trials = (4 if quick else 10) if n_trials is None else int(n_trials)
    layouts = study_layouts(mesh, model, design, (counts, side_counts, me_counts), out / "cache")
    frames = _frames(mesh, design, cases, sol, layouts)
    t1 = time.perf_counter()
    results = _grid(model, design, frames, sigmas, n_trials, seed, layouts)
    t_est = time.perf_counter() - t1
    keys = list(layouts)
    _write(out, results, sigmas, layouts, cases, sol, mesh, model, design, t_ref, t_est, quick, n_trials)
    return {"results": results, "sigmas": sigmas, "keys": keys, "layouts": layouts}


def study_layouts(mesh, model, design, counts, cache_dir) -> dict:
    """The layouts of :func:`validation.studies.marker_layouts.marker_layouts` for ``counts`` = (front, side, side-me
    counts), side-me with the beam model's error map from the calibration cases solved on ``mesh`` (cached in
    ``cache_dir``)."""
    front, side, me = counts
    if not me:
        return marker_layouts(model, design, front, side)
    calib = [(c, solve_case(mesh, c, cache_dir)) for c in calibration_cases(design, StudyCase)]
    err = model_error_map(mesh, model, design, candidate_points(design), calib, sample_field,
                          lambda truth: beam_model_sampler(model, design, truth))
    return marker_layouts(model, design, front, side, me, err)


def _write(out, results, sigmas, layouts, cases, sol, mesh, model, design, t_ref, t_est, quick, n_trials):
    keys = list(layouts)
    unreached = [f"{c.name}: {sol[c.name]['message']}" for c in cases
                 if not np.all(np.isfinite(sol[c.name]["forces"]))]
    md = ["# Contacts from markers against the continuum reference", "",
          f"Reference: {mesh.label}, {mesh.n_vertex} vertices, P2, pads centred at the given heights "
          f"(displacement-controlled; true force = pad reaction, true height = pad centre). Beam model: "
          f"{model.description}. Layouts: \"front\", markers evenly spaced on the front beam's centre line from 4 "
          f"to {(design.height - 4e-3) * 1e3:g} mm; \"side\", markers on the centre lines of all members (front, "
          "back and crossbeams) placed by the estimator's covariance (`corot/placement.py`, listed below); "
          f"{n_trials} noisy frames per case, waypoint and noise level, "
          "each warm-started from the frame before (the first from a noise-free frame)."
          + (f" Reference solves {t_ref:.1f} s (cached), estimation {t_est:.1f} s." if np.isfinite(t_est) else ""),
          "", f"Reference {idealisation_note(design, DEFAULT_PLANE)}.", "",
          ""]
    md += targets_section(results, keys, 0.05e-3)
    md += ["", "## One contact (pads at nodes 2-8 and midway), pushes 2-10 mm", ""]
    md += _table(results, sigmas, keys, 1)
    md += ["", "## Two contacts at least 20 mm apart (force-controlled pads, 0.2/0.2 to 0.8/0.6 N)", ""]
    md += _table(results, sigmas, keys, 2)
    target_s = 0.05e-3
    for key in [k for k in (("front", 12), ("side", 24), ("side", 12)) if k in keys][:2]:
        md += ["", f"## Per case: {key[0]} layout, {key[1]} markers, σ = {target_s * 1e3:g} mm, pushes of 4 mm and "
               "more (largest pad displacement)", ""]
        md += _target_table(results, key, target_s)
    md += layouts_section(design, keys, layouts)
    if unreached:
        md += ["", "Waypoints the reference did not reach (left out):", ""] + [f"- {u}" for u in unreached]
    md += ["", "Figures: `estimate_finger.png` (the deformed reference with the markers, true and estimated "
           "contacts), `estimate_noise.png` (errors against noise)."]
    write_text((out / "estimate.md"), "\n".join(md) + "\n")
    summary = {f"{p}:{lay}:{n}:{s * 1e3:g}": summarise(select(results, (lay, n), s, p))
               for p in (1, 2) for lay, n in keys for s in sigmas}
    write_text((out / "estimate.json"), dumps_strict({"quick": quick, "summary": summary}, indent=1, default=float))
    write_text((out / "estimate_frames.json"), dumps_strict(results, default=_plain))

    plot_error_vs_noise(results, sigmas, keys, out / "estimate_noise.png")
    plot_marker_case(mesh, model, design, cases, sol, out / "estimate_finger.png")


def _plain(x):
    """JSON for the numpy values of the per-frame records."""
    return x.tolist() if isinstance(x, np.ndarray) else (bool(x) if isinstance(x, np.bool_) else float(x))


def write_report(out, quick: bool = False) -> None:
    """Rewrite ``estimate.md`` and the figures of ``out`` from its ``estimate_frames.json`` (no new trials)."""

    out = Path(out)
    results = json.loads((out / "estimate_frames.json").read_text())
    for r in results:
        for t in [r["clean"], *r["trials"]]:
            for k in ("f_err", "y_err", "f_cov", "y_cov", "f_sig", "y_sig"):
                if k in t:
                    t[k] = np.asarray(t[k])
    design = FinRayDesign()
    mesh = build_mesh(design, quick=quick)
    cases = default_cases(design, quick)
    sol = {c.name: solve_case(mesh, c, out / "cache") for c in cases}
    sigmas = sorted({r["sigma"] for r in results})
    keys = list(dict.fromkeys((r.get("layout", "front"), r["n"]) for r in results))
    model = corot.from_design(design)
    layouts = study_layouts(mesh, model, design, [sorted({n for lay, n in keys if lay == name})
                                                  for name in ("front", "side", "side-me")], out / "cache")
    layouts = {k: layouts[k] for k in keys}
    n_trials = len(results[0]["trials"])
    _write(out, results, sigmas, layouts, cases, sol, mesh, model, design, float("nan"),
           float("nan"), quick, n_trials)
