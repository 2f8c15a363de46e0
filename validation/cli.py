"""The ``finray`` command line.

    finray sense --node 5 --disp 10mm [--node 7 --disp 4mm] [--json] [--plot out.png]
    finray sense --node 5 --node 7 --stream   (one JSON list of displacements [m] per stdin line)
    finray push  --node 5 --force 0.5N [--json]
    finray solve frame.json [--json]
    finray estimate --markers FILE [--json]   (contacts from marker displacements)
    finray estimate --markers FILE --stream   (one JSON frame of marker observations per stdin line)
    finray estimate --place N --layout FILE.csv  (N markers on the side face placed by the estimator's covariance)
    finray estimate-validate --out DIR [--quick]
    finray snap --out DIR [--quick]           (the tip cases past their snap, both models)
    finray reference --node 5 --disp 10mm [--quick] [--json]
    finray convergence --node 5 [--quick]
    finray tables --out DIR [--quick]
    finray designs --out DIR [--quick] [--designs FILE] [--jobs N] [--scheduler ADDRESS]
    finray calibrate [--quick]
    finray idealisation --out DIR [--quick]

Values take plain SI numbers or a unit suffix (10mm, 0.5N). Bad input: one
line on stderr, exit code 2. Non-convergence: the message, exit code 1.

Imports are lazy per subcommand: ``sense``, ``push`` and ``solve`` load
neither the continuum reference nor the validation pipeline (nor scipy's
optimisers), and a one-shot ``sense``/``push`` runs the numpy backend,
since loading numba's compiled cache costs more (about 0.35 s) than the
solve it speeds up; ``--stream`` runs the compiled backend when numba is
installed. ``--backend`` (or ``FINRAY_BACKEND``) overrides either choice.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

from .cli_guard import check_paths, guarded  # the stdlib only: Ctrl-C while numpy loads is caught too

__all__ = ["main", "build_parser"]


class CliError(Exception):
    """A usage error reported as one line."""


#: The most load increments ``--steps`` (and a frame file's ``steps``) may ask for.
MAX_STEPS = 10_000
#: The most elements per segment ``--mesh`` may ask for.
MAX_MESH = 100


def _model_options(p: argparse.ArgumentParser) -> None:
    from geometry.inputs import Count

    g = p.add_argument_group("beam model")
    g.add_argument("--design", metavar="FILE", help="design JSON (SI units); default: the paper's Table I finger")
    g.add_argument("--model", metavar="FILE.json", help="a beam model file (finray calibrate --design ... --write "
                                                        "writes one); the options below change it")
    g.add_argument("--mesh", default=None,
                   help=f"sparse (30 nodes), dense (68 nodes) or elements per segment, 1..{MAX_MESH} (default: the "
                        "calibrated model's)")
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
    g.add_argument("--steps", type=Count("--steps", 1, MAX_STEPS), default=None,
                   help=f"load increments, 1..{MAX_STEPS} (default: 2 for sense, 10 for push; cut back where the "
                        "path needs it)")
    g.add_argument("--backend", default=None, choices=["auto", "numpy", "numba"],
                   help="solver backend (default: numpy for one call, the compiled one for --stream)")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block): ``finray sense: error: ...``, exit code 2.

    A negative quantity with a unit (``--disp -2mm``) is a value, not an option: no option of
    ``finray`` starts with a digit.
    """

    def __init__(self, *args, **kwargs):
        import re

        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?[A-Za-zµ]*$")

    def error(self, message):
        import re

        message = re.sub(r"'([^']{60})[^']{20,}'", r"'\1…'", message.splitlines()[0])  # a long value: its start
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(light: bool = False) -> argparse.ArgumentParser:
    """The ``finray`` parser; ``light``: only the beam-model subcommands (no reference or validation imports)."""
    parser = _Parser(prog="finray", description="Fin-Ray finger deformation <-> contact force")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)

    s = sub.add_parser("sense", help="contact forces from contact-node displacements (displacement control)")
    s.add_argument("--node", type=int, action="append", required=True, help="contact node label 1..n (repeat)")
    s.add_argument("--disp", action="append", help="push of that node in +x, e.g. 10mm (repeat; not with --stream)")
    s.add_argument("--stream", action="store_true",
                   help="read one JSON list of displacements [m] (one per --node) per stdin line, write one JSON "
                        "line of forces and flags per sample, each warm-started from the previous equilibrium")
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

    from geometry.inputs import Count

    e = sub.add_parser("estimate", help="contact forces and heights on the front face from marker observations")
    e.add_argument("--markers", metavar="FILE",
                   help="marker file (CSV or JSON, mm): the material points, their observed positions or "
                        "displacements and standard deviations (docs/markers.md)")
    e.add_argument("--place", type=Count("--place", 2, 60), default=None, metavar="N",
                   help="instead of estimating: choose N markers (2..60) on the centre lines of all members by the "
                        "estimator's covariance (A-optimal at one and two contacts) and write them to --layout")
    e.add_argument("--layout", metavar="FILE.csv", help="with --place: the marker file to write (CSV, zero "
                   "displacements)")
    e.add_argument("--sigma", default="0.05mm", help="with --place: the markers' standard deviation (default 0.05mm)")
    e.add_argument("--stream", action="store_true",
                   help="read one JSON object per stdin line, {\"disp_mm\": [[ux, uy], ...]} or {\"pos_mm\": "
                        "[[x, y], ...]} for the file's markers (optionally \"sigma_mm\"), write one JSON line per "
                        "frame, each warm-started from the frame before")
    e.add_argument("--max-contacts", type=int, default=3, choices=[0, 1, 2, 3])
    e.add_argument("--friction", action="store_true", help="also estimate a tangential force per contact")
    e.add_argument("--json", action="store_true")
    _model_options(e)
    e.set_defaults(func=_run_estimate)

    if light:
        return parser
    try:
        from reference_fem.cli import register
    except ImportError:  # pragma: no cover - the reference package is part of the distribution
        register = None
    if register is not None:
        register(sub)

    from . import cli_designs, cli_tables, idealisation

    cli_tables.register(sub)
    cli_designs.register(sub, cli_tables._run_options)
    idealisation.register(sub)
    from . import estimate_study, snap_study

    estimate_study.register(sub)
    snap_study.register(sub)
    return parser


