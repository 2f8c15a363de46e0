"""The depth law's constants, fitted once on 3D spot cases and validated on held-out ones.

Data: the 3D spot dataset (``validation/data/depth_3d.json``, made by
``validation/studies/depth_cases.py``): per case the 3D solid's pad forces and the
2D plane-stress and plane-strain forces on the same in-plane mesh. The law
(``geometry.depth.DepthLaw``) is f = 1/(1 + (ℓ/b)^p), ℓ = c·√(h̄·s).

Steps (``python -m validation.fit.depth_fit [--write]``):

1. :func:`weight_curves`: for every training case, the 2D depth-aware
   force as a function of f, from solves at interior f and the dataset's
   plane-stress (f = 0) and plane-strain (f = 1) forces, interpolated by a
   polynomial through them (the force is smooth in f);
2. :func:`fit_law`: (c, p) minimising the rms relative force error of the
   training cells at nodes 2–8 (Nelder–Mead);
3. :func:`validate`: every case solved again with the fitted law's own f
   (no interpolation), training, held-out and beside (nodes 1 and 9) apart;
4. :func:`report_markdown` / :func:`write`: the table of docs/idealisation.md
   and ``validation/data/depth_law.json`` (constants and the held-out
   figures that the reports' headers cite).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geometry import FinRayDesign
from geometry.depth import DEPTH_LAW, DepthLaw, plane_label, strain_weight
from geometry.outputs import write_text
from reference_fem import build_mesh, solve_reference
from validation.studies.depth_cases import DATA_FILE, load_dataset

__all__ = ["F_GRID", "WeightCurve", "weight_curves", "fit_law", "CellError", "validate", "report_markdown",
           "summary", "write", "LAW_FILE", "load_law_summary", "idealisation_note", "MESH_ERROR_NOTE"]

log = logging.getLogger(__name__)

LAW_FILE = Path(__file__).resolve().parents[1] / "data" / "depth_law.json"
#: the weights solved for the interpolation in f, besides the dataset's f = 0 and f = 1
F_GRID = (0.25, 0.5, 0.75)
#: nodes whose cells the fit and the targets count (the paper's averaged nodes)
TARGET_NODES = frozenset(range(2, 9))


def _mesh(design: FinRayDesign, size: float):

    return build_mesh(design, mesh_size=size)


def _depth_forces(record: dict, f: float, mesh=None) -> np.ndarray:
    """The 2D depth-aware forces (n_way, n_node) [N] of a dataset record at plane-strain weight f."""
    design = FinRayDesign(**record["design"])
    mesh = mesh or _mesh(design, record["mesh"]["in_plane_size_m"])
    disp = np.repeat(np.asarray(record["disps_m"])[:, None], len(record["nodes"]), axis=1)
    res = solve_reference(mesh, list(record["nodes"]), disp=disp, plane="depth", strain_weight=float(f),
                          keep_field=False, max_step=record["mesh"].get("max_step_m", 2e-3))
    if not res.converged or res.snaps:
        raise RuntimeError(f"{record['label']}: the depth-aware 2D path at f = {f:.4g} did not give a state before "
                           f"a snap: {res.message}")
    return np.asarray(res.forces_N, float)


def _usable(record: dict) -> bool:
    return all(record.get(k, {}).get("forces_N") is not None for k in ("3d", "stress", "strain"))


@dataclass(frozen=True)
class WeightCurve:
    """One training case: F_2D(f) as polynomial coefficients per cell (n_cell, deg + 1), the cells' 3D forces
    (n_cell,) [N], their nodes (n_cell,), and the case's design."""

    label: str
    design: FinRayDesign
    coef: np.ndarray
    F3: np.ndarray
    nodes: np.ndarray

    def forces(self, f: float) -> np.ndarray:
        """The interpolated 2D forces of the cells at weight f [N]."""
        return np.array([np.polyval(c, f) for c in self.coef])


