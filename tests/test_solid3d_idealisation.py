"""The idealisation study's arithmetic and its command line (no 3D solves here)."""

import numpy as np
import pytest

from validation import cli
from validation.studies.idealisation import best_factor


def test_best_factor_recovers_a_uniform_modulus_factor():
    r = np.array([[1.12, 1.12], [1.12, np.nan]])
    s, left = best_factor(r)
    assert s == pytest.approx(1.12, rel=1e-12) and left == pytest.approx(0.0, abs=1e-12)


def test_best_factor_is_the_geometric_mean_and_reports_the_worst_case():
    r = np.array([1.0, 1.21])
    s, left = best_factor(r)
    # exp(mean log r) = sqrt(1.21) = 1.1; the worst 2D error s/r - 1 is +10 % (at r = 1)
    assert s == pytest.approx(1.1, rel=1e-12) and left == pytest.approx(0.1, rel=1e-12)


def test_bad_layer_count_is_one_line_and_exit_2(tmp_path, capsys):
    assert cli.main(["idealisation", "--out", str(tmp_path), "--layers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--layers must be at least 1" in err and len(err.splitlines()) == 1


def test_reference_3d_rejects_plane_strain(capsys):
    assert cli.main(["reference", "--node", "5", "--disp", "2mm", "--quick", "--3d", "--plane-strain"]) == 2
    assert "--3d takes neither" in capsys.readouterr().err


def test_edge_layer_width_is_recovered_from_exact_mixes():
    from validation.studies.idealisation import (
        DESIGNS,
        Spot,
        SpotForces,
        edge_layer_width,
    )

    delta = 1.7e-3  # [m]; the default design's b = 20 mm gives a plane-stress share 2δ/b = 0.17
    phi = 2 * delta / DESIGNS["default"].b
    results, spots = {}, []
    for node, fs, fe in ((2, np.array([1.0, 2.0]), np.array([1.2, 2.3])), (5, np.array([0.5, 0.9]), np.array([0.6, 1.1]))):
        sp = Spot("default", node, (2e-3, 6e-3))
        spots.append(sp)
        for kind, f in (("stress", fs), ("strain", fe), ("3d", (1 - phi) * fe + phi * fs)):
            results[sp, kind] = SpotForces(sp, kind, f, True, "", 0.0, 0)
    assert edge_layer_width(results, spots) == pytest.approx(delta, rel=1e-12)
