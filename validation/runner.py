"""Reference solves as cached, parallel jobs (local processes or a Dask cluster).

A *job* is one reference path: a design, a mesh, loaded pads and a path of
force or displacement waypoints. Its result is cached on disk under a key
made from all of these and the reference code version, written atomically
(temporary file, then ``os.replace``), so an interrupted run resumes and no
job is computed twice.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ReferenceJob", "DiskCache", "run_reference_job", "run_jobs", "code_version", "default_cache_dir"]

log = logging.getLogger(__name__)


def code_version() -> str:
    """Hash of the reference solver's source: results of older code are not reused."""
    import reference_fem

    h = hashlib.sha256()
    root = Path(reference_fem.__file__).parent
    for p in sorted(root.glob("*.py")):
        if p.name == "cli.py":  # the command line does not change results
            continue
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def default_cache_dir() -> Path:
    return Path(os.environ.get("FINRAY_CACHE", Path.home() / ".cache" / "finray"))


@dataclass(frozen=True)
class ReferenceJob:
    """One reference path. ``path`` is (n_way, n_pad) in N (force) or m (disp)."""

    design: dict
    quick: bool
    mesh_size: float | None
    nodes: tuple
    loading: str
    path: tuple
    material: str = "neo-hookean"
    plane: str = "stress"
    contact: str = "point"
    rtol: float = 1e-6
    max_iter: int = 40
    max_cutbacks: int = 6
    max_substeps: int = 60
    guide_disp: tuple | None = None  # force jobs: pad displacements approached before each force waypoint

    def key(self, version: str) -> str:
        blob = json.dumps({**self.__dict__, "version": version}, sort_keys=True, default=float)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]


class DiskCache:
    """JSON results keyed by job, one file each, written atomically."""

    def __init__(self, directory: str | Path | None):
        self.dir = None if directory is None else Path(directory)
        if self.dir is not None:
            self.dir.mkdir(parents=True, exist_ok=True)

    def get(self, key: str):
        if self.dir is None:
            return None
        f = self.dir / f"{key}.json"
        try:
            return json.loads(f.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def put(self, key: str, value: dict) -> None:
        if self.dir is None:
            return
        fd, tmp = tempfile.mkstemp(dir=self.dir, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump(value, fh)
        os.replace(tmp, self.dir / f"{key}.json")


_MESHES: dict = {}  # per-process memo of built meshes (pure function of its key)


def _mesh(design_dict, quick, mesh_size, contact):
    from geometry import FinRayDesign
    from reference_fem import build_mesh

    key = (json.dumps(design_dict, sort_keys=True), quick, mesh_size, contact)
    if key not in _MESHES:
        _MESHES.clear()
        _MESHES[key] = build_mesh(FinRayDesign.from_dict(design_dict), mesh_size=mesh_size, quick=quick,
                                  contact=contact)
    return _MESHES[key]


def run_reference_job(job: ReferenceJob) -> dict:
    """Solve one job; a plain dict (JSON-able) with NaN for anything not reached."""
    from reference_fem import solve_reference

    mesh = _mesh(job.design, job.quick, job.mesh_size, job.contact)
    kw = dict(material=job.material, plane=job.plane, contact=job.contact, rtol=job.rtol, max_iter=job.max_iter,
              max_cutbacks=job.max_cutbacks, max_substeps=job.max_substeps, keep_field=False)
    path = np.asarray(job.path, float)
    if job.loading == "force":
        if job.guide_disp is not None:
            kw["guide_disp"] = np.asarray(job.guide_disp, float)
        res = solve_reference(mesh, list(job.nodes), force=path, **kw)
    else:
        res = solve_reference(mesh, list(job.nodes), disp=path, **kw)
    return {
        "forces_N": np.asarray(res.forces_N, float).tolist(),
        "displacements_m": np.asarray(res.displacements_m, float).tolist(),
        "converged": bool(res.converged),
        "message": res.message,
        "n_reached": int(res.n_reached),
        "n_dof": int(res.n_dof),
        "n_elem": int(res.n_elem),
        "wall_time_s": float(res.wall_time_s),
        "mesh_size_m": float(res.mesh_size),
    }


def _progress(total, desc, enabled):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="job", leave=False)


def run_jobs(jobs, n_jobs: int = 1, scheduler: str | None = None, cache_dir=None, progress: bool = True,
             desc: str = "reference") -> list[dict]:
    """Run ``jobs`` (cached), in order of the input; returns one result dict per job.

    ``scheduler``: address of a Dask distributed scheduler (``tcp://host:8786``)
    to submit the uncached jobs to; otherwise ``n_jobs`` local processes.
    """
    version = code_version()
    cache = DiskCache(cache_dir)
    results: list = [None] * len(jobs)
    todo = []
    for i, job in enumerate(jobs):
        hit = cache.get(job.key(version))
        if hit is not None:
            results[i] = hit
        else:
            todo.append(i)
    log.info("%d jobs: %d cached, %d to run", len(jobs), len(jobs) - len(todo), len(todo))
    if not todo:
        return results
    bar = _progress(len(todo), desc, progress)

    def done(i, value):
        results[i] = value
        cache.put(jobs[i].key(version), value)
        bar.update(1)

    try:
        if scheduler:
            from distributed import Client, as_completed as dask_completed

            with Client(scheduler) as client:
                futures = {client.submit(run_reference_job, jobs[i], pure=False): i for i in todo}
                for fut in dask_completed(futures):
                    done(futures[fut], fut.result())
        elif n_jobs <= 1 or len(todo) == 1:
            for i in todo:
                done(i, run_reference_job(jobs[i]))
        else:
            import multiprocessing as mp

            old = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
            os.environ.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
            try:
                with ProcessPoolExecutor(max_workers=n_jobs, mp_context=mp.get_context("spawn")) as pool:
                    futures = {pool.submit(run_reference_job, jobs[i]): i for i in todo}
                    for fut in as_completed(futures):
                        done(futures[fut], fut.result())
            finally:
                for k, v in old.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
    finally:
        bar.close()
    return results