def weight_curves(records) -> list[WeightCurve]:
    """:class:`WeightCurve` of every usable record (2D solves at ``F_GRID``)."""
    out = []
    for rec in filter(_usable, records):
        design = FinRayDesign(**rec["design"])
        mesh = _mesh(design, rec["mesh"]["in_plane_size_m"])
        fs = (0.0, *F_GRID, 1.0)
        Fs = [np.asarray(rec["stress"]["forces_N"])] + [_depth_forces(rec, f, mesh) for f in F_GRID] \
            + [np.asarray(rec["strain"]["forces_N"])]
        stack = np.stack([F.ravel() for F in Fs])  # (n_f, n_cell)
        coef = np.array([np.polyfit(fs, stack[:, i], len(fs) - 1) for i in range(stack.shape[1])])
        nodes = np.tile(np.asarray(rec["nodes"]), len(rec["disps_m"]))
        out.append(WeightCurve(rec["label"], design, coef, np.asarray(rec["3d"]["forces_N"], float).ravel(), nodes))
        log.info("weight curve of %s", rec["label"])
    return out


def _errors(law: DepthLaw, curves) -> np.ndarray:
    e = [c.forces(law.weight(c.design)) / c.F3 - 1.0 for c in curves]
    keep = [np.isin(c.nodes, list(TARGET_NODES)) for c in curves]
    return np.concatenate([x[k] for x, k in zip(e, keep)])


def fit_law(curves, start=(4.0, 1.5)) -> tuple[DepthLaw, float, float]:
    """(c, p) minimising the rms relative force error of the curves' cells at nodes 2–8:
    (law, rms [%], max [%]). Raises RuntimeError if the search does not converge."""
    from scipy.optimize import (
        minimize,  # not at import: the CLI's report headers import this module
    )

    def rms(x):
        if not np.all(np.asarray(x) > 0):
            return 1e3
        return float(np.sqrt(np.mean(_errors(DepthLaw(float(x[0]), float(x[1])), curves) ** 2)))

    opt = minimize(rms, start, method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-9, "maxiter": 2000})
    if not opt.success:
        raise RuntimeError(f"the depth law's fit did not converge: {opt.message}")
    law = DepthLaw(float(opt.x[0]), float(opt.x[1]), source="validation/fit/depth_fit.py on the training 3D cases "
                                                            "of validation/data/depth_3d.json")
    e = _errors(law, curves)
    return law, 100 * float(np.sqrt(np.mean(e**2))), 100 * float(np.abs(e).max())


@dataclass(frozen=True)
class CellError:
    """One cell: case, set, node, push [m], 3D force [N], 2D forces [N] and the relative errors [%]."""

    label: str
    set: str
    node: int
    disp_m: float
    F3: float
    F_depth: float
    F_stress: float
    F_strain: float
    f: float

    def error(self, kind: str = "depth") -> float:
        return 100.0 * (getattr(self, f"F_{kind}") / self.F3 - 1.0)


def validate(law: DepthLaw, records) -> list[CellError]:
    """Every usable record's cells with the 2D depth-aware force at the law's own f (solved, not
    interpolated)."""
    cells = []
    for rec in filter(_usable, records):
        design = FinRayDesign(**rec["design"])
        f = law.weight(design)
        Fd = _depth_forces(rec, f)
        F3, Fs, Fe = (np.asarray(rec[k]["forces_N"], float) for k in ("3d", "stress", "strain"))
        for j, d in enumerate(rec["disps_m"]):
            for i, k in enumerate(rec["nodes"]):
                cells.append(CellError(rec["label"], rec["set"], int(k), float(d), F3[j, i], Fd[j, i], Fs[j, i],
                                       Fe[j, i], f))
    return cells


def summary(cells, set_: str, nodes=TARGET_NODES, kind: str = "depth") -> dict:
    """Mean and max |error| [%] and the cell count of ``set_`` at ``nodes``."""
    e = np.array([abs(c.error(kind)) for c in cells if c.set == set_ and c.node in nodes])
    return {"mean_abs_pct": float(e.mean()) if e.size else math.nan,
            "max_abs_pct": float(e.max()) if e.size else math.nan, "n": int(e.size)}


