"""The validation plumbing: metric, cases, cache and resume, local processes and a Dask cluster."""

import json
import os

import numpy as np
import pytest

from corot import BeamSpec
from validation.cases import CaseError, load_cases
from validation.metric import error_ratio, force_error, summarise
from validation.records import ReferenceOutcome
from validation.run import executor, reference
from validation.run import jobs as keys
from validation.run.pipeline import ModelRun, RunConfig, evaluate


def test_error_ratio_is_the_papers_definition():
    # e = (u_ref - D)/D × 100: a reference that moves 9.6 mm under the force estimated for 10 mm is -4 %
    assert error_ratio(9.6e-3, 10e-3) == pytest.approx(-4.0)
    assert force_error(1.05, 1.0) == pytest.approx(5.0)
    s = summarise([-2, -3, -4, -5, -6, np.nan])
    # the paper's Table II row for node 2: A. = 4, SD = 1.41 (population SD of |e|)
    assert s["mean_abs"] == pytest.approx(4.0) and s["sd"] == pytest.approx(1.41, abs=5e-3) and s["n"] == 5
    assert np.isnan(summarise([np.nan])["mean_abs"])


def test_default_cases_are_the_papers_tables():
    cs = load_cases()
    assert [len(t.rows) for t in cs.tables] == [9, 6, 5]
    t3 = cs.table("III")
    assert [r.name for r in t3.rows] == ["2+3", "4+5", "6+7", "8+9", "2+8", "4+7"]
    assert t3.rows[4].column_label(0) == "2/10"
    assert cs.table("IV").rows[3].columns[4] == pytest.approx((10e-3, 6e-3, 2e-3))
    assert [r.excluded_from_average for r in cs.table("II").rows] == [True] + [False] * 7 + [True]
    assert {s.id for s in cs.studies} == {"mesh", "radius"}


def test_user_case_file_errors_name_the_row_and_field(tmp_path):
    f = tmp_path / "c.json"
    f.write_text(json.dumps({"tables": [{"id": "X", "rows": [{"nodes": [3, 12], "columns": [[2, 2]]}]}]}))
    with pytest.raises(CaseError, match=r"table X row 1: 'nodes' must be contact labels 1..9"):
        load_cases(f)
    f.write_text(json.dumps({"tables": [{"id": "X", "rows": [{"nodes": [3], "columns": [[-2]]}]}]}))
    with pytest.raises(CaseError, match="positive displacement"):
        load_cases(f)


@pytest.fixture(scope="module")
def small_job():
    cfg = RunConfig(quick=True)
    return cfg.job([5], "disp", [[1e-3], [2e-3]])


def test_cache_makes_a_second_run_free_and_resumes_after_interruption(tmp_path, small_job, monkeypatch):
    first = executor.run_jobs([small_job], cache_dir=tmp_path, progress=False)[0]
    assert first.converged and len(list(tmp_path.glob("*.json"))) == 1
    assert not list(tmp_path.glob("*.tmp"))  # written atomically

    def boom(job):
        raise AssertionError("a cached job was computed again")

    monkeypatch.setattr(reference, "run_reference_job", boom)
    again = executor.run_jobs([small_job], cache_dir=tmp_path, progress=False)[0]
    assert again.to_json() == first.to_json()
    # a different load case has a different key
    other = RunConfig(quick=True).job([5], "disp", [[1e-3], [2.5e-3]])
    assert other.key(keys.code_version()) != small_job.key(keys.code_version())


def test_dask_cluster_gives_the_same_result_as_a_local_run(tmp_path, small_job):
    distributed = pytest.importorskip("distributed")
    local = executor.run_jobs([small_job], cache_dir=None, progress=False)[0]
    force = RunConfig(quick=True).job([5], "force", local.forces_N * 1.01, start_disp=small_job.path)
    local_f, _ = reference.run_reference_job(force)  # computes its own displacement path
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        remote, remote_f = executor.run_jobs([small_job, force], scheduler=cl.scheduler_address, cache_dir=tmp_path,
                                           progress=False)
    assert np.allclose(remote.forces_N, local.forces_N, rtol=1e-12)
    # the force job got the states of the path from the client (the worker shares no disk)
    assert np.allclose(remote_f.displacements_m, local_f.displacements_m, rtol=1e-12)
    assert len(list(tmp_path.glob("*.json"))) == 2  # results from the cluster are cached too


