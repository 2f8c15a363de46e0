"""corot's own commands: ``finray sense``, ``push``, ``solve`` and ``estimate``.

They load neither the continuum reference nor the validation studies, so
that they start fast. The beam-model options (``--design``, ``--model``,
``--mesh``, ...) build one :class:`corot.BeamSpec` in one place
(:func:`beam_spec`).
"""

from __future__ import annotations

import argparse
import logging
import sys

from validation.cli.guard import CliError, ready, stdin_lines

log = logging.getLogger(__name__)


#: The most load increments ``--steps`` (and a frame file's ``steps``) may ask for.
MAX_STEPS = 10_000


#: The most elements per segment ``--mesh`` may ask for.
MAX_MESH = 100


def model_options(p: argparse.ArgumentParser) -> None:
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


def load_design(path):
    from geometry import FinRayDesign

    return FinRayDesign.load(path) if path else FinRayDesign()


def beam_spec(args):
    """The :class:`corot.spec.BeamSpec` selected by the CLI options: the packaged default (or ``--model``),
    changed by the flags."""
    from corot.spec import DEFAULT, joint_rule, load_spec

    base = load_spec(args.model) if getattr(args, "model", None) else DEFAULT
    changes = {}
    if args.mesh is not None:
        changes["mesh"] = _mesh_option(args.mesh)
    if args.length_model is not None and args.length_model != base.length_model:
        changes["length_model"] = args.length_model
        changes["mu"] = None  # another length model: the paper's mu, unless --mu
    if args.mu is not None:
        changes["mu"] = args.mu
    if args.no_shear:
        changes["shear"] = False
    if args.axial is not None:
        changes["axial"] = args.axial
    if args.contact_point is not None:
        changes["contact_point"] = args.contact_point
    changes = joint_rule(changes)  # mu alone selects the radius rule (corot.spec.joint_rule, the one place)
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
    return finger_of(args, design).model


def finger_of(args, design=None):
    """The :class:`corot.Finger` selected by the CLI options: the design file (read here, once, unless
    ``design`` is given) and the beam spec (:func:`beam_spec`)."""
    from corot import Finger

    return Finger(design or load_design(args.design), beam_spec(args))


def path_controls(args, method: str = "exact", n_inc: int = 2, stream: bool = False):
    """The control record of ``--steps`` and ``--backend``: :class:`corot.PathControls`, or
    :class:`corot.PaperControls` for ``--method paper`` (which has no backend)."""
    from corot import PaperControls, PathControls

    n_inc = n_inc if args.steps is None else args.steps
    if method == "paper":
        if args.backend is not None:
            raise CliError(f"--backend {args.backend} does not apply to --method paper (it has no compiled kernel)")
        return PaperControls(n_inc=n_inc)
    return PathControls(n_inc=n_inc, backend=backend_of(args, stream))


def backend_of(args, stream: bool = False) -> str:
    import os

    if args.backend is not None:
        return args.backend
    if os.environ.get("FINRAY_BACKEND", "").strip():
        return "auto"  # corot reads it
    return "auto" if stream else "numpy"


def model_json(model) -> dict:
    return {"model": model.description, "model_spec": None if model.spec is None else model.spec.to_dict()}


def _pairs(args, values, unit, name, limits):
    import numpy as np

    from geometry import parse_quantity

    if len(args.node) != len(values):
        raise CliError(f"give one {name} per --node ({len(args.node)} nodes, {len(values)} values)")
    out = np.array([parse_quantity(v, unit, f"--{name}") for v in values])  # finite, in SI units
    return check_load(out, unit, f"--{name}", limits, typed=values)


def check_load(out, unit: str, name: str, limits: dict, typed=None):
    """``out`` (pushes [m] or forces [N]) as an array if each lies within what the finger can take
    (``limits``: :meth:`geometry.FinRayDesign.load_limits`, the rule of both models): the one rule of
    ``--disp``/``--uy``/``--force`` and of every ``--stream`` sample; CliError naming ``name`` and the value as
    the user typed it (``typed``, else in SI) otherwise. A non-finite value passes here: the quantity parser
    and the model's loading refuse it."""
    import numpy as np

    out = np.asarray(out, dtype=float)
    limit = limits[unit]
    what = ("the finger's width (a contact point pushed further crosses the back beam)" if unit == "m" else
            "E·b·h of the thinnest wall (it would stretch that wall to twice its length)")
    big = np.abs(out) > limit
    if big.any():
        i = int(np.argmax(big))
        shown = f"{out[i]:g} {unit}" if typed is None else str(typed[i])[:40]
        raise CliError(f"{name} {shown} is beyond {limit:g} {unit}, {what}")
    return out


def contact_mode(args) -> str:
    """``--contact``, with ``--uy`` (measured u_y per node) selecting "xy"; CliError for a conflict."""
    uy = getattr(args, "uy", None)
    if uy and args.contact not in (None, "xy"):
        raise CliError(f"--uy prescribes the measured u_y of each node (contact xy): leave out --contact "
                       f"{args.contact}")
    if args.contact == "xy" and not uy and not args.stream:
        raise CliError("--contact xy prescribes u_x and u_y: give one --uy per --node (e.g. --uy 0.2mm)")
    return "xy" if uy else (args.contact or "sliding")


