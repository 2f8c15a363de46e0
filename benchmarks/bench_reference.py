"""Benchmark of the continuum reference: the 10 mm single-pad push on the default mesh.

Prints, per node: DOFs, substeps, Newton iterations, time per iteration and
total time; then one tangent factorisation with each SuperLU column ordering
(scikit-umfpack is not installed here, so spsolve uses SuperLU as well).

    python benchmarks/bench_reference.py [--quick] [--nodes 5 1 9]
"""

import argparse
import logging
import time

import numpy as np
import scipy.sparse.linalg as spla

from geometry import FinRayDesign
from reference_fem import build_mesh, solve_reference
from reference_fem.assembly import evaluate
from reference_fem.solver import pad_system


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--nodes", type=int, nargs="+", default=[5, 1, 9])
    ap.add_argument("--disp", type=float, default=10e-3)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)

    t0 = time.perf_counter()
    mesh = build_mesh(FinRayDesign(), quick=args.quick)
    print(f"mesh: {mesh.n_vertex} vertices, {mesh.n_elem} triangles, size {mesh.mesh_size * 1e3:.3f} mm, "
          f"gmsh {time.perf_counter() - t0:.2f} s")
    for node in args.nodes:
        t0 = time.perf_counter()
        pad_system(mesh, [node], "pad")
        t_setup = time.perf_counter() - t0
        res = solve_reference(mesh, [node], disp=[args.disp])
        n_it = sum(res.iterations)
        print(
            f"node {node}: {res.n_dof} DOFs, {len(res.iterations)} substeps, {n_it} Newton iterations, "
            f"{res.n_cutbacks} cut-backs, {res.wall_time_s / max(n_it, 1):.3f} s/iteration, "
            f"solve {res.wall_time_s:.2f} s (+ {t_setup:.2f} s one-off pad setup); "
            f"F = {res.forces_N[-1, 0]:.5f} N; {res.message}"
        )

    ps = pad_system(mesh, [5], "pad")
    _, _, _, Ke = evaluate(ps.disc, np.zeros(ps.disc.n_dof), mesh.E, mesh.nu, "neo-hookean", "stress")
    nf = ps.n_free_disp
    K = ps.pattern.matrix(Ke)[:nf, :nf].tocsc()
    b = np.ones(nf)
    for spec, kw in [
        ("COLAMD", {}),
        ("MMD_AT_PLUS_A", {}),
        ("MMD_AT_PLUS_A", dict(diag_pivot_thresh=0.0, options={"SymmetricMode": True})),
        ("MMD_ATA", {}),
    ]:
        t0 = time.perf_counter()
        lu = spla.splu(K, permc_spec=spec, **kw)
        t1 = time.perf_counter()
        lu.solve(b)
        t2 = time.perf_counter()
        print(f"splu {spec:14s} {'symmetric' if kw else 'default  '}: factor {t1 - t0:.3f} s, solve {t2 - t1:.3f} s, "
              f"fill {lu.L.nnz + lu.U.nnz}")
    t0 = time.perf_counter()
    spla.spsolve(K, b)
    print(f"spsolve (default, SuperLU COLAMD): {time.perf_counter() - t0:.3f} s")


if __name__ == "__main__":
    main()