def report_markdown(law: DepthLaw, fit_rms: float, fit_max: float, cells) -> str:
    """The law, the fit and per set the cell table (3D force, depth-aware, plane stress, plane strain)."""
    lines = [f"Law: {law.describe()}, c = {law.c:.4f}, p = {law.p:.4f} (default design: f = "
             f"{law.weight(FinRayDesign()):.4f}). Fit on the training cells at nodes 2–8 (interpolated in f): "
             f"rms {fit_rms:.2f} %, max {fit_max:.2f} %.", ""]
    for set_ in ("training", "held-out", "beside"):
        sub = [c for c in cells if c.set == set_]
        if not sub:
            continue
        s = summary(cells, set_, TARGET_NODES if set_ != "beside" else frozenset((1, 9)))
        ss, se = (summary(cells, set_, TARGET_NODES if set_ != "beside" else frozenset((1, 9)), k)
                  for k in ("stress", "strain"))
        lines += [f"### {set_}", "",
                  f"Mean \\|error\\| of the depth law {s['mean_abs_pct']:.2f} %, max {s['max_abs_pct']:.2f} % over "
                  f"{s['n']} cells (plane stress {ss['mean_abs_pct']:.1f} % / {ss['max_abs_pct']:.1f} %, plane strain "
                  f"{se['mean_abs_pct']:.1f} % / {se['max_abs_pct']:.1f} %).", "",
                  "| case | node | d [mm] | f | F 3D [N] | depth law [N] | error | plane stress | plane strain |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for c in sub:
            lines.append(f"| {c.label} | {c.node} | {c.disp_m * 1e3:g} | {c.f:.3f} | {c.F3:.4f} | {c.F_depth:.4f} | "
                         f"{c.error():+.2f} % | {c.error('stress'):+.1f} % | {c.error('strain'):+.1f} % |")
        lines.append("")
    return "\n".join(lines)


def write(law: DepthLaw, fit_rms: float, fit_max: float, cells, path: Path = LAW_FILE) -> None:
    """``validation/data/depth_law.json``: the constants, the fit and each set's figures."""
    data = {"law": law.describe(), "c": law.c, "p": law.p, "source": law.source,
            "fit": {"rms_pct": fit_rms, "max_pct": fit_max},
            "sets": {s: summary(cells, s, TARGET_NODES if s != "beside" else frozenset((1, 9)))
                     for s in ("training", "held-out", "beside")}}
    write_text(Path(path), json.dumps(data, indent=2) + "\n")


def load_law_summary(path: Path = LAW_FILE) -> dict | None:
    """The fit's record (:func:`write`), or None where there is none."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


#: The reference mesh's own error, measured by refining the joints (README, Known limits): the default
#: graded mesh's forces lie 0.2-0.3 % above the extrapolated limit; the quick mesh is within 2 % of it.
MESH_ERROR_NOTE = ("mesh error: the default graded mesh's forces lie 0.2-0.3 % above the extrapolated mesh limit "
                   "(the quick mesh's within 2 %)")


def idealisation_note(design: FinRayDesign, plane: str) -> str:
    """A report header's line on the reference's idealisation, its f, its error against the 3D solid
    (the held-out 3D set of :data:`LAW_FILE`) and the mesh's error."""
    f = strain_weight(plane, design)
    text = f"idealisation: {plane_label(plane, f)}"
    rec = load_law_summary()
    if plane == "depth":
        text += f", {DEPTH_LAW.describe()}"
        if rec and rec.get("c") == DEPTH_LAW.c and rec.get("p") == DEPTH_LAW.p:
            h = rec["sets"]["held-out"]
            text += (f"; against the 3D solid on the held-out 3D set (nodes 2-8, {h['n']} cells): mean |error| "
                     f"{h['mean_abs_pct']:.2f} %, max {h['max_abs_pct']:.2f} % (docs/idealisation.md)")
    elif plane == "stress":
        text += "; against the 3D solid of a 20 mm-deep finger about 13 % too soft (docs/idealisation.md)"
    return f"{text}; {MESH_ERROR_NOTE}"


def main(argv=None) -> int:

    p = argparse.ArgumentParser(prog="python -m validation.fit.depth_fit", description=__doc__.split("\n\n")[0])
    p.add_argument("--data", default=str(DATA_FILE), help="the 3D spot dataset (validation/data/depth_3d.json)")
    p.add_argument("--write", action="store_true", help="write validation/data/depth_law.json and print the table")
    args = p.parse_args(argv)
    records = load_dataset(args.data)["cases"]
    curves = weight_curves([r for r in records if r["set"] == "training"])
    law, _, _ = fit_law(curves)
    # the packaged constants are the fit's to 4 decimals (geometry/depth.py): validated as packaged
    law = DepthLaw(round(law.c, 4), round(law.p, 4), source=law.source)
    e = _errors(law, curves)
    rms, mx = 100 * float(np.sqrt(np.mean(e**2))), 100 * float(np.abs(e).max())
    cells = validate(law, records)
    print(report_markdown(law, rms, mx, cells))
    if args.write:
        write(law, rms, mx, cells)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

