"""``finray designs``: the beam model against the reference over a family of designs.

The steps (:func:`run_family`): the reference by displacement of every row
of every design (:func:`validation.fit.joint_fit.family_references`, one run of
the cached, parallel or Dask runner), the beam forces of the model under
test and of the comparison model, the reference loaded by the tested
model's forces (one force job per row, started from the row's displacement
path, as ``finray tables`` does) for the paper's e, then one table per
design, the summary and the figure (:mod:`validation.report.family`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from corot import BeamSpec, ModelError
from validation.family import design_cases
from validation.fit.calibration import calibration_spec
from validation.fit.depth_fit import idealisation_note
from validation.fit.joint_fit import family_references
from validation.report import family as fr
from validation.run.beam import beam_row

log = logging.getLogger(__name__)


def old_rule(spec: BeamSpec) -> BeamSpec:
    """The comparison model: ``spec`` with the rule before the joint rule, rigid zones of μ·R_node with μ
    the committed Table II fit of the radius rule (``validation/data/calibration.json``, its "best")."""
    mu = calibration_spec().mu
    return spec.replace(joints="radius", mu=mu, name=f"radius rule (mu = {mu:.3f}, Table II fit)")


@dataclass(frozen=True)
class FamilyResult:
    """What :func:`run_family` made: cells, per-design summaries, timings [s]."""

    cells: list
    summaries: list
    timings: dict


def _beam_forces(spec, target):
    """Per row the forces (n_col, n_node) [N] and post-snap flags (n_col,) of the model ``spec`` builds (NaN
    and False if it cannot be built), and the reason it cannot ("" if it can)."""
    try:
        model = spec.build(target.design)
    except ModelError as exc:
        return ([np.full((len(r.columns), len(r.nodes)), np.nan) for r in target.rows],
                [np.zeros(len(r.columns), dtype=bool) for r in target.rows], str(exc))
    rows = [beam_row(model, row) for row in target.rows]
    return [b.forces for b in rows], [b.post_snap for b in rows], ""


def _reference_under(config, targets, F_new, runner, with_e: bool):
    """u_ref (per design, per row (n_col, n_node) [m]) under the new model's forces, and per row and column
    the reason a cell has none."""
    jobs, where = [], []
    for t, F in zip(targets, F_new):
        cfg = dataclasses.replace(config, design=t.design)
        for r, row in enumerate(t.rows):
            ok = np.all(np.isfinite(F[r]), axis=1)
            n_ok = int(np.argmin(ok)) if not ok.all() else len(ok)
            if with_e and n_ok:
                jobs.append(cfg.job(row.nodes, "force", F[r][:n_ok], start_disp=row.columns))
                where.append((t.id, r))
    out = dict(zip(where, runner.run(jobs, desc="reference by force"))) if jobs else {}
    u_all, why_all = [], []
    for t, F in zip(targets, F_new):
        u_t, why_t = [], []
        for r, row in enumerate(t.rows):
            u = np.full((len(row.columns), len(row.nodes)), np.nan)
            why = ["e not computed (--no-e)" if not with_e else "beam model has no force"] * len(row.columns)
            res = out.get((t.id, r))
            if res is not None:
                u[: len(res.displacements_m)] = res.displacements_m
                why = [res.waypoint_message(j) if j < len(res.displacements_m) and not np.all(np.isfinite(u[j]))
                       else ("" if j < len(res.displacements_m) else "beam model has no force")
                       for j in range(len(row.columns))]
            u_t.append(u)
            why_t.append(why)
        u_all.append(u_t)
        why_all.append(why_t)
    return u_all, why_all


def run_family(config, family, spec, old_spec, out: Path, with_e: bool = True) -> FamilyResult:
    """Evaluate ``spec`` (and ``old_spec``'s forces) on every design of ``family``; write the report to ``out``."""
    t0 = time.perf_counter()
    runner = config.runner()
    targets = family_references(config, family.designs, design_cases, runner)
    t_disp = time.perf_counter() - t0
    F_new, F_old, snapped, build_errors = [], [], [], {}
    for t in targets:
        fn, sn, why = _beam_forces(spec, t)
        fo, so, _ = _beam_forces(old_spec, t)
        F_new.append(fn)
        F_old.append(fo)
        snapped.append((sn, so))
        if why:
            build_errors[t.id] = why
            log.warning("design %s: the model cannot be built: %s", t.id, why)
    t_beam = time.perf_counter() - t0 - t_disp
    u_ref, reasons = _reference_under(config, targets, F_new, runner, with_e)
    t_force = time.perf_counter() - t0 - t_disp - t_beam
    cells = []
    for t, fn, fo, u, why, sn in zip(targets, F_new, F_old, u_ref, reasons, snapped):
        if t.id in build_errors:
            why = [[f"beam model invalid: {build_errors[t.id]}"] * len(r.columns) for r in t.rows]
        mine = fr.cells_of(t, fn, fo, u, why, snapped=sn)
        fr.write_design_table(out / f"{t.id}.md", t.id, mine, spec.describe(), old_spec.describe())
        cells += mine
    summaries = fr.summarise_designs(cells, family)
    timings = {"reference_by_displacement_s": t_disp, "beam_models_s": t_beam, "reference_by_force_s": t_force,
               "total_s": time.perf_counter() - t0}
    setup = _setup(config, spec, old_spec, family, timings)
    fr.write_summary(out, summaries, setup)
    fr.write_cells_csv(out / "cells.csv", cells)
    fr.plot_errors_vs_parameters(out / "errors_vs_parameters.png", summaries, family)
    return FamilyResult(cells, summaries, timings)


def _setup(config, spec, old_spec, family, timings) -> str:
    return "\n".join([
        f"- designs: {family.source} ({len(family.split('training'))} training, "
        f"{len(family.split('held-out'))} held-out)",
        f"- reference: {config.mesh_label()}, {config.material}, plane {config.plane}, {config.contact} contact",
        "- reference " + idealisation_note(config.design, config.plane) + " (the default design's f; each design "
        "has its own)",
        f"- new: {spec.describe()}" + (f" ({spec.source})" if spec.source else ""),
        f"- old: {old_spec.describe()}",
        "- timings [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items())])
