"""Reference solves as cached, parallel jobs (local processes or a Dask cluster).

A *job* is one reference path: a design, a mesh, loaded pads and a path of
force or displacement waypoints. Its result is cached on disk under a key
made from all of these and the reference code version, written atomically
(temporary file, then ``os.replace``), so an interrupted run resumes and no
job is computed twice.

A force job with ``start_disp`` (what the validation pipeline makes) solves
each force waypoint by Newton from the reference's equilibrium at the
displacements ``start_disp[j]``, reached along the displacement path of the
same row. That path is its *parent*, a displacement job whose states (the
reduced unknowns at each waypoint) are kept in memory and cached on disk
beside its result, so one displacement path serves every beam-model
variant of a row: ``run_jobs`` runs the parents first and hands their
states to the force jobs (also to Dask workers, which need no shared disk).
"""

from __future__ import annotations

import dataclasses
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
    start_disp: tuple | None = None  # force jobs: the displacement row whose states start the waypoints

    def key(self, version: str) -> str:
        d = {k: v for k, v in self.__dict__.items() if not (k == "start_disp" and v is None)}
        blob = json.dumps({**d, "version": version}, sort_keys=True, default=float)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]

    def parent(self) -> "ReferenceJob | None":
        """The displacement job whose states start this force job (None if it has none)."""
        if self.loading != "force" or self.start_disp is None:
            return None
        return dataclasses.replace(self, loading="disp", path=self.start_disp, guide_disp=None, start_disp=None)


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

    def get_states(self, key: str):
        """The states array of a displacement job, or None."""
        if self.dir is None:
            return None
        try:
            return np.load(self.dir / f"{key}.states.npy", allow_pickle=False)
        except (FileNotFoundError, ValueError, OSError):
            return None

    def put_states(self, key: str, states: np.ndarray) -> None:
        if self.dir is None:
            return
        fd, tmp = tempfile.mkstemp(dir=self.dir, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            np.save(fh, np.asarray(states, float), allow_pickle=False)
        os.replace(tmp, self.dir / f"{key}.states.npy")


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


_STATES: dict = {}  # per-process memo of displacement-job states, by job key


def _run_group(jobs, states=None, force_limit=None) -> list[dict]:
    """Jobs of one group: force jobs of one parent, or one job without a parent."""
    if jobs[0].parent() is None:
        return [run_reference_job(job) for job in jobs]
    return run_release_group(jobs, states, force_limit)


def path_force_limit(result) -> float | None:
    """The largest force [N] a single pad carries on a displacement path that folds, else None.

    On one pad the force-controlled path is the displacement-controlled path
    up to its first force maximum; where that path folds (``fold_m``), the
    largest force along its accepted substeps bounds every force with an
    equilibrium on the connected path.
    """
    if len(result.nodes) != 1 or not result.fold_m or not len(result.substep_forces_N):
        return None
    return float(np.abs(result.substep_forces_N).max())


def run_release_group(jobs, states=None, force_limit=None) -> list[dict]:
    """Force jobs that share one parent (a row's displacement path), in one process.

    The parent's path is computed once if its ``states`` are not given, and
    each start state's tangent is factorised once for all the jobs
    (``solve_reference(start_cache=...)``).
    """
    jobs = list(jobs)
    if states is None or not _states_fit(jobs[0], states, max(len(j.path) for j in jobs)):
        parent = run_reference_job(jobs[0].parent())
        states, force_limit = parent["_states"], parent.get("path_force_limit")
    cache: dict = {}
    return [run_reference_job(job, states, start_cache=cache, force_limit=force_limit) for job in jobs]


def _states_fit(job: ReferenceJob, states, n_way: int) -> bool:
    from reference_fem.solver import pad_system

    mesh = _mesh(job.design, job.quick, job.mesh_size, job.contact)
    n_red = pad_system(mesh, list(job.nodes), job.contact).n_red
    states = np.asarray(states, float)
    return states.ndim == 2 and states.shape[1] == n_red and len(states) >= n_way


def run_reference_job(job: ReferenceJob, states=None, start_cache: dict | None = None,
                      force_limit: float | None = None) -> dict:
    """Solve one job; a plain dict (JSON-able) with NaN for anything not reached.

    A displacement job's dict also carries ``"_states"`` (its reduced states,
    a numpy array; not JSON). A force job with ``start_disp`` starts from
    ``states`` (the parent's), computing the parent's path itself when they
    are not given or do not fit the pads. ``force_limit`` is the parent's
    ``path_force_limit`` (a single-pad force beyond it is N.A. at once).
    """
    from reference_fem import solve_reference

    mesh = _mesh(job.design, job.quick, job.mesh_size, job.contact)
    kw = dict(material=job.material, plane=job.plane, contact=job.contact, rtol=job.rtol, max_iter=job.max_iter,
              max_cutbacks=job.max_cutbacks, max_substeps=job.max_substeps, keep_field=False)
    path = np.asarray(job.path, float)
    extra = {}
    if job.loading == "force" and job.start_disp is not None:
        if states is None or not _states_fit(job, states, len(path)):
            parent = run_reference_job(job.parent())
            states, start_cache, force_limit = parent["_states"], None, parent.get("path_force_limit")
        res = solve_reference(mesh, list(job.nodes), force=path, start_states=np.asarray(states, float)[: len(path)],
                              start_cache=start_cache, force_limit=force_limit, **kw)
    elif job.loading == "force":
        if job.guide_disp is not None:
            kw["guide_disp"] = np.asarray(job.guide_disp, float)
        res = solve_reference(mesh, list(job.nodes), force=path, **kw)
    else:
        res = solve_reference(mesh, list(job.nodes), disp=path, return_states=True, **kw)
        extra["_states"] = res.states
        extra["path_force_limit"] = path_force_limit(res)
    return {
        "forces_N": np.asarray(res.forces_N, float).tolist(),
        "displacements_m": np.asarray(res.displacements_m, float).tolist(),
        "converged": bool(res.converged),
        "message": res.message,
        "waypoint_messages": list(res.waypoint_messages),
        "n_reached": int(res.n_reached),
        # the largest |load| of any accepted substep, per pad: how far a path that stopped got
        "farthest_abs_load": (np.abs(res.substep_loads).max(axis=0).tolist() if len(res.substep_loads) else None),
        "n_dof": int(res.n_dof),
        "n_elem": int(res.n_elem),
        "wall_time_s": float(res.wall_time_s),
        "mesh_size_m": float(res.mesh_size),
        **extra,
    }


def _progress(total, desc, enabled):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="job", leave=False)