LIGHT_COMMANDS = ("sense", "push", "solve", "estimate")


def _design(path):
    from geometry import FinRayDesign

    return FinRayDesign.load(path) if path else FinRayDesign()


def beam_spec(args):
    """The :class:`corot.spec.BeamSpec` selected by the CLI options: the packaged default (or ``--model``),
    changed by the flags."""
    from corot.spec import DEFAULT, load_spec

    base = load_spec(args.model) if getattr(args, "model", None) else DEFAULT
    changes = {}
    if args.mesh is not None:
        changes["mesh"] = _mesh_option(args.mesh)
    if args.length_model is not None and args.length_model != base.length_model:
        changes["length_model"] = args.length_model
        changes["mu"] = None  # another length model: the design's own mu, unless --mu
    if args.mu is not None:
        changes["mu"] = args.mu
        changes["joints"] = "radius"  # a node-radius factor is the radius rule's constant
    if args.no_shear:
        changes["shear"] = False
    if args.axial is not None:
        changes["axial"] = args.axial
    if args.contact_point is not None:
        changes["contact_point"] = args.contact_point
    changes = {k: v for k, v in changes.items() if getattr(base, k) != v or k == "mu"}
    if changes.keys() == {"mu"} and changes["mu"] == base.mu:
        changes = {}
    return base.replace(**changes) if changes else base


def _mesh_option(text: str):
    """``--mesh``: "sparse", "dense" or a number of elements per segment in 1..MAX_MESH."""
    t = text.strip()
    if t.isdigit() or t.lstrip("+-").isdigit():
        if len(t) > 6 or not 1 <= int(t) <= MAX_MESH:
            raise CliError(f"--mesh must be sparse, dense or 1..{MAX_MESH} elements per segment (the limit), "
                           f"got {t[:40]}")
        return int(t)
    return t


def beam_model(args, design=None):
    """The co-rotational model selected by the CLI options (the packaged calibrated default)."""
    return beam_spec(args).build(design or _design(args.design))


def _backend(args, stream: bool = False) -> str:
    import os

    if args.backend is not None:
        return args.backend
    if os.environ.get("FINRAY_BACKEND", "").strip():
        return "auto"  # corot reads it
    return "auto" if stream else "numpy"


def _model_json(model) -> dict:
    return {"model": model.description, "model_spec": None if model.spec is None else model.spec.to_dict()}


#: the largest contact force the CLI accepts, as a multiple of E·b·h (h the thinnest wall): the force
#: that would stretch that wall to twice its length in Hooke's law (the reference's limit as well)
MAX_FORCE_EBH = 1.0


def _pairs(args, values, unit, name):
    import numpy as np

    from geometry import parse_quantity

    if len(args.node) != len(values):
        raise CliError(f"give one {name} per --node ({len(args.node)} nodes, {len(values)} values)")
    out = np.array([parse_quantity(v, unit, f"--{name}") for v in values])
    return check_load(out, unit, f"--{name}", _design(args.design))


