"""Sensing: the contact forces at two nodes of the finger from their displacements.

Pushing node 3 by a small amount while node 7 is held in place, and then the other way round, gives
the finger's 2 × 2 contact stiffness column by column (central differences of a push and a pull,
so that the first nonlinear term cancels). The cross terms are the force one node feels when the
other is pushed; by Maxwell–Betti reciprocity they are equal.

Run: python examples/sense_reciprocity.py
"""

import numpy as np

from corot import from_design, sense
from corot import PathControls
from geometry import FinRayDesign

PUSH = 1e-5  # [m]: small enough that the central difference is the tangent


def main():
    model = from_design(FinRayDesign(), mesh="dense", length_model="rigid", mu=0.387, shear=True)
    K = np.empty((2, 2))
    for j in range(2):
        F = []
        for sign in (1.0, -1.0):
            disp = np.zeros(2)
            disp[j] = sign * PUSH
            res = sense(model, labels=[3, 7], disp=disp, controls=PathControls.of(n_inc=2, tol=1e-12))
            if not res.converged:
                raise RuntimeError(res.message)
            F.append(res.forces_N)
        K[:, j] = (F[0] - F[1]) / (2 * PUSH)
    print("contact stiffness of nodes 3 and 7 [N/m]:")
    print(K)
    print(f"cross terms: {K[0, 1]:.4f} and {K[1, 0]:.4f} N/m")
    return K


if __name__ == "__main__":
    main()
