"""Generate examples/markers_36mm.csv: a camera frame of 12 front-beam markers from the continuum reference.

The reference finger (quick mesh) is pushed 6 mm by a pad centred at 36 mm,
midway between contact nodes 4 and 5 (no beam node there); its deformed P2
field is interpolated at 12 material points on the front beam's centre line
and Gaussian noise of 0.05 mm (seed 7) is added to each component. The
pad's reaction, the true force, is printed and written in the file's
first line (a comment).
Run: python examples/make_marker_file.py [OUT.csv]
"""

import sys
from pathlib import Path

import numpy as np

from corot.markers import write_markers
from geometry import FinRayDesign
from reference_fem import build_mesh
from validation.studies.markers import (
    StudyCase,
    front_markers,
    sample_field,
    solve_case,
)

HEIGHT, PUSH, SIGMA, SEED = 36e-3, 6e-3, 0.05e-3, 7


def main(out=None):
    out = Path(__file__).with_name("markers_36mm.csv") if out is None else Path(out)
    design = FinRayDesign()
    mesh = build_mesh(design, quick=True)
    sol = solve_case(mesh, StudyCase((HEIGHT,), (PUSH,), "example"))
    markers = front_markers(design, 12, SIGMA)
    clean = sample_field(mesh, sol["u"][0], markers.material_points(design))
    noisy = clean + np.random.default_rng(SEED).normal(0.0, SIGMA, clean.shape)
    write_markers(markers.with_observations(noisy), out)
    force = float(sol["forces"][0, 0])
    text = out.read_text()
    out.write_text(f"# reference (quick mesh): pad at {HEIGHT * 1e3:g} mm pushed {PUSH * 1e3:g} mm carries "
                   f"{force:.6f} N; noise sigma {SIGMA * 1e3:g} mm, seed {SEED}\n" + text)
    print(f"wrote {out}: true force {force:.6f} N at {HEIGHT * 1e3:g} mm")
    return out, force


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
