"""``finray estimate-validate``: the marker estimator against the continuum reference."""

from __future__ import annotations

import logging
from pathlib import Path

from geometry.inputs import Count
from validation.studies.markers import run_study

log = logging.getLogger(__name__)


def register(sub) -> None:
    """``finray estimate-validate``: the study above."""
    p = sub.add_parser("estimate-validate", help="validate the marker estimator against the continuum reference")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--quick", action="store_true", help="the quick mesh, fewer cases, noise levels and trials")
    p.add_argument("--trials", type=Count("--trials", 1, 10_000), default=None,
                   help="noisy frames per case and noise level, 1..10000")
    p.add_argument("--seed", type=Count("--seed", 0, 2**32 - 1), default=0,
                   help="the noise's random seed, 0..4294967295 (default 0)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    if args.trials is not None and args.trials < 1:
        from validation.cli.guard import CliError

        raise CliError(f"--trials must be a positive integer, got {args.trials}")
    run_study(args.out, quick=args.quick, n_trials=args.trials, seed=args.seed)
    print(f"wrote {Path(args.out) / 'estimate.md'}")
    return 0