def test_a_force_beyond_the_references_path_is_named_in_the_na_reason(monkeypatch):
    # the reference is stubbed: by displacement it carries at most 0.01 N at node 5, and by
    # force it does not converge; the beam model's own forces (about 0.4 N at 2 mm) are larger
    from validation.cases import Table

    row = [r for r in load_cases().table("II").rows if r.nodes == (5,)][0]

    def fake_run(self, jobs, desc=""):
        out = []
        for job in jobs:
            n = len(job.path)
            if job.loading == "disp":
                out.append(ReferenceOutcome([[0.002 * (k + 1)] for k in range(n)], [[np.nan]] * n, True, "ok"))
            else:
                out.append(ReferenceOutcome([[np.nan]] * n, [[np.nan]] * n, False, "stalled (stub)"))
        return out

    monkeypatch.setattr(executor.Runner, "run", fake_run)
    config = RunConfig(quick=True, progress=False)
    recs = evaluate(config, [Table("II", "", (row,))], [ModelRun(BeamSpec(name="m", length_model="rigid", mu=0.37))])
    assert len(recs) == len(row.columns)
    for r in recs:
        assert np.isnan(r.error_pct)
        assert "stalled (stub)" in r.reason
        assert "larger than the reference's force at every displacement of this row, at most 0.01 N" in r.reason


def test_a_reference_state_beyond_its_validity_gives_no_error_and_says_why(monkeypatch):
    # the stubbed reference converges, but its states at the row's last column are strained beyond the
    # material law's validity (reference_fem/validity.py): that column gets neither e nor a force error
    from reference_fem.validity import STRAIN_LIMIT
    from validation.cases import Table

    row = [r for r in load_cases().table("II").rows if r.nodes == (5,)][0]
    n_col = len(row.columns)
    strains = [0.1] * (n_col - 1) + [1.5 * STRAIN_LIMIT]

    def fake_run(self, jobs, desc=""):
        out = []
        for job in jobs:
            n = len(job.path)
            disp = [[d[0]] for d in row.columns[:n]]
            out.append(ReferenceOutcome([[0.5 * (k + 1)] for k in range(n)], disp, True, "ok",
                                        max_strain=strains[:n], strain_at_m=[(1e-3, 2e-3)] * n))
        return out

    monkeypatch.setattr(executor.Runner, "run", fake_run)
    config = RunConfig(quick=True, progress=False)
    recs = evaluate(config, [Table("II", "", (row,))], [ModelRun(BeamSpec(name="m", length_model="rigid", mu=0.37))])
    assert np.all(np.isfinite([r.error_pct for r in recs[:-1]])) and not any(r.reason for r in recs[:-1])
    last = recs[-1]
    assert np.isnan(last.error_pct) and np.isnan(last.force_error_pct)
    assert "beyond its validity" in last.reason and "(1.0, 2.0) mm" in last.reason