def check_load(out, unit: str, name: str, design):
    """``out`` (pushes [m] or forces [N]) as an array if each lies within what the finger can take: the one
    rule of ``--disp``/``--force`` and of every ``--stream`` sample; CliError naming ``name`` otherwise."""
    import numpy as np

    out = np.asarray(out, dtype=float)
    if not np.all(np.isfinite(out)):
        raise CliError(f"{name} must be finite numbers ({unit})")
    if unit == "m":
        limit, what = float(design.width), "the finger's width (a contact point pushed further crosses the back beam)"
    else:
        limit = MAX_FORCE_EBH * design.E * design.b * min(design.h_front, design.h_back, design.h_cross)
        what = "E·b·h of the thinnest wall (it would stretch that wall to twice its length)"
    big = np.abs(out) > limit
    if big.any():
        v = out[np.argmax(big)]
        raise CliError(f"{name} {v:g} {unit} is beyond {limit:g} {unit}, {what}")
    return out


def _run_sense(args) -> int:
    from corot import sense

    if args.stream:
        return _run_stream(args)
    if not args.disp:
        raise CliError("give one --disp per --node (or --stream)")
    model = beam_model(args)
    disp = _pairs(args, args.disp, "m", "disp")
    kw = {} if args.steps is None else {"n_inc": args.steps}
    res = sense(model, args.node, disp, contact=args.contact, method=args.method, backend=_backend(args), **kw)
    if args.plot:
        from .figures import plot_finger

        plot_finger(model, res.solve.u, res.labels, res.forces_N, args.plot,
                    title=f"sense: {model.description}")
    if args.json:
        out = res.to_json()
        out.update(_model_json(model))
        print(json.dumps(out, indent=2))
    elif not res.converged:  # no value to print: one line, where and why
        print(f"finray sense: no solution: {res.message}", file=sys.stderr)
    else:
        print(f"model: {model.description}; contact {res.contact}, method {res.method}")
        print(f"{'node':>4} {'prescribed [mm]':>16} {'achieved [mm]':>14} {'force [N]':>11}")
        for k, d, a, f in zip(res.labels, res.prescribed_m, res.achieved_m, res.forces_N):
            flag = "  (pulling)" if k in res.tensile_labels else ""
            print(f"{k:>4} {d * 1e3:>16.4f} {a * 1e3:>14.4f} {f:>11.5f}{flag}")
        for cp in res.critical_points:
            print(f"critical point passed: {cp.describe()}")
        if res.post_snap:
            print(f"POST-SNAP BRANCH: the finger {res.snap.describe()}")
        print(f"state {'stable' if res.stable else 'NOT STABLE'} with the contact displacements held")
        print("converged by arc length through the critical points above" if res.critical_points
              else f"converged: {res.message}")
    return _exit_code(res.converged, res.strain)


def _exit_code(converged: bool, strain) -> int:
    """0 for a converged state within the beam model's validity; 1 (with one line on stderr) otherwise."""
    if not converged:
        return 1
    if not strain.ok:
        print(f"finray: no valid solution: {strain.message}", file=sys.stderr)
        return 1
    return 0


def _run_push(args) -> int:
    from corot import push

    model = beam_model(args)
    forces = _pairs(args, args.force, "N", "force")
    kw = {} if args.steps is None else {"n_inc": args.steps}
    res = push(model, args.node, forces, backend=_backend(args), **kw)
    if args.plot:
        from .figures import plot_finger

        plot_finger(model, res.solve.u, res.labels, res.forces_N, args.plot, title=f"push: {model.description}")
    if args.json:
        out = res.to_json()
        out.update(_model_json(model))
        print(json.dumps(out, indent=2))
    else:
        print(f"model: {model.description}")
        print(f"{'node':>4} {'force [N]':>10} {'ux [mm]':>10} {'uy [mm]':>10}")
        for k, f, (ux, uy) in zip(res.labels, res.forces_N, res.displacements_m):
            print(f"{k:>4} {f:>10.5f} {ux * 1e3:>10.4f} {uy * 1e3:>10.4f}")
        tx, ty = res.tip_displacement_m
        print(f" tip {'':>10} {tx * 1e3:>10.4f} {ty * 1e3:>10.4f}")
        print(f"{'converged' if res.converged else 'NOT CONVERGED'}: {res.message}")
    return _exit_code(res.converged, res.strain)


