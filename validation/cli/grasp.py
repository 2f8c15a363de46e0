"""``finray grasp``: one reference grasp and the beam model's forces from its contact nodes' displacements
(``validation.studies.grasp``); ``finray grasp --out DIR`` the study."""

from __future__ import annotations

import json
import sys

from validation.cli.gripper import add_gripper_options

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("grasp", help="a rigid object pressed into the reference finger; the beam model's forces "
                                     "from the contact nodes' displacements (the paper's way)")
    p.add_argument("--object", default="cylinder", choices=("cylinder", "plate", "box", "ellipse"),
                   help="the object (ellipse: two fingers only)")
    p.add_argument("--radius", default=None, help="cylinder radius or box edge radius (default 15mm; two fingers: "
                                                "20mm, a box's edge 3mm)")
    p.add_argument("--height", default=None, help="contact height on the front face, e.g. 32mm (default: node 4)")
    p.add_argument("--node", type=float, default=None, help="contact height as a node number, e.g. 4 or 4.5")
    p.add_argument("--indent", action="append", default=None, help="indentation(s), e.g. 4mm (repeat for a path)")
    p.add_argument("--mu", type=float, default=0.0, help="Coulomb friction coefficient (default 0)")
    p.add_argument("--quick", action="store_true", help="the quick reference mesh")
    p.add_argument("--json", action="store_true", help="print the record as JSON")
    p.add_argument("--out", default=None, metavar="DIR", help="run the grasp study and write DIR/grasp.md")
    p.add_argument("--nodes", default="bracket", choices=("bracket", "nearest"),
                   help="the paper's way's nodes: those bracketing the patch (default) or the nearest (the old rule)")
    p.add_argument("--sense", action="store_true", help="with --out DIR: read the grip force from 24 markers on the "
                                                         "held-out grasps (issue #30), DIR/grasp_sense.md")
    p.add_argument("--frames", type=int, default=20, help="noisy frames per waypoint for --sense (default 20)")
    p.add_argument("--design", default=None, help="design JSON (default: the paper's finger)")
    add_gripper_options(p)
    p.set_defaults(func=_run)


def _case(args, design):
    from geometry import parse_quantity
    from validation.studies.grasp import GraspCase

    if args.height is not None and args.node is not None:
        raise ValueError("give --height or --node, not both")
    if args.node is not None:
        height = args.node * design.crossbeam_spacing
    else:
        height = parse_quantity(args.height, "m", "--height") if args.height else 4 * design.crossbeam_spacing
    radius = None if args.object == "plate" else parse_quantity(args.radius or "15mm", "m", "--radius")
    indent = [parse_quantity(v, "m", "--indent") for v in (args.indent or ["4mm"])]
    return GraspCase(args.object, radius, height, tuple(indent), args.mu, args.quick)


def _run(args) -> int:
    from geometry import FinRayDesign
    from validation.studies.grasp import evaluate_case, run_study

    if args.fingers == 2:
        from validation.cli.gripper import run_gripper

        return run_gripper(args)
    design = FinRayDesign.load(args.design) if args.design else FinRayDesign()
    if args.sense:
        if args.out is None:
            raise ValueError("--sense needs --out DIR (the folder of grasp_sense.md)")
        return _sense(args, design)
    if args.out is not None:
        path = run_study(args.out, design, quick=True, rule=args.nodes)
        print(f"wrote {path}")
        return 0
    from validation.run.cache import default_cache_dir

    rec = evaluate_case(design, _case(args, design), cache_dir=default_cache_dir(), rule=args.nodes)
    if args.json:
        from validation.studies.gripper import strict

        json.dump(strict(rec), sys.stdout, indent=1, allow_nan=False)  # an unreached waypoint: null, its reason beside
        print()
        return 0 if rec["converged"] else 1
    if not rec["converged"]:
        print(f"NOT CONVERGED: {rec['message']}")
        return 1
    print(f"{rec['label']}: {rec['message']}")
    for r in rec["rows"]:
        line = (f"indent {r['indent_m'] * 1e3:g} mm: reference F_n {r['F_ref_N'][0]:.4f} N, F_t {r['F_ref_N'][1]:.4f} N "
                f"at {r['action_ref_m'] * 1e3:.2f} mm")
        if "normal_err" in r:
            line += (f"; beam from nodes {r['nodes']}: normal error {100 * r['normal_err']:+.2f} %, tangential error "
                     f"{100 * r['tangential_err']:+.2f} % of F_n, height error {r['action_err_mm']:+.2f} mm")
        else:
            line += f"; {r.get('reason', '')}"
        print(line)
    return 0


def _sense(args, design) -> int:
    from corot.spec import DEFAULT
    from validation.run.cache import default_cache_dir
    from validation.studies.grasp_sense import run_sense_study

    if not 1 <= args.frames <= 1000:
        raise ValueError(f"--frames must be 1..1000 noisy frames per waypoint, got {args.frames}")
    path = run_sense_study(args.out, design, DEFAULT.build(design), n_frames=args.frames,
                           cache_dir=default_cache_dir())
    print(f"wrote {path}")
    return 0
