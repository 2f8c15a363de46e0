"""``finray grasp``: one reference grasp and the beam model's forces from its contact nodes' displacements
(``validation.studies.grasp``); ``finray grasp --out DIR`` the study."""

from __future__ import annotations

from geometry.outputs import dumps_strict

from validation.cli.gripper import add_gripper_options

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("grasp", help="a rigid object pressed into the reference finger; the beam model's forces "
                                     "from the contact nodes' displacements (the paper's way)")
    p.add_argument("--object", default=None, choices=("cylinder", "plate", "box", "ellipse"),
                   help="the object, default cylinder (ellipse: two fingers only)")
    p.add_argument("--radius", default=None, help="cylinder radius or box edge radius (default 15mm; two fingers: "
                                                "20mm, a box's edge 3mm; not with a plate)")
    p.add_argument("--height", default=None, help="contact height on the front face, e.g. 32mm (default: node 4)")
    p.add_argument("--node", default=None, help="contact height as a node number, e.g. 4 or 4.5")
    p.add_argument("--indent", action="append", default=None, help="indentation(s), e.g. 4mm (repeat for a path)")
    p.add_argument("--mu", default=None, help="Coulomb friction coefficient, 0..2 (default 0)")
    p.add_argument("--quick", action="store_true", help="the quick reference mesh")
    p.add_argument("--json", action="store_true", help="print the record as JSON")
    p.add_argument("--out", default=None, metavar="DIR", help="run the grasp study (its own cases, the quick "
                                                             "mesh) and write DIR/grasp.md")
    p.add_argument("--nodes", default="bracket", choices=("bracket", "nearest"),
                   help="the paper's way's nodes: those bracketing the patch (default) or the nearest (the old rule)")
    p.add_argument("--sense", action="store_true", help="with --out DIR: read the grip force from 24 markers on the "
                                                         "held-out grasps (issue #30), DIR/grasp_sense.md")
    p.add_argument("--frames", type=int, default=20, help="noisy frames per waypoint for --sense (default 20)")
    p.add_argument("--design", default=None, help="design JSON (default: the paper's finger)")
    add_gripper_options(p)
    p.set_defaults(func=_run)


#: The options of one grasp, which ``--out`` (the study, its own cases) does not take.
_CASE_OPTIONS = ("object", "radius", "height", "node", "indent", "mu", "json")


def _number(text: str, option: str) -> float:
    """``text`` as a finite plain number; ValueError naming ``option`` and the text as typed."""
    import math

    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{option} must be a number, got {text[:40]!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{option} must be a finite number, got {text[:40]!r}")
    return v


def _case(args, design):
    """The GraspCase of the options, each checked against the finger's own scale (the bounds of
    ``validation.studies.grasp.reference_grasp``, before any mesh), the option named as typed."""
    from geometry import parse_quantity
    from validation.studies.grasp import GraspCase

    shape = args.object or "cylinder"
    if args.height is not None and args.node is not None:
        raise ValueError("give --height or --node, not both")
    top = design.height
    lo, hi = 0.5 * design.crossbeam_spacing, float(design.height - design.R_node)  # the straight front face
    if args.node is not None:
        node, step = _number(args.node, "--node"), design.crossbeam_spacing
        if not lo <= node * step <= hi:
            raise ValueError(f"--node {args.node} must lie in {lo / step:g}..{hi / step:.4g} (node numbers along "
                             f"the straight front face, {lo * 1e3:g}..{hi * 1e3:.4g} mm)")
        height = node * step
    elif args.height is not None:
        height = parse_quantity(args.height, "m", "--height")
        if not lo <= height <= hi:
            raise ValueError(f"--height {args.height} must lie in {lo * 1e3:g}..{hi * 1e3:.4g} mm (the straight "
                             f"front face)")
    else:
        height = 4 * design.crossbeam_spacing
    radius = None
    if shape == "plate":
        if args.radius is not None:
            raise ValueError(f"--radius {args.radius}: a plate has no radius (give --object cylinder or box)")
    else:
        text = args.radius or "15mm"
        radius = parse_quantity(text, "m", "--radius")
        lo, hi = design.h_front / 10, 10 * top
        if not lo <= radius <= hi:
            raise ValueError(f"--radius {text} must lie in {lo * 1e3:g}..{hi * 1e3:g} mm (a tenth of the front wall "
                             f"to ten times the finger's height)")
    indent = []
    for text in args.indent or ["4mm"]:
        v = parse_quantity(text, "m", "--indent")
        if not 0 < v < design.width / 2:
            raise ValueError(f"--indent {text} must lie in (0, {design.width / 2 * 1e3:g}) mm (half the finger's "
                             f"width)")
        indent.append(v)
    mu = 0.0 if args.mu is None else _number(args.mu, "--mu")
    if not 0 <= mu <= 2:
        raise ValueError(f"--mu {args.mu} must lie in 0..2 (a Coulomb friction coefficient)")
    return GraspCase(shape, radius, height, tuple(indent), mu, args.quick)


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
        given = [f"--{k}" for k in _CASE_OPTIONS if getattr(args, k) not in (None, False)]
        if given:
            raise ValueError(f"--out runs the grasp study on its own cases: it takes no {', '.join(given)}")
        path = run_study(args.out, design, quick=True, rule=args.nodes)
        print(f"wrote {path}")
        return 0
    from validation.run.cache import default_cache_dir

    rec = evaluate_case(design, _case(args, design), cache_dir=default_cache_dir(), rule=args.nodes)
    if args.json:
        print(dumps_strict(rec, indent=1))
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
