"""Speed of the sensing path (displacement -> force): the calibrated default, and the dense centre-line finger.

Prints figures for the numpy backend and, when numba is installed, the compiled
one (corot.fast); not a test. Run: python benchmarks/bench_corot.py
Targets: the default model cold (0 -> 10 mm) <= 3 ms, a warm
update <= 0.25 ms; ``finray sense --node 5 --disp 10mm --json`` <= 0.5 s as a
whole process. Last, the tip cases past their snap (docs/snap.md). The machine is shared: figures are the best of repeated runs.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from corot import Sensor, evaluate, from_design, sense  # noqa: E402
from corot.path import PathProblem  # noqa: E402
from corot import PathControls  # noqa: E402
from geometry import FinRayDesign  # noqa: E402


def best_of(fn, repeat=7, number=20):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times), float(np.median(times))


def sensor_update_time(model, labels, start, backend, n=40, repeat=5) -> float:
    """Best of ``repeat`` passes [s per update]: a Sensor from ``start`` [m] on, 0.1 mm more each update."""
    sensor = Sensor(model, labels, controls=PathControls.of(n_inc=1, backend=backend))
    best = np.inf
    for _ in range(repeat):
        sensor.reset()
        sensor.update(start)
        t0 = time.perf_counter()
        for k in range(1, n + 1):
            sensor.update(np.asarray(start) + 1e-4 * k)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main():
    default = from_design(FinRayDesign())
    dense = from_design(FinRayDesign(), mesh="dense", length_model="rigid", mu=0.387, shear=True, axial="linear",
                        contact_point="centre")
    cli_process()
    for model in (default, dense):
        bench(model)
    past_the_snap(default)


def past_the_snap(model):
    """The tip cases at 10 mm, followed by arc length past their folds (docs/snap.md): time, steps, the snap."""
    print(f"=== past the snap (arc-length continuation), {model!r}")
    for labels in ([9], [8, 9], [7, 8, 9]):
        D = [10e-3] * len(labels)
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            r = sense(model, labels, D)
            times.append(time.perf_counter() - t0)
        snap = r.snap
        print(f"nodes {labels} at 10 mm: best {min(times):.2f} s, {r.solve.n_inc} steps, "
              f"{len(r.critical_points)} critical points ({', '.join(cp.kind for cp in r.critical_points)}); "
              f"F = {np.round(r.forces_N, 4).tolist()} N; snapped at "
              f"{np.round(r.snap_displacement_m * 1e3, 4).tolist()} mm, "
              f"{np.round(snap.reactions_before, 4).tolist()} -> {np.round(snap.reactions_after, 4).tolist()} N")


def cli_process():
    """Whole-process time of a one-shot ``finray sense`` (best of 5)."""
    import subprocess

    root = os.path.join(os.path.dirname(__file__), "..")
    env = dict(os.environ, PYTHONPATH=root)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "validation", "sense", "--node", "5", "--disp", "10mm", "--json"],
                       capture_output=True, check=True, cwd=root, env=env)
        times.append(time.perf_counter() - t0)
    print(f"finray sense --node 5 --disp 10mm --json, whole process: best {min(times):.3f} s, "
          f"median {float(np.median(times)):.3f} s")


def bench(model):
    print(f"=== {model!r}")
    u = np.zeros(model.n_dof)
    u[model.fixed] = 0
    t_eval, _ = best_of(lambda: evaluate(model, u), number=200)
    st = evaluate(model, u)
    system = PathProblem.of(model).system
    t_solve, _ = best_of(lambda: system.solve(st.K_t, u), number=200)
    print(f"element evaluation (F_int and K_t of {model.n_elem} elements): {t_eval * 1e6:8.1f} us")
    print(f"banded assemble + solve ({system.n} unknowns, bandwidth {system.kl}): {t_solve * 1e6:8.1f} us")

    import subprocess

    # first call in a fresh process: JIT compile (empty cache) or load from the on-disk cache
    code = ("import time, sys; sys.path.insert(0, %r); from corot import from_design, sense; "
            "from geometry import FinRayDesign; m = from_design(FinRayDesign(), mesh='dense', length_model='rigid', "
            "mu=0.387, shear=True, axial='linear', contact_point='centre'); t0 = time.perf_counter(); "
            "sense(m, [5], [1e-3], n_inc=1, backend='numba'); "
            "print(time.perf_counter() - t0)" % os.path.join(os.path.dirname(__file__), ".."))
    try:
        import numba  # noqa: F401

        backends = ["numpy", "numba"]
        t_first = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout)
        print(f"numba first call in a new process, dense model (compile, or load from the cache): {t_first:6.2f} s")
    except ImportError:
        backends = ["numpy"]
        print("numba is not installed: numpy backend only (pip install finray[fast])")
    cases = [("one node (5), 10 mm", [5], [10e-3]), ("three nodes (2, 5, 8), 2/6/10 mm", [2, 5, 8], [2e-3, 6e-3, 10e-3])]
    for backend in backends:
        print(f"--- backend {backend}")
        for name, labels, D in cases:
            for n_inc in (None, 10):
                c = PathControls(n_inc=2 if n_inc is None else n_inc, backend=backend)
                r = sense(model, labels, D, controls=c)
                best, med = best_of(lambda: sense(model, labels, D, controls=c))
                print(f"full solve, {name}, {r.solve.n_inc} increments{' (the default)' if n_inc is None else ''}: "
                      f"best {best * 1e3:6.2f} ms, median {med * 1e3:6.2f} ms "
                      f"({int(r.solve.n_iter.sum())} corrector iterations)")

        # a control loop: the measured displacement moves by 0.1 mm per frame
        prev = sense(model, [5], [6e-3], controls=PathControls.of(n_inc=2, backend=backend))
        start = prev
        best = np.inf
        for _ in range(5):
            prev = start
            t0 = time.perf_counter()
            iters = 0
            for d in 6e-3 + 1e-4 * np.arange(1, 41):
                prev = sense(model, [5], [d], start=prev, controls=PathControls.of(n_inc=1, backend=backend))
                iters += int(prev.solve.n_iter.sum())
            best = min(best, (time.perf_counter() - t0) / 40)
        print(f"warm update (sense, start=previous), one node, 0.1 mm per frame: {best * 1e3:6.3f} ms per update "
              f"({iters / 40:.1f} corrector iterations each)")
        best = sensor_update_time(model, [5], [6e-3], backend)
        print(f"warm update (corot.Sensor), one node, 0.1 mm per frame: {best * 1e3:6.3f} ms per update")
        prev = sense(model, [2, 5, 8], [2e-3, 4e-3, 6e-3], controls=PathControls.of(n_inc=2, backend=backend))
        t0 = time.perf_counter()
        for k in range(1, 41):
            prev = sense(model, [2, 5, 8], [2e-3 + 1e-4 * k, 4e-3 + 1e-4 * k, 6e-3 + 1e-4 * k], start=prev, controls=PathControls.of(n_inc=1, backend=backend))
        dt = (time.perf_counter() - t0) / 40
        print(f"warm update (sense, start=previous), three nodes, 0.1 mm per frame: {dt * 1e3:6.3f} ms per update")
        best = sensor_update_time(model, [2, 5, 8], [2e-3, 4e-3, 6e-3], backend)
        print(f"warm update (corot.Sensor), three nodes, 0.1 mm per frame: {best * 1e3:6.3f} ms per update")

if __name__ == "__main__":
    main()