def run_sense(args) -> int:
    """``finray sense``: the pad displacement goes --disp → parse and limit (:func:`_pairs`) →
    :class:`corot.ContactControl` (interleave, the finiteness check) → :func:`corot.solve_path` → forces."""
    import numpy as np

    from corot import sense
    from geometry.outputs import dumps_strict

    contact = contact_mode(args)
    if args.stream:
        return _run_stream(args, contact)
    if not args.disp:
        raise CliError("give one --disp per --node (or --stream)")
    finger = finger_of(args)
    limits = finger.load_limits()
    disp = _pairs(args, args.disp, "m", "disp", limits)
    if contact == "xy":
        disp = np.column_stack([disp, _pairs(args, args.uy, "m", "uy", limits)])
    res = sense(finger, args.node, disp, contact=contact, method=args.method,
                controls=path_controls(args, args.method))
    model = finger.model
    if args.plot:
        from validation.report.figures import plot_finger

        plot_finger(model, res.solve.u, res.labels, res.forces_N, args.plot,
                    title=f"sense: {model.description}")
    if args.json:
        out = res.to_json()
        out.update(model_json(model))
        print(dumps_strict(out, indent=2))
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
    return exit_code(res.converged, res.strain)


def exit_code(converged: bool, strain) -> int:
    """0 for a converged state within the beam model's validity; 1 (with one line on stderr) otherwise."""
    if not converged:
        return 1
    if not strain.ok:
        print(f"finray: no valid solution: {strain.message}", file=sys.stderr)
        return 1
    return 0


def run_push(args) -> int:
    from corot import push
    from geometry.outputs import dumps_strict

    finger = finger_of(args)
    model = finger.model
    forces = _pairs(args, args.force, "N", "force", finger.load_limits())
    res = push(finger, args.node, forces, controls=path_controls(args, n_inc=10))
    if args.plot:
        from validation.report.figures import plot_finger

        plot_finger(model, res.solve.u, res.labels, res.forces_N, args.plot, title=f"push: {model.description}")
    if args.json:
        out = res.to_json()
        out.update(model_json(model))
        print(dumps_strict(out, indent=2))
    else:
        print(f"model: {model.description}")
        print(f"{'node':>4} {'force [N]':>10} {'ux [mm]':>10} {'uy [mm]':>10}")
        for k, f, (ux, uy) in zip(res.labels, res.forces_N, res.displacements_m):
            print(f"{k:>4} {f:>10.5f} {ux * 1e3:>10.4f} {uy * 1e3:>10.4f}")
        if res.tip_displacement_m is not None:
            tx, ty = res.tip_displacement_m
            print(f" tip {'':>10} {tx * 1e3:>10.4f} {ty * 1e3:>10.4f}")
        print(f"{'converged' if res.converged else 'NOT CONVERGED'}: {res.message}")
    return exit_code(res.converged, res.strain)


def _stream_sample(line: str, n: int, limits: dict | None = None, pairs: bool = False) -> list:
    """The displacements [m] of one stream line: a JSON list of n numbers (n [ux, uy] pairs for the "xy"
    contact, ``pairs``), or an object with ``disp_m``; each checked as ``--disp`` is (:func:`check_load`)."""
    from geometry.inputs import InputError, loads_json

    what = f"{n} [ux, uy] pairs" if pairs else f"{n} displacements"
    try:
        d = loads_json(line, "the line")
    except InputError as exc:
        raise CliError(f"{exc}: give a list of {what} in m") from None
    if isinstance(d, dict):
        d = d.get("disp_m")

    def number(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool)

    ok = isinstance(d, list) and len(d) == n and all(
        (isinstance(x, list) and len(x) == 2 and all(map(number, x))) if pairs else number(x) for x in d)
    if not ok:
        raise CliError(f"a sample must be a JSON list of {what} in m (one per --node), got {line[:60]!r}")
    if limits is not None:
        check_load(d, "m", "the sample's displacement", limits)
    return d


def _run_stream(args, contact: str = "sliding") -> int:
    """``sense --stream``: one JSON line of forces and flags per stdin line; exit 2 if a line was bad, 1 if a
    sample did not converge or lies beyond the model's validity (its ``strain``)."""
    from corot import ModelError, Sensor
    from geometry.outputs import dumps_strict

    if args.disp or getattr(args, "uy", None):
        raise CliError("--stream reads the displacements from stdin: leave out --disp and --uy (give [ux, uy] "
                       "pairs per node with --contact xy)")
    finger = finger_of(args)
    limits = finger.load_limits()
    sensor = Sensor(finger, args.node, contact=contact, controls=path_controls(args, n_inc=1, stream=True))
    code = 0
    ready("stdin")
    for k, line, too_long in stdin_lines():
        if too_long:
            sys.stdout.write(dumps_strict({"sample": k, "error": too_long, "converged": False}) + "\n")
            return 2
        if not line.strip():
            continue
        ready(f"sample {k}")
        try:
            reading = sensor.update(_stream_sample(line, len(sensor.labels), limits, pairs=contact == "xy"))
            out = reading.to_json()
            code = max(code, 0 if reading.valid else 1)  # not converged, or beyond the model's validity
        except (CliError, ModelError) as exc:
            out = {"sample": k, "error": str(exc), "converged": False}
            code = 2
        out["sample"] = k
        sys.stdout.write(dumps_strict(out) + "\n")
        sys.stdout.flush()
    return code


def run_solve(args) -> int:
    from corot import load_frame, solve_frame
    from geometry.outputs import dumps_strict

    spec = load_frame(args.frame)
    ready("solve")
    res = solve_frame(spec)
    disp = res.u.reshape(-1, 3)
    reac = res.F_ext.reshape(-1, 3).copy()
    if args.json:
        print(dumps_strict({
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
    return exit_code(res.converged, res.strain)
