"""A gripper's control loop: contact forces streamed from measured displacements with corot.Sensor.

The finger is pressed at contact points 3 and 6, held, and released; each
sample is one warm-started update from the previous equilibrium.
Run: python examples/stream_sensor.py
"""

import numpy as np

from corot import Sensor, from_design
from geometry import FinRayDesign


def main():
    model = from_design(FinRayDesign())  # the packaged calibrated default (finray sense's)
    sensor = Sensor(model, labels=[3, 6])
    press = np.linspace(0.0, 6e-3, 30)
    samples = np.concatenate([press, np.full(10, 6e-3), press[::-1]])
    readings = [sensor.update([d, 0.5 * d]) for d in samples]
    peak = readings[35]
    print(f"held at {peak.displacements_m * 1e3} mm: forces {peak.forces_N} N ({peak.message})")
    return samples, readings


if __name__ == "__main__":
    main()
