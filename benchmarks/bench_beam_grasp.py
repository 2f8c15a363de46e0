"""The beam model's grasp (corot.grasp.solve_beam_grasp): warm time per grasp.

Two mirrored Table I fingers at 50 mm opening close by 6 mm on a cylinder r 20 mm centred at 40 mm
height (μ_f 0.3), the object released, then (optionally) pulled out along the fingers until it leaves
them. Each case is timed warm (the models and faces built by a first call), best of 3, and printed with
its Newton iterations and Uzawa augmentations; the mirror-symmetric grasp both on one finger (the
default) and on both (``symmetry=False``). Target (issue 30): <= 50 ms warm per grasp. Not a test.
Run: python benchmarks/bench_beam_grasp.py
"""

from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from corot.grasp import BeamGraspCase, BeamGraspControls, solve_beam_grasp  # noqa: E402
from geometry.gripper import Gripper  # noqa: E402
from geometry.obstacles import Cylinder, Pose  # noqa: E402


def _time(gripper, obstacle, case, controls, symmetry, reps=3):
    best, res = float("inf"), None
    for _ in range(reps):
        t = time.perf_counter()
        res = solve_beam_grasp(gripper, obstacle, case, controls, symmetry=symmetry)
        best = min(best, time.perf_counter() - t)
    return best, res


def main():
    g, ob = Gripper(opening_m=0.05), Cylinder(0.02)
    ctl = BeamGraspControls(max_pull_m=0.06)
    solve_beam_grasp(g, ob, BeamGraspCase(6e-3, Pose((0.0, 0.04)), 0.3, pull=False), ctl)  # build the models
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f} (timings under that load)")
    for pull in (False, True):
        for mu in (0.0, 0.3):
            case = BeamGraspCase(6e-3, Pose((0.0, 0.04)), mu, pull=pull)
            for symmetry in (True, False):
                dt, r = _time(g, ob, case, ctl, symmetry, reps=3 if not pull else 1)
                what = "close+release+pull" if pull else "close+release"
                po = "-" if r.pull_out_N is None else f"{r.pull_out_N:.4f} N"
                print(f"{what:19s} mu_f {mu:.1f} {'one finger (mirror)' if symmetry else 'both fingers      '}: "
                      f"{dt * 1e3:8.1f} ms warm, {r.n_iter:4d} Newton iterations, {r.n_uzawa:3d} augmentations, "
                      f"grip {r.grip_force_N:.4f} N, pull-out {po}")


if __name__ == "__main__":
    main()
