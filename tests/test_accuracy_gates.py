"""CI accuracy gates on the quick reference mesh (thresholds in validation/data/gates.json).

The beam model is calibrated here against the reference (Table II force
errors, nodes 2-8, by displacement loading), then evaluated with the
paper's displacement metric (the reference loaded by the beam forces). The
Table II gate, the held-out Table III gate, Table IV's mean over all 75
cells and the exact multi-node reach run in the default suite; the Table II
gate must fail for a model whose modulus is 1 % too high (and, with
``--runslow``, 1 % too low, or whose node-radius factor is 5 % off: the
thresholds are regression bounds about 3x the measured means). The full
gates over Tables II-IV run with ``--runslow``: past the tip's critical
points both models give the state after the snap (docs/snap.md).
"""

import dataclasses
import os

import numpy as np
import pytest

from corot import sense
from corot import PathControls
from corot.spec import PAPER_MU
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


def _negative_control(table2, name, **changes):
    model = dataclasses.replace(table2["best"], name=name, **changes)
    records = evaluate_rows(table2["config"], table2["rows"], [model], disp_results=table2["disp"])
    return _gate(records, model.name, "Table II mean |e| [%]")


def test_table_II_gate_fails_when_the_modulus_is_off_by_one_percent(table2):
    gate = _negative_control(table2, "E + 1 %", E_scale=1.01 * table2["best"].E_scale)
    assert not gate.passed, gate.line()
    # a 1 % stiffer model overestimates the forces by 1 %, so the reference, loaded by them, moves about
    # 1 % too far (by 1 %/(dlnF/dlnu); the finger's path stiffens mildly with the push)
    assert 0.5 < gate.value < 1.5, gate.line()


@pytest.mark.slow
@pytest.mark.parametrize("name, changes", [("E - 1 %", {"E_scale": 0.99}), ("mu + 5 %", {"mu": 1.05}),
                                           ("mu - 5 %", {"mu": 0.95})])
def test_table_II_gate_fails_for_each_realistic_negative_control(table2, name, changes):
    best = table2["best"]
    base = {"E_scale": best.E_scale, "mu": PAPER_MU if best.mu is None else best.mu}
    scaled = {k: v * base[k] for k, v in changes.items()}
    gate = _negative_control(table2, name, **scaled)
    assert not gate.passed, gate.line()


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


def test_table_IV_gate_holds_over_all_75_cells_for_the_calibrated_model(table2):
    # held out from the calibration like Table III: every cell present (the three tip cells past the
    # snap, docs/snap.md), none excused
    rows = load_cases().table("IV").rows
    config = table2["config"]
    disp = reference_by_displacement(config, rows)
    records = [r for r in evaluate_rows(config, rows, [table2["best"]], disp_results=disp)
               if not r.excluded_from_average]
    errors = np.array([r.error_pct for r in records], float)
    missing = [f"{r.nodes} @ {r.case} mm: {r.reason}" for r in records if not np.isfinite(r.error_pct)]
    assert len(errors) == 75 and not missing, missing  # 75 of 75 cells, the tip's past their snap
    assert np.mean(np.abs(errors)) <= load_thresholds()["table_mean_abs_error_max_pct"]["IV"]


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
