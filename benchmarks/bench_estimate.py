"""Warm-started marker frames: corot.estimate.MarkerEstimator on a press, hold and release of one contact.

A contact between nodes 4 and 5 (36.5 mm) is pressed to 0.7 N, held and
released over 200 frames; 12 markers on the front beam observe the beam
model's own displacements with 0.05 mm Gaussian noise (seed 0). Each frame
is one :meth:`MarkerEstimator.update` warm-started from the frame before.
Prints the frame time (median, 95th percentile, largest; best of 3 passes
for the median), beam-model solves per frame, and the time of a cold frame.
Target: one warm frame in <= 20 ms. Run: python benchmarks/bench_estimate.py
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from corot import from_design, solve_path  # noqa: E402
from corot.estimate import MarkerEstimator  # noqa: E402
from corot.spec import Finger  # noqa: E402
from corot.markers import MarkerSet, marker_kinematics  # noqa: E402
from corot import Loading, PathControls, WarmStart  # noqa: E402
from geometry import FinRayDesign  # noqa: E402


def frames(model, est, rng, sigma=0.05e-3):
    force = np.concatenate([np.linspace(0.05, 0.7, 80), np.full(40, 0.7), np.linspace(0.7, 0.05, 80)])
    out, u, F0 = [], None, None
    for f in force:
        F1, _ = est._loads(np.array([f, 36.5]), 1)
        res = solve_path(model, Loading.of(model, loads=F1, loads0=F0), PathControls.of(n_inc=1), WarmStart(u, None))
        u, F0 = res.u, F1
        x, _ = marker_kinematics(model, est.mm, u, jacobian=False)
        out.append(x - est.X + rng.normal(0.0, sigma, x.shape))
    return force, out


def main():
    design = FinRayDesign()
    model = from_design(design)
    n = 12
    ms = MarkerSet(member=("front",) * n, s_m=np.linspace(4e-3, 76e-3, n), offset_m=np.zeros(n),
                   disp_m=np.zeros((n, 2)), sigma_m=np.full((n, 2), 0.05e-3))
    est = MarkerEstimator(Finger.of(model), ms)
    force, data = frames(model, est, np.random.default_rng(0))
    est.update(data[0])  # compile or load numba's cache
    best = None
    for _ in range(3):
        est.reset()
        times, solves, errs = [], [], []
        for f, d in zip(force, data):
            t0 = time.perf_counter()
            e = est.update(d)
            times.append(time.perf_counter() - t0)
            solves.append(e.n_solves)
            errs.append(abs(e.forces_N[0] / f - 1) if e.ok and e.n_contacts == 1 else np.nan)
        t = np.array(times[1:])  # the first frame of a pass is cold
        if best is None or np.median(t) < np.median(best[0]):
            best = (t, np.array(solves[1:]), np.array(errs), times[0])
    t, solves, errs, cold = best
    print(f"model: {model!r}")
    print(f"{len(t)} warm frames, {n} markers, sigma 0.05 mm: median {np.median(t) * 1e3:.2f} ms, 95th percentile "
          f"{np.percentile(t, 95) * 1e3:.2f} ms, largest {t.max() * 1e3:.2f} ms; {solves.mean():.1f} beam-model "
          f"solves per frame; cold first frame {cold * 1e3:.1f} ms")
    print(f"frames with one contact found: {np.isfinite(errs).sum()} of {len(errs)}; force error median "
          f"{np.nanmedian(errs) * 100:.2f} % (the noise's, against the model's own data)")


if __name__ == "__main__":
    main()
