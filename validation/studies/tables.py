"""The study of ``finray tables``: Tables II-IV and the paper's mesh and radius studies.

:func:`regenerate` is the plan: the case file's tables × the beam models
(the calibrated ones, the paper's, the studies' variants) → the runner →
error records → the report's outputs.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from corot import BeamSpec
from validation.cases import Row, load_cases
from validation.fit.calibration import calibrate
from validation.fit.depth_fit import idealisation_note
from validation.paper import PAPER_MODEL
from validation.report import figures as figures
from validation.report.outputs import MAIN, RunSummary, write_outputs
from validation.run.pipeline import (
    ModelRun,
    evaluate,
    reference_by_displacement,
    reference_fields,
    short_name,
)

log = logging.getLogger(__name__)


TABLE_IDS = ("II", "III", "IV")


@dataclass(frozen=True)
class TablesResult:
    """What ``regenerate`` made: the records, the calibrations (best first), the main model's name, timings [s]."""

    records: list
    calibrations: list
    main_model: str
    timings: dict


def model_runs(cases, only, calibrations, all_models=False) -> tuple[list, list]:
    """The tables to evaluate and the model runs of ``finray tables``: ``(tables, runs)``.

    The best calibrated model runs on the selected tables with both control
    methods, the paper's μ with the exact one (and, with ``all_models``,
    every other calibration); each selected study runs its own variants on
    the rows it takes.
    """
    tables = [t for t in cases.tables if t.id in only]
    main = tuple(t.id for t in tables)
    runs = []
    if calibrations:
        runs.append(ModelRun(calibrations[0].spec(), ("exact", "paper"), main, short=MAIN))
    runs.append(ModelRun(PAPER_MODEL, ("exact",), main, short="paper_mu"))
    if all_models:
        runs += [ModelRun(c.spec(), ("exact",), main, short=short_name(c.spec())) for c in calibrations[1:]]
    for study in cases.studies:
        if study.id in only:
            tables.append(cases.study_table(study.id))
            runs += [ModelRun(v, ("exact",), (study.id,)) for v in map(BeamSpec.from_dict, study.variants)]
    return tables, runs


def regenerate(config, out: Path, only=None, cases=None, all_models=False) -> TablesResult:
    """Compute the selected tables and studies (default all of ``cases``); write tables, figures and report.md.

    The steps: the reference by displacement of every row, the calibration
    on Table II (if the cases have one), :func:`validation.run.pipeline.evaluate`
    of the model runs (:func:`model_runs`), the figures, the outputs
    (:func:`validation.report.outputs.write_outputs`).
    """
    t0 = time.perf_counter()
    cases = cases or load_cases()
    only = tuple(only) if only is not None else tuple(t.id for t in cases.tables) + tuple(s.id for s in cases.studies)
    runner = config.runner()
    has_II = any(t.id == "II" for t in cases.tables)
    tables, _ = model_runs(cases, only, [], all_models)
    rows = [r for t in tables for r in t.rows] + (list(cases.table("II").rows) if has_II else [])
    disp = reference_by_displacement(config, rows, runner)
    t_disp = time.perf_counter() - t0
    cals = calibrate(config.design, cases.table("II").rows, disp, plane=config.plane) if has_II else []
    t_cal = time.perf_counter() - t0 - t_disp
    tables, runs = model_runs(cases, only, cals, all_models)
    records = evaluate(config, tables, runs, disp_results=disp, runner=runner)
    t_eval = time.perf_counter() - t0 - t_disp - t_cal
    figs = _figures(config, out, records, runs[0] if runs[0].short == MAIN else None, cases, runner)
    timings = {"reference_by_displacement_s": t_disp, "calibration_s": t_cal,
               "beam_models_and_reference_by_force_s": t_eval, "total_s": time.perf_counter() - t0}
    write_outputs(out, records, RunSummary(_setup(config, runs, timings), _calibration_table(cals)), figs)
    return TablesResult(records, cals, runs[0].spec.name, timings)


def _setup(config, runs, timings) -> str:
    ref = (f"{config.mesh_label()}: P2 triangles, total-Lagrangian {config.material}, "
           f"plane {config.plane} (thickness b = {config.design.b * 1e3:g} mm), {config.contact} contact "
           "(frictionless pads that translate and tilt)")
    design = ", ".join(f"{k} = {v:g}" for k, v in config.design.to_dict().items())
    models = "; ".join(f"{r.label}: {r.spec.name} ({r.spec.describe()})" for r in runs
                       if r.short in (MAIN, "paper_mu"))
    return (f"- design (SI): {design}\n- reference: {ref}\n- {idealisation_note(config.design, config.plane)}\n"
            f"- beam models: {models} (the paper's mu: its per-element Eq. 6 is invalid on the dense mesh at "
            "mu = 0.7, so the joint-only form)\n"
            "- timings [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))


def _calibration_table(cals) -> str:
    if not cals:
        return ""
    lines = ["| model | mu | rms force error [%] | max [%] |", "|---|---:|---:|---:|"]
    return "\n".join(lines + [f"| {c.name} | {c.mu:.4f} | {c.rms_force_error_pct:.3f} | {c.max_force_error_pct:.3f} |"
                              for c in cals])


#: The cells drawn as deformed shapes (paper Figs. 6, 11-15): (nodes, push of each [m]).
DEFORMED_CASES = (((5,), (10e-3,)), ((4, 5), (10e-3, 10e-3)), ((2, 5, 8), (6e-3, 6e-3, 6e-3)))


def _figure_cell(cases, nodes, D):
    """The row and column of ``cases`` that hold the push ``D`` of ``nodes`` (a one-column row if none)."""
    for t in cases.tables:
        for row in t.rows:
            for j, col in enumerate(row.columns):
                if row.nodes == nodes and np.allclose(col, D):
                    return row, j
    return Row(table="figure", group="figure", nodes=nodes, columns=(tuple(D),), excluded_from_average=False), 0


def _figures(config, out, records, main_run, cases, runner) -> list[str]:
    """The error-line figure of every table and the main model's deformed shapes (none without a main
    model); their file names."""
    out.mkdir(parents=True, exist_ok=True)
    names = []
    studies = {s.id: s.rows_from for s in cases.studies}
    for table in dict.fromkeys(r.table for r in records):
        path = out / f"error_lines_{table}.png"
        figures.plot_error_lines(records, path, table=table, title=f"Error ratio per node, {table}",
                                 paper_table=studies.get(table))
        names.append(path.name)
    if main_run is None:
        return names
    model = main_run.spec.build(config.design)
    cells = [_figure_cell(cases, nodes, D) for nodes, D in DEFORMED_CASES]
    for row, j, s, res in reference_fields(config, main_run.spec, [c[0] for c in cells], [c[1] for c in cells],
                                           runner):
        if not res.converged or res.field is None:
            log.warning("deformed-shape figure %s skipped: %s", row.name, res.message)
            continue
        D = np.asarray(row.columns[j])
        name = "deformed_" + "_".join(map(str, row.nodes)) + ".png"
        e = (res.displacements_m[-1] - D) / D * 100
        figures.plot_deformed_overlay(
            model, s.solve.u,
            res.field["points"], res.field["triangles"], res.field["vertex_displacements"], out / name,
            labels=list(row.nodes), forces=s.forces_N,
            title=f"nodes {row.name} at {'/'.join(f'{d * 1e3:g}' for d in D)} mm: "
                  f"e = {', '.join(f'{v:+.2f}' for v in e)} %")
        names.append(name)
    return names
