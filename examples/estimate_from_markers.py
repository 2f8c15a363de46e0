"""Contact force and height from a camera frame of markers: corot.estimate on examples/markers_36mm.csv.

The file (made by examples/make_marker_file.py from the continuum reference)
holds 12 markers on the front beam, their observed displacements and
standard deviations (0.05 mm). The estimator fits the calibrated beam model
and chooses the number of contacts itself. The same from the shell:
    finray estimate --markers examples/markers_36mm.csv
Run: python examples/estimate_from_markers.py
"""

from pathlib import Path

from corot import Finger
from corot.estimate import MarkerEstimator
from corot.markers import read_markers
from geometry import FinRayDesign


def main(path=None):
    path = Path(__file__).with_name("markers_36mm.csv") if path is None else Path(path)
    design = FinRayDesign()
    markers = read_markers(path, design)
    estimator = MarkerEstimator(Finger(design), markers)
    est = estimator.update(markers.disp_m, markers.sigma_m)
    print(est)
    return est


if __name__ == "__main__":
    main()