def _stream_sample(line: str, n: int, design=None) -> list:
    """The displacements [m] of one stream line: a JSON list of n numbers, or an object with ``disp_m``;
    each checked as ``--disp`` is (:func:`check_load`)."""
    from geometry.inputs import InputError, loads_json

    try:
        d = loads_json(line, "the line")
    except InputError as exc:
        raise CliError(f"{exc}: give a list of {n} displacements in m") from None
    if isinstance(d, dict):
        d = d.get("disp_m")
    if not (isinstance(d, list) and len(d) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                         for x in d)):
        raise CliError(f"a sample must be a JSON list of {n} displacements in m (one per --node), got {line[:60]!r}")
    if design is not None:
        check_load(d, "m", "the sample's displacement", design)
    return d


def _run_stream(args) -> int:
    """``sense --stream``: one JSON line of forces and flags per stdin line; exit 2 if a line was bad, 1 if a
    sample did not converge or lies beyond the model's validity (its ``strain``)."""
    from corot import ModelError, Sensor

    if args.disp:
        raise CliError("--stream reads the displacements from stdin: leave out --disp")
    design = _design(args.design)
    model = beam_model(args, design)
    kw = {} if args.steps is None else {"n_inc": args.steps}
    sensor = Sensor(model, args.node, contact=args.contact, backend=_backend(args, stream=True), **kw)
    code = 0
    for k, line in enumerate(sys.stdin, start=1):
        if not line.strip():
            continue
        try:
            reading = sensor.update(_stream_sample(line, len(sensor.labels), design))
            out = reading.to_json()
            code = max(code, 0 if reading.valid else 1)  # not converged, or beyond the model's validity
        except (CliError, ModelError) as exc:
            out = {"sample": k, "error": str(exc), "converged": False}
            code = 2
        out["sample"] = k
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()
    return code


def _run_estimate(args) -> int:
    """``estimate``: one frame from the marker file, or ``--stream`` frames from stdin (exit 1 if one failed);
    ``--place N``: a marker layout."""
    from corot.estimate import MarkerEstimator
    from corot.markers import read_markers

    if args.place is not None:
        return _run_place(args)
    if args.markers is None:
        raise CliError("give --markers FILE (a marker file to estimate from) or --place N --layout FILE.csv")
    if args.layout is not None:
        raise CliError("--layout goes with --place N (a marker layout to write)")
    design = _design(args.design)
    markers = read_markers(args.markers, design)
    model = beam_model(args, design)
    est = MarkerEstimator(model, markers, design, max_contacts=args.max_contacts, friction=args.friction,
                          backend=_backend(args, stream=args.stream))
    if args.stream:
        return _run_estimate_stream(est, markers, design)
    res = est.update(markers.disp_m, markers.sigma_m)
    if args.json:
        out = res.to_json()
        out.update(_model_json(model))
        out["markers"] = markers.n
        print(json.dumps(out, indent=2))
    elif res.ok:
        print(f"model: {model.description}; {markers.n} markers ({markers.name})")
        print(f"{'contact':>7} {'force [N]':>10} {'± 1σ':>8} {'height [mm]':>12} {'± 1σ':>8}"
              + (f" {'tangential [N]':>15} {'± 1σ':>8}" if args.friction else ""))
        for i in range(res.n_contacts):
            line = (f"{i + 1:>7} {res.forces_N[i]:>10.5f} {res.force_sigma_N[i]:>8.5f} {res.heights_m[i] * 1e3:>12.3f}"
                    f" {res.height_sigma_m[i] * 1e3:>8.3f}")
            if args.friction:
                line += f" {res.tangential_N[i]:>15.5f} {res.tangential_sigma_N[i]:>8.5f}"
            print(line)
        print(res.message)
    else:
        print(f"{res.status.upper()}: {res.message}")
    return 0 if res.ok else 1


def _run_place(args) -> int:
    """``estimate --place N --layout FILE.csv``: the layout of :func:`corot.placement.place_markers`."""
    import numpy as np

    from corot.markers import SIGMA_MM_RANGE, write_markers
    from corot.placement import place_markers
    from geometry import parse_quantity

    if args.markers is not None or args.stream:
        raise CliError("--place N writes a marker layout: it takes no --markers or --stream")
    if args.layout is None:
        raise CliError("--place N needs --layout FILE.csv (the marker file to write)")
    sigma = parse_quantity(args.sigma, "m", "--sigma")
    lo, hi = SIGMA_MM_RANGE
    if not lo <= sigma * 1e3 <= hi:
        raise CliError(f"--sigma (a standard deviation) must lie in {lo:g}..{hi:g} mm, got {args.sigma}")
    design = _design(args.design)
    model = beam_model(args, design)
    pl = place_markers(model, design, args.place, sigma=sigma, friction=args.friction)
    write_markers(pl.markers, args.layout)
    per = ", ".join(f"{m} {k}" for m, k in pl.members().items())
    print(f"wrote {args.layout}: {args.place} markers ({per}); criterion {pl.criterion:.4g} (mean squared standard "
          f"deviation in units of the targets); at sigma = {sigma * 1e3:g} mm the largest force deviation over "
          f"{len(pl.loads)} representative loads is {100 * float(np.nanmax(pl.force_sigma)):.2f} % (Cramér-Rao)")
    return 0


