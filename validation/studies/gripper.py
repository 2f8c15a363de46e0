"""The two-finger grasp: the continuum reference's gripper, and beside it the beam model and the sensor.

For one :class:`geometry.gripper.GraspSetup` (object, height, strokes, μ_f, pull):

1. the reference (``reference_fem.contact.gripper.solve_gripper``, quick mesh by default): grip force, each
   finger's resultant and point of action, the object's pose, the pull-out force (cached in the one reference
   cache, keyed by the setup, the mesh and ``code_version()``);
2. the beam model's prediction, :func:`beam_prediction` (``corot.grasp.solve_beam_grasp``, merged from branch
   grasp-beam) and its errors against the reference: grip force [%], object pose [mm], pull-out force [%];
3. the sensor's reading, :func:`sensor_reading`: **the hook** where the marker estimator on a two-finger grasp
   plugs in (branch grasp-sense); on this branch it reports that it is not available, with the reason.

``finray grasp --fingers 2 ...`` runs one setup; ``finray grasp --fingers 2 --out DIR`` the study
(:func:`study_setups`), writing ``gripper.md``, ``gripper.json``, a figure and a VTU per case.
"""

from __future__ import annotations

import zlib
import logging
import time
from pathlib import Path

import numpy as np

from corot.grasp import solve_beam_grasp
from geometry.gripper import GraspSetup
from geometry.obstacles import Cylinder, Ellipse, RoundedBox, plate_between
from reference_fem.contact.gripper import solve_gripper
from reference_fem.contact.gripper_results import plot_gripper, write_gripper_vtu
from reference_fem.mesh import build_mesh
from validation.run.cache import DiskCache, default_cache_dir
from validation.run.jobs import record_key
from geometry.outputs import write_json, write_text
from geometry.outputs import json_values

__all__ = ["make_object", "reference_record", "beam_prediction", "sensor_reading", "compare", "evaluate_setup",
           "study_setups", "run_study", "strict"]

log = logging.getLogger(__name__)

#: version of the cached record's layout; part of the key
RECORD_FORMAT = 1


#: ``x`` (numbers, arrays, tuples, dicts) as JSON values, non-finite numbers as None (the one rule,
#: :func:`geometry.outputs.json_values`)
strict = json_values


def make_object(shape: str, radius: float | None = None, size: tuple | None = None):
    """The object a gripper holds: "cylinder" (``radius``), "box" (``size`` = width, height; edge ``radius``),
    "plate" (``size`` = thickness, length; edges a quarter of the thickness), "ellipse" (``size`` = semi-axes a
    across, b along the fingers). Lengths [m]."""
    if shape == "cylinder":
        return Cylinder(20e-3 if radius is None else radius)
    if shape == "box":
        w, h = size or (30e-3, 24e-3)
        return RoundedBox(w, h, 3e-3 if radius is None else radius)
    if shape == "plate":
        t, L = size or (6e-3, 40e-3)
        return plate_between(t, L)
    if shape == "ellipse":
        a, b = size or (12e-3, 20e-3)
        return Ellipse(a, b)
    raise ValueError(f"object must be one of ('cylinder', 'box', 'plate', 'ellipse'), got {shape!r}")


def _key(setup: GraspSetup, mesh) -> str:
    return record_key({"format": RECORD_FORMAT, "setup": repr(setup), "n_vertex": mesh.n_vertex}, 24)


def _stem(setup: GraspSetup) -> str:
    return f"gripper_{zlib.crc32(repr(setup).encode()):08x}"  # a file name, stable across code versions


