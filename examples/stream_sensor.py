"""A gripper's control loop: contact forces streamed from measured displacements with corot.Sensor.

The finger is pressed at contact points 3 and 6, held, and released; each
sample is one warm-started update from the previous equilibrium.
Run: python examples/stream_sensor.py [forces.png]
"""

import sys

import numpy as np

from corot import Sensor, from_design
from geometry import FinRayDesign


def main(plot=None):
    model = from_design(FinRayDesign())  # the packaged calibrated default (finray sense's)
    sensor = Sensor(model, labels=[3, 6])
    press = np.linspace(0.0, 6e-3, 30)
    samples = np.concatenate([press, np.full(10, 6e-3), press[::-1]])
    readings = [sensor.update([d, 0.5 * d]) for d in samples]
    peak = readings[35]
    print(f"held at {peak.displacements_m * 1e3} mm: forces {peak.forces_N} N ({peak.message})")
    if plot:
        _plot(readings, plot)
    return samples, readings


def _plot(readings, path):
    """The two streamed contact forces against the sample index."""
    import matplotlib.pyplot as plt

    forces = np.array([r.forces_N for r in readings])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k, label in enumerate(readings[0].labels):
        ax.plot(forces[:, k], marker=".", label=f"contact point {label}")
    ax.set(xlabel="sample", ylabel="force [N]", title="press, hold, release: one warm update a sample")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
