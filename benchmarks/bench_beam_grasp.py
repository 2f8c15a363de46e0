"""The beam model's grasp (corot.grasp.solve_beam_grasp): warm time per grasp.

Two mirrored Table I fingers at 50 mm opening close by 6 mm (waypoints 2, 4, 6 mm) on a cylinder r 20 mm
centred at 40 mm height, frictionless and μ_f 0.3; then (optionally) pulled 5 mm out along the fingers
until the grasp slips. Each case is timed warm (the models and faces built by a first call), best of 3,
and printed with its Newton iterations and Uzawa augmentations; the mirror-symmetric grasp both on one
finger (the default) and on both (``symmetry=False``). Target (issue 30): <= 50 ms warm per grasp.
Timings are of the machine as it is (its load average printed). Not a test.
Run: python benchmarks/bench_beam_grasp.py
"""

from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from corot.grasp import solve_beam_grasp  # noqa: E402
from geometry.gripper import GraspSetup, Gripper  # noqa: E402
from geometry.obstacles import Cylinder  # noqa: E402


def _time(setup, symmetry, reps=3):
    best, res = float("inf"), None
    for _ in range(reps):
        t = time.perf_counter()
        res = solve_beam_grasp(setup, symmetry=symmetry)
        best = min(best, time.perf_counter() - t)
    return best, res


def main():
    g, ob = Gripper(opening_m=0.05), Cylinder(0.02)
    solve_beam_grasp(GraspSetup(obstacle=ob, y_m=0.04, strokes_m=(6e-3,), gripper=g))  # build the models
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f} (timings under that load)")
    for pull in (0.0, 5e-3):
        for mu in (0.0, 0.3):
            setup = GraspSetup(obstacle=ob, y_m=0.04, strokes_m=(2e-3, 4e-3, 6e-3), mu_f=mu, pull_m=pull, gripper=g)
            for symmetry in (True, False):
                dt, r = _time(setup, symmetry)
                what = "close+pull" if pull else "close"
                po = "-" if r.pull_out_N is None else f"{r.pull_out_N:.4f} N"
                print(f"{what:10s} mu_f {mu:.1f} {'one finger (mirror)' if symmetry else 'both fingers      '}: "
                      f"{dt * 1e3:7.1f} ms warm, {r.n_iter:4d} Newton iterations, {r.n_uzawa:3d} augmentations, "
                      f"grip {r.grip_force_N:.4f} N, pull-out {po}")


if __name__ == "__main__":
    main()
