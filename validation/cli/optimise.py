"""``finray optimise``: NSGA-II on the validated beam model, every reported design checked against the
continuum reference (``validation/optimise/``, docs/optimise.md)."""

from __future__ import annotations

import logging

from reference_fem.cli import one_line_errors

__all__ = ["register", "run_optimise"]

log = logging.getLogger(__name__)

#: ``--quick``: a small population and budget, the quick reference mesh, one reported design (and those of the
#: gains), each checked at its grip row alone: the smoke path of the command (a test runs it).
QUICK = {"pop": 6, "evaluations": 12, "report": 1}


def register(sub, run_options) -> None:
    """Add the ``optimise`` subcommand (``run_options``: the reference options shared with ``tables``)."""
    from geometry.inputs import Count
    from validation.optimise.problem import OBJECTIVES, VALIDATED_BOX

    p = sub.add_parser("optimise", help="NSGA-II design optimisation on the beam model, the front checked against "
                                        "the continuum reference")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--object", default="cylinder", choices=("cylinder", "plate", "box"))
    p.add_argument("--radius", default="20mm", help="cylinder radius or box edge radius (default 20mm)")
    p.add_argument("--height", default="32mm", help="height on the front face where the object first touches "
                                                     "(default 32mm, node 4 of the Table I finger)")
    p.add_argument("--stroke", default="6mm", help="how far the object is pressed into the face (default 6mm)")
    p.add_argument("--objectives", default="grip,sensing",
                   help="comma list of " + ", ".join(OBJECTIVES) + " (default grip,sensing)")
    p.add_argument("--vary", default=None, help="comma list of design variables (default all: "
                                                + ",".join(VALIDATED_BOX) + ")")
    p.add_argument("--markers", type=Count("--markers", 2, 60), default=12,
                   help="marker budget of the sensing bound (default 12)")
    p.add_argument("--sigma", default="0.05mm", help="marker (and contact-node) standard deviation (default 0.05mm)")
    p.add_argument("--strain-limit", type=float, default=None, help="peak surface strain allowed (default the "
                                                                      "beam model's validity, 1.5)")
    p.add_argument("--grip", default="beam-grasp", choices=("beam-grasp", "node"),
                   help="the grip model: the beam model's grasp (corot.grasp, default) or the paper's way at the "
                        "contact nodes (node: about 15 times faster, within about 1 %% of it on the Table I finger)")
    p.add_argument("--allow-snap", action="store_true", help="do not constrain the stroke to be snap-free")
    p.add_argument("--pop", type=Count("--pop", 4, 1000), default=None, help="population (default 40)")
    p.add_argument("--evaluations", type=Count("--evaluations", 4, 1000000), default=None,
                   help="design evaluations (default 2000)")
    p.add_argument("--report", type=Count("--report", 1, 100), default=None,
                   help="designs of the front reported and checked (default 12)")
    p.add_argument("--seed", type=int, default=1)
    run_options(p, with_design=False)
    p.set_defaults(func=run_optimise)


def _question(args):
    from geometry import parse_quantity
    from validation.optimise.problem import GraspTask, Question

    radius = None if args.object == "plate" else parse_quantity(args.radius, "m", "--radius")
    task = GraspTask(args.object, radius, parse_quantity(args.height, "m", "--height"),
                     parse_quantity(args.stroke, "m", "--stroke"))
    objectives = tuple(s.strip() for s in args.objectives.split(",") if s.strip())
    kw = {} if args.strain_limit is None else {"strain_limit": args.strain_limit}
    return Question(task, objectives, no_snap=not args.allow_snap, n_markers=args.markers,
                    sigma_m=parse_quantity(args.sigma, "m", "--sigma"), grip=args.grip, **kw)


@one_line_errors("optimise")
def run_optimise(args) -> int:
    """``finray optimise``: optimise, check, write ``--out``; print the front (exit 0)."""
    from corot.spec import DEFAULT
    from validation.cli.tables import out_folder, run_config
    from validation.optimise.outputs import run_and_report
    from validation.optimise.problem import DesignBox

    question = _question(args)
    box = DesignBox.of(None if args.vary is None else [s.strip() for s in args.vary.split(",") if s.strip()])
    args.design = None
    config = run_config(args)
    quick = QUICK if args.quick else {}
    pop = args.pop or quick.get("pop", 40)
    n_eval = args.evaluations or quick.get("evaluations", 2000)
    n_report = args.report or quick.get("report", 12)
    out = out_folder(args.out, "--out")
    spec = config.inherit(DEFAULT)
    s = run_and_report(question, box, spec, out, config.quick, pop, n_eval, args.seed, config.n_jobs,
                       config.scheduler, config.cache_dir, config.progress, n_report, grip_only=args.quick)
    for r in s["reported"]:
        vals = ", ".join(f"{o} {r[o]:.4g}" if r[o] is not None else f"{o} —" for o in question.objectives)
        err = "—" if r["check_max_error_pct"] is None else f"{r['check_max_error_pct']:.2f} %"
        print(f"{r['id']:<8} {vals}; reference check max error {err}" + ("  FLAGGED" if r["flagged"] else ""))
    per = s["s_per_evaluation"]
    print(f"\n{s['evaluations']} evaluations ({s['computed']} computed"
          + (f", {per * 1e3:.1f} ms each" if per else "") + f") in {s['wall_s']:.1f} s; front of {s['front_size']}; "
          f"flagged: {', '.join(s['flagged']) or 'none'}")
    print(f"written to {out}/report.md")
    return 0
