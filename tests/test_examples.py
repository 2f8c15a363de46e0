"""Examples are executable and pinned: each is run and checked against an independent fact."""

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_sense_two_nodes_example_round_trips(capsys):
    result, back = load("sense_two_nodes").main()
    assert result.converged and back.converged
    # the forces it prints push the finger back to the displacements it started from
    assert np.allclose(back.displacements_m[:, 0], [4e-3, 8e-3], rtol=0, atol=1e-9)  # m: converged to round-off
    assert "node 3" in capsys.readouterr().out


def test_stream_sensor_example_matches_force_control(capsys):
    from corot import from_design, push
    from geometry import FinRayDesign

    samples, readings = load("stream_sensor").main()
    assert len(readings) == len(samples) and all(r.converged for r in readings)
    # the held forces, pushed back by force control (an independent solve), give the held displacements
    held = readings[35]
    back = push(from_design(FinRayDesign()), held.labels, held.forces_N)
    assert np.allclose(back.displacements_m[:, 0], held.displacements_m, rtol=0, atol=1e-9)  # m
    # the release ends at the unloaded finger: zero force to round-off
    assert np.abs(readings[-1].forces_N).max() < 1e-9  # N
    assert "held at" in capsys.readouterr().out
