"""``finray tables`` and ``finray calibrate``: the options, then the studies they run."""

from __future__ import annotations

import argparse
import dataclasses
import logging
from pathlib import Path

from corot.spec import save_spec
from geometry.units import dumps_json
from reference_fem.cli import check_output_file, one_line_errors
from validation.studies.tables import TABLE_IDS, regenerate

log = logging.getLogger(__name__)


def run_options(p: argparse.ArgumentParser, with_design: bool = True) -> None:
    p.add_argument("--quick", action="store_true", help="coarse reference mesh (CI): within 2 %% of the mesh limit")
    p.add_argument("--mesh-size", default=None, help="reference target element size, e.g. 0.25mm")
    p.add_argument("--jobs", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (tcp://host:8786)")
    p.add_argument("--cache", default=None, metavar="DIR", help="reference result cache (default ~/.cache/finray)")
    p.add_argument("--no-cache", action="store_true", help="recompute every reference solve")
    if with_design:
        p.add_argument("--design", metavar="FILE", help="design JSON (default: the paper's finger)")
    p.add_argument("--plane", default="depth", choices=["depth", "stress", "strain"],
                   help="the 2D idealisation of the finger's depth, of the reference and the calibrated beam "
                        "models (default the depth law, docs/idealisation.md; part of every cache key)")
    p.add_argument("--contact", default="pad", choices=["pad", "point"],
                   help="reference contact: a rigid 2·R_node pad that slides and tilts (default), or one "
                        "front-face vertex (a point load: not mesh-converged at large forces)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(sub) -> None:
    """Add the ``tables`` and ``calibrate`` subcommands to the CLI's subparsers ``sub``."""
    t = sub.add_parser("tables", help="regenerate Tables II-IV and the mesh/radius studies against the reference")
    t.add_argument("--out", required=True, metavar="DIR", help="output folder")
    t.add_argument("--only", default=None, help="comma list of table and study ids (default every one of the case "
                                                 "file: II, III, IV, mesh, radius)")
    t.add_argument("--cases", metavar="FILE", help="a case file of your own (same format as validation/data/cases.json)")
    t.add_argument("--all-models", action="store_true",
                   help="run the held-out tables with every calibrated model, not only the best")
    t.add_argument("--gates", action="store_true", help="check the CI accuracy gates; exit 1 if one fails")
    run_options(t)
    t.set_defaults(func=run_tables)

    c = sub.add_parser("calibrate", help="fit mu (and optionally E) per effective-length model on Table II; "
                                         "with --design FILE, refit the joint rule on that design")
    c.add_argument("--fit-E", action="store_true", help="fit Young's modulus too")
    c.add_argument("--write", metavar="FILE.json", help="save the calibration (validation/data/calibration.json "
                                                         "is the CLI's default model); with --design, a model "
                                                         "file for --model")
    c.add_argument("--json", action="store_true")
    c.add_argument("--family", action="store_true", help="fit the joint rule on the training designs of a design "
                                                          "file (the packaged model's constants)")
    c.add_argument("--designs", metavar="FILE", help="the design file of --family (default: the packaged family)")
    c.add_argument("--cases", metavar="FILE", help="fit on table II of this case file (default: the paper's)")
    run_options(c)
    c.set_defaults(func=run_calibrate)


def out_folder(path, option: str) -> Path:
    """``path`` as a folder to write into (created if absent); ValueError naming ``option`` if it cannot be."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{option} {path} is a file, not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{option} {path}: the folder cannot be created ({exc.strerror or exc})") from None
    return p


def run_config(args):
    """The RunConfig of the common options; ValueError naming the option when one is invalid.

    Checked before anything is computed: the design, ``--mesh-size``,
    ``--jobs``, and that ``--cache`` is (or can be made) a folder.
    """
    from geometry import FinRayDesign, parse_quantity
    from validation.run.cache import default_cache_dir
    from validation.run.pipeline import RunConfig

    design = FinRayDesign.load(args.design) if getattr(args, "design", None) else FinRayDesign()
    size = parse_quantity(args.mesh_size, "m", "--mesh-size") if args.mesh_size else None
    if size is not None and size <= 0:
        raise ValueError(f"--mesh-size must be a positive length (m), got {args.mesh_size}")
    if size is not None:
        from reference_fem.mesh import MAX_THROUGH, MIN_THROUGH

        h_min = min(design.h_front, design.h_back, design.h_cross)
        if not MIN_THROUGH <= h_min / size <= MAX_THROUGH:  # build_mesh's bound, checked before any job runs
            raise ValueError(f"--mesh-size {args.mesh_size} must give {MIN_THROUGH}-{MAX_THROUGH} elements through "
                             f"the thinnest wall ({h_min * 1e3:g} mm): between {h_min / MAX_THROUGH * 1e3:.3g} and "
                             f"{h_min / MIN_THROUGH * 1e3:.3g} mm")
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if args.scheduler is not None and not args.scheduler.strip():
        raise ValueError("--scheduler needs an address, e.g. tcp://host:8786")
    cache = None if args.no_cache else (args.cache or default_cache_dir())
    if cache is not None:
        name = "--cache" if args.cache else "the cache folder ($FINRAY_CACHE or ~/.cache/finray)"
        if Path(cache).exists() and not Path(cache).is_dir():
            raise ValueError(f"{name} {cache} is a file, not a folder")
        try:
            out_folder(cache, name)
        except ValueError as exc:  # cannot be created (a read-only or full disk): one warning, uncached
            log.warning("%s: the run continues uncached", exc)
            cache = None
    return RunConfig(design=design, quick=args.quick, mesh_size=size, n_jobs=args.jobs, scheduler=args.scheduler,
                     cache_dir=cache, progress=not args.no_progress, contact=args.contact,
                     plane=getattr(args, "plane", "depth"))


@one_line_errors("calibrate")
def run_calibrate(args) -> int:
    """``finray calibrate``: fit every candidate on Table II, print them (best first), optionally save.

    With ``--design FILE``: refit the joint rule's constants on that design alone (the per-design
    fallback, :func:`run_calibrate_design`).
    """
    from validation.cases import load_cases
    from validation.fit.calibration import calibrate, save_calibration
    from validation.run.pipeline import reference_by_displacement

    check_output_file(args.write, "--write")
    if args.family and args.design:
        raise ValueError("give --family (fit on a design file's training designs) or --design FILE (one design), "
                         "not both")
    for mode, given in (("--family", args.family), ("--design FILE", args.design)):
        ignored = [o for o, v in (("--cases", args.cases), ("--fit-E", args.fit_E)) if v]
        if given and ignored:  # that mode fits the joint rule on its own cases, E held
            raise ValueError(f"calibrate {mode} fits the joint rule on its own cases: it takes no {', '.join(ignored)}")
    config = run_config(args)
    if args.family:
        return run_calibrate_family(args, config)
    if args.design:
        return run_calibrate_design(args, config)
    cases = load_cases(args.cases) if args.cases else load_cases()
    if not any(t.id == "II" for t in cases.tables):
        raise ValueError(f"--cases {args.cases}: calibrate fits on table II, and the case file has none")
    rows = cases.table("II").rows
    disp = reference_by_displacement(config, rows)
    cals = calibrate(config.design, rows, disp, fit_E=args.fit_E, plane=config.plane)
    if args.write:
        save_calibration(cals, args.write, {"reference": f"{config.mesh_label()}, {config.contact} contact",
                                            "fit_E": args.fit_E,
                                            "cases": "Table II, nodes 2-8, 2-10 mm (force error)"})
    if args.json:
        print(dumps_json([dataclasses.asdict(c) for c in cals], indent=2))
    else:
        print(f"calibration against the {config.mesh_label()} (single-node cases, relative force error)")
        w = max(len(c.name) for c in cals)
        print(f"{'model':<{w}} {'mu':>7} {'E x':>7} {'rms [%]':>8} {'max [%]':>8}")
        for c in cals:
            print(f"{c.name:<{w}} {c.mu:>7.4f} {c.E_scale:>7.4f} {c.rms_force_error_pct:>8.3f} "
                  f"{c.max_force_error_pct:>8.3f}")
        print(f"best: {cals[0].name}, mu = {cals[0].mu:.4f}")
    return 0


def run_calibrate_family(args, config) -> int:
    """``finray calibrate --family [--designs FILE]``: the joint rule's constants fitted on the training
    designs of a design file (default the packaged family, ``validation/data/designs.json``), the radius
    rule's mu refitted on them for comparison; with ``--write``, the file the packaged default model is
    copied from (``validation/data/joint_rule.json``)."""

    from corot.spec import DEFAULT
    from validation.family import load_family
    from validation.fit.joint_fit import fit_family_rules

    family = load_family(args.designs)
    rules = fit_family_rules(config, family, DEFAULT)
    solid, radius, spring, where = rules.solid, rules.radius, rules.spring, rules.where
    if args.write:
        save_spec(rules.spec, args.write, reference=where, plane=config.plane, designs=family.source,
                  cells="single-node rows at 10 % and 25 % of the width (validation.fit.joint_fit.fitting_cells)",
                  solid=solid.to_dict(), radius=radius.to_dict(), spring=spring.to_dict())
    print(f"joint rules fitted on {rules.n_training} training designs against the {where} ({solid.n_cells} cells)")
    print(f"solid   zone_factor {solid.constants[0]:.4f}, zone_root {solid.constants[1]:.4f}: "
          f"rms {solid.rms_force_error_pct:.3f} %, max {solid.max_force_error_pct:.3f} %")
    print(f"radius  mu {radius.constants[0]:.4f}: rms {radius.rms_force_error_pct:.3f} %, "
          f"max {radius.max_force_error_pct:.3f} %")
    print(f"spring  zone_factor {spring.constants[0]:.4f}, zone_root {spring.constants[1]:.4f}, "
          f"joint_spring {spring.constants[2]:.4f}: rms {spring.rms_force_error_pct:.3f} %, "
          f"max {spring.max_force_error_pct:.3f} %")
    return 0


def run_calibrate_design(args, config) -> int:
    """``finray calibrate --design FILE``: the packaged model's force errors on the design's cases
    (``validation.family.design_cases``), the joint rule's constants refitted on them, and, with
    ``--write``, the refitted model as a spec file for ``--model`` (and ``corot.spec.load_spec``)."""

    import numpy as np

    from corot.spec import DEFAULT
    from validation.family import FamilyDesign, design_cases
    from validation.fit.joint_fit import (
        family_references,
        fit_joint_constants,
        force_errors,
    )

    target = family_references(config, [FamilyDesign(args.design, "training", config.design, {})],
                               design_cases)[0]
    base = config.inherit(DEFAULT)
    e0 = force_errors(base, target)
    fit = fit_joint_constants([target], base, "solid", start=(DEFAULT.zone_factor, DEFAULT.zone_root))
    where = f"{config.mesh_label()}, plane {config.plane}, {config.contact} contact"
    spec = fit.spec.replace(name=f"refitted on {args.design}",
                            source=f"finray calibrate --design {args.design} ({where}): rms force error "
                                   f"{fit.rms_force_error_pct:.3g} % over {fit.n_cells} cells")
    if args.write:
        save_spec(spec, args.write, calibration={
            "design": config.design.to_dict(), "reference": where, "plane": config.plane,
            "packaged": {"rms_force_error_pct": float(np.sqrt(np.nanmean(e0**2))),
                         "max_force_error_pct": float(np.nanmax(np.abs(e0)))},
            "refitted": fit.to_dict()})
    if args.json:
        print(dumps_json({"packaged_rms_pct": float(np.sqrt(np.nanmean(e0**2))),
                          "packaged_max_pct": float(np.nanmax(np.abs(e0))), **fit.to_dict()}, indent=2))
        return 0
    print(f"joint rule on {args.design} against the {where} ({fit.n_cells} cells, force error [%])")
    print(f"packaged  zone_factor {DEFAULT.zone_factor:.4f}, zone_root {DEFAULT.zone_root:.4f}: "
          f"rms {np.sqrt(np.nanmean(e0**2)):.3f}, max {np.nanmax(np.abs(e0)):.3f}")
    print(f"refitted  zone_factor {fit.constants[0]:.4f}, zone_root {fit.constants[1]:.4f}: "
          f"rms {fit.rms_force_error_pct:.3f}, max {fit.max_force_error_pct:.3f}")
    if args.write:
        print(f"written to {args.write}: use it with --model {args.write}")
    return 0


def _check_reach(cases, design, source) -> None:
    """ValueError naming the row if a case pushes a node further than the finger's width (the reference's
    limit, ``reference_fem.solver.load_limits``), before any job runs."""
    for t in cases.tables:
        for i, row in enumerate(t.rows):
            D = max(max(c) for c in row.columns)
            if D > design.width:
                raise ValueError(f"{source}: table {t.id} row {i + 1} pushes by {D * 1e3:g} mm, further than the "
                                 f"finger's width ({design.width * 1e3:g} mm) that the reference can represent")


@one_line_errors("tables")
def run_tables(args) -> int:
    """``finray tables``: regenerate, print the summary; with ``--gates`` exit 1 if a gate fails.

    Every option is checked before anything is computed (exit 2): the case
    file, ``--only``, ``--gates`` without a table it gates, ``--out`` and
    ``--cache`` that are files.
    """
    from validation.cases import load_cases
    from validation.gates import check_gates, paper_reproduction_gate
    from validation.report import markdown as markdown
    from validation.report.layout import summary_table

    cases = load_cases(args.cases) if args.cases else load_cases()
    known = [t.id for t in cases.tables] + [s.id for s in cases.studies]
    only = None if args.only is None else tuple(s.strip() for s in args.only.split(",") if s.strip())
    if only == ():
        raise ValueError(f"--only needs at least one id of the case file's tables and studies, {', '.join(known)}")
    unknown = set(only or ()) - set(known)
    if unknown:
        raise ValueError(f"--only takes ids of the case file's tables and studies, {', '.join(known)}; "
                         f"unknown {sorted(unknown)}")
    if args.gates and not set(only or known) & set(TABLE_IDS):
        raise ValueError(f"--gates checks Tables {', '.join(TABLE_IDS)}, and none of them is selected "
                         f"({', '.join(only or known)}): nothing would be checked")
    config = run_config(args)
    _check_reach(cases, config.design, args.cases or "cases.json")
    out = out_folder(args.out, "--out")
    result = regenerate(config, out, only=only, cases=cases, all_models=args.all_models)
    print(markdown.summary_markdown(summary_table(result.records)))
    print(f"\nwritten to {out}/report.md in {result.timings['total_s']:.1f} s")
    if args.gates:
        present = {r.table for r in result.records}
        selected = only or known
        gates = check_gates(result.records, result.main_model,
                            tables=tuple(t for t in TABLE_IDS if t in selected and t in present))
        if "II" in present and any(r.model_short == "paper_mu" for r in result.records):
            gates.append(paper_reproduction_gate(result.records))
        for g in gates:
            print(g.line())
        return 0 if all(g.passed for g in gates) else 1
    return 0
