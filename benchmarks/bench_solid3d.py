"""Benchmark of the 3D reference on the finger (quick in-plane mesh, 0.5 mm): building blocks and whole process.

Per layer count over the half depth: DOFs, the residual evaluation, the
tangent (element kernel), its scatter into the reduced pattern, the
reduced pattern (once per pad set), the CHOLMOD symbolic analysis and one
numeric factorisation for both methods (simplicial LDLᵀ with the inertia,
supernodal LLᵀ), and SuperLU on the same matrix for comparison.

``--compare DIR`` also times the quick 3D spot case (``finray reference
--node 5 --disp 2mm --quick --3d``: node 5 pushed 2 mm, 2 layers) as a
whole process, alternating runs of the code under DIR (e.g. an export of
an earlier commit: ``git archive REV | tar -x -C DIR``) and of this tree,
and prints both times and the forces' relative difference.

    python benchmarks/bench_solid3d.py [--layers 2 3] [--size 0.5mm] [--compare DIR --rounds 2]

Measured, before = c6959fd, alternating whole-process runs on the 2 shared
cores (wall, CPU in brackets). Lighter load (2 rounds): before 18.0 / 17.6 s
(20.6 / 20.4 s); after with the stability verdict 15.1 / 14.8 s (16.7 /
16.5 s); after without it, the default, 12.7 / 13.3 s (14.4 / 15.1 s).
Heavy load (other sessions' test suites, 2 rounds): before 47.3 / 56.2 s
(19.4 / 19.8 s); with the verdict 52.5 / 51.9 s (17.2 / 17.2 s); default
43.7 / 42.3 s (14.4 / 14.6 s). Force 0.24155 N in all, after = before to
3.7e-12 relative. Building blocks (lighter load): residual 0.19 s, residual
+ tangent 0.89 s, scatter 0.11 s, pattern 1.3 s, LDLᵀ analysis + factor
2.6 s, factor 2.1 s; LLᵀ 2.9 s, 2.4 s.
"""

import argparse
import json
import logging
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

from geometry import FinRayDesign, parse_quantity
from reference_fem import build_mesh
from reference_fem.solid3d import extrude, pad_problem
from reference_fem.solid3d.assembly import evaluate
from reference_fem.solid3d.linalg import SymmetricSolver

HERE = Path(__file__).resolve().parents[1]
_CASE = """
import json, sys, time
import numpy as np
from geometry import FinRayDesign
from reference_fem import build_mesh
from reference_fem.solid3d import extrude, solve_solid3d
t = time.perf_counter()
m3 = extrude(build_mesh(FinRayDesign(), quick=True), n_layer=2)
r = solve_solid3d(m3, [5], disp=[[2e-3]], keep_field=False{extra})
print(json.dumps({"F": float(r.forces_N[0, 0]), "solve_s": r.wall_time_s, "stable": getattr(r, "stable", None)}))
"""


def _time(fn, *a, **k):
    t0 = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t0


def blocks(m2, n: int, superlu: bool) -> str:
    """One line of building-block times [s] for ``n`` layers."""
    m3 = extrude(m2, n_layer=n)
    pb = pad_problem(m3, [5])
    u = np.zeros(m3.n_dof)
    _, t_res = _time(evaluate, m3, u, tangent=False)
    ev, t_tan = _time(evaluate, m3, u)
    s, t_pat = _time(pb.solver, "disp")
    data, t_sc = _time(s.pattern.data, ev.Ke)
    line = (f"{n} layers: {m3.n_dof} DOFs, {m3.n_elem} wedges; residual {t_res:.2f} s, residual + tangent "
            f"{t_tan:.2f} s, scatter {t_sc:.2f} s, pattern {t_pat:.1f} s")
    for method in ("ldlt", "llt"):
        sv = SymmetricSolver(s.pattern, method=method)
        _, t_first = _time(sv.factor, data)  # symbolic analysis + numeric factorisation
        _, t_num = _time(sv.factor, data)
        line += f", {method} analysis + factor {t_first:.1f} s, factor {t_num:.1f} s"
    if superlu:
        _, t_lu = _time(spla.splu, s.pattern.full(data), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                        options={"SymmetricMode": True})
        line += f", SuperLU {t_lu:.1f} s"
    return line


def whole_process(path: Path, extra: str = "") -> dict:
    """The quick spot case in a fresh interpreter with ``path`` first on sys.path: its result and wall time [s].

    ``extra``: more keyword arguments of ``solve_solid3d`` as source text (", stability=False").
    """
    env = dict(os.environ, PYTHONPATH=str(path))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    # cwd = path too: "python -c" puts the working directory before PYTHONPATH
    code = _CASE.replace("{extra}", extra)
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=str(path), capture_output=True, text=True, check=True)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["whole_s"] = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    res["cpu_s"] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)  # less sensitive to other load
    return res


def compare(ref: Path, rounds: int) -> None:
    """Alternate whole-process runs of the code under ``ref`` and of this tree (with the stability verdict
    and without it, the default); print each and the medians."""
    runs = (("before", ref, ""), ("after, stability=True", HERE, ", stability=True"), ("after (default)", HERE, ""))
    times, cpu, F = ({name: [] for name, _, _ in runs} for _ in range(3))
    for i in range(rounds):
        for name, path, extra in runs:
            r = whole_process(path, extra)
            times[name].append(r["whole_s"])
            cpu[name].append(r["cpu_s"])
            F[name] = r["F"]  # the last round's
            print(f"round {i + 1} {name}: whole process {r['whole_s']:.1f} s (CPU {r['cpu_s']:.1f} s, solve "
                  f"{r['solve_s']:.1f} s), "
                  f"F = {r['F']!r} N, stable = {r['stable']}", flush=True)
    for name, _, _ in runs:
        print(f"quick 3D spot case, {name}, median of {rounds}: whole process {np.median(times[name]):.1f} s "
              f"(CPU {np.median(cpu[name]):.1f} s); force relative to before {F[name] / F['before'] - 1:+.1e}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--layers", type=int, nargs="*", default=[2, 3])
    ap.add_argument("--size", default="0.5mm")
    ap.add_argument("--superlu", action="store_true", help="also time SuperLU (slow)")
    ap.add_argument("--compare", help="directory holding the code to compare with (whole-process runs)")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    if args.layers:
        m2 = build_mesh(FinRayDesign(), mesh_size=parse_quantity(args.size, "m"))
        for n in args.layers:
            print(blocks(m2, n, args.superlu), flush=True)
    if args.compare:
        compare(Path(args.compare), args.rounds)


if __name__ == "__main__":
    main()
