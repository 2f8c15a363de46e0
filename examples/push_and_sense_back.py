"""Force → displacement (push) and back (sense): the two controls are inverses.

A 0.8 N push at node 5 deforms the finger; sensing the displacement that push produced must give
the 0.8 N back, and the deformed finger is drawn with the force.

Run: python examples/push_and_sense_back.py [finger.png]
"""

import sys

from corot import from_design, push, sense
from corot import PathControls
from geometry import FinRayDesign

FORCE = 0.8  # [N] on node 5, into the finger


def main(plot=None):
    model = from_design(FinRayDesign(), mesh="dense", length_model="rigid", mu=0.387, shear=True)
    pushed = push(model, labels=[5], forces=[FORCE], controls=PathControls.of(tol=1e-10))
    ux = pushed.displacements_m[0, 0]
    print(f"push {FORCE} N at node 5: ux = {ux * 1e3:.4f} mm, tip moves "
          f"{pushed.tip_displacement_m[0] * 1e3:.3f} mm, {pushed.tip_displacement_m[1] * 1e3:.3f} mm")
    back = sense(model, labels=[5], disp=[ux], controls=PathControls.of(n_inc=2, tol=1e-10))
    print(f"sense {ux * 1e3:.4f} mm at node 5: {back.forces_N[0]:.6f} N")
    if plot:
        from validation.report.figures import plot_finger

        plot_finger(model, pushed.solve.u, pushed.labels, pushed.forces_N, plot, title="push 0.8 N at node 5")
    return pushed, back


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
