"""A finger design from a file: the paper's finger in a material twice as stiff.

``design_stiff.json`` is the paper's Table I finger with E = 40 MPa instead of 20 MPa; every CLI
command takes it with ``--design examples/design_stiff.json``. Pushing the same displacements needs
forces in proportion to E.

Run: python examples/design_file.py
"""

from pathlib import Path

from corot import from_design, sense
from corot import PathControls
from geometry import FinRayDesign

DESIGN = Path(__file__).with_name("design_stiff.json")


def main():
    stiff = FinRayDesign.load(DESIGN)
    paper = FinRayDesign()
    forces = {}
    for name, design in (("paper", paper), ("stiff", stiff)):
        model = from_design(design, mesh="dense", length_model="rigid", mu=0.387, shear=True)
        res = sense(model, labels=[4, 6], disp=[5e-3, 5e-3], controls=PathControls.of(n_inc=2, tol=1e-10))
        if not res.converged:
            raise RuntimeError(res.message)
        forces[name] = res.forces_N
        print(f"{name}: E = {design.E / 1e6:g} MPa, forces at nodes 4 and 6 for 5 mm: {res.forces_N} N")
    return forces


if __name__ == "__main__":
    main()
