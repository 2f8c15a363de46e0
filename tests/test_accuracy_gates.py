"""CI accuracy gates on the quick reference mesh (thresholds in validation/data/gates.json).

The beam model is calibrated here against the reference (Table II force
errors, nodes 2-8, by displacement loading), then evaluated with the
paper's displacement metric (the reference loaded by the beam forces). The
Table II gate, the held-out Table III gate and the exact multi-node reach
run in the default suite, and so does Table IV's mean over the cells that
converge (its gate also asks for all of them); the Table II gate must fail
for a model whose modulus is off by 10 %. The full gates over Tables II-IV
run with ``--runslow``, every cell included: past the tip's critical
points both models give the state after the snap (docs/snap.md).
"""

import dataclasses
import os

import numpy as np
import pytest

from corot import sense
from corot import PathControls
from validation.cases import Table, load_cases
from validation.fit.calibration import calibrate
from validation.gates import check_gates, load_thresholds, paper_reproduction_gate
from validation.paper import PAPER_MODEL, paper_error
from validation.run.pipeline import (
    ModelRun,
    RunConfig,
    evaluate,
    reference_by_displacement,
)


def _config(tmp_path_factory):
    # FINRAY_TEST_CACHE reuses reference results between local runs; CI starts empty.
    # Pads, as in the tables: a point load is not mesh-converged at large forces (at nodes 1+2+3 pushed
    # 10 mm its quick-mesh path folds at 8.47 mm, while the pads' path passes; docs/accuracy.md, Known limits)
    cache = os.environ.get("FINRAY_TEST_CACHE") or tmp_path_factory.mktemp("cache")
    return RunConfig(quick=True, n_jobs=2, progress=False, cache_dir=cache, contact="pad")


def evaluate_rows(config, rows, variants, disp_results):
    """Records of ``rows`` (one table) for each variant, exact method."""
    return evaluate(config, [Table(rows[0].table, "", tuple(rows))], [ModelRun(v) for v in variants],
                    disp_results=disp_results)


@pytest.fixture(scope="module")
def table2(tmp_path_factory):
    config = _config(tmp_path_factory)
    cases = load_cases()
    rows = cases.table("II").rows
    disp = reference_by_displacement(config, rows)
    cals = calibrate(config.design, rows, disp)
    best = cals[0].spec()
    records = evaluate_rows(config, rows, [best], disp_results=disp)
    return dict(config=config, rows=rows, disp=disp, cals=cals, best=best, records=records)


def _gate(records, model, name, tables=("II",)):
    return {g.name: g for g in check_gates(records, model, tables=tables)}[name]


def test_reference_displacement_paths_reach_10mm_at_every_node_but_the_tip(table2):
    bad = [v.message for k, v in table2["disp"].items() if not v.converged and k[0] != (9,)]
    assert not bad, bad


def test_the_tip_path_folds_where_the_beam_model_buckles(table2):
    # pushing node 9 the continuum's connected path folds a little past 9 mm (the lowest crossbeam and
    # the back beam's base segment buckle) and snaps; the calibrated beam model finds its fold at the
    # same push, independently: the two must agree
    ref = next(v for k, v in table2["disp"].items() if k[0] == (9,))
    assert ref.converged and ref.stable and ref.snaps, ref.message
    D_ref = ref.snaps[0].displacement_from[0]
    model = table2["best"].build(table2["config"].design)
    beam = sense(model, [9], [10e-3], controls=PathControls.of(n_inc=20))
    if model.fd_tangent:  # literal Eq. 6 cuts: no strain energy, not continued past the singular point
        assert not beam.converged and ("bifurcation" in beam.message or "limit point" in beam.message)
        D_beam = beam.solve.lam * 10e-3
    else:  # past its fold the beam model follows its path on by arc length to a post-snap state (docs/snap.md)
        assert beam.converged and beam.post_snap, beam.message
        D_beam = beam.critical_points[0].displacement[0]
    assert 8.5e-3 < D_ref < 10e-3
    assert abs(D_beam / D_ref - 1) < 0.01, (D_beam, D_ref)


def test_calibration_picks_the_model_with_the_smallest_force_error(table2):
    best = table2["cals"][0]
    assert best.rms_force_error_pct < 1.0  # relative force error over nodes 2-8, 2-10 mm
    assert all(best.rms_force_error_pct <= c.rms_force_error_pct for c in table2["cals"])


