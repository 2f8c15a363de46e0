"""Command-line hook: ``finray reference`` and ``finray convergence``.

The main CLI calls ``register(subparsers)``; ``run_reference`` and
``run_convergence`` return the exit code (0 converged, 1 not converged).
Bad input raises ValueError / geometry.DesignError with a one-line message;
Ctrl-C prints one line and returns 130. JSON output is always valid JSON
(NaN as null).
"""

from __future__ import annotations

import argparse
import functools
import logging
import sys

import numpy as np

from geometry.depth import DEFAULT_PLANE, PLANES
from geometry.inputs import Count
from geometry.outputs import OutputFailed, is_output_failure
from geometry.outputs import check_output_file as check_output
from geometry.units import (  # re-exported: one parser for every command
    dumps_json,
    parse_quantity,
)

__all__ = ["register", "run_reference", "run_convergence", "parse_quantity", "one_line_errors",
           "check_output_file"]

log = logging.getLogger(__name__)

#: Exit code of a command stopped by Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130


def one_line_errors(command: str):
    """Decorate a subcommand: an OSError becomes a ValueError naming the file (exit 2 in ``main``). Ctrl-C
    and SIGTERM pass on to the CLI's error boundary (``validation.cli.guard.guarded``: one line with what
    was saved, if the exception says, exit 130 or 143)."""

    def wrap(func):
        @functools.wraps(func)
        def run(args) -> int:
            try:
                return func(args)
            except OSError as exc:
                if is_output_failure(exc):  # a full disk: an output failure (exit 1), not bad input
                    raise OutputFailed(f"{exc.filename or 'an output'}: {exc.strerror or exc}") from None
                where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
                raise ValueError(f"{where}{exc.strerror or exc}") from None

        return run

    return wrap


def check_output_file(path, option: str, endings=None) -> None:
    """ValueError naming ``option`` if ``path`` cannot be written as a file (``geometry.outputs``: a folder,
    no parent folder, a FIFO or a device; only ``stat``, nothing created)."""
    check_output(path, option, endings)


def _plane(args) -> str:
    """The idealisation of ``--plane`` / ``--plane-strain`` (ValueError when they disagree)."""
    if args.plane_strain and args.plane not in (None, "strain"):
        raise ValueError(f"--plane-strain and --plane {args.plane} disagree: give one")
    return "strain" if args.plane_strain else (args.plane or DEFAULT_PLANE)


def _add_common(p: argparse.ArgumentParser) -> None:
    size = p.add_mutually_exclusive_group()
    size.add_argument("--mesh-size", help="element size, e.g. 0.25mm (default: wall thickness / 4)")
    size.add_argument("--quick", action="store_true", help="coarser mesh (wall thickness / 2)")
    p.add_argument("--plane", choices=PLANES, default=None,
                   help="the 2D idealisation of the finger's depth: depth (default, geometry/depth.py), stress, strain")
    p.add_argument("--plane-strain", action="store_true", help="the same as --plane strain")
    p.add_argument("--material", choices=["neo-hookean", "svk"], default="neo-hookean")
    p.add_argument("--contact", choices=["pad", "point"], default="pad")
    p.add_argument("--design", help="design JSON file (FinRayDesign fields, SI units)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


class _Load(argparse.Action):
    """Collect --force/--disp in order, each paired with the preceding --node."""

    def __call__(self, parser, ns, values, option_string=None):
        loads = getattr(ns, "loads", None) or []
        loads.append((self.dest, values))
        ns.loads = loads


def register(subparsers) -> None:
    """Add the ``reference`` and ``convergence`` subcommands to an argparse subparsers object."""
    p = subparsers.add_parser(
        "reference",
        help="solve the continuum reference finger under pad loads",
        description="Continuum reference (gmsh + scikit-fem): push pads by force or displacement. "
        "Example: finray reference --node 5 --disp 10mm --node 6 --disp 4mm --json",
    )
    p.add_argument("--node", type=int, action="append", required=True, help="contact node label 1..n (repeatable)")
    p.add_argument("--force", dest="force", action=_Load, help="pad force, e.g. 0.5N")
    p.add_argument("--disp", dest="disp", action=_Load, help="pad displacement, e.g. 10mm")
    p.add_argument("--vtu", help="write the deformed mesh (displacement, von Mises) to this VTU file")
    p.add_argument("--plot", help="draw the deformed finger to this image file")
    p.add_argument("--3d", dest="solid3d", action="store_true",
                   help="the 3D solid: the finger extruded over its half depth (pads, neo-Hookean only)")
    p.add_argument("--layers", type=Count("--layers", 1, 16), default=None,
                   help="with --3d: element layers over the half depth, 1..16 (default 2)")
    _add_common(p)
    p.set_defaults(func=run_reference, loads=None)

    c = subparsers.add_parser(
        "convergence",
        help="mesh convergence of the pad force (Richardson extrapolation)",
        description="Pad force at a prescribed displacement on a sequence of meshes.",
    )
    c.add_argument("--node", type=int, default=5)
    c.add_argument("--disp", default="10mm")
    c.add_argument("--sizes", help="comma-separated element sizes, e.g. 0.5mm,0.33mm,0.25mm (default h/2..h/8)")
    c.add_argument("--plane", choices=PLANES, default=None, help="depth (default), stress or strain")
    c.add_argument("--plane-strain", action="store_true", help="the same as --plane strain")
    c.add_argument("--material", choices=["neo-hookean", "svk"], default="neo-hookean")
    c.add_argument("--contact", choices=["pad", "point"], default="pad")
    c.add_argument("--design", help="design JSON file")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=run_convergence)


