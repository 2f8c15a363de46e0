"""Contact forces on a Fin-Ray finger from the displacements of two contact nodes.

Run: python examples/sense_two_nodes.py
"""

from corot import from_design, push, sense
from corot import PathControls
from geometry import FinRayDesign


def main():
    design = FinRayDesign()  # the paper's Table I finger
    model = from_design(design, mesh="dense", length_model="rigid", mu=0.387, shear=True, axial="linear",
                        contact_point="centre")
    result = sense(model, labels=[3, 7], disp=[4e-3, 8e-3])
    for k, f in zip(result.labels, result.forces_N):
        print(f"node {k}: {f:.4f} N")
    back = push(model, result.labels, result.forces_N, controls=PathControls.of(tol=1e-10))
    print("push with those forces gives ux =", back.displacements_m[:, 0])
    return result, back


if __name__ == "__main__":
    main()