def test_table_II_gate_holds_for_the_calibrated_model(table2):
    gate = _gate(table2["records"], table2["best"].name, "Table II mean |e| [%]")
    assert gate.passed, gate.line()


def test_table_II_gate_fails_when_the_modulus_is_off_by_ten_percent(table2):
    stiff = dataclasses.replace(table2["best"], name="E + 10 %", E_scale=1.1)
    records = evaluate_rows(table2["config"], table2["rows"], [stiff], disp_results=table2["disp"])
    gate = _gate(records, stiff.name, "Table II mean |e| [%]")
    assert not gate.passed
    # a 10 % stiffer model overestimates the forces by 10 %, so the reference moves about 10 % too far
    assert 7.0 < gate.value < 11.0


def test_the_papers_model_against_our_reference_reproduces_its_errors_against_ansys(table2):
    # the paper's own model (its E, no depth law) against the depth-aware reference: its published e
    # (Table II, against Ansys) within the gate's mean difference, every cell of nodes 2-8 present
    paper = ModelRun(PAPER_MODEL, short="paper_mu")
    records = evaluate(table2["config"], [Table("II", "", tuple(table2["rows"]))], [paper],
                       disp_results=table2["disp"])
    gate = paper_reproduction_gate(records)
    assert gate.passed, gate.line()
    # the gate measures the mean distance from the published cells: 2.5 points off fails, 1.5 passes
    for off, passes in ((2.5, False), (1.5, True)):
        moved = [dataclasses.replace(r, error_pct=paper_error(r) + off) for r in records]
        g = paper_reproduction_gate(moved)
        assert g.passed == passes and g.value == pytest.approx(off), g.line()


@pytest.fixture(scope="module")
def table3(table2):
    # held out from the calibration: the adjacent and non-adjacent pairs
    rows = load_cases().table("III").rows
    config = table2["config"]
    disp = reference_by_displacement(config, rows)
    return evaluate_rows(config, rows, [table2["best"]], disp_results=disp)


def test_table_III_gate_holds_for_the_calibrated_model(table2, table3):
    gate = _gate(table3, table2["best"].name, "Table III mean |e| [%]", tables=("III",))
    assert gate.passed, gate.line()


def test_exact_multi_node_control_reaches_its_prescribed_displacements(table2, table3):
    reach = [g for g in check_gates(table3, table2["best"].name, tables=("III",)) if g.name.startswith("exact")]
    assert len(reach) == 1, "no exact-control gate was evaluated"
    assert reach[0].passed, reach[0].line()


def test_table_IV_mean_over_its_converged_cells_holds_for_the_calibrated_model(table2):
    # held out from the calibration like Table III; the gate itself also requires every cell, which
    # fails at 7+8+9 @ 10 mm (test_all_gates_on_tables_II_to_IV): here the accuracy of the cells that
    # exist, and that every missing one says why (a named singular point of the beam model's path)
    rows = load_cases().table("IV").rows
    config = table2["config"]
    disp = reference_by_displacement(config, rows)
    records = [r for r in evaluate_rows(config, rows, [table2["best"]], disp_results=disp)
               if not r.excluded_from_average]
    errors = np.array([r.error_pct for r in records], float)
    ok = np.isfinite(errors)
    assert ok.sum() >= 0.9 * len(errors)
    assert np.mean(np.abs(errors[ok])) <= load_thresholds()["table_mean_abs_error_max_pct"]["IV"]
    for r in records:
        if not np.isfinite(r.error_pct):
            assert "bifurcation" in r.reason or "limit point" in r.reason, r.reason


@pytest.mark.slow
def test_all_gates_on_tables_II_to_IV(tmp_path_factory):
    # every cell of Tables II-IV converges in both models, the three tip cases past their snap
    # (docs/snap.md), with no list of exceptions (validation/gates.py)
    config = _config(tmp_path_factory)
    cases = load_cases()
    rows = [r for t in cases.tables for r in t.rows]
    disp = reference_by_displacement(config, rows)
    best = calibrate(config.design, cases.table("II").rows, disp)[0].spec()
    records = evaluate(config, cases.tables, [ModelRun(best)], disp_results=disp)
    gates = check_gates(records, best.name)
    assert all(g.passed for g in gates), "\n".join(g.line() for g in gates)
