"""``finray tables`` and ``finray calibrate``: regenerate the paper's tables against the reference."""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

__all__ = ["register", "run_tables", "run_calibrate", "regenerate"]

log = logging.getLogger(__name__)

TABLE_IDS = ("II", "III", "IV")
PAPER_VARIANT = dict(name="paper mu = 0.7 (joint-only Eq. 6)", mesh="dense", length_model="joint", mu=0.7,
                     shear=False)


def _run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="coarse reference mesh (CI): within 2 %% of the mesh limit")
    p.add_argument("--mesh-size", default=None, help="reference target element size, e.g. 0.25mm")
    p.add_argument("--jobs", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (tcp://host:8786)")
    p.add_argument("--cache", default=None, metavar="DIR", help="reference result cache (default ~/.cache/finray)")
    p.add_argument("--no-cache", action="store_true", help="recompute every reference solve")
    p.add_argument("--design", metavar="FILE", help="design JSON (default: the paper's finger)")
    p.add_argument("--contact", default="pad", choices=["pad", "point"],
                   help="reference contact: a rigid 2·R_node pad that slides and tilts (default), or one "
                        "front-face vertex (a point load: not mesh-converged at large forces)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(sub) -> None:
    t = sub.add_parser("tables", help="regenerate Tables II-IV and the mesh/radius studies against the reference")
    t.add_argument("--out", required=True, metavar="DIR", help="output folder")
    t.add_argument("--only", default="II,III,IV,mesh,radius", help="comma list of II, III, IV, mesh, radius")
    t.add_argument("--cases", metavar="FILE", help="a case file of your own (same format as validation/data/cases.json)")
    t.add_argument("--all-models", action="store_true",
                   help="run the held-out tables with every calibrated model, not only the best")
    t.add_argument("--gates", action="store_true", help="check the CI accuracy gates; exit 1 if one fails")
    _run_options(t)
    t.set_defaults(func=run_tables)

    c = sub.add_parser("calibrate", help="fit mu (and optionally E) per effective-length model on Table II")
    c.add_argument("--fit-E", action="store_true", help="fit Young's modulus too")
    c.add_argument("--write", metavar="FILE.json", help="save the calibration (validation/data/calibration.json "
                                                         "is the CLI's default model)")
    c.add_argument("--json", action="store_true")
    _run_options(c)
    c.set_defaults(func=run_calibrate)


def _config(args):
    from geometry import FinRayDesign, parse_quantity

    from .pipeline import RunConfig
    from .runner import default_cache_dir

    design = FinRayDesign.load(args.design) if args.design else FinRayDesign()
    size = parse_quantity(args.mesh_size, "m", "--mesh-size") if args.mesh_size else None
    if size is not None and size <= 0:
        raise ValueError(f"--mesh-size must be a positive length (m), got {args.mesh_size}")
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    cache = None if args.no_cache else (args.cache or default_cache_dir())
    return RunConfig(design=design, quick=args.quick, mesh_size=size, n_jobs=args.jobs, scheduler=args.scheduler,
                     cache_dir=cache, progress=not args.no_progress, contact=args.contact)


def _calibrations(config, cases, disp):
    from .calibration import calibrate

    return calibrate(config.design, cases.table("II").rows, disp)


def run_calibrate(args) -> int:
    from .calibration import calibrate, save_calibration
    from .cases import load_cases
    from .pipeline import reference_disp_rows

    config = _config(args)
    rows = load_cases().table("II").rows
    disp = reference_disp_rows(config, rows)
    cals = calibrate(config.design, rows, disp, fit_E=args.fit_E)
    if args.write:
        save_calibration(cals, args.write, {"reference": f"{config.mesh_label()}, {config.contact} contact",
                                            "fit_E": args.fit_E,
                                            "cases": "Table II, nodes 2-8, 2-10 mm (force error)"})
    if args.json:
        print(json.dumps([c.__dict__ for c in cals], indent=2))
    else:
        print(f"calibration against the {config.mesh_label()} (single-node cases, relative force error)")
        w = max(len(c.name) for c in cals)
        print(f"{'model':<{w}} {'mu':>7} {'E x':>7} {'rms [%]':>8} {'max [%]':>8}")
        for c in cals:
            print(f"{c.name:<{w}} {c.mu:>7.4f} {c.E_scale:>7.4f} {c.rms_force_error_pct:>8.3f} "
                  f"{c.max_force_error_pct:>8.3f}")
        print(f"best: {cals[0].name}, mu = {cals[0].mu:.4f}")
    return 0


def regenerate(config, out: Path, only=("II", "III", "IV", "mesh", "radius"), cases=None, all_models=False):
    """Compute every requested table and study; write CSV/Markdown/LaTeX, figures and report.md.

    Returns (records, calibrations, best variant name, timings).
    """
    from .cases import load_cases
    from .pipeline import ModelVariant, offset_plans, plan_rows, records_from_plans, reference_disp_rows
    from .runner import run_jobs

    t0 = time.perf_counter()
    cases = cases or load_cases()
    out.mkdir(parents=True, exist_ok=True)
    tables = [t for t in cases.tables if t.id in only or (t.id == "II" and ("mesh" in only or "radius" in only))]
    rows = [r for t in tables for r in t.rows]
    disp = reference_disp_rows(config, rows)
    t_disp = time.perf_counter() - t0
    cals = _calibrations(config, cases, disp) if any(t.id == "II" for t in cases.tables) else []
    t_cal = time.perf_counter() - t0 - t_disp
    best = cals[0].variant() if cals else None
    paper = ModelVariant(**PAPER_VARIANT)
    records = []
    main_rows = [r for t in tables if t.id in only for r in t.rows]
    variants = [v for v in (best, paper) if v is not None]
    if all_models:
        variants += [c.variant() for c in cals[1:]]
    groups = [(main_rows, variants[:1], ("exact", "paper"), None), (main_rows, variants[1:], ("exact",), None)]
    for study in cases.studies:
        if study.id in only:
            groups.append((cases.table(study.rows_from).rows, [ModelVariant.from_dict(v) for v in study.variants],
                           ("exact",), study.id))
    # every beam row first, then one pool for every force job (they overlap; equal jobs run once)
    planned, jobs = [], []
    for g_rows, g_variants, methods, tag in groups:
        plans, g_jobs = plan_rows(config, g_rows, g_variants, methods)
        planned.append((offset_plans(plans, len(jobs)), tag))
        jobs += g_jobs
    t_beam = time.perf_counter() - t0 - t_disp - t_cal
    results = run_jobs(jobs, n_jobs=config.n_jobs, scheduler=config.scheduler, cache_dir=config.cache_dir,
                       progress=config.progress, desc="reference by force") if jobs else []
    for plans, tag in planned:
        recs = records_from_plans(plans, results, disp)
        for r in recs:
            if tag is not None:
                r["table"] = tag
        records += recs
    t_all = time.perf_counter() - t0
    timings = {"reference_by_displacement_s": t_disp, "calibration_s": t_cal, "beam_models_s": t_beam,
               "reference_by_force_s": t_all - t_disp - t_cal - t_beam, "total_s": t_all}
    _write_outputs(config, out, cases, records, cals, best, paper, timings)
    return records, cals, (best.name if best else paper.name), timings


def _write_outputs(config, out, cases, records, cals, best, paper, timings):
    from . import figures, writers

    writers.write_csv(records, out / "errors_long.csv")
    sections = []
    ref = (f"{config.mesh_label()}: P2 triangles, total-Lagrangian {config.material}, "
           f"plane {config.plane} (thickness b = {config.design.b * 1e3:g} mm), {config.contact} contact "
           "(frictionless pads that translate and tilt)")
    design = ", ".join(f"{k} = {v:g}" for k, v in config.design.to_dict().items())
    sections.append(("Setup", f"- design (SI): {design}\n- reference: {ref}\n"
                              f"- beam models: {best.describe() if best else '-'} (best calibrated); "
                              f"{paper.describe()} (the paper's mu; its per-element Eq. 6 is invalid on the dense "
                              "mesh at mu = 0.7, so the joint-only form)\n"
                              f"- timings [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items())))
    if cals:
        lines = ["| model | mu | rms force error [%] | max [%] |", "|---|---:|---:|---:|"]
        lines += [f"| {c.name} | {c.mu:.4f} | {c.rms_force_error_pct:.3f} | {c.max_force_error_pct:.3f} |" for c in cals]
        sections.append(("Calibration (Table II single-node cases, force error)", "\n".join(lines)))
    summary = writers.summary_table(records)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    sections.append(("Summary (mean |e| beside the paper's)", writers.summary_markdown(summary)))
    models = sorted({(r["table"], r["model"], r["method"]) for r in records})
    for table, model, method in models:
        slug = f"table_{table}_{_slug(model)}_{method}"
        md = writers.table_markdown(records, table, model, method=method)
        (out / f"{slug}.md").write_text(md)
        (out / f"{slug}.tex").write_text(writers.table_latex(records, table, model, method=method))
        sections.append((f"Table {table}: {model}, {method} method", f"[{slug}.md]({slug}.md), "
                                                                      f"[{slug}.tex]({slug}.tex)\n\n{md}"))
    figs = []
    for table in sorted({r["table"] for r in records}):
        mods = sorted({r["model"] for r in records if r["table"] == table})
        path = out / f"error_lines_{table}.png"
        figures.plot_error_lines(records, path, table=table, models=mods, title=f"Error ratio per node, {table}")
        figs.append(path.name)
    if best is not None:
        figs += _deformed_figures(config, out, best)
    sections.append(("Figures", "\n".join(f"![{f}]({f})" for f in figs)))
    writers.write_report(out, sections)


DEFORMED_CASES = (((5,), (10e-3,)), ((4, 5), (10e-3, 10e-3)), ((2, 5, 8), (6e-3, 6e-3, 6e-3)))


def _deformed_figures(config, out, variant) -> list:
    """The beam model's deformed line over the reference mesh, loaded by the beam forces (Figs. 6, 11-15)."""
    from corot import sense
    from reference_fem import build_mesh, solve_reference

    from . import figures

    model = variant.build(config.design)
    mesh = build_mesh(config.design, mesh_size=config.mesh_size, quick=config.quick, contact=config.contact)
    names = []
    for nodes, D in DEFORMED_CASES:
        s = sense(model, nodes, D, tol=1e-9)
        if not s.converged:
            log.warning("deformed-shape figure %s skipped: %s", nodes, s.message)
            continue
        res = solve_reference(mesh, list(nodes), force=s.forces_N, guide_disp=D, contact=config.contact,
                              rtol=config.rtol, keep_field=True)
        if not res.converged:
            log.warning("deformed-shape figure %s skipped: %s", nodes, res.message)
            continue
        name = "deformed_" + "_".join(map(str, nodes)) + ".png"
        e = (res.displacements_m[-1] - np.asarray(D)) / np.asarray(D) * 100
        figures.plot_deformed_overlay(
            model, s.solve.u, res.points, res.triangles, res.vertex_displacements, out / name, labels=list(nodes),
            forces=s.forces_N, title=f"nodes {'+'.join(map(str, nodes))} at {'/'.join(f'{d * 1e3:g}' for d in D)} mm: "
                                     f"e = {', '.join(f'{v:+.2f}' for v in e)} %")
        names.append(name)
    return names


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text).strip("_").lower()[:48]


def run_tables(args) -> int:
    from .cases import load_cases
    from .gates import check_gates

    config = _config(args)
    only = tuple(s.strip() for s in args.only.split(",") if s.strip())
    unknown = set(only) - {"II", "III", "IV", "mesh", "radius"}
    if unknown:
        raise ValueError(f"--only takes II, III, IV, mesh, radius; unknown {sorted(unknown)}")
    cases = load_cases(args.cases) if args.cases else None
    out = Path(args.out)
    records, cals, best, timings = regenerate(config, out, only=only, cases=cases, all_models=args.all_models)
    from . import writers

    print(writers.summary_markdown(writers.summary_table(records)))
    print(f"\nwritten to {out}/report.md in {timings['total_s']:.1f} s")
    if args.gates:
        present = {r["table"] for r in records}
        gates = check_gates(records, best, tables=tuple(t for t in TABLE_IDS if t in only and t in present))
        for g in gates:
            print(g.line())
        return 0 if all(g.passed for g in gates) else 1
    return 0