def reference_record(setup: GraspSetup, mesh, cache_dir=None, out_dir=None, plot=None, vtu=None) -> dict:
    """The reference's strict-JSON record of ``setup`` (cached); with ``out_dir`` (or ``plot``/``vtu`` paths) the
    figure and VTU of the last waypoint (solved again when they are wanted and missing)."""
    cache, key = DiskCache(cache_dir), _key(setup, mesh)
    stem = None if out_dir is None else Path(out_dir) / _stem(setup)
    plot = f"{stem}.png" if stem is not None else plot
    vtu = f"{stem}.vtu" if stem is not None else vtu
    wanted = [p for p in (plot, vtu) if p is not None and not Path(p).exists()]
    hit = None if wanted else cache.get_record(key)
    if hit is not None:
        return hit
    c0 = time.process_time()
    res = solve_gripper(setup, mesh)
    rec = strict(res.to_json())
    rec["cpu_time_s"] = time.process_time() - c0
    if res.ways:
        if plot is not None:
            plot_gripper(res, plot)
            rec["figure"] = Path(plot).name
        if vtu is not None:
            write_gripper_vtu(res, vtu)
    cache.put_record(key, rec)
    return rec


def beam_prediction(setup: GraspSetup) -> dict:
    """The beam model's grasp of ``setup`` (``corot.grasp.solve_beam_grasp``), strict JSON with its wall time."""
    t0 = time.perf_counter()
    try:
        res = solve_beam_grasp(setup)
    except (ValueError, RuntimeError, NotImplementedError) as exc:
        return {"available": False, "reason": f"beam model: {exc}"}
    rec = strict(res.to_json())
    rec["available"] = True
    rec["wall_time_s"] = time.perf_counter() - t0
    return rec


def sensor_reading(setup: GraspSetup, reference: dict) -> dict:
    """THE HOOK for the sensor: the grip read from each finger's markers on the reference grasp (branch
    grasp-sense's estimator). Not on this branch: reported as not available, with the reason."""
    return {"available": False, "reason": "the marker estimator on a two-finger grasp (branch grasp-sense) is not "
                                          "merged on this branch: no reading"}


def _pose_mm(rec_pose) -> np.ndarray | None:
    if rec_pose is None:
        return None
    if isinstance(rec_pose, dict):
        return np.array([rec_pose["x_m"], rec_pose["y_m"]]) * 1e3
    return np.asarray(rec_pose[:2], float) * 1e3


def compare(ref: dict, beam: dict) -> dict:
    """Errors of the beam model against the reference at the end of closing: grip force [%], object pose [mm]
    (largest of x, y), pull-out force [%]; each None with a reason when either side has no number."""
    out = {}
    closed = next((w for w in reversed(ref.get("waypoints", [])) if w["phase"] == "close"), None)
    if not beam.get("available") or not beam.get("converged") or ref.get("grip_N") is None or closed is None:
        why = beam.get("reason") or beam.get("message") or ref.get("message") or "no grasp"
        return {"grip_err_pct": None, "pose_err_mm": None, "pull_out_err_pct": None, "reason": why}
    out["grip_err_pct"] = 100 * (beam["grip_force_N"] / ref["grip_N"] - 1.0)
    pb, pr = _pose_mm(beam.get("pose")), _pose_mm(closed["pose"])
    out["pose_err_mm"] = None if pb is None else float(np.abs(pb - pr).max())
    if ref.get("pull_out_N") is not None and beam.get("pull_out_N") is not None:
        out["pull_out_err_pct"] = 100 * (beam["pull_out_N"] / ref["pull_out_N"] - 1.0)
    else:
        out["pull_out_err_pct"] = None
        out["pull_out_reason"] = (ref.get("pull_note") if ref.get("pull_out_N") is None
                                  else beam.get("pull_message", "the beam model gives no pull-out force"))
    return out


def evaluate_setup(setup: GraspSetup, quick: bool = True, mesh=None, cache_dir=None, out_dir=None, plot=None,
                   vtu=None) -> dict:
    """Reference, beam model and sensor on ``setup``: {"reference", "beam", "sensor", "errors", "label"}."""
    mesh = build_mesh(setup.gripper.right, quick=quick) if mesh is None else mesh
    ref = reference_record(setup, mesh, cache_dir, out_dir, plot, vtu)
    beam = beam_prediction(setup)
    return {"label": setup.label, "reference": ref, "beam": beam, "sensor": sensor_reading(setup, ref),
            "errors": compare(ref, beam)}


