"""The validation pipeline: beam-model forces, reference solves, error records.

For every row of a table (a node group over its displacement columns) and
every beam-model variant:

1. the co-rotational model turns each column's prescribed displacements D
   into contact forces F (Algorithm 4, exact or paper method);
2. the reference is loaded by those forces (one path through the columns)
   and gives the pad displacements u_ref: error ratio e = (u_ref − D)/D;
3. the reference is also loaded by the displacements D themselves (one path
   per row, shared by all variants) and gives F_ref(D): force error.

The reference is loaded at the contact nodes by frictionless rigid pads
(2·R_node long on the front face, free to slide in y and to tilt) by
default. A point load (``RunConfig(contact="point")``, a single vertex of
the front face, exactly the face-contact beam model's) is singular in a 2D
continuum: its local indentation grows as the mesh is refined. At the
soft nodes this is invisible (node 5: pad and point differ by 0.3 %), but
at node 1, 10 mm (60-70 N) the point gives 58 N on the quick mesh and
stops at 8.49 mm on the default mesh, where the pad gives 69.9 N (quick)
and 69.1 N (default), and with point contact on the quick mesh nodes
1+2+3 pushed 10 mm fold at 8.47 mm. So the tables and the CI gates use
pads. On every mesh the tip's path (node 9 alone) folds at 9.02-9.04 mm
with pads (9.08 mm with a point on the quick mesh), where the calibrated
beam model finds its bifurcation (9.07 mm): that case is N.A. with the
reason in both models (``tests/test_accuracy_gates.py``).
Newton's relative tolerance is 1e-6 (40 iterations a substep): near the
buckling loads the residual stalls at 1e-9 to 1e-7 of the pad forces,
which is converged for a metric read to 0.01 %.

Force loading of the reference starts from its displacement path: each
column's beam forces are solved by Newton (force substeps with cut-back)
from the reference's own equilibrium at that column's displacements D,
taken from step 3's path (``ReferenceJob.start_disp``). Near 10 mm at the
base and the tip the finger passes a force limit point (a crossbeam
buckles), where plain force loading from the unloaded finger has no nearby
equilibrium on its path; starting next to D finds the equilibrium under F
next to D, which is what the metric asks. It is the same state as guiding
the pads to D first and then releasing them (tested), with the guide path
computed once per row instead of once per variant: every variant's force
job of a row reuses the states of one displacement path.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .cases import Row
from .metric import error_ratio, force_error
from .runner import ReferenceJob, run_jobs

__all__ = ["ModelVariant", "RunConfig", "beam_row", "evaluate_rows", "plan_rows", "offset_plans", "records_from_plans",
           "reference_disp_rows"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ModelVariant:
    """A co-rotational model choice; ``E_scale`` multiplies the design's E."""

    name: str
    mesh: str | int = "dense"
    length_model: str = "rigid"
    mu: float = 0.3
    shear: bool = True
    E_scale: float = 1.0
    axial: str = "linear"
    contact_point: str = "centre"

    @classmethod
    def from_dict(cls, d: dict) -> "ModelVariant":
        keys = ("name", "mesh", "length_model", "mu", "shear", "E_scale", "axial", "contact_point")
        return cls(**{k: d[k] for k in keys if k in d})

    def build(self, design):
        from corot import from_design

        if self.E_scale != 1.0:
            design = design.replace(E=design.E * self.E_scale)
        return from_design(design, mesh=self.mesh, length_model=self.length_model, mu=self.mu, shear=self.shear,
                           axial=self.axial, contact_point=self.contact_point)

    def describe(self) -> str:
        form = {"paper": "per-element Eq. 6", "joint": "joint-only Eq. 6", "rigid": "rigid joint zones",
                "none": "plain"}[self.length_model]
        mesh = self.mesh if isinstance(self.mesh, str) else f"{self.mesh} elements per segment"
        s = f"{mesh}, {form}, mu = {self.mu:.4g}, {'Timoshenko' if self.shear else 'Euler-Bernoulli'}"
        if self.axial != "linear":
            s += f", {self.axial} axial law"
        if self.contact_point == "face":
            s += ", contact on the front face"
        return s + (f", E x {self.E_scale:.4g}" if self.E_scale != 1.0 else "")


