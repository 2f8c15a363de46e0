"""``finray grasp --fingers 2``: the two-finger grasp (``validation.studies.gripper``): the continuum reference
(always on the quick mesh), and beside it the beam model's prediction and the sensor's reading, with their
errors; ``--out DIR`` the study."""

from __future__ import annotations

import json
import sys

__all__ = ["add_gripper_options", "run_gripper"]


def add_gripper_options(p) -> None:
    """The gripper's options of ``finray grasp``."""
    p.add_argument("--fingers", type=int, default=1, choices=(1, 2), help="1: one finger, the object on a path "
                   "(default); 2: the gripper closing on a free object")
    p.add_argument("--stroke", action="append", default=None, help="each base's travel towards the centre, e.g. "
                   "6mm (repeat for waypoints; default 2, 4, 6 mm); --fingers 2")
    p.add_argument("--pull", nargs="?", const="4mm", default=None, help="pull the object out along the fingers "
                   "after closing, by this travel (default 4mm) until it slips; --fingers 2")
    p.add_argument("--size", default=None, help="box width,height; plate thickness,length; ellipse semi-axes a,b "
                   "(e.g. 12mm,20mm); --fingers 2")
    p.add_argument("--weight", default=None, help="the object's weight (e.g. 0.2N), hung after closing")
    p.add_argument("--plot", default=None, metavar="PNG", help="figure of the fingers wrapping the object")
    p.add_argument("--vtu", default=None, metavar="VTU", help="the fingers, contact points and object as VTU")
    p.add_argument("--full", action="store_true", help="with --out: the whole study grid (long)")


def _friction(text) -> float:
    """``--mu`` as typed: a finite Coulomb coefficient in 0..2 (default 0); ValueError naming it otherwise."""
    import math

    if text is None:
        return 0.0
    try:
        mu = float(text)
    except ValueError:
        raise ValueError(f"--mu must be a number, got {str(text)[:40]!r}") from None
    if not (math.isfinite(mu) and 0 <= mu <= 2):
        raise ValueError(f"--mu {text} must lie in 0..2 (a Coulomb friction coefficient)")
    return mu


def _setup(args):
    from geometry import FinRayDesign, parse_quantity
    from geometry.gripper import GraspSetup, touching_gripper
    from validation.studies.gripper import make_object

    radius = parse_quantity(args.radius, "m", "--radius") if args.radius is not None else None
    size = None
    if args.size is not None:
        parts = args.size.split(",")
        if len(parts) != 2:
            raise ValueError(f"--size must be two lengths A,B (e.g. 12mm,20mm), got {args.size!r}")
        size = tuple(parse_quantity(v, "m", "--size") for v in parts)
    shape = args.object or "cylinder"
    if shape == "cylinder" and radius is None:
        radius = 20e-3
    ob = make_object(shape, radius, size)
    height = parse_quantity(args.height, "m", "--height") if args.height else 0.04
    strokes = tuple(parse_quantity(v, "m", "--stroke") for v in (args.stroke or ["2mm", "4mm", "6mm"]))
    if any(not 0 < v <= 0.012 for v in strokes):
        raise ValueError(f"--stroke must lie in (0, 12] mm, got {args.stroke}")
    pull = parse_quantity(args.pull, "m", "--pull") if args.pull is not None else 0.0
    if not 0 <= pull <= 0.02:
        raise ValueError(f"--pull must lie in [0, 20] mm, got {args.pull}")
    weight = parse_quantity(args.weight, "N", "--weight") if args.weight is not None else 0.0
    design = FinRayDesign.load(args.design) if args.design else FinRayDesign()
    return GraspSetup(ob, height, tuple(sorted(strokes)), mu_f=_friction(args.mu), pull_m=pull, weight_N=weight,
                      gripper=touching_gripper(ob, design))


def _fmt_ref(ref: dict) -> list[str]:
    lines = [f"reference: {ref['message']} (CPU {ref.get('cpu_time_s', 0.0):.1f} s)"]
    closed = next((w for w in reversed(ref["waypoints"]) if w["phase"] == "close"), None)
    if closed is not None:
        lines.append(f"  grip force {ref['grip_N']:.4f} N at stroke {closed['stroke_m'] * 1e3:g} mm; object at "
                     f"x {closed['pose']['x_m'] * 1e3:+.3f} mm, y {closed['pose']['y_m'] * 1e3:.3f} mm, "
                     f"θ {closed['pose']['theta_rad']:+.2e} rad")
        for f in closed["fingers"]:
            at = "no contact" if f["action_s_m"] is None else f"acting at height {f['action_s_m'] * 1e3:.2f} mm"
            lines.append(f"  {f['side']:5s} finger: normal {f['normal_N']:.4f} N, tangential {f['tangential_N']:+.4f} N"
                         f", {at}, {f['n_touch']} points touching ({f['n_stick']} sticking)")
    if ref["pull_m"] > 0:
        po = "–" if ref["pull_out_N"] is None else f"{ref['pull_out_N']:.4f} N"
        lines.append(f"  pull-out force {po}: {ref['pull_note']}")
    return lines


def _fmt_beam(rec: dict) -> list[str]:
    beam, e = rec["beam"], rec["errors"]
    if not beam.get("available"):
        return [f"beam model: not available ({beam.get('reason')})"]
    if not beam.get("converged"):
        return [f"beam model: NOT CONVERGED ({beam.get('message')})"]
    ms = 1e3 * beam.get("wall_time_s", 0.0)
    out = [f"beam model ({ms:.0f} ms): grip force {beam['grip_force_N']:.4f} N "
           f"(error {e['grip_err_pct']:+.2f} %), object pose error {e['pose_err_mm']:.3f} mm"]
    if beam.get("pull_out_N") is not None or rec["reference"]["pull_m"] > 0:
        po = "–" if beam.get("pull_out_N") is None else f"{beam['pull_out_N']:.4f} N"
        err = "" if e.get("pull_out_err_pct") is None else f" (error {e['pull_out_err_pct']:+.2f} %)"
        out.append(f"  pull-out force {po}{err}: {beam.get('pull_message', '')}")
    return out


def run_gripper(args) -> int:
    from validation.run.cache import default_cache_dir
    from validation.studies.gripper import evaluate_setup, run_study, strict

    if args.out is not None:
        path = run_study(args.out, full=args.full, quick=True)
        print(f"wrote {path}")
        return 0
    setup = _setup(args)
    rec = evaluate_setup(setup, quick=True, cache_dir=default_cache_dir(), plot=args.plot, vtu=args.vtu)
    ref = rec["reference"]
    if args.json:
        json.dump(strict(rec), sys.stdout, indent=1, allow_nan=False)
        print()
        return 0 if ref["converged"] else 1
    print(setup.label)
    for line in _fmt_ref(ref) + _fmt_beam(rec):
        print(line)
    sensor = rec["sensor"]
    print(f"sensor: {'not available (' + sensor['reason'] + ')' if not sensor.get('available') else sensor}")
    return 0 if ref["converged"] else 1
