"""``finray snap``: the tip cases past their snap in both models."""

from __future__ import annotations

from pathlib import Path

from validation.studies.snap import CASES, run_snap_study


def register(sub) -> None:
    """``finray snap``: the study above."""
    p = sub.add_parser("snap", help="the tip cases past their snap in the beam model and the reference")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--quick", action="store_true", help="the coarse reference mesh")
    p.add_argument("--mesh-size", default=None, help="the reference's element size, e.g. 1mm (one element "
                                                     "through the walls: the quickest run; not with --quick)")
    p.add_argument("--case", default=None, choices=["+".join(map(str, c)) for c in CASES],
                   help="one tip case only (default all three; --quick --case 9 is the quickest run)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    try:
        from geometry import parse_quantity

        cases = CASES if args.case is None else [c for c in CASES if "+".join(map(str, c)) == args.case]
        size = None if args.mesh_size is None else parse_quantity(args.mesh_size, "m", "--mesh-size")
        if size is not None and (args.quick or not 0.1e-3 <= size <= 1e-3):
            raise ValueError(f"--mesh-size must lie in 0.1mm..1mm (the limit), without --quick; got {args.mesh_size}")
        lines = run_snap_study(args.out, quick=args.quick, cases=cases, mesh_size=size)
    except RuntimeError as exc:
        import sys

        print(f"finray snap: no solution: {exc}", file=sys.stderr)
        return 1
    print("\n".join(lines[4:]))
    print(f"wrote {Path(args.out) / 'snap.md'}")
    return 0