@dataclass(frozen=True)
class RunConfig:
    """Where and how the reference runs."""

    design: object = None  # geometry.FinRayDesign; default the paper's
    quick: bool = False
    mesh_size: float | None = None
    material: str = "neo-hookean"
    plane: str = "stress"
    contact: str = "pad"
    rtol: float = 1e-6
    n_jobs: int = 1
    scheduler: str | None = None
    cache_dir: object = None
    progress: bool = True
    n_inc: int = 10

    def __post_init__(self):
        if self.design is None:
            from geometry import FinRayDesign

            object.__setattr__(self, "design", FinRayDesign())

    def job(self, nodes, loading, path, guide=None, start_disp=None) -> ReferenceJob:
        def tup(a):
            return None if a is None else tuple(map(tuple, np.asarray(a, float).tolist()))

        return ReferenceJob(
            design=self.design.to_dict(), quick=self.quick, mesh_size=self.mesh_size, nodes=tuple(nodes),
            loading=loading, path=tup(path), material=self.material, plane=self.plane, contact=self.contact,
            rtol=self.rtol, guide_disp=tup(guide), start_disp=tup(start_disp),
        )

    def mesh_label(self) -> str:
        if self.mesh_size is not None:
            return f"mesh size {self.mesh_size * 1e3:g} mm"
        return "quick mesh" if self.quick else "default reference mesh"


@dataclass(frozen=True)
class BeamRow:
    forces: np.ndarray  # (n_col, k) [N]
    achieved: np.ndarray  # (n_col, k) [m]
    converged: np.ndarray  # (n_col,) bool
    messages: tuple
    beyond_limit: np.ndarray  # (n_col,) bool
    wall_time_s: float = 0.0


def beam_row(model, row: Row, method: str = "exact", n_inc: int = 10) -> BeamRow:
    """Co-rotational forces for every column of ``row``."""
    import time

    from corot import sense

    n_col, k = len(row.columns), len(row.nodes)
    F = np.full((n_col, k), np.nan)
    A = np.full((n_col, k), np.nan)
    conv = np.zeros(n_col, bool)
    lim = np.zeros(n_col, bool)
    msgs = []
    t0 = time.perf_counter()
    for j, D in enumerate(row.columns):
        r = sense(model, row.nodes, D, method=method, n_inc=n_inc, tol=1e-9)
        conv[j] = r.converged
        msgs.append(r.message)
        if r.converged:
            F[j], A[j] = r.forces_N, r.achieved_m
            lim[j] = r.beyond_force_limit()
    return BeamRow(F, A, conv, tuple(msgs), lim, time.perf_counter() - t0)


def _leading(mask: np.ndarray) -> int:
    """Number of leading True values."""
    bad = np.flatnonzero(~mask)
    return int(bad[0]) if len(bad) else len(mask)


def reference_disp_rows(config: RunConfig, rows) -> dict:
    """F_ref(D) for each distinct row: {row key: result dict}."""
    keys, jobs = [], []
    for row in rows:
        key = (row.nodes, row.columns)
        if key not in keys:
            keys.append(key)
            jobs.append(config.job(row.nodes, "disp", row.columns))
    out = run_jobs(jobs, n_jobs=config.n_jobs, scheduler=config.scheduler, cache_dir=config.cache_dir,
                   progress=config.progress, desc="reference by displacement")
    return dict(zip(keys, out))


def evaluate_rows(config: RunConfig, rows, variants, methods=("exact",), disp_results=None) -> list[dict]:
    """Error records (one per loaded node and column) for ``rows`` × ``variants`` × ``methods``.

    ``methods`` may include "paper"; it is run for multi-node rows only (for
    one node the two methods coincide).
    """
    rows = list(rows)
    if disp_results is None:
        disp_results = reference_disp_rows(config, rows)
    plans, jobs = plan_rows(config, rows, variants, methods)
    force_results = run_jobs(jobs, n_jobs=config.n_jobs, scheduler=config.scheduler, cache_dir=config.cache_dir,
                             progress=config.progress, desc="reference by force") if jobs else []
    return records_from_plans(plans, force_results, disp_results)


