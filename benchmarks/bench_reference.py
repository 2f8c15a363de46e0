"""Benchmark of the continuum reference: single-pad pushes on the quick and default meshes.

Prints, per mesh and node: DOFs, substeps, Newton iterations, time per
iteration and total time, once with each linear solver backend (CHOLMOD
LDLᵀ with the analysis reused, and SuperLU), in the same process; then one
factorisation of the default mesh's free tangent with each backend, and the
one-off costs (mesh, pad system). Figures, not a test.

    python benchmarks/bench_reference.py [--meshes quick default] [--nodes 5 1 9] [--disp 10e-3]
"""

import argparse
import logging
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def _best(f, n=3):
    t = np.inf
    for _ in range(n):
        t0 = time.perf_counter()
        out = f()
        t = min(t, time.perf_counter() - t0)
    return t, out


def main():
    from geometry import FinRayDesign
    from reference_fem import build_mesh, solve_reference
    from reference_fem.linalg import SymmetricSolver, cholmod_available
    from reference_fem.newton import start_point
    from reference_fem.problem import PadProblem

    ap = argparse.ArgumentParser()
    ap.add_argument("--meshes", nargs="+", default=["quick", "default"], choices=["quick", "default"])
    ap.add_argument("--nodes", type=int, nargs="+", default=[5, 1, 9])
    ap.add_argument("--disp", type=float, default=10e-3)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    backends = ["cholmod", "superlu"] if cholmod_available() else ["superlu"]
    if len(backends) == 1:
        print("scikit-sparse is not installed: SuperLU only (./install.sh installs CHOLMOD)")
    for which in args.meshes:
        t0 = time.perf_counter()
        mesh = build_mesh(FinRayDesign(), quick=which == "quick")
        print(f"\n{which} mesh: {mesh.n_vertex} vertices, {mesh.n_elem} triangles, size "
              f"{mesh.mesh_size * 1e3:.3f} mm, gmsh {time.perf_counter() - t0:.2f} s")
        for node in args.nodes:
            disp = min(args.disp, 9e-3) if node == 9 else args.disp  # the tip's path folds past ~9.02 mm
            t0 = time.perf_counter()
            PadProblem(mesh, [node], "pad", "neo-hookean", "stress")
            t_setup = time.perf_counter() - t0
            for backend in backends:
                res = solve_reference(mesh, [node], disp=[disp], backend=backend, keep_field=False)
                n_it = sum(res.iterations)
                print(f"  node {node} @ {disp * 1e3:g} mm, {backend:8s}: {res.n_dof} DOFs, {len(res.iterations)} "
                      f"substeps, {n_it} iterations, {res.n_cutbacks} cut-backs, "
                      f"{res.wall_time_s / max(n_it, 1) * 1e3:.0f} ms/iteration, solve {res.wall_time_s:.2f} s "
                      f"(+ {t_setup:.2f} s one-off pad setup); F = {res.forces_N[-1, 0]:.6f} N")
        pb = PadProblem(mesh, [5], "pad", "neo-hookean", "stress")
        p0 = start_point(pb, pb.zero_state())
        nf = pb.n_free("disp")
        Kff = p0.K[:nf, :nf]
        for backend in backends:
            solver = SymmetricSolver(backend)
            t_first, _ = _best(lambda: solver.factor(Kff), n=1)
            t_re, f = _best(lambda: solver.factor(Kff))
            t_solve, _ = _best(lambda: f.solve(np.ones(nf)))
            print(f"  free tangent n = {nf}, nnz = {Kff.nnz}: {backend:8s} first factorisation {t_first * 1e3:.0f} ms "
                  f"(with the analysis), refactorisation {t_re * 1e3:.0f} ms, solve {t_solve * 1e3:.1f} ms, "
                  f"negative pivots {f.n_negative}")
        t_eval, _ = _best(lambda: pb.evaluate(p0.q))
        t_asm, _ = _best(lambda: pb.tangent(p0.ev))
        print(f"  one evaluation (F, P, A, f_int, element tangents) {t_eval * 1e3:.0f} ms; tangent assembly "
              f"{t_asm * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