def _frame(line: str, markers, design):
    """(disp (n, 2) [m], sigma (n, 2) [m] or None) of one stream line (see ``finray estimate --help``)."""
    import numpy as np

    from corot.markers import check_mm
    from geometry.inputs import InputError, loads_json

    n = markers.n
    try:
        d = loads_json(line, "the line")
    except InputError as exc:
        raise CliError(str(exc)) from None
    if not isinstance(d, dict) or (("disp_mm" in d) == ("pos_mm" in d)):
        raise CliError("a frame must be a JSON object with disp_mm or pos_mm: [[ux, uy], ...] in mm, one pair per "
                       "marker")
    key = "disp_mm" if "disp_mm" in d else "pos_mm"
    v = d[key]
    if not (isinstance(v, list) and len(v) == n and all(isinstance(p, list) and len(p) == 2 for p in v)):
        raise CliError(f"{key} must be a list of {n} [x, y] pairs of numbers (mm), one per marker of {markers.name}")
    v = np.array([[check_mm(x, key, f"marker {i + 1}") for x in p] for i, p in enumerate(v)], dtype=float) * 1e-3
    if v.shape != (n, 2) or not np.all(np.isfinite(v)):
        raise CliError(f"{key} must be {n} finite [x, y] pairs (mm), one per marker of {markers.name}, got shape "
                       f"{v.shape}")
    if key == "pos_mm":
        v = v - markers.material_points(design)
    sigma = None
    if "sigma_mm" in d:
        s = d["sigma_mm"]
        flat = s if isinstance(s, list) else [s]
        flat = [y for x in flat for y in (x if isinstance(x, list) else [x])]
        vals = [check_mm(x, "sigma_mm", "the frame") for x in flat]
        try:
            sigma = np.broadcast_to(np.reshape(np.array(vals, dtype=float), np.shape(s)) * 1e-3, (n, 2)).copy()
        except ValueError:
            raise CliError(f"sigma_mm must be a number, or one or two per marker (mm), for {n} markers") from None
    return v, sigma


def _run_estimate_stream(est, markers, design) -> int:
    from corot import ModelError

    code = 0
    for k, line in enumerate(sys.stdin, start=1):
        if not line.strip():
            continue
        try:
            disp, sigma = _frame(line, markers, design)
            out = est.update(disp, sigma).to_json()
            code = max(code, 0 if out["status"] == "ok" else 1)
        except (CliError, ModelError) as exc:
            out = {"frame": k, "status": "bad input", "error": str(exc)}
            code = 2
        out["frame"] = k
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()
    return code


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
            "strain": res.strain.to_json(),
        }, indent=2))
    else:
        print(f"{'node':>4} {'ux [m]':>12} {'uy [m]':>12} {'θz [rad]':>12} {'Fx [N]':>12} {'Fy [N]':>12} {'Mz [N·m]':>12}")
        for i, (d, r) in enumerate(zip(disp, reac)):
            print(f"{i:>4} " + " ".join(f"{v:>12.5g}" for v in (*d, *r)))
        print(f"{'converged' if res.converged else 'NOT CONVERGED'}: {res.message}")
    return _exit_code(res.converged, res.strain)


def main(argv=None) -> int:
    """Entry point; returns the exit code (0 ok, 1 not converged or the output lost, 2 bad input, 130 Ctrl-C,
    143 SIGTERM): the contract of :func:`validation.cli_guard.guarded`, kept for every command."""
    import os

    from .cli_guard import numba_cache_dir

    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    folder = numba_cache_dir()
    if folder:
        os.environ["NUMBA_CACHE_DIR"] = folder

    def run() -> int:
        parser = build_parser(light=command in LIGHT_COMMANDS)
        args = parser.parse_args(argv)  # --help (0) or a one-line usage error (2): SystemExit
        logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(name)s: %(message)s")
        check_paths(args)
        return args.func(args)

    return guarded(command or "", run, _bad_input_types)


def _bad_input_types() -> tuple:
    """The exception types that are bad input (exit 2), imported when an error needs them."""
    from corot import ModelError
    from geometry import DesignError

    return CliError, DesignError, ModelError, ValueError, KeyError


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
