"""Time the full regeneration of Tables II-IV and both studies (prints figures; not a test).

Run: python benchmarks/bench_tables.py [--quick] [--jobs 2] [--out DIR] [--contact point|pad] [--cache DIR]
Target: <= 10 minutes on the default reference mesh on a 2-core machine.
Uses a fresh cache so that every reference solve is timed (``--cache DIR`` keeps
it; a non-empty one times only what it lacks). Prints the slowest solves.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def main():
    from validation.report.layout import summary_table
    from validation.report.markdown import summary_markdown
    from validation.run.pipeline import RunConfig
    from validation.studies.tables import regenerate

    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None)
    ap.add_argument("--contact", default="pad", choices=["pad", "point"])
    ap.add_argument("--cache", default=None, metavar="DIR", help="keep the reference cache here")
    args = ap.parse_args()
    import contextlib
    import json

    with (contextlib.nullcontext(args.cache) if args.cache else tempfile.TemporaryDirectory()) as cache:
        out = Path(args.out or tempfile.mkdtemp(prefix="finray-bench-"))
        config = RunConfig(quick=args.quick, n_jobs=args.jobs, cache_dir=cache, progress=False, contact=args.contact)
        t0 = time.perf_counter()
        result = regenerate(config, out)
        records, timings = result.records, result.timings
        total = time.perf_counter() - t0
        n_ref = len(list(Path(cache).glob("*.json")))
        solves = []
        for f in Path(cache).glob("*.json"):
            d = json.loads(f.read_text())
            d = d.get("outcome", d)  # a cache entry wraps the outcome with its key and checksum
            solves.append((d.get("wall_time_s", 0.0), d.get("converged"), d.get("message", "")[:150]))
    solves.sort(reverse=True)
    busy = sum(t for t, _, _ in solves)
    print(f"sum of solve times {busy:.0f} s over {len(solves)} solves; the slowest:")
    for t, ok, msg in solves[:8]:
        print(f"  {t:7.1f} s  {'ok  ' if ok else 'FAIL'}  {msg}")
    print(f"reference mesh: {config.mesh_label()}, {config.contact} contact; {args.jobs} worker processes")
    print(f"reference solves: {n_ref}; error records: {len(records)}")
    for k, v in timings.items():
        print(f"{k:>32}: {v:8.1f} s")
    print(f"{'total wall time':>32}: {total:8.1f} s ({total / 60:.1f} min; target 10 min)")
    print(f"best calibrated model: {result.main_model}")
    print(summary_markdown(summary_table(records)))
    print(f"outputs in {out}")


if __name__ == "__main__":
    main()