def study_setups(full: bool = False) -> list[GraspSetup]:
    """The study's setups (object centre at 40 mm, strokes 2–8 mm, pulled 4 mm with friction).

    Default (affordable, docs/gripper.md gives its cost): a cylinder r = 20 mm at μ_f = 0, 0.3; r = 5 and 40 mm,
    a box, a plate and an ellipse at μ_f = 0.3. ``full``: every object at μ_f 0, 0.3 and 0.8, cylinders r 5, 10,
    20, 40 mm."""
    strokes = (2e-3, 4e-3, 6e-3, 8e-3)
    objs = [make_object("cylinder", r) for r in ((5e-3, 10e-3, 20e-3, 40e-3) if full else (5e-3, 20e-3, 40e-3))]
    objs += [make_object(s) for s in ("box", "plate", "ellipse")]
    mus = (0.0, 0.3, 0.8) if full else (0.3,)
    out = [GraspSetup(ob, 0.04, strokes, mu_f=mu, pull_m=4e-3 if mu > 0 else 0.0) for ob in objs for mu in mus]
    if not full:
        out.insert(0, GraspSetup(make_object("cylinder", 20e-3), 0.04, strokes))
    return out


def _row(rec: dict) -> str:
    ref, beam, e = rec["reference"], rec["beam"], rec["errors"]

    def f(v, fmt):
        return "–" if v is None else format(v, fmt)

    closed = next((w for w in reversed(ref.get("waypoints", [])) if w["phase"] == "close"), None)
    pose = "–" if closed is None else f"{closed['pose']['x_m'] * 1e3:+.3f}, {closed['pose']['y_m'] * 1e3:.3f}"
    return (f"| {rec['label']} | {f(ref.get('grip_N'), '.4f')} | {pose} | {f(ref.get('pull_out_N'), '.4f')} | "
            f"{f(ref.get('cpu_time_s'), '.0f')} | {f(beam.get('grip_force_N'), '.4f')} | "
            f"{f(beam.get('pull_out_N'), '.4f')} | {f(e.get('grip_err_pct'), '+.2f')} | "
            f"{f(e.get('pose_err_mm'), '.3f')} | {f(e.get('pull_out_err_pct'), '+.2f')} | "
            f"{'ok' if ref.get('converged') else ref.get('message', '')} |")


def run_study(out, full: bool = False, quick: bool = True, cache_dir=None, setups=None) -> Path:
    """Every setup of :func:`study_setups` (or ``setups``): ``gripper.md``, ``gripper.json``, figures, VTUs."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    setups = study_setups(full) if setups is None else list(setups)
    mesh = build_mesh(setups[0].gripper.right, quick=quick)
    cache_dir = default_cache_dir() if cache_dir is None else cache_dir
    records = []
    for s in setups:
        log.info("gripper study: %s", s.label)
        records.append(evaluate_setup(s, quick, mesh, cache_dir, out_dir=out))
    lines = ["# The two-finger grasp: reference, beam model, sensor", "",
             "Reference: two continuum fingers (quick mesh) closing on a free rigid object by the strokes, then a "
             "displacement-controlled pull along the fingers until gross slip (reference_fem.contact.gripper). "
             "Beam model: corot.grasp.solve_beam_grasp on the same GraspSetup. Errors at the end of closing.", "",
             "| case | grip ref [N] | pose ref x, y [mm] | pull-out ref [N] | ref CPU [s] | grip beam [N] | "
             "pull-out beam [N] | grip err [%] | pose err [mm] | pull-out err [%] | reference |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [_row(r) for r in records]
    cpu = sum(r["reference"].get("cpu_time_s") or 0.0 for r in records)
    lines += ["", f"Wall time {time.perf_counter() - t0:.0f} s; reference CPU time {cpu:.0f} s (records from the "
                  "cache cost nothing).", ""]
    lines += [f"![{r['label']}]({r['reference']['figure']})" for r in records if r["reference"].get("figure")]
    write_text(out / "gripper.md", "\n".join(lines) + "\n")
    write_json(out / "gripper.json", strict(records), indent=1)
    return out / "gripper.md"
