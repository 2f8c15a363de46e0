"""Streaming sensing on a recorded trajectory: corot.Sensor on 1000 samples of press, hold and release.

``benchmarks/data/press_hold_release.csv``: the measured push [m] of contact
points 3, 5 and 7 of the default finger, 1000 samples (press 400, hold 200,
release 400, 2 µm measurement noise). Each sample is one
:meth:`corot.Sensor.update` warm-started from the previous equilibrium.
Prints updates per second (best of 5 passes over the trajectory), corrector
iterations, flags, and the largest force difference against cold solves
from the unloaded finger at every 50th sample. Not a test.
Target: >= 2000 updates a second. Run: python benchmarks/bench_sensor.py
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from corot import Sensor, from_design, sense  # noqa: E402
from corot import PathControls  # noqa: E402
from geometry import FinRayDesign  # noqa: E402

LABELS = [3, 5, 7]
DATA = os.path.join(os.path.dirname(__file__), "data", "press_hold_release.csv")


def main():
    traj = np.loadtxt(DATA, delimiter=",", skiprows=2)
    model = from_design(FinRayDesign())
    print(f"model: {model!r}")
    for backend in ("numba", "numpy"):
        try:
            sensor = Sensor(model, LABELS, controls=PathControls.of(n_inc=1, backend=backend))
        except Exception as exc:  # noqa: BLE001 - numba missing: say so and go on
            print(f"--- backend {backend}: {exc}")
            continue
        sensor.update(traj[1])  # compile or load the cache
        best, readings = np.inf, None
        for _ in range(5 if backend == "numba" else 1):
            sensor.reset()
            t0 = time.perf_counter()
            out = [sensor.update(d) for d in traj]
            dt = time.perf_counter() - t0
            if dt < best:
                best, readings = dt, out
        iters = np.array([r.n_iter for r in readings])
        flags = sum(not r.converged for r in readings), sum(r.snapped for r in readings), \
            sum(not r.stable for r in readings)
        cold = [(k, sense(model, LABELS, traj[k], controls=PathControls.of(n_inc=2, backend=backend)).forces_N) for k in range(0, len(traj), 50)]
        diff = max(float(np.abs(readings[k].forces_N - f).max() / max(np.abs(f).max(), 1e-12)) for k, f in cold[1:])
        print(f"--- backend {backend}: {len(traj) / best:7.0f} updates/s ({best / len(traj) * 1e3:.3f} ms each), "
              f"{iters.mean():.2f} corrector iterations per update (max {iters.max()}); not converged / snapped / "
              f"unstable: {flags[0]} / {flags[1]} / {flags[2]}; peak forces {np.round(readings[600].forces_N, 4)} N; "
              f"largest relative difference from cold solves {diff:.1e}")


if __name__ == "__main__":
    main()
