"""The `reference` and `convergence` subcommands (registered into a parent parser)."""

import argparse
import json

import pytest

from geometry import DesignError
from reference_fem.cli import parse_quantity, register


def _parser():
    p = argparse.ArgumentParser(prog="finray")
    sub = p.add_subparsers(dest="command", required=True)
    register(sub)
    return p


@pytest.mark.parametrize(
    "text,unit,value",
    [("10mm", "m", 10e-3), ("0.5N", "N", 0.5), ("2e-3", "m", 2e-3), ("250um", "m", 250e-6), ("-1.5mN", "N", -1.5e-3)],
)
def test_parse_quantity(text, unit, value):
    assert parse_quantity(text, unit) == pytest.approx(value)


# "10 mm": the documented form has no space (a space between number and unit is refused)
@pytest.mark.parametrize("text", ["10kg", "abc", "1.0.0mm", "nan", "10 mm", "inf"])
def test_parse_quantity_rejects(text):
    with pytest.raises(ValueError):
        parse_quantity(text, "m")


def test_reference_json(capsys):
    args = _parser().parse_args(["reference", "--node", "5", "--disp", "2mm", "--quick", "--json"])
    assert args.func(args) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("nodes", "forces_N", "displacements_m", "converged", "message", "dofs", "elements"):
        assert key in data
    assert data["nodes"] == [5] and data["converged"]
    assert data["displacements_m"][0][0] == pytest.approx(2e-3)
    assert data["forces_N"][0][0] > 0


def test_reference_plane_option_names_the_idealisation_and_orders_the_forces(capsys):
    # the default is the depth law (its f in the JSON); plane stress is softer and plane strain stiffer
    out = {}
    for extra in ([], ["--plane", "stress"], ["--plane-strain"]):
        args = _parser().parse_args(["reference", "--node", "5", "--disp", "2mm", "--quick", "--json", *extra])
        assert args.func(args) == 0
        d = json.loads(capsys.readouterr().out)
        out[d["idealisation"]] = (d["forces_N"][0][0], d["strain_weight"])
    assert set(out) == {"depth", "stress", "strain"}
    assert out["stress"][1] == 0.0 and out["strain"][1] == 1.0 and 0.0 < out["depth"][1] < 1.0
    assert out["stress"][0] < out["depth"][0] < out["strain"][0]
    args = _parser().parse_args(["reference", "--node", "5", "--disp", "2mm", "--quick", "--plane", "stress",
                                 "--plane-strain"])
    with pytest.raises(ValueError, match="disagree"):
        args.func(args)


def test_reference_bad_input_raises_one_line_errors():
    p = _parser()
    args = p.parse_args(["reference", "--node", "11", "--disp", "2mm", "--quick"])
    with pytest.raises(DesignError, match="11"):
        args.func(args)
    args = p.parse_args(["reference", "--node", "5", "--disp", "2mm", "--mesh-size", "0mm"])
    with pytest.raises(ValueError, match="--mesh-size must be a positive length"):
        args.func(args)
    args = p.parse_args(["reference", "--node", "5", "--node", "6", "--disp", "2mm", "--quick"])
    with pytest.raises(ValueError, match="one --force or --disp per --node"):
        args.func(args)
