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
    assert np.allclose(back.displacements_m[:, 0], [4e-3, 8e-3], rtol=1e-3)
    assert "node 3" in capsys.readouterr().out
