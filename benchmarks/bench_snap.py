"""The reference's tip cases past their fold: snap, post-snap force and solve time per case.

Prints, for front nodes 9, 8+9 and 7+8+9 pushed to 10 mm on the quick and on the default (graded)
mesh, reached in one waypoint (``finray reference``) and along the tables' waypoints 2, 4, …, 10 mm:
the first fold (where the snap starts), the pad forces before and after the snap, the pad forces at
10 mm, whether that state is stable, the critical points passed, and the solve's CPU and wall time.
Not a test. Run: OPENBLAS_NUM_THREADS=1 python benchmarks/bench_snap.py [--quick-only]
(single-threaded BLAS, as the tables' workers run; the machine may be shared: times are one run).
"""

from __future__ import annotations

import os
import sys
import time


sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reference_fem import build_mesh, solve_reference  # noqa: E402

CASES = ([9], [8, 9], [7, 8, 9])


def _fmt(v) -> str:
    return "/".join(f"{x:.4f}" for x in v)


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    meshes = [("quick", True)] + ([] if "--quick-only" in argv else [("default", False)])
    print(f"{'mesh':8} {'nodes':7} {'path':9} {'ok':3} {'fold [mm]':>10} {'before [N]':>22} {'after [N]':>22} "
          f"{'at 10 mm [N]':>22} {'stable':6} {'crit':>4} {'cpu [s]':>8} {'wall [s]':>8}")
    for name, quick in meshes:
        mesh = build_mesh(quick=quick)
        for nodes in CASES:
            m = len(nodes)
            for label, path in (("1 waypt", [[10e-3] * m]), ("2..10 mm", [[d * 1e-3] * m for d in (2, 4, 6, 8, 10)])):
                c0, w0 = time.process_time(), time.perf_counter()
                r = solve_reference(mesh, nodes, disp=path, keep_field=False)
                cpu, wall = time.process_time() - c0, time.perf_counter() - w0
                sn = r.snaps[0] if r.snaps else None
                fold = f"{sn.displacement_from[0] * 1e3:.4f}" if sn else "-"
                before = _fmt(sn.reactions_before) if sn else "-"
                after = _fmt(sn.reactions_after) if sn else "-"
                end = _fmt(r.forces_N[-1]) if r.converged else r.message[:60]
                print(f"{name:8} {'+'.join(map(str, nodes)):7} {label:9} {'yes' if r.converged else 'no':3} {fold:>10} "
                      f"{before:>22} {after:>22} {end:>22} {str(r.stable):6} {len(r.critical_points):4d} "
                      f"{cpu:8.1f} {wall:8.1f}", flush=True)
                if r.converged:
                    for c in r.critical_points:
                        print(f"{'':30}{c.describe()}")


if __name__ == "__main__":
    main()
