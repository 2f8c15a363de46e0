"""The validation pipeline: from case tables and beam models to error records, one function per step.

:func:`evaluate` is the one orchestration (``finray tables``, the
benchmark and the tests call it). For every table, every row (a node group
over its displacement columns) and every beam model:

1. :func:`reference_by_displacement` loads the reference by the row's
   displacements D (one path per row, shared by all models): F_ref(D);
2. :func:`validation.run.beam.beam_row` turns each column's D into contact forces F with the
   co-rotational model (paper Algorithm 4, exact or paper method);
3. :func:`plan_rows` makes one reference force job per row and model, which
   starts each column from the reference's own equilibrium at D (the
   states of step 1's path) and gives the pad displacements u_ref;
4. :func:`error_records` makes the frozen
   :class:`~validation.records.ErrorRecord` of every cell: the paper's
   error ratio e = (u_ref − D)/D and the force error against F_ref(D), or
   the reason why a cell is not available.

Why force loading starts next to D, and why the reference is loaded by
pads, is in ``docs/metric.md``; the data flow in ``docs/architecture.md``.
:func:`reference_fields` gives the deformed-shape figures their reference
states from the same cached displacement paths.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np

from corot import BeamSpec

from geometry import FinRayDesign
from geometry.depth import DEFAULT_PLANE, strain_weight
from validation.cases import Row, Table
from validation.metric import error_ratio, force_error
from validation.records import BeamRow, ErrorRecord, ReferenceOutcome
from validation.run.beam import beam_path, beam_row
from validation.run.executor import Runner
from validation.run.jobs import ReferenceJob

__all__ = ["ModelRun", "RunConfig", "reference_by_displacement", "plan_rows",
           "error_records", "evaluate", "reference_fields", "short_name"]

log = logging.getLogger(__name__)


def short_name(spec: BeamSpec) -> str:
    """A short, stable label of a beam model for file names and legends: ``dense_joint_mu0.7``."""
    mu = "design" if spec.mu is None else f"{spec.mu:.3g}"
    s = f"{spec.mesh}_{spec.length_model}_mu{mu}"
    if spec.joints != "radius" and spec.length_model == "rigid":
        s = f"{spec.mesh}_{spec.joints}_z{spec.zone_factor:.3g}_r{spec.zone_root:.3g}"
    s += "_shear" if spec.shear else ""
    s += "_nh" if spec.axial != "linear" else ""
    s += "_face" if spec.contact_point == "face" else ""
    s += "" if spec.plane == DEFAULT_PLANE else f"_{spec.plane}"
    return s + (f"_E{spec.E_scale:.3g}" if spec.E_scale != 1.0 else "")


@dataclass(frozen=True)
class ModelRun:
    """A beam model to evaluate, with its control methods, on the tables named (None: every table).

    ``short`` labels its outputs (default :func:`short_name`). The "paper"
    method runs on multi-node rows only: for one node it is the exact one.
    """

    spec: BeamSpec
    methods: tuple = ("exact",)
    tables: tuple | None = None
    short: str = ""

    @property
    def label(self) -> str:
        """``short`` if given, else :func:`short_name` of the spec."""
        return self.short or short_name(self.spec)


@dataclass(frozen=True)
class RunConfig:
    """Where and how the reference runs (``design`` default: the paper's Table I finger)."""

    design: object = None
    quick: bool = False
    mesh_size: float | None = None
    material: str = "neo-hookean"
    plane: str = DEFAULT_PLANE
    contact: str = "pad"
    rtol: float = 1e-6
    n_jobs: int = 1
    scheduler: str | None = None
    cache_dir: object = None
    progress: bool = True

    def __post_init__(self):
        if self.design is None:

            object.__setattr__(self, "design", FinRayDesign())

    def job(self, nodes, loading, path, start_disp=None, waypoints=None, keep_field=False) -> ReferenceJob:
        """The reference job of this configuration for a path ([N] or [m], (n_way, n_pad)); its key names the
        idealisation and its plane-strain weight f."""
        def tup(a):
            return None if a is None else tuple(map(tuple, np.asarray(a, float).tolist()))

        return ReferenceJob(
            design=self.design.to_dict(), quick=self.quick, mesh_size=self.mesh_size, nodes=tuple(nodes),
            loading=loading, path=tup(path), material=self.material, plane=self.plane,
            strain_weight=strain_weight(self.plane, self.design), contact=self.contact,
            rtol=self.rtol, start_disp=tup(start_disp), waypoints=None if waypoints is None else tuple(waypoints),
            keep_field=keep_field,
        )

    def inherit(self, spec: BeamSpec) -> BeamSpec:
        """``spec`` with this reference's idealisation
        of the depth (``plane``): a beam model compared with the reference inherits its modulus law."""
        return spec if spec.plane == self.plane else dataclasses.replace(spec, plane=self.plane)

    def runner(self) -> Runner:
        """A runner with this configuration's workers, scheduler and cache."""
        return Runner(self.n_jobs, self.scheduler, self.cache_dir, self.progress)

    def mesh_label(self) -> str:
        """The reference mesh in words: "quick mesh", "mesh size 0.25 mm", ..."""
        if self.mesh_size is not None:
            return f"mesh size {self.mesh_size * 1e3:g} mm"
        return "quick mesh" if self.quick else "default reference mesh"


def _row_key(row: Row) -> tuple:
    return (row.nodes, row.columns)


def reference_by_displacement(config: RunConfig, rows, runner: Runner | None = None) -> dict:
    """F_ref(D) for each distinct row: ``{(nodes, columns): ReferenceOutcome}``."""
    keys, jobs = [], []
    for row in rows:
        if _row_key(row) not in keys:
            keys.append(_row_key(row))
            jobs.append(config.job(row.nodes, "disp", row.columns))
    out = (runner or config.runner()).run(jobs, desc="reference by displacement")
    return dict(zip(keys, out))


@dataclass(frozen=True)
class _Plan:
    """One (table, row, model, method): the beam forces and the index of its reference force job."""

    table: Table
    row: Row
    run: ModelRun
    method: str
    beam: BeamRow | None
    model_error: str | None
    job_index: int | None


def plan_rows(config: RunConfig, cases, models) -> tuple[list, list]:
    """Beam-model forces for every table × row × model × method: ``(plans, force jobs)``.

    A plan's job index points into the returned job list (None: nothing to
    run, the beam model is invalid or failed at the first column).
    """
    plans, jobs = [], []
    for run in models:
        try:
            model, model_error = run.spec.build(config.design), None
        except ValueError as exc:
            model, model_error = None, str(exc)
        for table in cases:
            if run.tables is not None and table.id not in run.tables:
                continue
            for row in table.rows:
                for method in run.methods:
                    if method == "paper" and len(row.nodes) == 1:
                        continue
                    if model is None:
                        plans.append(_Plan(table, row, run, method, None, model_error, None))
                        continue
                    beam = beam_row(model, row, method)
                    n_ok, job_index = beam.n_leading_converged(), None
                    if n_ok:
                        jobs.append(config.job(row.nodes, "force", beam.forces[:n_ok], start_disp=row.columns))
                        job_index = len(jobs) - 1
                    plans.append(_Plan(table, row, run, method, beam, None, job_index))
    return plans, jobs


def _reason(plan: _Plan, fres: ReferenceOutcome | None, dres: ReferenceOutcome, u_ref, j: int,
            i: int) -> tuple[str, str]:
    """Why cell (column j, node i) of a plan has no error ratio ("" if it has one), and the full reason.

    The full reason adds that the row's displacement path did not reach the
    column, which leaves F_ref(D) (the force error) unavailable but not e.
    """
    beam, F_ref = plan.beam, dres.forces_N
    reason = ""
    if plan.model_error:
        reason = f"beam model invalid: {plan.model_error}"
    elif dres.beyond_validity(j):
        reason = f"reference (displacement) beyond its validity: {dres.beyond_validity(j)}"
    elif not beam.converged[j]:
        reason = f"beam model did not converge: {beam.messages[j]}"
    elif fres is not None and fres.beyond_validity(j):
        reason = f"reference (force) beyond its validity: {fres.beyond_validity(j)}"
    elif not np.isfinite(u_ref[j, i]):
        reason = f"reference (force) did not converge: {fres.waypoint_message(j) if fres else 'not run'}"
        if len(plan.row.nodes) == 1 and np.isfinite(F_ref[:, i]).any() and beam.forces[j, i] > np.nanmax(F_ref[:, i]):
            reason += (f" (the beam force {beam.forces[j, i]:.4g} N is larger than the reference's "
                       f"force at every displacement of this row, at most {np.nanmax(F_ref[:, i]):.4g} N)")
    F_ref_ji = F_ref[j, i] if j < len(F_ref) else np.nan
    if not dres.converged and not np.isfinite(F_ref_ji):
        return reason, (reason + "; " if reason else "") + f"reference (displacement) did not converge: {dres.message}"
    return reason, reason


def error_records(plan: _Plan, fres: ReferenceOutcome | None, dres: ReferenceOutcome) -> list[ErrorRecord]:
    """The records of one plan from its force job's outcome ``fres`` and its row's displacement outcome."""
    row, beam, spec = plan.row, plan.beam, plan.run.spec
    F_ref = dres.forces_N
    u_ref = np.full((len(row.columns), len(row.nodes)), np.nan)
    if fres is not None:
        u_ref[: len(fres.displacements_m)] = fres.displacements_m
    out = []
    for j, D in enumerate(row.columns):
        for i, (node, d) in enumerate(zip(row.nodes, D)):
            cell_reason, reason = _reason(plan, fres, dres, u_ref, j, i)
            F_c = float(beam.forces[j, i]) if beam is not None else np.nan
            # a reference state beyond its material law's validity gives no F_ref(D) to compare with
            F_r = float(F_ref[j, i]) if j < len(F_ref) and not dres.beyond_validity(j) else np.nan
            out.append(ErrorRecord(
                table=plan.table.id, group=row.group, nodes=row.name, case=row.column_label(j), column=j,
                node=int(node), D_mm=d * 1e3, model=spec.name, model_short=plan.run.label,
                model_description=spec.describe(), method=plan.method, F_corot_N=F_c,
                achieved_mm=float(beam.achieved[j, i]) * 1e3 if beam is not None else np.nan,
                u_ref_mm=float(u_ref[j, i]) * 1e3,
                error_pct=float(error_ratio(u_ref[j, i], d)) if not cell_reason else np.nan,
                F_ref_N=F_r, force_error_pct=float(force_error(F_c, F_r)),
                tensile=bool(np.isfinite(F_c) and F_c < 0),
                beam_beyond_force_limit=bool(beam.beyond_limit[j]) if beam is not None else False,
                reference_converged_disp=bool(dres.converged), reason=reason,
                excluded_from_average=row.excluded_from_average))
    return out


def evaluate(config: RunConfig, cases, models, disp_results: dict | None = None,
             runner: Runner | None = None) -> list[ErrorRecord]:
    """Error records of every table of ``cases`` × model run of ``models``.

    Parameters
    ----------
    config : RunConfig
        The design and the reference's mesh, material and contact.
    cases : iterable of validation.cases.Table
        The tables (a study's via ``CaseSet.study_table``).
    models : iterable of ModelRun
        Beam models with their methods and the tables they run on.
    disp_results : dict, optional
        :func:`reference_by_displacement` of these rows, if already made.
    runner : Runner, optional
        Default ``config.runner()``; pass one to share its memory of states.

    Returns
    -------
    list of ErrorRecord
        One per table, row, column, loaded node, model and method, in that
        nesting (model outermost).
    """
    cases, models = list(cases), list(models)
    runner = runner or config.runner()
    rows = [r for t in cases for r in t.rows]
    if disp_results is None:
        disp_results = reference_by_displacement(config, rows, runner)
    t0 = time.perf_counter()
    plans, jobs = plan_rows(config, cases, models)
    log.info("beam models: %d rows in %.1f s", len(plans), time.perf_counter() - t0)
    force = runner.run(jobs, desc="reference by force") if jobs else []
    out = []
    for plan in plans:
        fres = force[plan.job_index] if plan.job_index is not None else None
        out += error_records(plan, fres, disp_results[_row_key(plan.row)])
    return out


def reference_fields(config: RunConfig, spec: BeamSpec, rows, cases_at, runner: Runner | None = None):
    """The reference's deformed field under the beam forces of chosen cells, for figures.

    Parameters
    ----------
    rows : list of Row
        The rows of the chosen cells.
    cases_at : list of int
        Per row, the column whose field to give.

    Returns
    -------
    list of (Row, int, corot.SenseResult, ReferenceOutcome)
        Per cell the beam solve and the reference outcome with ``field``;
        the force job starts from the row's cached displacement path, as the
        tables' jobs do, so the states are the tables' own.
    """
    model = spec.build(config.design)
    picks, jobs = [], []
    for row, j in zip(rows, cases_at):
        s = next((r for i, r in enumerate(beam_path(model, row)) if i == j), None)  # the cell's own state
        if s is None or not s.converged:
            log.warning("deformed-shape figure %s skipped: %s", row.name,
                        s.message if s else "the push stopped before this column")
            continue
        picks.append((row, j, s))
        jobs.append(config.job(row.nodes, "force", [s.forces_N], start_disp=row.columns, waypoints=[j],
                               keep_field=True))
    outcomes = (runner or config.runner()).run(jobs, desc="reference fields") if jobs else []
    return [(row, j, s, o) for (row, j, s), o in zip(picks, outcomes)]