def _die_with_parent() -> None:
    """Worker initializer: on Linux, end this worker when the parent process dies (a killed run
    must not leave workers computing in the background)."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except OSError:
            pass


def _execute(calls, n_jobs, scheduler, done, fn=None):
    """Run ``calls`` [(index, args)] of ``fn`` (default ``run_reference_job``); ``done(index, value)`` as each
    finishes."""
    if not calls:
        return
    fn = fn or run_reference_job
    if scheduler:
        from distributed import Client, as_completed as dask_completed

        with Client(scheduler) as client:
            futures = {client.submit(fn, *args, pure=False): i for i, args in calls}
            for fut in dask_completed(futures):
                done(futures[fut], fut.result())
    elif n_jobs <= 1 or len(calls) == 1:
        for i, args in calls:
            done(i, fn(*args))
    else:
        import multiprocessing as mp

        old = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
        os.environ.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        try:
            with ProcessPoolExecutor(max_workers=n_jobs, mp_context=mp.get_context("spawn"),
                                     initializer=_die_with_parent) as pool:
                futures = {pool.submit(fn, *args): i for i, args in calls}
                for fut in as_completed(futures):
                    done(futures[fut], fut.result())
        finally:
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def run_jobs(jobs, n_jobs: int = 1, scheduler: str | None = None, cache_dir=None, progress: bool = True,
             desc: str = "reference") -> list[dict]:
    """Run ``jobs`` (cached), in order of the input; returns one result dict per job.

    ``scheduler``: address of a Dask distributed scheduler (``tcp://host:8786``)
    to submit the uncached jobs to; otherwise ``n_jobs`` local processes.
    Displacement jobs run first (with the parents of force jobs whose states
    are neither in memory nor on disk), then the force jobs.
    """
    version = code_version()
    cache = DiskCache(cache_dir)
    results: list = [None] * len(jobs)
    todo, twins = [], {}  # twins: key -> indices of equal jobs (run once)
    for i, job in enumerate(jobs):
        k = job.key(version)
        hit = cache.get(k)
        if hit is not None:
            results[i] = hit
        elif k in twins:
            twins[k].append(i)
        else:
            twins[k] = [i]
            todo.append(i)
    log.info("%d jobs: %d cached, %d to run", len(jobs), len(jobs) - sum(map(len, twins.values())), len(todo))
    if not todo:
        return results

    def states_of(job):
        k = job.key(version)
        if k not in _STATES:
            st = cache.get_states(k)
            if st is not None:
                _STATES[k] = st
        return _STATES.get(k)

    # phase 1: displacement paths (requested ones, and parents without states)
    first: list = []  # (job, index into results or None)
    seen = set()
    for i in todo:
        if jobs[i].loading == "disp":
            first.append((jobs[i], i))
            seen.add(jobs[i].key(version))
    for i in todo:
        par = jobs[i].parent()
        if par is not None and par.key(version) not in seen and states_of(par) is None:
            seen.add(par.key(version))
            first.append((par, None))
    second = [i for i in todo if jobs[i].loading != "disp"]
    bar = _progress(len(first) + len(second), desc, progress)

    def done_first(n, value):
        job, i = first[n]
        k = job.key(version)
        st = value.pop("_states", None)
        if st is not None:
            _STATES[k] = np.asarray(st, float)
            cache.put_states(k, st)
        cache.put(k, value)
        if i is not None:
            results[i] = value
        limits[k] = value.get("path_force_limit")
        bar.update(1)

    def done_second(i, value):
        value.pop("_states", None)
        results[i] = value
        cache.put(jobs[i].key(version), value)
        bar.update(1)

    limits: dict = {}  # parent key -> its path_force_limit

    def limit_of(par):
        k = par.key(version)
        if k not in limits:
            hit = cache.get(k)
            limits[k] = None if hit is None else hit.get("path_force_limit")
        return limits[k]

    # force jobs of one parent run together (each start state factorised once for all of them)
    groups: dict = {}
    for i in second:
        par = jobs[i].parent()
        groups.setdefault(par.key(version) if par is not None else f"alone {i}", []).append(i)

    def done_group(g, values):
        for i, value in zip(group_list[g], values):
            done_second(i, value)

    try:
        _execute([(n, (job,)) for n, (job, _) in enumerate(first)], n_jobs, scheduler, done_first)
        group_list = list(groups.values())
        calls = []
        for g, idx in enumerate(group_list):
            par = jobs[idx[0]].parent()
            if par is None:
                calls.append((g, ([jobs[i] for i in idx], None)))
            else:
                calls.append((g, ([jobs[i] for i in idx], states_of(par), limit_of(par))))
        _execute(calls, n_jobs, scheduler, done_group, fn=_run_group)
    finally:
        bar.close()
    for idx in twins.values():
        for i in idx[1:]:
            results[i] = results[idx[0]]
    return results