def test_force_jobs_share_their_rows_displacement_path(tmp_path, monkeypatch):
    from reference_fem import build_mesh, solve_reference

    cfg = RunConfig(quick=True)
    D = [[1e-3], [2e-3]]
    by_disp = executor.run_jobs([cfg.job([5], "disp", D)], cache_dir=None, progress=False)[0]
    F0 = by_disp.forces_N
    jobs = [cfg.job([5], "force", F0 * s, start_disp=D) for s in (1.02, 0.97)]
    calls = []
    real = reference.run_reference_job

    def counting(job, *states, **kw):
        calls.append((job.loading, bool(states) and states[0] is not None))
        return real(job, *states, **kw)

    monkeypatch.setattr(reference, "run_reference_job", counting)
    got = executor.run_jobs(jobs, cache_dir=tmp_path, progress=False)
    # one displacement path (the parent), then both force jobs started from its states
    assert calls == [("disp", False), ("force", True), ("force", True)]
    assert len(list(tmp_path.glob("*.states.npy"))) == 1
    mesh = build_mesh(cfg.design, quick=True, contact=cfg.contact)
    for s, g in zip((1.02, 0.97), got):
        assert g.converged, g.message
        # the same state as guiding the pads to D and releasing them there (an independent route)
        guided = solve_reference(mesh, [5], force=F0 * s, guide_disp=D, contact=cfg.contact, rtol=cfg.rtol,
                                 max_iter=40, max_cutbacks=6, max_substeps=60, keep_field=False)
        assert np.allclose(g.displacements_m, guided.displacements_m, rtol=1e-6)
    # a new variant of the row in a new process: the states come from disk, no path is recomputed
    calls.clear()
    executor.run_jobs([cfg.job([5], "force", F0 * 1.01, start_disp=D)], cache_dir=tmp_path, progress=False)
    assert calls == [("force", True)]


@pytest.mark.parametrize("edited", ["geometry/frame.py", "reference_fem/solver.py", "reference_fem/solid3d/solver.py"])
def test_a_change_in_the_references_code_misses_the_cache(tmp_path, small_job, monkeypatch, edited):
    # the key covers the code that determines a result: copies of geometry/ and reference_fem/ stand in
    # for the installed packages, and one line added to any module of them, a subpackage's included, must
    # make the cached result stale
    import shutil

    import geometry
    import reference_fem

    roots = []
    for pkg in (geometry, reference_fem):
        src = os.path.dirname(pkg.__file__)
        roots.append(shutil.copytree(src, tmp_path / "code" / os.path.basename(src),
                                     ignore=shutil.ignore_patterns("__pycache__")))
    monkeypatch.setattr(keys, "code_version", lambda real=keys.code_version: real(roots))
    calls = []

    def fake(job, *args, **kw):  # a stand-in solve: only whether it runs matters here
        calls.append(job.loading)
        return ReferenceOutcome([[0.1], [0.2]], [[1e-3], [2e-3]], True, "stub"), np.zeros((2, 3))

    monkeypatch.setattr(reference, "run_reference_job", fake)
    cache = tmp_path / "cache"
    executor.run_jobs([small_job], cache_dir=cache, progress=False)
    executor.run_jobs([small_job], cache_dir=cache, progress=False)
    assert calls == ["disp"]  # the second run is a cache hit
    with open(tmp_path / "code" / edited, "a") as fh:
        fh.write("\n# a change in the code\n")
    executor.run_jobs([small_job], cache_dir=cache, progress=False)
    assert calls == ["disp", "disp"]
    # and the result format version is part of the key as well
    monkeypatch.setattr(keys, "RESULT_FORMAT", keys.RESULT_FORMAT + 1)
    executor.run_jobs([small_job], cache_dir=cache, progress=False)
    assert calls == ["disp", "disp", "disp"]


def test_the_runner_keeps_a_bounded_number_of_paths_in_memory(tmp_path, monkeypatch):
    def fake(job, *args, **kw):
        return ReferenceOutcome([[0.1]], [[1e-3]], True, "stub"), np.zeros((1, 3))

    monkeypatch.setattr(reference, "run_reference_job", fake)
    cfg = RunConfig(quick=True)
    r = executor.Runner(cache_dir=None, progress=False, max_states=2)
    jobs = [cfg.job([k], "disp", [[1e-3]]) for k in (2, 3, 4)]
    r.run(jobs)
    assert len(r.states) == 2  # the least recently used path was dropped
    version = keys.code_version()
    assert r.states_of(jobs[0], version) is None and r.states_of(jobs[2], version) is not None


