"""The ``finray`` command line.

    finray sense --node 5 --disp 10mm [--node 7 --disp 4mm] [--json] [--plot out.png]
    finray sense --node 5 --node 7 --stream   (one JSON list of displacements [m] per stdin line)
    finray push  --node 5 --force 0.5N [--json]
    finray solve frame.json [--json]
    finray estimate --markers FILE [--json]   (contacts from marker displacements)
    finray estimate --markers FILE --stream   (one JSON frame of marker observations per stdin line)
    finray estimate --place N --layout FILE.csv  (N markers on the side face placed by the estimator's covariance)
    finray estimate-validate --out DIR [--quick]
    finray see VIDEO|IMAGES... --camera CAM.json --layout L.csv [--annotate OUT.mp4]  (forces from camera frames)
    finray camera calibrate IMAGES... --board 9x6 --square 5mm --plane-image P.png --write CAM.json
    finray camera render --out DIR            (synthetic calibration views, a layout and a grasp video)
    finray snap --out DIR [--quick]           (the tip cases past their snap, both models)
    finray reference --node 5 --disp 10mm [--quick] [--json]
    finray convergence --node 5 [--quick]
    finray tables --out DIR [--quick]
    finray designs --out DIR [--quick] [--designs FILE] [--jobs N] [--scheduler ADDRESS]
    finray calibrate [--quick]
    finray idealisation --out DIR [--quick]
    finray optimise --out DIR [--quick] [--objectives grip,sensing] [--jobs N] [--scheduler ADDRESS]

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
import logging
import sys

from validation.cli.beam import model_options, run_push, run_sense, run_solve
from validation.cli.estimate import run_estimate
from validation.cli.guard import CliError, check_paths, guarded

log = logging.getLogger(__name__)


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
    s.add_argument("--uy", action="append",
                   help="measured u_y of that node, e.g. 0.2mm (repeat, one per --node): u_x (--disp) and u_y both "
                        "prescribed, contact xy (docs/architecture.md)")
    s.add_argument("--contact", default=None, choices=["sliding", "sticking", "xy"],
                   help="sliding (u_x prescribed, the paper's; default), sticking (u_y held at 0) or xy (u_x and "
                        "u_y measured: --uy, or [ux, uy] pairs per node with --stream)")
    s.add_argument("--plot", metavar="FILE.png")
    s.add_argument("--json", action="store_true")
    model_options(s)
    s.set_defaults(func=run_sense)

    p = sub.add_parser("push", help="deformed shape from contact forces (force control)")
    p.add_argument("--node", type=int, action="append", required=True, help="contact node label 1..n (repeat)")
    p.add_argument("--force", action="append", required=True, help="x-force on that node, e.g. 0.5N (repeat)")
    p.add_argument("--plot", metavar="FILE.png")
    p.add_argument("--json", action="store_true")
    model_options(p)
    p.set_defaults(func=run_push)

    f = sub.add_parser("solve", help="solve a generic planar frame from a JSON file (see README)")
    f.add_argument("frame", metavar="FRAME.json")
    f.add_argument("--json", action="store_true")
    f.set_defaults(func=run_solve)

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
    model_options(e)
    e.set_defaults(func=run_estimate)

    from validation.cli import camera

    camera.register(sub)  # see, camera: corot and OpenCV only (the render command imports the studies when run)
    if light:
        return parser
    try:
        from reference_fem.cli import register
    except ImportError:  # pragma: no cover - the reference package is part of the distribution
        register = None
    if register is not None:
        register(sub)

    from validation.cli import designs, grasp, idealisation, markers, optimise, snap, tables

    tables.register(sub)
    designs.register(sub, tables.run_options)
    idealisation.register(sub)
    markers.register(sub)
    snap.register(sub)
    grasp.register(sub)
    optimise.register(sub, tables.run_options)
    return parser


LIGHT_COMMANDS = ("sense", "push", "solve", "estimate", "see", "camera")


def main(argv=None) -> int:
    """Entry point; returns the exit code (0 ok, 1 not converged or the output lost, 2 bad input, 130 Ctrl-C,
    143 SIGTERM): the contract of :func:`validation.cli.guard.guarded`, kept for every command."""
    import os

    from validation.cli.guard import numba_cache_dir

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
