"""``finray idealisation``: the 2D idealisations against the 3D reference."""

from __future__ import annotations

import logging

from validation.studies.idealisation import DESIGNS, MeshSpec, run_idealisation

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    """Add ``finray idealisation --out DIR [--quick]``."""
    p = subparsers.add_parser("idealisation", help="2D plane stress / plane strain against the 3D reference",
                              description="Spot cases of the 3D reference against the 2D reference in plane stress and plane strain.")
    p.add_argument("--out", required=True, help="output directory (tables, figure, cache)")
    p.add_argument("--quick", action="store_true", help="default design, nodes 2, 5, 8 only")
    p.add_argument("--layers", type=int, default=MeshSpec.n_layer,
                   help="3D element layers over the half depth, 1..16")
    p.add_argument("--nodes", default=None, help="with --quick: comma list of the default design's nodes "
                                                  "(default 2,5,8; e.g. --nodes 5 --mesh-size 1mm --layers 1 for "
                                                  "a quick check)")
    p.add_argument("--mesh-size", default=None, help="in-plane element size of 2D and 3D, 0.25mm..1mm (default "
                                                     "0.5mm)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from geometry import parse_quantity

    if not 1 <= args.layers <= 16:
        raise ValueError(f"--layers must be at least 1 and at most 16 (the limit), got {args.layers}")
    nodes = None
    if args.nodes is not None:
        if not args.quick:
            raise ValueError("--nodes selects spots of --quick: give --quick too")
        parts = [s.strip() for s in args.nodes.split(",")]
        if not parts or not all(s.isdigit() and len(s) <= 3 for s in parts):
            raise ValueError(f"--nodes must be a comma list of node labels, got {args.nodes[:40]!r}")
        nodes = [DESIGNS["default"].check_label(int(s)) for s in parts]
    size = MeshSpec.size
    if args.mesh_size is not None:
        size = parse_quantity(args.mesh_size, "m", "--mesh-size")
        if not 0.25e-3 <= size <= 1e-3:
            raise ValueError(f"--mesh-size must lie in 0.25mm..1mm (the limit), got {args.mesh_size}")
    res = run_idealisation(args.out, quick=args.quick, mesh=MeshSpec(size=size, n_layer=args.layers), nodes=nodes)
    print(res["markdown"])
    print(f"figure: {res['figure']}")
    return 0 if res["converged"] else 1
