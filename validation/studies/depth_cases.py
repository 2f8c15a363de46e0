"""The 3D spot dataset for fitting and validating a depth-aware 2D law.

Each spot case pushes one or more pads of a design by displacement
waypoints and records the pad forces of the 3D solid
(``reference_fem.solid3d``, the whole finger) beside those of the 2D
reference in plane stress and in plane strain on the SAME in-plane mesh.
Two sets: "training" (the cases a depth law may be fitted to) and
"held-out" (never used in a fit); nodes 1 and 9 of the default design are
"beside" (reported, not counted among the targets at nodes 2-8).

A case that does not converge, whose 3D state at a waypoint is not stable
(free tangent not positive definite), or whose 2D path passed a snap is
recorded with its reason and no numbers.

    python -m validation.studies.depth_cases --out validation/data/depth_3d.json [--quick]

Each solved case is kept as JSON in ``OUT.parts/`` (key: design, nodes,
waypoints, meshes, max step), so an interrupted run resumes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geometry import FinRayDesign
from geometry.outputs import write_text
from reference_fem import build_mesh, solve_reference
from reference_fem.solid3d import extrude, solve_solid3d
from validation.run.jobs import record_key

__all__ = ["DepthCase", "MeshSpec3D", "COARSE", "coarse_cell", "training_cases", "held_out_cases", "all_cases", "solve_case",
           "through_depth_check", "build_dataset", "load_dataset", "DATA_FILE"]

log = logging.getLogger(__name__)

DATA_FILE = Path(__file__).resolve().parents[1] / "data" / "depth_3d.json"
FORMAT = 1
#: displacement substeps of at most 3 mm: the waypoints 3, 6, 9 mm are single substeps; the
#: converged state at a waypoint does not depend on it (same tolerance)
MAX_STEP = 3e-3
#: through-depth convergence: the smallest layer count whose forces are within this of one more layer
DEPTH_TOL = 3e-3
D_TRAIN = (2e-3, 6e-3, 10e-3)
D_HELD = (3e-3, 6e-3, 9e-3)
THICK = {"h_front": 1.5e-3, "h_back": 1.5e-3, "h_cross": 1.5e-3}
KINDS = ("3d", "stress", "strain")
THIN = {"h_front": 0.5e-3, "h_back": 0.5e-3, "h_cross": 0.5e-3}


@dataclass(frozen=True)
class MeshSpec3D:
    """In-plane element size [m] (2D and 3D), 3D element layers over b/2 and their grading (first/last)."""

    size: float = 0.5e-3
    n_layer: int = 2
    grading: float = 3.0

    def __post_init__(self):
        if not (math.isfinite(self.size) and self.size > 0):
            raise ValueError(f"size must be a positive length in m, got {self.size!r}")
        if int(self.n_layer) != self.n_layer or self.n_layer < 1:
            raise ValueError(f"n_layer must be a positive integer (layers over b/2), got {self.n_layer!r}")
        if not (math.isfinite(self.grading) and self.grading >= 1):
            raise ValueError(f"grading (first / last layer thickness) must be >= 1, got {self.grading!r}")


@dataclass(frozen=True)
class DepthCase:
    """One spot case: design overrides of ``FinRayDesign()`` (pairs of field and SI value), pushed nodes,
    displacement waypoints [m] (every node the same), its set and a label."""

    label: str
    set: str
    overrides: tuple
    nodes: tuple
    disps_m: tuple

    def __post_init__(self):
        if self.set not in ("training", "held-out", "beside"):
            raise ValueError(f"set must be training, held-out or beside, got {self.set!r}")
        if not self.nodes or any(int(k) != k for k in self.nodes):
            raise ValueError(f"nodes must be contact node labels (integers), got {self.nodes!r}")
        d = np.asarray(self.disps_m, dtype=float)
        if d.ndim != 1 or not len(d) or not np.all(np.isfinite(d)) or np.any(np.diff(d) <= 0) or d[0] <= 0:
            raise ValueError(f"disps_m must be increasing positive pad displacements in m, got {self.disps_m!r}")

    @property
    def design(self) -> FinRayDesign:
        return FinRayDesign(**dict(self.overrides))


def _case(label, set_, overrides, nodes, disps) -> DepthCase:
    return DepthCase(label, set_, tuple(sorted(overrides.items())), tuple(nodes), tuple(disps))


def training_cases() -> list[DepthCase]:
    """Default design nodes 2, 5, 8 (2, 6, 10 mm); node 5 at b = 2.5, 5, 10 mm (b = 20 mm is the default's
    node 5); walls 1.5 mm nodes 2, 5, 8."""
    out = [_case(f"default node {k}", "training", {}, [k], D_TRAIN) for k in (2, 5, 8)]
    out += [_case(f"b = {b * 1e3:g} mm node 5", "training", {"b": b}, [5], D_TRAIN) for b in (2.5e-3, 5e-3, 10e-3)]
    out += [_case(f"walls 1.5 mm node {k}", "training", THICK, [k], D_TRAIN) for k in (2, 5, 8)]
    return out


def held_out_cases() -> list[DepthCase]:
    """The held-out set (module docstring), 3, 6, 9 mm; nodes 1 and 9 (3, 6, 8 mm) as "beside"."""
    out = [_case(f"default node {k}", "held-out", {}, [k], D_HELD) for k in (3, 4, 6, 7)]
    out += [_case(f"b = {b * 1e3:g} mm node {k}", "held-out", {"b": b}, [k], D_HELD)
            for b in (5e-3, 10e-3, 30e-3, 40e-3) for k in (4, 6)]
    out += [_case(f"walls 0.5 mm node {k}", "held-out", THIN, [k], D_HELD) for k in (3, 6)]
    out += [_case(f"walls 1.5 mm node {k}", "held-out", THICK, [k], D_HELD) for k in (4, 7)]
    out += [_case("default nodes 3 + 6", "held-out", {}, [3, 6], D_HELD),
            _case("default nodes 3 + 5 + 7", "held-out", {}, [3, 5, 7], D_HELD)]
    out += [_case(f"default node {k}", "beside", {}, [k], (3e-3, 6e-3, 8e-3)) for k in (1, 9)]
    return out


def all_cases() -> list[DepthCase]:
    return training_cases() + held_out_cases()


def _mesh2d(design: FinRayDesign, size: float):

    return build_mesh(design, mesh_size=size)


def _two_d(m2, case: DepthCase, plane: str) -> dict:

    disp = np.repeat(np.asarray(case.disps_m)[:, None], len(case.nodes), axis=1)
    t0 = time.perf_counter()
    r = solve_reference(m2, list(case.nodes), disp=disp, plane=plane, keep_field=False, max_step=MAX_STEP)
    ok = bool(r.converged) and not r.snaps and r.stable is not False
    reason = "" if ok else (r.message if not r.converged else
                            f"passed a snap: {'; '.join(s.describe() for s in r.snaps)}" if r.snaps
                            else "free tangent not positive definite at the last waypoint")
    return {"forces_N": r.forces_N.tolist() if ok else None, "converged": bool(r.converged), "stable": r.stable,
            "reason": reason, "n_dof": int(r.n_dof), "wall_time_s": time.perf_counter() - t0}


def _three_d(m2, case: DepthCase, mesh: MeshSpec3D) -> dict:

    t0 = time.perf_counter()
    m3 = extrude(m2, mesh.n_layer, mesh.grading)
    disp = np.repeat(np.asarray(case.disps_m)[:, None], len(case.nodes), axis=1)
    r = solve_solid3d(m3, list(case.nodes), disp=disp, keep_field=False, max_step=MAX_STEP, stability=True)
    ok = bool(r.converged) and r.stable is True and "not positive definite" not in r.message
    reason = "" if ok else (r.message if not r.converged else f"not stable: {r.message}")
    return {"forces_N": r.forces_N.tolist() if ok else None, "converged": bool(r.converged), "stable": r.stable,
            "reason": reason, "message": r.message, "n_dof": int(r.n_dof), "n_elem": int(r.n_elem),
            "wall_time_s": time.perf_counter() - t0}


def solve_case(case: DepthCase, mesh: MeshSpec3D = MeshSpec3D()) -> dict:
    """One case's record: design, nodes, waypoints [m], meshes, and per model (3D, plane stress, plane
    strain) the whole finger's pad forces [N] as (n_way, n_node) lists (None with a reason where the
    solve failed, passed a snap or ended unstable), converged, stable and wall time [s]."""
    design = case.design
    m2 = _mesh2d(design, mesh.size)
    rec = {"label": case.label, "set": case.set, "design": design.to_dict(), "overrides": dict(case.overrides),
           "nodes": list(case.nodes), "disps_m": list(case.disps_m),
           "mesh": {"in_plane_size_m": mesh.size, "n_layer": mesh.n_layer, "grading": mesh.grading,
                    "max_step_m": MAX_STEP},
           "3d": _three_d(m2, case, mesh), "stress": _two_d(m2, case, "stress"), "strain": _two_d(m2, case, "strain")}
    rec["mesh"]["n_dof_3d"] = rec["3d"]["n_dof"]
    rec["mesh"]["n_dof_2d"] = rec["stress"]["n_dof"]
    log.info("%s (%s): 3D %s N in %.0f s", case.label, case.set, rec["3d"]["forces_N"], rec["3d"]["wall_time_s"])
    return rec


#: a coarse mesh for quick gates: one element through 1 mm walls, one layer over b/2 (about 22 k 3D DOFs)
COARSE = MeshSpec3D(size=1e-3, n_layer=1, grading=1.0)


def coarse_cell(b: float = 20e-3, node: int = 5, disp: float = 2e-3, overrides: dict | None = None) -> dict:
    """One cell (one node, one waypoint) on ``COARSE``: the ``solve_case`` record, for a CI gate.

    b : depth [m]; node : contact label; disp : pad displacement [m]; overrides : other design fields (SI).
    """
    if not (math.isfinite(b) and b > 0):
        raise ValueError(f"b must be a positive depth in m, got {b!r}")
    if not (math.isfinite(disp) and disp > 0):
        raise ValueError(f"disp must be a positive pad displacement in m, got {disp!r}")
    ov = dict(overrides or {}, b=b)
    return solve_case(_case(f"coarse cell b = {b * 1e3:g} mm node {node}", "training", ov, [node], [disp]), COARSE)


def _key(case: DepthCase, mesh: MeshSpec3D) -> str:
    return record_key({"case": [case.overrides, case.nodes, case.disps_m], "mesh": dataclasses.asdict(mesh),
                       "max_step": MAX_STEP, "format": FORMAT}, 16)


def _cached(case: DepthCase, mesh: MeshSpec3D, parts: Path | None, solve: bool = True) -> dict:
    path = None if parts is None else parts / f"{_key(case, mesh)}.json"
    if path is not None and path.exists():
        rec = json.loads(path.read_text())
        rec.update(label=case.label, set=case.set)
        return rec
    if not solve:
        return {"label": case.label, "set": case.set, "nodes": list(case.nodes), "disps_m": list(case.disps_m),
                "overrides": dict(case.overrides), "n_layer": mesh.n_layer, "not_solved": "not solved in this run"}
    rec = solve_case(case, mesh)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text(path, json.dumps(rec))
    return rec


def through_depth_check(case: DepthCase, base: MeshSpec3D, parts: Path | None, max_layer: int = 4,
                        solve: bool = True) -> dict:
    """3D forces with n and n + 1 layers from base.n_layer up, until they agree within ``DEPTH_TOL``.

    Returns {"label", "b_m", "rows": [{"n_layer", "forces_N", "n_dof", "wall_time_s"}], "n_layer": the
    smallest layer count within DEPTH_TOL of the next, or None if none up to ``max_layer`` - 1}.
    """
    rows, chosen = [], None
    for n in range(base.n_layer, max_layer + 1):
        rec = _cached(case, dataclasses.replace(base, n_layer=n), parts, solve).get("3d")
        if rec is None:
            break
        rows.append({"n_layer": n, "forces_N": rec["forces_N"], "n_dof": rec["n_dof"],
                     "wall_time_s": rec["wall_time_s"]})
        if len(rows) >= 2 and rows[-1]["forces_N"] is not None and rows[-2]["forces_N"] is not None:
            a, b = np.asarray(rows[-2]["forces_N"]), np.asarray(rows[-1]["forces_N"])
            rows[-2]["rel_diff_to_next"] = float(np.max(np.abs(a / b - 1)))
            if rows[-2]["rel_diff_to_next"] <= DEPTH_TOL:
                chosen = rows[-2]["n_layer"]
                break
    return {"label": case.label, "b_m": case.design.b, "rows": rows, "n_layer": chosen}


def build_dataset(out: Path, quick: bool = False, mesh: MeshSpec3D = MeshSpec3D(), solve: bool = True) -> dict:
    """Solve every case (``quick``: the default design's node 5 only) and write the dataset JSON to ``out``.

    ``solve=False`` writes what ``OUT.parts/`` holds: a case not solved yet is a record with its label,
    set and ``"not_solved"`` (no numbers), and is listed in the dataset's ``not_solved``.

    The deepest designs (b = 30 and 40 mm) get the layer count that ``through_depth_check`` finds on their
    node-6 case. Returns the dataset dict (``load_dataset`` reads it back).
    """
    out = Path(out)
    parts = out.with_name(out.name + ".parts")
    t0 = time.perf_counter()
    cases = [c for c in all_cases() if c.label == "default node 5"] if quick else all_cases()
    deep = (30e-3, 40e-3)
    recs = {c: _cached(c, mesh, parts, solve) for c in cases if c.design.b not in deep}  # the cheap ones first
    checks, layers = [], {}
    for b in () if quick else deep:
        case = next(c for c in cases if c.design.b == b and c.nodes == (6,))
        chk = through_depth_check(case, mesh, parts, solve=solve)
        checks.append(chk)
        layers[b] = chk["n_layer"] if chk["n_layer"] is not None else max(r["n_layer"] for r in chk["rows"])
    recs.update({c: _cached(c, dataclasses.replace(mesh, n_layer=layers[c.design.b]), parts, solve)
                 for c in cases if c.design.b in deep})
    records = [recs[c] for c in cases]
    missing = [r["label"] for r in records if "3d" not in r]
    data = {"format": FORMAT, "description": __doc__.split("\n\n")[0] + " " + _SETS, "units": _UNITS,
            "default_mesh": dataclasses.asdict(mesh), "max_step_m": MAX_STEP, "depth_tolerance": DEPTH_TOL,
            "through_depth": checks, "cases": records,
            "total_3d_time_s": float(sum(r["3d"]["wall_time_s"] for r in records if "3d" in r)),
            "not_solved": missing,
            "run_wall_time_s": time.perf_counter() - t0}
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out, json.dumps(data, indent=1) + "\n")
    return data


_SETS = ("Sets: training = default design nodes 2, 5, 8 (2, 6, 10 mm), node 5 at b = 2.5, 5, 10, 20 mm, walls "
         "1.5 mm nodes 2, 5, 8; held-out (never fitted) = default nodes 3, 4, 6, 7, b = 5, 10, 30, 40 mm at nodes "
         "4 and 6, walls 0.5 mm at nodes 3 and 6, walls 1.5 mm at nodes 4 and 7, nodes 3 + 6 and 3 + 5 + 7 "
         "together (3, 6, 9 mm); beside = default nodes 1 and 9 (3, 6, 8 mm), not counted in the 2-8 targets.")
_UNITS = ("SI: lengths and displacements in m, forces in N (whole finger, +x into the finger, per waypoint "
          "then per node), times in s; design as geometry.FinRayDesign.to_dict().")


def load_dataset(path: Path | str = DATA_FILE) -> dict:
    """The dataset written by ``build_dataset`` (dict; ``cases`` a list of records as ``solve_case``)."""
    data = json.loads(Path(path).read_text())
    if data.get("format") != FORMAT:
        raise ValueError(f"{path}: format must be {FORMAT}, got {data.get('format')!r}")
    return data


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.studies.depth_cases", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(DATA_FILE), help="the dataset JSON to write")
    ap.add_argument("--quick", action="store_true", help="the default design's node 5 only")
    ap.add_argument("--cached-only", action="store_true", help="write the cases already solved, solve none")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    for name in ("reference_fem", "numba", "gmsh"):
        logging.getLogger(name).setLevel(logging.WARNING)
    data = build_dataset(Path(args.out), quick=args.quick, solve=not args.cached_only)
    bad = [r["label"] for r in data["cases"] if "3d" in r and any(r[k]["forces_N"] is None for k in KINDS)]
    print(f"{len(data['cases'])} cases, 3D time {data['total_3d_time_s']:.0f} s, written to {args.out}"
          + (f"; without numbers: {bad}" if bad else "") + (f"; not solved: {data['not_solved']}"
                                                               if data["not_solved"] else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
