"""``finray designs``: the beam model against the reference over a family of designs."""

from __future__ import annotations

import logging

from reference_fem.cli import one_line_errors
from validation.studies.designs import old_rule, run_family

log = logging.getLogger(__name__)


def register(sub, run_options) -> None:
    """Add the ``designs`` subcommand (``run_options`` adds the reference options shared with ``tables``)."""
    d = sub.add_parser("designs", help="the beam model against the reference over a family of designs")
    d.add_argument("--out", required=True, metavar="DIR", help="output folder")
    d.add_argument("--designs", metavar="FILE", help="a design file of your own (same format as "
                                                     "validation/data/designs.json; default: the packaged family)")
    d.add_argument("--model", metavar="FILE.json", help="the beam model to test (a spec written by "
                                                        "finray calibrate --write; default: the packaged one)")
    d.add_argument("--only", default=None, help="comma list of design ids (default: every design of the file)")
    d.add_argument("--no-e", action="store_true", help="force errors only (no reference force jobs for e)")
    run_options(d, with_design=False)
    d.set_defaults(func=run_designs)


def _select(family, only):
    from validation.cases import CaseError
    from validation.family import DesignFamily

    if only is None:
        return family
    ids = [s.strip() for s in only.split(",") if s.strip()]
    if not ids:
        raise CaseError(f"--only needs at least one design id of {family.source}")
    return DesignFamily(designs=tuple(family.get(i) for i in ids), source=family.source)


@one_line_errors("designs")
def run_designs(args) -> int:
    """``finray designs``: evaluate, write the report, print the summary (exit 0)."""
    from corot.spec import DEFAULT, load_spec
    from validation.cli.tables import out_folder, run_config
    from validation.family import load_family
    from validation.report.family import aggregate, fmt

    family = _select(load_family(args.designs), args.only)
    args.design = None
    config = run_config(args)
    spec = config.inherit(load_spec(args.model) if args.model else DEFAULT)
    old_spec = config.inherit(old_rule(DEFAULT))
    out = out_folder(args.out, "--out")
    result = run_family(config, family, spec, old_spec, out, with_e=not args.no_e)
    for s in result.summaries:
        print(f"{s.split:<9} {s.design:<40} force new {fmt(s.mean_force_new)}/{fmt(s.max_force_new)} %, "
              f"old {fmt(s.mean_force_old)}/{fmt(s.max_force_old)} %, e {fmt(s.mean_e_new)}/{fmt(s.max_e_new)} %")
    for split in ("training", "held-out"):
        agg = aggregate(result.summaries, split)
        if agg:
            print(f"{split}: worst design mean |force error| {fmt(agg['worst_mean_force_new'])} %, "
                  f"max {fmt(agg['worst_max_force_new'])} %")
    print(f"\nwritten to {out}/summary.md in {result.timings['total_s']:.1f} s")
    return 0