def _design(args):
    from geometry import FinRayDesign

    return FinRayDesign.load(args.design) if getattr(args, "design", None) else FinRayDesign()


@one_line_errors("reference")
def run_reference(args) -> int:
    """Run ``finray reference``; print a table or JSON; 0 if converged within the material law's validity
    (``reference_fem.validity``) else 1."""
    from . import build_mesh, plot_deformed, solve_reference, write_vtu

    check_output_file(args.vtu, "--vtu")
    check_output_file(args.plot, "--plot")
    if args.layers is not None and not getattr(args, "solid3d", False):
        raise ValueError(f"--layers {args.layers} sets the 3D solid's layers: give --3d too (the 2D reference has "
                         f"none)")
    design = _design(args)
    nodes = [design.check_label(k) for k in args.node]
    loads = args.loads or []
    if len(loads) != len(nodes):
        raise ValueError(f"give one --force or --disp per --node: {len(nodes)} node(s), {len(loads)} load(s)")
    kinds = {k for k, _ in loads}
    if len(kinds) != 1:
        raise ValueError("load all nodes the same way: all --force or all --disp")
    kind = kinds.pop()
    unit = "N" if kind == "force" else "m"
    values = np.array([parse_quantity(v, unit, f"--{kind}") for _, v in loads])
    _check_loads(design, kind, unit, [v for _, v in loads], values)
    mesh_size = parse_quantity(args.mesh_size, "m", "--mesh-size") if args.mesh_size else None
    if mesh_size is not None and mesh_size <= 0:
        raise ValueError(f"--mesh-size must be a positive length (m), got {args.mesh_size}")
    mesh = build_mesh(design, mesh_size=mesh_size, quick=args.quick, contact=args.contact)
    if getattr(args, "solid3d", False):
        res = _solve_3d(args, mesh, nodes, kind, values)
    else:
        res = solve_reference(
            mesh,
            nodes,
            **{kind: values},
            material=args.material,
            plane=_plane(args),
        )
    if args.vtu:
        write_vtu(res, args.vtu)
    if args.plot:
        plot_deformed(res, args.plot)
    if args.json:
        print(dumps_json(res.to_json(), indent=2))
    else:
        print(
            f"continuum reference: {res.material}, {res.plane_label}, {res.contact} contact, "
            f"{res.n_dof} DOFs, {res.n_elem} elements"
        )
        if res.n_reached == 0:
            print(f"no waypoint reached at nodes {list(res.nodes)}")
        else:
            print(f"{'node':>5} {'disp [mm]':>11} {'force [N]':>11} {'tilt [rad]':>11}")
            last = res.n_reached - 1
            for j, k in enumerate(res.nodes):
                print(
                    f"{k:5d} {res.displacements_m[last, j] * 1e3:11.4f} {res.forces_N[last, j]:11.5f} "
                    f"{res.tilts_rad[last, j]:11.4f}"
                )
        for c in res.critical_points:
            print(f"passed a {c.describe()}")
        for sn in res.snaps:
            print(sn.describe())
        if res.stable is not None:
            print(f"final state {'stable' if res.stable else 'not stable'} (free tangent "
                  f"{'positive definite' if res.stable else 'indefinite'})")
        print(res.message)
        if res.strain_message():
            print(res.strain_message())
    if res.converged and not res.within_validity:
        print(f"finray: no valid solution: {res.strain_message()}", file=sys.stderr)
        return 1
    return 0 if res.converged else 1


def _check_loads(design, kind: str, unit: str, typed, values) -> None:
    """ValueError naming ``--disp``/``--force`` and the value as typed beyond the solver's limit
    (``reference_fem.solver.load_limits``), before the mesh is built."""
    from .solver import MAX_FORCE_EBH

    if unit == "m":
        limit, why = float(design.width), "the finger's width (the pad would cross the back beam)"
    else:
        limit = MAX_FORCE_EBH * design.E * design.b * min(design.h_front, design.h_back, design.h_cross)
        why = "E·b·h of the thinnest wall (a force that would double the wall's length)"
    for text, v in zip(typed, values):
        if abs(v) > limit:
            raise ValueError(f"--{kind} {str(text)[:40]} is beyond {limit:g} {unit}, {why}")


def _solve_3d(args, mesh, nodes, kind, values):
    """``finray reference --3d``: the extruded solid (reference_fem.solid3d) on the same in-plane mesh."""
    from .solid3d import extrude, solve_solid3d

    if args.plane_strain or args.plane is not None or args.material != "neo-hookean" or args.contact != "pad":
        raise ValueError("--3d takes neither --plane nor --plane-strain nor --material svk nor --contact point")
    return solve_solid3d(extrude(mesh, n_layer=2 if args.layers is None else args.layers), nodes, **{kind: values})


@one_line_errors("convergence")
def run_convergence(args) -> int:
    """Run ``finray convergence``; print the table or JSON; 0 if every size converged."""
    from . import mesh_convergence

    design = _design(args)
    design.check_label(args.node)
    sizes = None if args.sizes is None else [parse_quantity(s, "m", "--sizes") for s in args.sizes.split(",")]
    if sizes is not None and min(sizes) <= 0:
        raise ValueError(f"--sizes must be positive lengths (m), got {args.sizes}")
    study = mesh_convergence(
        design,
        node=args.node,
        disp=parse_quantity(args.disp, "m", "--disp"),
        sizes=sizes,
        material=args.material,
        plane=_plane(args),
        contact=args.contact,
    )
    if args.json:
        print(dumps_json(study.to_json(), indent=2))
    else:
        print(study.table())
    return 0 if np.all(np.isfinite(study.forces_N)) else 1
