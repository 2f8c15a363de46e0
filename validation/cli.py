"""The ``finray`` command line.

    finray sense --node 5 --disp 10mm [--node 7 --disp 4mm] [--json] [--plot out.png]
    finray push  --node 5 --force 0.5N [--json]
    finray solve frame.json [--json]
    finray reference --node 5 --disp 10mm [--quick] [--json]
    finray convergence --node 5 [--quick]
    finray tables --out DIR [--quick]
    finray calibrate [--quick]
    finray idealisation --out DIR [--quick]

Values take plain SI numbers or a unit suffix (10mm, 0.5N). Bad input: one
line on stderr, exit code 2. Non-convergence: the message, exit code 1.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

import numpy as np

__all__ = ["main", "build_parser"]


class CliError(Exception):
    """A usage error reported as one line."""


def _model_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("beam model")
    g.add_argument("--design", metavar="FILE", help="design JSON (SI units); default: the paper's Table I finger")
    g.add_argument("--mesh", default=None,
                   help="sparse (30 nodes), dense (68 nodes) or elements per segment (default: the calibrated model's)")
    g.add_argument("--length-model", default=None, choices=["rigid", "joint", "paper", "none"],
                   help="effective-length model (default: the calibrated model)")
    g.add_argument("--mu", default=None, type=float, help="node-radius modification factor (default: calibrated)")
    g.add_argument("--no-shear", action="store_true", help="Euler-Bernoulli instead of Timoshenko elements")
    g.add_argument("--axial", default=None, choices=["linear", "neo-hookean"],
                   help="axial law: Hooke (linear) or the reference's neo-Hookean solid in uniaxial stress "
                        "(matters where a member stretches by more than a few percent; default: calibrated)")
    g.add_argument("--contact-point", default=None, choices=["centre", "face"],
                   help="where the object pushes: the front beam's centre line (the paper's) or its outer face, "
                        "on a rigid link of h_front/2 (default: the calibrated model's)")
    g.add_argument("--steps", type=int, default=10, help="load increments (default 10)")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block): ``finray sense: error: ...``, exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="finray", description="Fin-Ray finger deformation <-> contact force")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)

    s = sub.add_parser("sense", help="contact forces from contact-node displacements (displacement control)")
    s.add_argument("--node", type=int, action="append", required=True, help="contact node label 1..n (repeat)")
    s.add_argument("--disp", action="append", required=True, help="push of that node in +x, e.g. 10mm (repeat)")
    s.add_argument("--method", default="exact", choices=["exact", "paper"])
    s.add_argument("--contact", default="sliding", choices=["sliding", "sticking"])
    s.add_argument("--plot", metavar="FILE.png")
    s.add_argument("--json", action="store_true")
    _model_options(s)
    s.set_defaults(func=_run_sense)

    p = sub.add_parser("push", help="deformed shape from contact forces (force control)")
    p.add_argument("--node", type=int, action="append", required=True, help="contact node label 1..n (repeat)")
    p.add_argument("--force", action="append", required=True, help="x-force on that node, e.g. 0.5N (repeat)")
    p.add_argument("--plot", metavar="FILE.png")
    p.add_argument("--json", action="store_true")
    _model_options(p)
    p.set_defaults(func=_run_push)

    f = sub.add_parser("solve", help="solve a generic planar frame from a JSON file (see README)")
    f.add_argument("frame", metavar="FRAME.json")
    f.add_argument("--json", action="store_true")
    f.set_defaults(func=_run_solve)

    try:
        from reference_fem.cli import register
    except ImportError:  # pragma: no cover - the reference package is part of the distribution
        register = None
    if register is not None:
        register(sub)

    from . import cli_tables, idealisation

    cli_tables.register(sub)
    idealisation.register(sub)
    return parser


def _design(path):
    from geometry import FinRayDesign

    return FinRayDesign.load(path) if path else FinRayDesign()


def beam_model(args, design=None):
    """The co-rotational model selected by the CLI options (calibrated defaults)."""
    from corot import from_design

    from .calibration import default_beam_options

    design = design or _design(args.design)
    opts = default_beam_options()
    mesh = args.mesh or opts.get("mesh", "dense")
    if isinstance(mesh, str) and mesh.isdigit():
        mesh = int(mesh)
    length_model = args.length_model or opts["length_model"]
    if args.mu is not None:
        mu = args.mu
    elif args.length_model is None or args.length_model == opts["length_model"]:
        mu = opts["mu"]
    else:
        mu = None  # the design's own mu
    shear = opts["shear"] and not args.no_shear if args.length_model is None else not args.no_shear
    axial = args.axial or opts.get("axial", "linear")
    contact_point = args.contact_point or opts.get("contact_point", "centre")
    return from_design(design, mesh=mesh, length_model=length_model, mu=mu, shear=shear, axial=axial,
                       contact_point=contact_point)


def _pairs(args, values, unit, name):
    from geometry import parse_quantity

    if len(args.node) != len(values):
        raise CliError(f"give one {name} per --node ({len(args.node)} nodes, {len(values)} values)")
    return np.array([parse_quantity(v, unit, f"--{name}") for v in values])


def _run_sense(args) -> int:
    from corot import sense

    model = beam_model(args)
    disp = _pairs(args, args.disp, "m", "disp")
    res = sense(model, args.node, disp, contact=args.contact, method=args.method, n_inc=args.steps)
    if args.plot:
        from .figures import plot_finger

        plot_finger(model, res.solve.u, res.labels, res.forces_N, args.plot,
                    title=f"sense: {model.description}")
    if args.json:
        out = res.to_json()
        out["model"] = model.description
        print(json.dumps(out, indent=2))
    else:
        print(f"model: {model.description}; contact {res.contact}, method {res.method}")
        print(f"{'node':>4} {'prescribed [mm]':>16} {'achieved [mm]':>14} {'force [N]':>11}")
        for k, d, a, f in zip(res.labels, res.prescribed_m, res.achieved_m, res.forces_N):
            flag = "  (pulling)" if k in res.tensile_labels else ""
            print(f"{k:>4} {d * 1e3:>16.4f} {a * 1e3:>14.4f} {f:>11.5f}{flag}")
        print(f"{'converged' if res.converged else 'NOT CONVERGED'}: {res.message}")
    return 0 if res.converged else 1


def _run_push(args) -> int:
    from corot import push

    model = beam_model(args)
    forces = _pairs(args, args.force, "N", "force")
    res = push(model, args.node, forces, n_inc=args.steps)
    if args.plot:
        from .figures import plot_finger

        plot_finger(model, res.solve.u, res.labels, res.forces_N, args.plot, title=f"push: {model.description}")
    if args.json:
        out = res.to_json()
        out["model"] = model.description
        print(json.dumps(out, indent=2))
    else:
        print(f"model: {model.description}")
        print(f"{'node':>4} {'force [N]':>10} {'ux [mm]':>10} {'uy [mm]':>10}")
        for k, f, (ux, uy) in zip(res.labels, res.forces_N, res.displacements_m):
            print(f"{k:>4} {f:>10.5f} {ux * 1e3:>10.4f} {uy * 1e3:>10.4f}")
        tx, ty = res.tip_displacement_m
        print(f" tip {'':>10} {tx * 1e3:>10.4f} {ty * 1e3:>10.4f}")
        print(f"{'converged' if res.converged else 'NOT CONVERGED'}: {res.message}")
    return 0 if res.converged else 1


def _run_solve(args) -> int:
    from corot import load_frame, solve_frame

    spec = load_frame(args.frame)
    res = solve_frame(spec)
    disp = res.u.reshape(-1, 3)
    reac = res.F_ext.reshape(-1, 3).copy()
    if args.json:
        print(json.dumps({
            "converged": bool(res.converged),
            "message": res.message,
            "displacements": disp.tolist(),
            "reactions": reac.tolist(),
            "increments": int(res.n_inc),
        }, indent=2))
    else:
        print(f"{'node':>4} {'ux [m]':>12} {'uy [m]':>12} {'θz [rad]':>12} {'Fx [N]':>12} {'Fy [N]':>12} {'Mz [N·m]':>12}")
        for i, (d, r) in enumerate(zip(disp, reac)):
            print(f"{i:>4} " + " ".join(f"{v:>12.5g}" for v in (*d, *r)))
        print(f"{'converged' if res.converged else 'NOT CONVERGED'}: {res.message}")
    return 0 if res.converged else 1


def main(argv=None) -> int:
    """Entry point; returns the exit code (0 ok, 1 not converged, 2 bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a one-line usage error (2), already printed
        return int(exc.code or 0)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(name)s: %(message)s")
    from corot import ModelError
    from geometry import DesignError

    try:
        return int(args.func(args))
    except (CliError, DesignError, ModelError, ValueError, FileNotFoundError, KeyError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"finray {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