def plan_rows(config: RunConfig, rows, variants, methods=("exact",)):
    """Beam-model forces for ``rows`` × ``variants`` × ``methods``: (plans, force jobs).

    A plan's job index points into the returned job list (None: nothing to
    run, the beam model failed at the first column or is invalid). Plans of
    several calls can share one ``run_jobs`` call (``offset_plans``).
    """
    plans, jobs = [], []
    for variant in variants:
        try:
            model = variant.build(config.design)
            model_error = None
        except ValueError as exc:
            model, model_error = None, str(exc)
        for row in rows:
            for method in methods:
                if method == "paper" and len(row.nodes) == 1:
                    continue
                if model is None:
                    plans.append((variant, row, method, None, model_error, None))
                    continue
                beam = beam_row(model, row, method, config.n_inc)
                n_ok = _leading(beam.converged)
                job_index = None
                if n_ok:
                    jobs.append(config.job(row.nodes, "force", beam.forces[:n_ok], start_disp=row.columns))
                    job_index = len(jobs) - 1
                plans.append((variant, row, method, beam, None, job_index))
    return plans, jobs


def offset_plans(plans, offset: int):
    """``plans`` with their job indices shifted by ``offset`` (for a concatenated job list)."""
    return [(v, r, m, b, e, None if j is None else j + offset) for v, r, m, b, e, j in plans]


def records_from_plans(plans, force_results, disp_results) -> list[dict]:
    """Error records from plans, the force jobs' results and the displacement rows' results."""
    records = []
    for variant, row, method, beam, model_error, job_index in plans:
        dres = disp_results[(row.nodes, row.columns)]
        F_ref = np.asarray(dres["forces_N"], float)
        fres = force_results[job_index] if job_index is not None else None
        u_ref = np.full((len(row.columns), len(row.nodes)), np.nan)
        if fres is not None:
            got = np.asarray(fres["displacements_m"], float)
            u_ref[: len(got)] = got
        for j, D in enumerate(row.columns):
            for i, (node, d) in enumerate(zip(row.nodes, D)):
                reason = ""
                if model_error:
                    reason = f"beam model invalid: {model_error}"
                elif not beam.converged[j]:
                    reason = f"beam model did not converge: {beam.messages[j]}"
                elif not np.isfinite(u_ref[j, i]):
                    msg = fres["message"] if fres else "not run"
                    if fres and j < len(fres.get("waypoint_messages", ())) and fres["waypoint_messages"][j]:
                        msg = fres["waypoint_messages"][j]
                    reason = f"reference (force) did not converge: {msg}"
                    if len(row.nodes) == 1 and np.isfinite(F_ref[:, i]).any() and \
                            beam.forces[j, i] > np.nanmax(F_ref[:, i]):
                        reason += (f" (the beam force {beam.forces[j, i]:.4g} N is larger than the reference's "
                                   f"force at every displacement of this row, at most {np.nanmax(F_ref[:, i]):.4g} N)")
                F_c = beam.forces[j, i] if beam is not None else np.nan
                rec = {
                    "table": row.table, "group": row.group, "nodes": row.name, "case": row.column_label(j),
                    "column": j, "node": int(node), "D_mm": d * 1e3,
                    "model": variant.name, "model_description": variant.describe(), "method": method,
                    "F_corot_N": F_c,
                    "achieved_mm": beam.achieved[j, i] * 1e3 if beam is not None else np.nan,
                    "u_ref_mm": u_ref[j, i] * 1e3,
                    "error_pct": float(error_ratio(u_ref[j, i], d)) if not reason else np.nan,
                    "F_ref_N": F_ref[j, i] if j < len(F_ref) else np.nan,
                    "force_error_pct": float(force_error(F_c, F_ref[j, i])) if j < len(F_ref) else np.nan,
                    "tensile": bool(np.isfinite(F_c) and F_c < 0),
                    "beam_beyond_force_limit": bool(beam.beyond_limit[j]) if beam is not None else False,
                    "reference_converged_disp": bool(dres["converged"]),
                    "reason": reason,
                    "excluded_from_average": row.excluded_from_average,
                }
                if not dres["converged"] and not np.isfinite(rec["F_ref_N"]):
                    rec["reason"] = (rec["reason"] + "; " if rec["reason"] else "") + \
                        f"reference (displacement) did not converge: {dres['message']}"
                records.append(rec)
    return records
