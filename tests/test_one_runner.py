"""One cell, one answer: ``finray tables`` and ``finray designs`` make the same beam force and the same
reference jobs (so one cache entry, one reference outcome) for the same cell.

Both studies are run for real up to the runner, which is replaced by one that records the jobs it is given
and answers each with a plausible stand-in outcome (the reference's solve is not what is tested here, its
plumbing is). The cell is one row of the design family's cases of the default design, handed to
``finray tables`` as a case file of its own.
"""
from __future__ import annotations

import numpy as np

from corot.spec import DEFAULT
from geometry import FinRayDesign
from validation.cases import Table
from validation.family import DesignFamily, FamilyDesign, design_cases
from validation.records import ReferenceOutcome
from validation.run import executor
from validation.run.jobs import code_version
from validation.run.pipeline import ModelRun, RunConfig, evaluate
from validation.studies import designs as designs_study


def _recording_runner(monkeypatch):
    seen = []

    def fake_run(self, jobs, desc=""):
        out = []
        for job in jobs:
            seen.append(job)
            path = np.asarray(job.path, float)
            if job.loading == "disp":  # a stiffness of 100 N/m at every pad
                out.append(ReferenceOutcome((100.0 * path).tolist(), path.tolist(), True, "ok",
                                            n_reached=len(path)))
            else:
                out.append(ReferenceOutcome(path.tolist(), (path / 100.0).tolist(), True, "ok",
                                            n_reached=len(path)))
        return out

    monkeypatch.setattr(executor.Runner, "run", fake_run)
    return seen


def test_a_cell_has_one_beam_force_and_one_reference_job_in_tables_and_designs(tmp_path, monkeypatch):
    design = FinRayDesign()
    row = [r for r in design_cases(design).rows if r.nodes == (5,)][0]
    config = RunConfig(design=design, quick=True, progress=False)
    spec = config.inherit(DEFAULT)

    seen = _recording_runner(monkeypatch)
    recs = evaluate(config, [Table("II", "", (row,))], [ModelRun(spec)])
    tables_jobs = {j.key(code_version()) for j in seen}
    tables_F = np.array([r.F_corot_N for r in recs])

    seen.clear()
    family = DesignFamily(designs=(FamilyDesign("default", "training", design, {}),), source="test")
    result = designs_study.run_family(config, family, spec, spec, tmp_path, with_e=True)
    designs_jobs = {j.key(code_version()) for j in seen}
    cells = [c for c in result.cells if c.nodes == "5"]

    assert len(tables_jobs) == 2  # the row's displacement path and its force job
    assert tables_jobs <= designs_jobs  # the same jobs: one cache entry, one reference outcome
    assert len(cells) == len(row.columns)
    np.testing.assert_array_equal([c.F_new_N for c in cells], tables_F)  # the same beam force, bit for bit
