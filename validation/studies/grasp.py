"""The sensor on a grasp, the paper's way: a rigid object pressed into the reference, its contact nodes' displacements
fed to the beam model, and the forces compared.

For one :class:`GraspCase` (object, radius, height, indentations, μ_f):

1. the reference grasp (``reference_fem.contact.solve_grasp``): the object is placed against the front face at
   the height and pushed in +x to each indentation; the truth is the resultant contact force on the finger
   (normal F_x, tangential F_y) and its point of action (the normal force's centroid height);
2. the contact nodes a user of the paper's method would choose (:func:`chosen_nodes`): by default the two that
   bracket the point of action, or the node at it (``rule="nearest"``: the nodes in the patch widened by a quarter
   pitch, else the one nearest the point of action), each prescribed with its own displacement (no distributed load);
3. the reference displacement of the front face at each chosen node's height (``validation.studies.marker_layouts.sample_field``)
   is prescribed at that node of the packaged beam model (``corot.spec.DEFAULT``): u_x only when frictionless
   (the node slides, ``corot.sense``), u_x and u_y with friction (both components prescribed, so the beam model
   returns a tangential force too);
4. errors: total normal force (relative), tangential force (relative to the reference normal force) and the
   resultant's height (beam: Σ F_k y_k / Σ F_k) [mm].

``finray grasp`` runs one case; ``finray grasp --out DIR`` the study (:func:`study_cases`), writing
``grasp.md``, ``grasp.json`` and figures. Reference solves are records of the one reference cache
(``validation.run.cache.DiskCache``) keyed by the case, the mesh and ``code_version()`` (the code of
``geometry`` and ``reference_fem``).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from corot.controls import PathControls
from corot.finger import sense
from corot.spec import DEFAULT
from geometry.frame import beam_frame
from geometry.outputs import dumps_strict, write_text
from reference_fem.contact import (
    make_obstacle,
    plate_between,
    place_against,
    plot_grasp,
    solve_grasp,
    write_grasp_vtu,
)
from reference_fem.contact.grasp import GraspOptions, GraspProblem
from reference_fem.mesh import build_mesh
from validation.run.cache import DiskCache, default_cache_dir
from validation.run.jobs import record_key
from validation.studies.grasp_markers import (
    MARKER_HEADER,
    fmt_marker_cells,
    grasp_layouts,
    marker_rows,
    marker_summary,
    wants_markers,
)
from validation.studies.marker_layouts import sample_field

__all__ = ["GraspCase", "reference_grasp", "displaced_finger", "DisplacedFinger", "chosen_nodes", "beam_forces",
           "evaluate_case", "evaluate_markers", "study_cases", "run_study"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GraspCase:
    """One grasp: ``shape`` ("cylinder", "plate", "box"), ``radius_m`` (cylinder or box edge), contact height
    ``height_m`` on the front face, indentations ``indent_m`` (waypoints, +x into the finger), ``mu_f``."""

    shape: str
    radius_m: float | None
    height_m: float
    indent_m: tuple
    mu_f: float = 0.0
    quick: bool = False
    angle_rad: float = 0.0

    def __post_init__(self) -> None:
        make_obstacle(self.shape, self.radius_m)  # checks the shape and radius
        if not (math.isfinite(self.height_m) and self.height_m > 0):
            raise ValueError(f"height must be a positive height on the front face in m, got {self.height_m!r}")
        ind = tuple(float(v) for v in self.indent_m)
        if not ind or not all(math.isfinite(v) and 0 < v < 0.02 for v in ind):
            raise ValueError(f"indentations must be in (0, 20) mm, in m, got {self.indent_m!r}")
        object.__setattr__(self, "indent_m", ind)
        if not (math.isfinite(self.mu_f) and 0 <= self.mu_f <= 2):
            raise ValueError(f"mu_f must be a friction coefficient in [0, 2], got {self.mu_f!r}")

    @property
    def label(self) -> str:
        r = "" if self.radius_m is None else f" r={self.radius_m * 1e3:g}mm"
        tilt = f", tilted {math.degrees(self.angle_rad):g} deg" if self.angle_rad else ""
        return f"{self.shape}{r} at {self.height_m * 1e3:.4g}mm{tilt}, mu_f={self.mu_f:g}"


def _mesh(design, quick: bool):
    return build_mesh(design, quick=quick)


#: version of the cached reference record's layout (:func:`reference_record`); part of the key
RECORD_FORMAT = 1
#: length of the plate pressed parallel to the face [m]
PLATE_LENGTH_M = 40e-3


def _key(design, case: GraspCase, mesh, points=None) -> str:
    d = {"format": RECORD_FORMAT, "case": asdict(case), "design": design.to_dict(), "n_vertex": mesh.n_vertex}
    if points is not None:
        d["points"] = np.round(np.asarray(points, float), 12).tolist()
    return record_key(d, 24)


def reference_grasp(design, case: GraspCase, mesh=None):
    """The reference ``GraspResult`` of ``case`` on ``design`` (``mesh`` default: the case's quick or default mesh)."""
    mesh = _mesh(design, case.quick) if mesh is None else mesh
    ob, options = make_obstacle(case.shape, case.radius_m), GraspOptions()
    if case.shape == "plate" and case.angle_rad == 0.0:
        # a plate parallel to the face: 40 mm long about the height (an endless one reaches the clamped root and
        # pushes the clamp: 901 N at 0.24 mm), on the rough law that a flush flat contact needs (contact.gripper)
        ob, options = plate_between(4e-3, PLATE_LENGTH_M, 1e-3), GraspOptions(rough_m=None)
    pb_boundary = GraspProblem(mesh, ob, case.mu_f, "neo-hookean", "depth", options).boundary
    lo, hi = 0.5 * design.crossbeam_spacing, float(design.height - design.R_node)
    if not lo <= case.height_m <= hi:
        raise ValueError(f"height {case.height_m * 1e3:.4g} mm is off the straight front face "
                         f"({lo * 1e3:.4g}..{hi * 1e3:.4g} mm)")
    pose0 = place_against(pb_boundary, ob, case.height_m, case.angle_rad, x_face=mesh.x_face)
    way = [[d, 0.0] for d in case.indent_m]
    return solve_grasp(mesh, ob, pose0, way, mu_f=case.mu_f, boundary=pb_boundary, options=options)


@dataclass(frozen=True, eq=False)
class DisplacedFinger:
    """The reference finger displaced by a grasp at one waypoint: ``sample(points)`` gives the displacement
    (n, 2) [m] at material points (n, 2) [m] of the solid (e.g. on the members' centre lines), from the P2 field."""

    mesh: object
    u: np.ndarray
    force_N: np.ndarray
    action_y_m: float

    def sample(self, points) -> np.ndarray:
        return sample_field(self.mesh, self.u, np.asarray(points, float))


def displaced_finger(design, case: GraspCase, j: int = -1, mesh=None) -> DisplacedFinger:
    """The :class:`DisplacedFinger` of ``case`` at waypoint j (for markers sampled anywhere on the side face)."""
    mesh = _mesh(design, case.quick) if mesh is None else mesh
    res = reference_grasp(design, case, mesh)
    if not res.converged:
        raise RuntimeError(f"the reference grasp {case.label} did not converge: {res.message}")
    return DisplacedFinger(mesh=mesh, u=res.u[j], force_N=res.force_N[j], action_y_m=float(res.action_s_m[j]))


#: the paper's way's node rules: "bracket" (default) and "nearest" (:func:`chosen_nodes`)
NODE_RULES = ("bracket", "nearest")
BRACKET_TOL_M = 0.5e-3  # a point of action this close to a node is read at that node: the height target itself


def chosen_nodes(design, patch_m, action_m: float, rule: str = "bracket") -> np.ndarray:
    """Contact labels (1-based) of the paper's way. ``"bracket"``: the node within :data:`BRACKET_TOL_M` of the
    point of action, else the two nodes that bracket it (one at the ends of the face); ``"nearest"``: the nodes
    in the patch widened by a quarter pitch, else the one nearest the point of action."""
    if rule not in NODE_RULES:
        raise ValueError(f"node rule must be one of {NODE_RULES}, got {rule!r}")
    y = _node_heights(design)
    if rule == "bracket":
        at = np.flatnonzero(np.abs(y - action_m) <= BRACKET_TOL_M)
        return (at if len(at) else np.r_[np.flatnonzero(y < action_m)[-1:], np.flatnonzero(y > action_m)[:1]]) + 1
    pitch = design.crossbeam_spacing
    inside = np.flatnonzero((y >= patch_m[0] - pitch / 4) & (y <= patch_m[1] + pitch / 4))
    if len(inside) == 0:
        inside = np.array([int(np.argmin(np.abs(y - action_m)))])
    return inside + 1


def _node_heights(design) -> np.ndarray:
    frame = beam_frame(design)
    return np.asarray(frame.X[frame.contact_nodes, 1], float)


def beam_forces(model, labels, disp_xy: np.ndarray, mu_f: float):
    """Beam forces (k, 2) [N] at contact nodes ``labels`` prescribed u_x (frictionless) or u_x and u_y (friction),
    or None with the message when the beam model does not converge."""
    xy = mu_f != 0.0  # with friction the measured u_y is prescribed too (corot.ContactControl, mode "xy")
    r = sense(model, labels, disp_xy if xy else disp_xy[:, 0], contact="xy" if xy else "sliding",
              controls=PathControls(n_inc=4))
    if not r.converged:
        return None, r.message
    return np.column_stack([r.forces_N, r.tangential_N]), r.message


def reference_record(design, case: GraspCase, mesh, cache_dir=None, out_dir=None, points=None) -> dict:
    """The reference side of ``case``, JSON-ready and cached: per waypoint the resultant, its point of action, the
    patch and the face displacement (u_x, u_y) at every contact node's height. With ``out_dir`` the figure and
    VTU of the last waypoint are written there (the grasp is solved again if they are missing). With ``points``
    (n, 2) [m] (material points, e.g. markers) each waypoint also holds the displacement there,
    ``points_disp_m`` (n, 2) [m]; the points are part of the record's key."""
    cache, key = DiskCache(cache_dir), _key(design, case, mesh, points)
    figure_missing = out_dir is not None and not (Path(out_dir) / f"{_stem(case)}.png").exists()
    hit = None if figure_missing else cache.get_record(key)
    if hit is not None:
        return hit
    res = reference_grasp(design, case, mesh)
    y = _node_heights(design)
    pts = np.column_stack([np.full(len(y), mesh.x_face), y])
    ways = []
    for j in range(len(case.indent_m)):
        ok = bool(np.all(np.isfinite(res.force_N[j])))
        ways.append({"indent_m": case.indent_m[j], "F_ref_N": [float(v) for v in res.force_N[j]],
                     "action_ref_m": float(res.action_s_m[j]), "patch_m": [float(v) for v in res.patch_m[j]],
                     "node_disp_m": sample_field(mesh, res.u[j], pts).tolist() if ok else None})
        if points is not None:
            ways[-1]["points_disp_m"] = sample_field(mesh, res.u[j], np.asarray(points, float)).tolist() if ok else None
    rec = {"case": asdict(case), "label": case.label, "converged": bool(res.converged), "message": res.message,
           "wall_time_s": res.wall_time_s, "waypoints": ways}
    if out_dir is not None and res.converged:
        stem = Path(out_dir) / _stem(case)
        plot_grasp(res, f"{stem}.png")
        write_grasp_vtu(res, f"{stem}.vtu")
    cache.put_record(key, rec)
    return rec


def evaluate_case(design, case: GraspCase, mesh=None, model=None, cache_dir=None, out_dir=None, points=None,
                  rule: str = "bracket") -> dict:
    """Reference grasp (cached, :func:`reference_record`, with the displacements at ``points`` if given) and the
    paper's way at every waypoint of ``case`` (its nodes by ``rule``, :func:`chosen_nodes`)."""
    mesh = _mesh(design, case.quick) if mesh is None else mesh
    model = DEFAULT.build(design) if model is None else model
    rec = dict(reference_record(design, case, mesh, cache_dir, out_dir, points))
    rec["rows"] = [_row(design, model, w, case.mu_f, rule) for w in rec["waypoints"]]
    rec["node_rule"] = rule
    if out_dir is not None and (Path(out_dir) / f"{_stem(case)}.png").exists():
        rec["figure"] = f"{_stem(case)}.png"
    return rec


def evaluate_markers(design, case: GraspCase, mesh=None, model=None, cache_dir=None, out_dir=None, layouts=None,
                     seed=0) -> dict:
    """:func:`evaluate_case` and, beside the paper's way, the marker way (``validation.studies.grasp_markers``):
    24 side-face markers (``layouts``: {friction: MarkerSet}, default placed here, friction-aware when μ_f > 0),
    10 noisy frames per waypoint at σ = 0.05 mm (seeded by ``seed``), in ``rec["markers"]`` (one per waypoint)."""
    mesh = _mesh(design, case.quick) if mesh is None else mesh
    model = DEFAULT.build(design) if model is None else model
    friction = case.mu_f > 0
    layouts = grasp_layouts(model, design, (friction,)) if layouts is None else layouts
    markers = layouts[friction]
    rec = evaluate_case(design, case, mesh, model, cache_dir, out_dir, points=markers.material_points(design))
    rec["markers"] = marker_rows(model, design, markers, rec, seed)
    rec["marker_layout"] = {"member": list(markers.member), "s_m": [float(v) for v in markers.s_m],
                            "offset_m": [float(v) for v in markers.offset_m]}
    return rec


def _stem(case: GraspCase) -> str:
    r = "" if case.radius_m is None else f"_r{case.radius_m * 1e3:g}"
    return f"grasp_{case.shape}{r}_y{case.height_m * 1e3:.4g}_mu{case.mu_f:g}"


def _row(design, model, way: dict, mu_f: float, rule: str = "bracket") -> dict:
    """The beam model's answer at one waypoint: the paper's way (u_x; u_x and u_y with friction) and, beside it,
    u_x and u_y prescribed also when frictionless (``*_xy``)."""
    F = np.asarray(way["F_ref_N"])
    row = {k: way[k] for k in ("indent_m", "F_ref_N", "action_ref_m", "patch_m")}
    if way["node_disp_m"] is None:
        row["reason"] = "reference waypoint not reached"
        return row
    labels = chosen_nodes(design, way["patch_m"], way["action_ref_m"], rule)
    y = _node_heights(design)[labels - 1]
    d = np.asarray(way["node_disp_m"])[labels - 1]
    row.update(nodes=[int(k) for k in labels], disp_m=d.tolist())
    for suffix, mu in (("", mu_f), ("_xy", max(mu_f, 1.0))):
        Fb, msg = beam_forces(model, labels, d, mu)
        if Fb is None:
            row["reason" + suffix] = f"beam model: {msg}"
            continue
        tot = Fb.sum(axis=0)
        row["F_beam_N" + suffix] = Fb.tolist()
        row["normal_err" + suffix] = float(tot[0] / F[0] - 1.0)
        row["tangential_err" + suffix] = float((tot[1] - F[1]) / F[0])
        row["action_err_mm" + suffix] = float(((Fb[:, 0] * y).sum() / tot[0] - way["action_ref_m"]) * 1e3)
    return row


def study_cases(design, quick: bool = True) -> list[GraspCase]:
    """The study's subset of the issue's table (about 10 minutes on the quick mesh on this 2-core machine):

    - cylinder r = 15 mm, frictionless, at nodes 2–8 and midway between nodes 3–7, pushed 2–10 mm;
    - r = 5 and 40 mm and a box corner (edge radius 2 mm) at nodes 3, 5 and 7, 2–8 mm;
    - a plate tilted 10° (its face leaning away from the base, so that it meets the top of the face first);
    - r = 15 mm with μ_f = 0.3, 0.5 and 0.8 at nodes 4 and 6, 2–8 mm.

    A plate parallel to the face is not in the study (``finray grasp --object plate`` presses a 40 mm one on the
    rough contact law, :func:`reference_grasp`)."""
    p = design.crossbeam_spacing
    push = (2e-3, 4e-3, 6e-3, 8e-3)
    heights = (2, 3, 3.5, 4, 4.5, 5, 5.5, 6, 6.5, 7, 8)
    cases = [GraspCase("cylinder", 15e-3, h * p, push + (10e-3,), 0.0, quick) for h in heights]
    cases += [GraspCase(shape, r, h * p, push, 0.0, quick) for shape, r in (("cylinder", 5e-3), ("cylinder", 40e-3),
                                                                        ("box", 2e-3)) for h in (3, 5, 7)]
    cases.append(GraspCase("plate", None, 8 * p, (2e-3, 4e-3, 6e-3), 0.0, quick, math.radians(-10.0)))
    cases += [GraspCase("cylinder", 15e-3, h * p, push, mu, quick) for mu in (0.3, 0.5, 0.8) for h in (4, 6)]
    return cases


def _summary(records: list, pitch: float) -> list[str]:
    """The targets of issue #24 that the table measures, one line each (``pitch``: the crossbeam spacing [m])."""
    def rows(pick):
        return [r for rec in records for r in rec["rows"] if "normal_err" in r and pick(rec["case"], r)]

    def r15(c):
        return c["shape"] == "cylinder" and c["radius_m"] == 15e-3

    out = []
    sel = rows(lambda c, r: r15(c) and c["mu_f"] == 0 and 3 * pitch - 1e-9 <= c["height_m"] <= 7 * pitch + 1e-9
               and r["indent_m"] <= 8e-3 + 1e-12)
    if sel:
        e = np.array([abs(r["normal_err"]) for r in sel])
        out.append(f"Frictionless cylinder r = 15 mm, nodes 3–7 and between, 2–8 mm: |normal error| largest "
                   f"{100 * e.max():.2f} %, {np.count_nonzero(e < 0.05)} of {len(e)} waypoints within 5 % (target: all).")
    sel = rows(lambda c, r: r15(c) and c["mu_f"] == 0.5)
    if sel:
        t = np.array([abs(r["tangential_err"]) for r in sel])
        out.append(f"Friction mu_f = 0.5 (cylinder r = 15 mm): |tangential error| largest {t.max():.3f} x F_n, "
                   f"{np.count_nonzero(t <= 0.1)} of {len(t)} waypoints within 0.1 x F_n (target: all).")
    sel = rows(lambda c, r: r15(c) and c["mu_f"] == 0 and "normal_err_xy" in r)
    if sel:
        e = np.array([abs(r["normal_err_xy"]) for r in sel])
        out.append(f"Beside it, frictionless r = 15 mm with u_x and u_y prescribed: |normal error| largest "
                   f"{100 * e.max():.2f} %.")
    return out


def _fmt_row(rec: dict, r: dict) -> str:
    c = rec["case"]
    rad = "–" if c["radius_m"] is None else f"{c['radius_m'] * 1e3:g}"
    head = (f"| {c['shape']} | {rad} | {c['height_m'] * 1e3:.4g} | {c['mu_f']:g} | {r['indent_m'] * 1e3:g} | "
            f"{r['F_ref_N'][0]:.4f} | {r['F_ref_N'][1]:.4f} | ")
    if "normal_err" not in r:
        return head + f"{r.get('reason', '')} | | | | | |"
    nodes = ",".join(str(k) for k in r["nodes"])
    return head + (f"{nodes} | {100 * r['normal_err']:+.2f} | {100 * r['tangential_err']:+.2f} | "
                   f"{r['action_err_mm']:+.2f} | {(r['patch_m'][1] - r['patch_m'][0]) * 1e3:.2f} | "
                   + (f"{100 * r['normal_err_xy']:+.2f} |" if "normal_err_xy" in r else "– |"))


def write_table(records: list, out: Path, wall: float, pitch: float) -> Path:
    """``grasp.md`` (the table, a summary of the targets, the figures) and ``grasp.json`` in ``out``."""
    lines = ["# The sensor on a grasp, the paper's way", "",
             "Reference: rigid object pressed into the continuum finger (penalty + Uzawa contact, Coulomb friction); "
             "beam model (packaged default) from the reference displacements of the two contact nodes bracketing "
             "the point of action, or the node at it (within 0.5 mm). Errors: normal force (relative), tangential "
             "force (relative to the normal force), resultant height [mm]. Beside it (cylinder r = 15 mm, frictionless at "
             "nodes 3–7 and between, and mu_f = 0.5), the marker estimator on 24 side-face markers placed by its "
             "covariance (friction-aware with friction), 10 noisy frames per waypoint at σ = 0.05 mm: the same "
             "errors per frame, their RMS and largest over the frames that are ok.", "",
             "| object | r [mm] | height [mm] | mu_f | indent [mm] | F_n ref [N] | F_t ref [N] | nodes | "
             "normal err [%] | tangential err [% of F_n] | height err [mm] | patch [mm] | normal err, u_x and u_y "
             "[%] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    lines[-2] += " " + " | ".join(MARKER_HEADER) + " |"
    lines[-1] += "---|" * len(MARKER_HEADER)
    for rec in records:
        marks = rec.get("markers") or [None] * len(rec["rows"])
        lines += [_fmt_row(rec, r) + fmt_marker_cells(m) for r, m in zip(rec["rows"], marks)]
    lines += [""] + _summary(records, pitch) + marker_summary(records)
    bad = [rec["label"] + ": " + rec["message"] for rec in records if not rec["converged"]]
    lines += [f"Not converged: {'; '.join(bad)}" if bad else "Every reference grasp converged.",
              f"Wall time {wall:.0f} s.", ""]
    lines += [f"![{rec['label']}]({rec['figure']})" for rec in records if rec.get("figure")]
    out = Path(out)
    write_text((out / "grasp.md"), "\n".join(lines) + "\n")
    write_text((out / "grasp.json"), dumps_strict(records, indent=1))
    return out / "grasp.md"


def run_study(out, design, quick: bool = True, cache_dir=None, cases=None, rule: str = "bracket") -> Path:
    """Every case of :func:`study_cases` (or ``cases``), the table and one figure and VTU per case in ``out`` (the
    paper's way's nodes by ``rule``); the marker way (:func:`evaluate_markers`) on ``grasp_markers.wants_markers``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    mesh = _mesh(design, quick)
    model = DEFAULT.build(design)
    cache_dir = default_cache_dir() if cache_dir is None else cache_dir
    cases = study_cases(design, quick) if cases is None else list(cases)
    pitch = design.crossbeam_spacing
    marked = [wants_markers(asdict(c), pitch) for c in cases]
    layouts = grasp_layouts(model, design, sorted({c.mu_f > 0 for c, m in zip(cases, marked) if m}))
    records = []
    for case, m in zip(cases, marked):
        log.info("grasp study: %s", case.label)
        if m:
            records.append(evaluate_markers(design, case, mesh, model, cache_dir, out, layouts, seed=len(records)))
        else:
            records.append(evaluate_case(design, case, mesh, model, cache_dir, out_dir=out, rule=rule))
    return write_table(records, out, time.perf_counter() - t0, design.crossbeam_spacing)