def test_a_figures_reference_field_is_the_state_of_its_table_cell(tmp_path, monkeypatch):
    # the deformed-shape figures start from the row's cached displacement path, as the table's force
    # job does: the same equilibrium (to Newton's tolerance), and no displacement path is solved again
    from validation.cases import Row, Table
    from validation.run.pipeline import reference_fields

    row = Row(table="T", group="single", nodes=(5,), columns=((1e-3,), (2e-3,)), excluded_from_average=False)
    config = RunConfig(quick=True, progress=False, cache_dir=tmp_path)
    model = BeamSpec(name="m", length_model="rigid", mu=0.37)
    r = config.runner()
    records = evaluate(config, [Table("T", "", (row,))], [ModelRun(model)], runner=r)
    calls = []
    real = reference.run_reference_job

    def counting(job, *args, **kw):
        calls.append(job.loading)
        return real(job, *args, **kw)

    monkeypatch.setattr(reference, "run_reference_job", counting)
    ((_, j, beam, outcome),) = reference_fields(config, model, [row], [1], runner=r)
    assert calls == ["force"]
    assert outcome.converged and outcome.field is not None
    cell = records[1]
    assert (cell.case, j) == ("2", 1)
    assert beam.forces_N[0] == pytest.approx(cell.F_corot_N, rel=1e-12)  # the same beam solve
    assert outcome.displacements_m[0, 0] * 1e3 == pytest.approx(cell.u_ref_mm, rel=1e-6)
    n_pt = len(outcome.field["points"])
    assert outcome.field["vertex_displacements"].shape == (n_pt, 2)


def test_finray_tables_runs_the_calibrated_model_the_papers_mu_and_each_studys_variants():
    from validation.fit.calibration import Calibration
    from validation.studies.tables import model_runs

    cases = load_cases()
    cal = Calibration(length_model="rigid", shear=True, mu=0.4, E_scale=1.0, rms_force_error_pct=0.1,
                      max_force_error_pct=0.3, n_cases=35, mu_bound=1.0)
    tables, runs = model_runs(cases, ("II", "mesh"), [cal])
    assert [t.id for t in tables] == ["II", "mesh"]
    assert tables[1].rows == cases.table("II").rows  # the study reuses Table II's rows under its own id
    main, paper_mu, *study = runs
    assert (main.short, main.methods, main.tables, main.spec.mu) == ("calibrated", ("exact", "paper"), ("II",), 0.4)
    assert (paper_mu.short, paper_mu.tables, paper_mu.spec.mu) == ("paper_mu", ("II",), 0.7)
    assert [r.label for r in study] == ["sparse_paper_mu1_stress", "dense_paper_mu0.5_stress"]  # the paper's E
    assert all(r.tables == ("mesh",) for r in study)
    # without a calibration (a case file without Table II) the paper's mu is the main model
    _, runs = model_runs(cases, ("III",), [])
    assert [r.short for r in runs] == ["paper_mu"]


def test_a_force_above_a_folding_paths_largest_force_is_na_at_once_also_from_the_cache(tmp_path):
    # the tip's displacement path folds a little past 9 mm (and is followed through the snap); its largest
    # force up to the fold bounds the force jobs
    cfg = RunConfig(quick=True)
    D = [[8e-3], [10e-3]]
    parent = executor.run_jobs([cfg.job([9], "disp", D)], cache_dir=tmp_path, progress=False)[0]
    assert parent.converged and parent.stable and len(parent.snaps) == 1, parent.message
    assert parent.path_force_limit is not None
    assert parent.path_force_limit >= parent.snaps[0].reactions_before[0] - 1e-9
    assert parent.path_force_limit >= parent.forces_N[0, 0]
    above = [[parent.forces_N[0, 0]], [1.05 * parent.path_force_limit]]
    # a new Runner: the parent's states and its limit come from disk
    got = executor.Runner(cache_dir=tmp_path, progress=False).run([cfg.job([9], "force", above, start_disp=D)])[0]
    assert np.isfinite(got.forces_N[0, 0])  # the 8 mm force is found from its own state
    # the early verdict (solve_reference's force_limit), not the end of a search
    assert "no equilibrium on the connected path" in got.waypoint_message(1)
