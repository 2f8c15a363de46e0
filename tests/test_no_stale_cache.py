"""No cached result outlives the code that produced it: every study cache is keyed by ``code_version()``.

Each study's cache is filled under one code version; with the same version the entry is served (the solver is
not called), and after a change of the code version (monkeypatched, as an edit to ``reference_fem/`` would
change it) the same call recomputes: the solver is called again. The runner's own keys are covered by
``tests/test_validation_runner.py`` (an edit to a reference file misses the cache).
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from geometry import FinRayDesign
from validation.run import jobs
from validation.studies import depth_cases, grasp, markers


class Recomputed(Exception):
    """Raised by a stand-in solver: the study asked for a new solve instead of serving its cache."""


def _solver(*_args, **_kwargs):
    raise Recomputed


@pytest.fixture
def version(monkeypatch):
    """Set the code version seen by every study key (``jobs.record_key`` reads ``jobs.code_version``)."""

    def use(tag: str) -> None:
        monkeypatch.setattr(jobs, "code_version", lambda roots=None: tag)

    return use


def test_record_key_depends_on_code_version(version):
    version("a")
    ka = jobs.record_key({"case": 1})
    version("b")
    assert jobs.record_key({"case": 1}) != ka
    assert jobs.record_key({"case": 1}) == jobs.record_key({"case": 1})  # and on nothing else that varies


def test_marker_study_fields_recompute_after_a_code_change(tmp_path, version, monkeypatch):
    mesh = SimpleNamespace(n_vertex=10, mesh_size=1e-3, design=FinRayDesign(), points=np.zeros((3, 2)))
    case = markers.StudyCase((0.03,), (2e-3,), "single at 30 mm")
    version("a")
    entry = tmp_path / f"{markers._key(mesh, case)}.npz"
    np.savez_compressed(entry, forces=np.ones((1, 1)), disp=np.full((1, 1), 2e-3), u=np.zeros((1, 4)),
                        message=np.array("cached"), wall=0.0)
    monkeypatch.setattr(markers, "solve_reference", _solver)
    assert markers.solve_case(mesh, case, cache_dir=tmp_path)["message"] == "cached"  # same code: served
    version("b")
    with pytest.raises(Recomputed):
        markers.solve_case(mesh, case, cache_dir=tmp_path)


def test_3d_dataset_parts_recompute_after_a_code_change(tmp_path, version, monkeypatch):
    case = depth_cases.training_cases()[0]
    mesh = depth_cases.COARSE
    version("a")
    part = tmp_path / f"{depth_cases._key(case, mesh)}.json"
    part.write_text(json.dumps({"cached": True}))
    monkeypatch.setattr(depth_cases, "solve_case", _solver)
    assert depth_cases._cached(case, mesh, tmp_path)["cached"] is True  # same code: served
    version("b")
    with pytest.raises(Recomputed):
        depth_cases._cached(case, mesh, tmp_path)


def test_grasp_records_recompute_after_a_code_change(tmp_path, version, monkeypatch):
    design = FinRayDesign()
    case = grasp.study_cases(design, quick=True)[0]
    mesh = SimpleNamespace(n_vertex=10)
    version("a")
    grasp.DiskCache(tmp_path).put_record(grasp._key(design, case, mesh), {"cached": True})
    monkeypatch.setattr(grasp, "reference_grasp", _solver)
    assert grasp.reference_record(design, case, mesh, cache_dir=tmp_path)["cached"] is True
    version("b")
    with pytest.raises(Recomputed):
        grasp.reference_record(design, case, mesh, cache_dir=tmp_path)


def test_every_study_cache_is_keyed_by_record_key():
    """A source guard: no study or fit module hashes a key of its own (it would miss the code version)."""
    root = Path(__file__).resolve().parents[1] / "validation"
    own = [p.relative_to(root).as_posix() for p in sorted(root.rglob("*.py"))
           if p.parent.name in ("studies", "fit") and "hashlib" in p.read_text()]
    assert own == [], f"study modules hashing their own cache keys (use validation.run.jobs.record_key): {own}"
