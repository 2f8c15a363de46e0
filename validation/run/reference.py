"""The adapter from a :class:`~validation.run.jobs.ReferenceJob` to ``reference_fem.solve_reference``.

:func:`run_reference_job` solves one job and returns its
:class:`~validation.records.ReferenceOutcome` (and a displacement path's
states); :func:`run_release_group` solves the force jobs of one parent in one
process, each start state's tangent factorised once. A worker keeps the
meshes of at most two configurations.
"""

from __future__ import annotations

import json
import logging
from functools import lru_cache

import numpy as np

from geometry import FinRayDesign
from reference_fem import build_mesh, solve_reference
from reference_fem.solid3d import extrude, solve_solid3d
from validation.records import ReferenceOutcome
from validation.run.jobs import ReferenceJob

log = logging.getLogger(__name__)


@lru_cache(maxsize=2)  # a worker process holds the meshes of at most two configurations
def _mesh(design_json: str, quick: bool, mesh_size, contact: str):

    return build_mesh(FinRayDesign.from_dict(json.loads(design_json)), mesh_size=mesh_size, quick=quick,
                      contact=contact)


def _mesh_of(job: ReferenceJob):
    return _mesh(json.dumps(job.design, sort_keys=True), job.quick, job.mesh_size, job.contact)


@lru_cache(maxsize=1)  # a worker holds the extruded mesh of one configuration
def _solid(design_json: str, quick: bool, mesh_size, contact: str, layers: int, grading: float):
    return extrude(_mesh(design_json, quick, mesh_size, contact), layers, grading)


def _run_solid3d(job: ReferenceJob):
    """A displacement path of the 3D solid: ``(outcome, None)``."""
    if job.loading != "disp" or job.start_disp is not None:
        raise ValueError("a 3D job (layers) is a displacement path: loading 'disp', no start_disp")
    mesh = _solid(json.dumps(job.design, sort_keys=True), job.quick, job.mesh_size, job.contact, job.layers,
                  job.grading)
    res = solve_solid3d(mesh, list(job.nodes), disp=np.asarray(job.path, float), rtol=job.rtol,
                        max_iter=job.max_iter, max_cutbacks=job.max_cutbacks, keep_field=job.keep_field)
    return _outcome(res, job.keep_field), None


def _outcome(res, keep_field: bool) -> ReferenceOutcome:
    field = None
    if keep_field:
        field = {"points": res.points, "triangles": res.triangles, "vertex_displacements": res.vertex_displacements}
    js = res.to_json()
    return ReferenceOutcome(
        forces_N=res.forces_N, displacements_m=res.displacements_m, converged=bool(res.converged),
        message=res.message, waypoint_messages=tuple(res.waypoint_messages), n_reached=int(res.n_reached),
        farthest_abs_load=(np.abs(res.substep_loads).max(axis=0).tolist() if len(res.substep_loads) else None),
        n_dof=int(res.n_dof), n_elem=int(res.n_elem), wall_time_s=float(res.wall_time_s),
        mesh_size_m=float(res.mesh_size), field=field, path_force_limit=path_force_limit(res),
        critical_points=tuple(js["critical_points"]), snaps=tuple(js["snaps"]), stable=js["stable"],
        max_strain=tuple(np.asarray(res.max_strain, dtype=float)),
        strain_at_m=tuple(map(tuple, np.asarray(res.strain_at_m, dtype=float))))


def path_force_limit(result) -> float | None:
    """The largest force [N] a single pad carries on a displacement path up to its first fold, else None.

    On one pad the force-controlled path is the displacement-controlled path
    up to its first force maximum; where that path folds (a limit point of
    the displacement path, ``passed_folds_m``, or a fold it could not be
    followed past, ``fold_m``), a force above the largest one along its
    accepted substeps up to the fold has no equilibrium on the connected
    force path (under force control the finger would snap there).
    """
    folds = list(result.fold_m and [result.fold_m]) + list(result.passed_folds_m)
    if result.loading != "disp" or len(result.nodes) != 1 or not folds or not len(result.substep_forces_N):
        return None
    u = np.abs(np.asarray(result.substep_loads, float)[:, 0])
    u_fold = abs(float(folds[0][0]))
    # the substeps up to the first fold: before the pad displacement first turns back beyond it
    back = np.nonzero((np.diff(u) < 0) & (u[1:] < u_fold))[0]
    end = int(back[0]) + 1 if len(back) else len(u)
    return float(np.abs(result.substep_forces_N[:end]).max())


def run_reference_job(job: ReferenceJob, states=None, start_cache: dict | None = None,
                      force_limit: float | None = None):
    """Solve one job: ``(outcome, states)``.

    ``states`` returned are the reduced states of a displacement job (None
    for a force job). A force job with ``start_disp`` starts from
    ``states`` (its parent's), computing the parent's path itself when they
    are not given; ``start_cache`` is shared by force jobs of one parent
    (``solve_reference(start_cache=...)``), ``force_limit`` is the parent's
    ``path_force_limit`` (a single-pad force beyond it is N.A. at once).
    """
    if job.layers is not None:
        return _run_solid3d(job)
    mesh = _mesh_of(job)
    kw = dict(material=job.material, plane=job.plane, strain_weight=job.strain_weight if job.plane == "depth" else None,
              contact=job.contact, rtol=job.rtol, max_iter=job.max_iter,
              max_cutbacks=job.max_cutbacks, max_substeps=job.max_substeps, keep_field=job.keep_field)
    path = np.asarray(job.path, float)
    if job.loading == "disp":
        res = solve_reference(mesh, list(job.nodes), disp=path, return_states=True, **kw)
        return _outcome(res, job.keep_field), np.asarray(res.states, float)
    if job.start_disp is None:
        res = solve_reference(mesh, list(job.nodes), force=path, **kw)
        return _outcome(res, job.keep_field), None
    rows = job.start_rows()
    if states is None or len(states) <= max(rows):
        parent, states = run_reference_job(job.parent())
        start_cache, force_limit = None, parent.path_force_limit
    res = solve_reference(mesh, list(job.nodes), force=path, start_states=np.asarray(states, float)[rows],
                          start_cache=start_cache, force_limit=force_limit, **kw)
    return _outcome(res, job.keep_field), None


def run_release_group(jobs, states=None, force_limit: float | None = None) -> list[ReferenceOutcome]:
    """Force jobs that share one parent (a row's displacement path), in one process.

    The parent's path is computed once if its ``states`` are not given (and
    then its ``path_force_limit`` with it), and each start state's tangent is
    factorised once for all the jobs.
    """
    jobs = list(jobs)
    if jobs[0].parent() is None:
        return [run_reference_job(job)[0] for job in jobs]
    if states is None:
        parent, states = run_reference_job(jobs[0].parent())
        force_limit = parent.path_force_limit
    cache: dict = {}
    return [run_reference_job(job, states, start_cache=cache, force_limit=force_limit)[0] for job in jobs]
