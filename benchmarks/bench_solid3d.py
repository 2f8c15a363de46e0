"""Benchmark of the 3D reference's building blocks on the finger (quick in-plane mesh).

Per layer count over the half depth: DOFs, the residual evaluation, the
tangent (element kernel), the reduced pattern (once per pad set), the
CHOLMOD symbolic analysis and one numeric factorisation, and SuperLU on
the same matrix for comparison.

    python benchmarks/bench_solid3d.py [--layers 2 3] [--size 0.5mm]
"""

import argparse
import logging
import time

import numpy as np
import scipy.sparse.linalg as spla

from geometry import FinRayDesign, parse_quantity
from reference_fem import build_mesh
from reference_fem.solid3d import extrude, pad_problem
from reference_fem.solid3d.assembly import evaluate


def _time(fn, *a, **k):
    t0 = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--layers", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--size", default="0.5mm")
    ap.add_argument("--superlu", action="store_true", help="also time SuperLU (slow)")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    m2 = build_mesh(FinRayDesign(), mesh_size=parse_quantity(args.size, "m"))
    for n in args.layers:
        m3 = extrude(m2, n_layer=n)
        pb = pad_problem(m3, [5])
        u = np.zeros(m3.n_dof)
        _, t_res = _time(evaluate, m3, u, tangent=False)
        ev, t_tan = _time(evaluate, m3, u)
        s, t_pat = _time(pb.solver, "disp")
        data = s.pattern.data(ev.Ke)
        _, t_first = _time(s.factor, data)  # symbolic analysis + numeric factorisation
        _, t_num = _time(s.factor, data)
        line = (f"{n} layers: {m3.n_dof} DOFs, {m3.n_elem} wedges; residual {t_res:.2f} s, residual + tangent "
                f"{t_tan:.2f} s, pattern {t_pat:.1f} s, CHOLMOD analysis + factor {t_first:.1f} s, factor {t_num:.1f} s")
        if args.superlu:
            _, t_lu = _time(spla.splu, s.pattern.full(data), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})
            line += f", SuperLU {t_lu:.1f} s"
        print(line, flush=True)


if __name__ == "__main__":
    main()
