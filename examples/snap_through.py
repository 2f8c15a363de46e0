"""An indenter pushed past the tip's fold: the finger snaps, and the sensor says in which sample.

Contact points 8 and 9 are pressed together to 10 mm in 0.5 mm samples. At
about 8.1 mm the finger's connected path folds (docs/snap.md); the update of
that sample follows the path by arc length to the post-snap branch, reports
``snapped`` with the displacement it snapped at and the force drop, and the
samples after it are ``post_snap``.
Run: python examples/snap_through.py [snap.png]
"""

import sys

import numpy as np

from corot import Sensor, from_design
from geometry import FinRayDesign


def main(plot=None):
    model = from_design(FinRayDesign())  # the packaged calibrated default (finray sense's)
    sensor = Sensor(model, labels=[8, 9])
    samples = np.arange(1, 21) * 0.5e-3
    readings = [sensor.update([d, d]) for d in samples]
    for d, r in zip(samples, readings):
        if r.snapped:
            print(f"sample at {d * 1e3:.1f} mm: snapped at {np.round(r.snap_disp_m * 1e3, 4).tolist()} mm, "
                  f"forces now {np.round(r.forces_N, 4).tolist()} N")
    print(f"at {samples[-1] * 1e3:.1f} mm: forces {np.round(readings[-1].forces_N, 4).tolist()} N "
          f"({'post-snap branch' if readings[-1].post_snap else 'no snap'})")
    if plot:
        _plot(samples, readings, plot)
    return samples, readings


def _plot(samples, readings, path):
    """The sampled forces against the push, the snapping sample marked."""
    import matplotlib.pyplot as plt

    forces = np.array([r.forces_N for r in readings])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k, label in enumerate(readings[0].labels):
        ax.plot(samples * 1e3, forces[:, k], marker="o", label=f"contact point {label}")
    for d, r in zip(samples, readings):
        if r.snapped:
            ax.axvline(r.snap_disp_m[0] * 1e3, color="grey", ls="--", lw=1, label="snapped here")
    ax.set(xlabel="push of both contact points [mm]", ylabel="force [N]", title="pressed past the tip's fold")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
