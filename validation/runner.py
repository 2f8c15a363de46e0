"""Reference solves as cached, parallel jobs (local processes or a Dask cluster).

A *job* (:class:`ReferenceJob`) is one reference path: a design, a mesh,
loaded pads and a path of force or displacement waypoints. Its result (a
:class:`validation.records.ReferenceOutcome`) is cached on disk under a key
made from every field of the job and :func:`code_version` (the source of
``geometry/`` and ``reference_fem/`` and the result format), written
atomically (temporary file, then ``os.replace``), so an interrupted run
resumes and no job is computed twice. Each entry carries its key, format
and checksum, checked on every read: a damaged or foreign entry is
recomputed with a warning naming the file (:class:`DiskCache`). Claim files
let concurrent runs on one cache share the work; Ctrl-C stops the workers
at once and raises :class:`RunInterrupted` saying what was saved.

A force job with ``start_disp`` (what the validation pipeline makes) solves
each force waypoint by Newton from the reference's equilibrium at the
displacements ``start_disp[j]``, reached along the displacement path of the
same row. That path is its *parent*, a displacement job whose states (the
reduced unknowns at each waypoint) are cached on disk beside its result and
kept in memory by the :class:`Runner` (bounded), so one displacement path
serves every beam-model variant of a row: a run solves the parents first
and hands their states to the force jobs (also to Dask workers, which need
no shared disk). The data flow is drawn in ``docs/architecture.md``.
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import json
import logging
import os
import shutil
import socket
import tempfile
import time
from collections import OrderedDict
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from geometry.depth import DEFAULT_PLANE

from .records import ReferenceOutcome

__all__ = ["ReferenceJob", "DiskCache", "CacheDirError", "CacheEntryError", "RunInterrupted", "SchedulerError",
           "Runner", "run_reference_job", "run_jobs", "code_version",
           "default_cache_dir", "init_worker", "RESULT_FORMAT"]

log = logging.getLogger(__name__)

#: Version of the cached result format (``ReferenceOutcome.to_json`` in a checked envelope,
#: ``DiskCache``); part of every cache key.
RESULT_FORMAT = 6

#: Packages whose source determines a reference result (their ``cli.py`` does not).
CODE_PACKAGES = ("geometry", "reference_fem")


def code_version(roots=None) -> str:
    """Hash of the code that determines a reference result, and of :data:`RESULT_FORMAT`.

    ``roots`` are package directories (default: those of
    :data:`CODE_PACKAGES`); every ``*.py`` in them and their subpackages
    (``reference_fem/solid3d/`` among them) but a ``cli.py`` is hashed.
    Results of other code or another format are never reused.
    """
    if roots is None:
        import importlib

        roots = [Path(importlib.import_module(p).__file__).parent for p in CODE_PACKAGES]
    h = hashlib.sha256(f"format {RESULT_FORMAT}".encode())
    for root in map(Path, roots):
        for p in sorted(root.rglob("*.py")):
            if p.name == "cli.py":
                continue
            h.update(f"{root.name}/{p.relative_to(root).as_posix()}".encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def default_cache_dir() -> Path:
    """``$FINRAY_CACHE`` if set, else ``~/.cache/finray``; CacheDirError if ``FINRAY_CACHE`` is set but empty
    (it would be the current folder)."""
    env = os.environ.get("FINRAY_CACHE")
    if env is not None and not env.strip():
        raise CacheDirError("FINRAY_CACHE is set but empty: give a folder, or unset it for ~/.cache/finray")
    return Path(env) if env is not None else Path.home() / ".cache" / "finray"


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during :meth:`Runner.run`; the message says what was saved to the cache."""


class SchedulerError(ValueError):
    """The Dask scheduler given cannot be used (unreachable, or dask.distributed missing)."""


#: Seconds to wait for a Dask scheduler to answer before reporting it unreachable.
SCHEDULER_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class ReferenceJob:
    """One reference path.

    ``path`` is (n_way, n_pad) in N (``loading="force"``) or m (``"disp"``).
    A force job with ``start_disp`` (the displacement rows of its parent)
    starts waypoint j from the parent's state at row ``waypoints[j]``
    (default j). ``keep_field`` keeps the displacement field of the last
    reached waypoint in the outcome (for figures).
    """

    design: dict
    quick: bool
    mesh_size: float | None
    nodes: tuple
    loading: str
    path: tuple
    material: str = "neo-hookean"
    plane: str = DEFAULT_PLANE
    strain_weight: float | None = None  # the idealisation's plane-strain weight f (geometry.depth)
    contact: str = "point"
    rtol: float = 1e-6
    max_iter: int = 40
    max_cutbacks: int = 6
    max_substeps: int = 60
    start_disp: tuple | None = None
    waypoints: tuple | None = None
    keep_field: bool = False

    def key(self, version: str) -> str:
        """Cache key of this job's result under code ``version``."""
        blob = json.dumps({**dataclasses.asdict(self), "version": version}, sort_keys=True, default=float)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]

    def parent(self) -> "ReferenceJob | None":
        """The displacement job whose states start this force job (None if it has none)."""
        if self.loading != "force" or self.start_disp is None:
            return None
        return dataclasses.replace(self, loading="disp", path=self.start_disp, start_disp=None, waypoints=None,
                                   keep_field=False)

    def start_rows(self) -> list[int]:
        """Rows of the parent's states that start the waypoints."""
        return list(self.waypoints) if self.waypoints is not None else list(range(len(self.path)))


class CacheDirError(ValueError):
    """A cache directory that is a file or cannot be created."""


class CacheEntryError(ValueError):
    """A cache file that is damaged, truncated, foreign or of another layout (the message names the file)."""


#: A claim older than this [s] is taken to be abandoned (its owner on another host cannot be checked).
CLAIM_STALE_S = 24 * 3600.0
#: A claim file still empty or unreadable after this [s] was never completed: abandoned.
CLAIM_WRITE_S = 10.0


def _process_start(pid: int) -> str | None:
    """The start time of process ``pid`` (Linux ``/proc/PID/stat`` field 22), None where unknown."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _payload_digest(payload) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _check_outcome(out: ReferenceOutcome, shape) -> None:
    """Schema check of a cached outcome; CacheEntryError saying what is wrong."""
    f, d = out.forces_N, out.displacements_m
    if f.ndim != 2 or f.shape != d.shape:
        raise CacheEntryError(f"forces_N {f.shape} and displacements_m {d.shape} are not one (n_way, n_pad) shape")
    if shape is not None and f.shape != tuple(shape):
        raise CacheEntryError(f"holds {f.shape} waypoints x pads, the job has {tuple(shape)}")
    if not isinstance(out.converged, bool) or not isinstance(out.message, str):
        raise CacheEntryError("'converged' is not a boolean or 'message' not a string")
    if isinstance(out.n_reached, bool) or not isinstance(out.n_reached, int) or not 0 <= out.n_reached <= len(f):
        raise CacheEntryError(f"n_reached = {out.n_reached!r} is not a count of its {len(f)} waypoints")
    if len(out.waypoint_messages) not in (0, len(f)) or not all(isinstance(m, str) for m in out.waypoint_messages):
        raise CacheEntryError("waypoint_messages do not match its waypoints")
    if out.converged and not (np.all(np.isfinite(f)) and np.all(np.isfinite(d))):
        raise CacheEntryError("says converged but holds non-finite forces or displacements")


class DiskCache:
    """Outcomes keyed by job, one JSON file each (states beside as ``.npy``), written atomically.

    Every entry carries its key, :data:`RESULT_FORMAT` and the sha256 of its
    outcome (and of the states file beside it); a read checks all of them
    and the outcome's schema. A damaged, truncated, foreign (another key's)
    or older entry is logged as a warning naming the file and reads as a
    miss, so the job is computed again and the entry rewritten.

    ``claim``/``release`` make a claim file per key, so that concurrent runs
    on one cache directory share the work instead of repeating it (see
    :meth:`Runner.run`). ``directory=None`` caches nothing.
    """

    def __init__(self, directory: str | Path | None):
        self.dir = None if directory is None else Path(directory)
        self._why_abandoned = ""
        if self.dir is not None:
            if self.dir.exists() and not self.dir.is_dir():
                raise CacheDirError(f"cache directory {self.dir} is a file, not a directory")
            try:
                self.dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise CacheDirError(f"cache directory {self.dir} cannot be created: {exc.strerror or exc}") from None

    def _entry(self, key: str) -> dict | None:
        """The checked envelope of ``key`` (None if absent); CacheEntryError if it is not a valid entry."""
        path = self.dir / f"{key}.json"
        try:
            text = path.read_bytes().decode()
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            raise CacheEntryError(f"unreadable: {exc}") from None
        try:
            env = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CacheEntryError(f"not JSON ({exc})") from None
        if not isinstance(env, dict) or not {"key", "format", "sha256", "outcome"} <= set(env):
            raise CacheEntryError("not a cache entry (no key, format, sha256 and outcome)")
        if env["format"] != RESULT_FORMAT:
            raise CacheEntryError(f"result format {env['format']!r}, this code reads {RESULT_FORMAT}")
        if env["key"] != key:
            raise CacheEntryError(f"holds the entry of key {env['key']!r:.40}")
        if env["sha256"] != _payload_digest(env["outcome"]):
            raise CacheEntryError("checksum mismatch (the file was changed or damaged)")
        return env

    def get(self, key: str, shape=None) -> ReferenceOutcome | None:
        """The cached outcome of ``key``, or None (absent, or damaged: then a warning names the file).

        ``shape`` (n_way, n_pad), when given, must be the outcome's.
        """
        if self.dir is None:
            return None
        try:
            env = self._entry(key)
            if env is None:
                return None
            try:
                out = ReferenceOutcome.from_json(env["outcome"])
            except (TypeError, ValueError, KeyError, AttributeError) as exc:
                raise CacheEntryError(f"outcome of the wrong shape ({exc})") from None
            _check_outcome(out, shape)
            return out
        except CacheEntryError as exc:
            log.warning("cache entry %s ignored and recomputed: %s", self.dir / f"{key}.json", exc)
            return None

    def put(self, key: str, value: ReferenceOutcome, states: np.ndarray | None = None) -> None:
        """Cache ``value`` under ``key`` (atomically); with ``states``, write them first and record their checksum."""
        if self.dir is None:
            return
        meta = None
        if states is not None:
            states = np.ascontiguousarray(states, float)
            self._write(f"{key}.states.npy", lambda fh: np.save(fh, states, allow_pickle=False))
            meta = {"shape": list(states.shape), "sha256": hashlib.sha256(states.tobytes()).hexdigest()}
        payload = value.to_json()
        env = {"key": key, "format": RESULT_FORMAT, "sha256": _payload_digest(payload), "states": meta,
               "outcome": payload}
        self._write(f"{key}.json", lambda fh: fh.write(json.dumps(env).encode()))

    def get_states(self, key: str) -> np.ndarray | None:
        """The states array of a displacement job, or None (absent, or damaged: then a warning names the file).

        The states are checked against the shape and checksum recorded in
        the job's JSON entry, so a truncated or foreign ``.states.npy`` is
        never used.
        """
        if self.dir is None:
            return None
        path = self.dir / f"{key}.states.npy"
        try:
            env = self._entry(key)
            if env is None or not path.exists():
                return None
            meta = env.get("states")
            if not isinstance(meta, dict):
                raise CacheEntryError(f"its entry {key}.json records no states")
            try:
                st = np.load(path, allow_pickle=False)
            except (ValueError, OSError, EOFError) as exc:
                raise CacheEntryError(f"not a readable .npy array ({exc})") from None
            if st.dtype != np.float64 or list(st.shape) != meta.get("shape"):
                raise CacheEntryError(f"{st.dtype} {st.shape}, its entry records float64 {meta.get('shape')}")
            if hashlib.sha256(np.ascontiguousarray(st).tobytes()).hexdigest() != meta.get("sha256"):
                raise CacheEntryError("checksum mismatch (the file was changed or damaged)")
            return st
        except CacheEntryError as exc:
            log.warning("cache entry %s ignored and recomputed: %s", path, exc)
            return None

    # ------------------------------------------------------------- claims
    def claim(self, key: str) -> bool:
        """Claim ``key`` for this process (a ``.claim`` file); False if a live run holds it.

        A claim whose process has ended (same host) or that is older than
        :data:`CLAIM_STALE_S` (another host) is taken over. Always True
        without a directory.
        """
        if self.dir is None:
            return True
        path = self.dir / f"{key}.claim"
        for _ in range(2):
            try:
                fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                if self.claimed_by_other(key):
                    return False
                log.warning("claim %s taken over: %s", path, self._why_abandoned)
                path.unlink(missing_ok=True)  # abandoned: take it over
                continue
            with os.fdopen(fd, "w") as fh:
                json.dump({"pid": os.getpid(), "host": socket.gethostname(), "run": "finray",
                           "started": _process_start(os.getpid())}, fh)
            return True
        return False

    def claimed_by_other(self, key: str) -> bool:
        """True while another live finray run holds the claim of ``key``.

        Abandoned (False, the reason in ``_why_abandoned``): a claim older than :data:`CLAIM_STALE_S`; one
        still empty or unreadable after :data:`CLAIM_WRITE_S`; one that is not a finray claim; on this host,
        one whose process has ended or is another process than the one that wrote it (its start time).
        """
        if self.dir is None:
            return False
        path = self.dir / f"{key}.claim"
        try:
            age = time.time() - path.stat().st_mtime
            owner = json.loads(path.read_text())
        except FileNotFoundError:
            return False
        except (OSError, ValueError):
            self._why_abandoned = f"empty or unreadable for {age:.0f} s"
            return age < CLAIM_WRITE_S  # being written this instant, or never completed
        self._why_abandoned = self._abandoned(owner, age)
        return not self._why_abandoned

    @staticmethod
    def _abandoned(owner, age: float) -> str:
        """Why the claim ``owner`` (its JSON) of age ``age`` [s] is abandoned; "" if its run is live."""
        if age >= CLAIM_STALE_S:
            return f"older than {CLAIM_STALE_S / 3600:g} h"
        if not isinstance(owner, dict) or owner.get("run") != "finray" or not isinstance(owner.get("pid"), int):
            return "not a finray claim"
        if owner.get("host") != socket.gethostname():
            return ""
        pid = owner["pid"]
        if pid == os.getpid():
            return "this process's own"
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return f"process {pid} has ended"
        except PermissionError:
            pass
        started = _process_start(pid)
        if started is not None and owner.get("started") != started:
            return f"process {pid} is not the finray run that wrote it"
        return ""

    def release(self, key: str) -> None:
        """Remove this process's claim of ``key`` (if it holds it)."""
        if self.dir is None:
            return
        path = self.dir / f"{key}.claim"
        try:
            if json.loads(path.read_text()).get("pid") == os.getpid():
                path.unlink()
        except (OSError, ValueError, AttributeError):
            pass

    def _write(self, name: str, write) -> None:
        """Write the entry ``name`` atomically (a temporary file renamed); a folder in its place is removed."""
        target = self.dir / name
        if target.is_dir() and not target.is_symlink():
            log.warning("cache entry %s is a folder: removed and rewritten", target)
            shutil.rmtree(target, ignore_errors=True)
        fd, tmp = tempfile.mkstemp(dir=self.dir, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                write(fh)
            os.replace(tmp, self.dir / name)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


@lru_cache(maxsize=2)  # a worker process holds the meshes of at most two configurations
def _mesh(design_json: str, quick: bool, mesh_size, contact: str):
    from geometry import FinRayDesign
    from reference_fem import build_mesh

    return build_mesh(FinRayDesign.from_dict(json.loads(design_json)), mesh_size=mesh_size, quick=quick,
                      contact=contact)


def _mesh_of(job: ReferenceJob):
    return _mesh(json.dumps(job.design, sort_keys=True), job.quick, job.mesh_size, job.contact)


def _outcome(res, keep_field: bool) -> ReferenceOutcome:
    field = None
    if keep_field:
        field = {"points": res.points, "triangles": res.triangles, "vertex_displacements": res.vertex_displacements}
    js = res.to_json()
    return ReferenceOutcome(
        forces_N=res.forces_N, displacements_m=res.displacements_m, converged=bool(res.converged),
        message=res.message, waypoint_messages=tuple(res.waypoint_messages), n_reached=int(res.n_reached),
        farthest_abs_load=(np.abs(res.substep_loads).max(axis=0).tolist() if len(res.substep_loads) else None),
        n_dof=int(res.n_dof), n_elem=int(res.n_elem), wall_time_s=float(res.wall_time_s),
        mesh_size_m=float(res.mesh_size), field=field, path_force_limit=path_force_limit(res),
        critical_points=tuple(js["critical_points"]), snaps=tuple(js["snaps"]), stable=js["stable"],
        max_strain=tuple(np.asarray(res.max_strain, dtype=float)),
        strain_at_m=tuple(map(tuple, np.asarray(res.strain_at_m, dtype=float))))


def path_force_limit(result) -> float | None:
    """The largest force [N] a single pad carries on a displacement path up to its first fold, else None.

    On one pad the force-controlled path is the displacement-controlled path
    up to its first force maximum; where that path folds (a limit point of
    the displacement path, ``passed_folds_m``, or a fold it could not be
    followed past, ``fold_m``), a force above the largest one along its
    accepted substeps up to the fold has no equilibrium on the connected
    force path (under force control the finger would snap there).
    """
    folds = list(result.fold_m and [result.fold_m]) + list(result.passed_folds_m)
    if result.loading != "disp" or len(result.nodes) != 1 or not folds or not len(result.substep_forces_N):
        return None
    u = np.abs(np.asarray(result.substep_loads, float)[:, 0])
    u_fold = abs(float(folds[0][0]))
    # the substeps up to the first fold: before the pad displacement first turns back beyond it
    back = np.nonzero((np.diff(u) < 0) & (u[1:] < u_fold))[0]
    end = int(back[0]) + 1 if len(back) else len(u)
    return float(np.abs(result.substep_forces_N[:end]).max())


def run_reference_job(job: ReferenceJob, states=None, start_cache: dict | None = None,
                      force_limit: float | None = None):
    """Solve one job: ``(outcome, states)``.

    ``states`` returned are the reduced states of a displacement job (None
    for a force job). A force job with ``start_disp`` starts from
    ``states`` (its parent's), computing the parent's path itself when they
    are not given; ``start_cache`` is shared by force jobs of one parent
    (``solve_reference(start_cache=...)``), ``force_limit`` is the parent's
    ``path_force_limit`` (a single-pad force beyond it is N.A. at once).
    """
    from reference_fem import solve_reference

    mesh = _mesh_of(job)
    kw = dict(material=job.material, plane=job.plane, strain_weight=job.strain_weight if job.plane == "depth" else None,
              contact=job.contact, rtol=job.rtol, max_iter=job.max_iter,
              max_cutbacks=job.max_cutbacks, max_substeps=job.max_substeps, keep_field=job.keep_field)
    path = np.asarray(job.path, float)
    if job.loading == "disp":
        res = solve_reference(mesh, list(job.nodes), disp=path, return_states=True, **kw)
        return _outcome(res, job.keep_field), np.asarray(res.states, float)
    if job.start_disp is None:
        res = solve_reference(mesh, list(job.nodes), force=path, **kw)
        return _outcome(res, job.keep_field), None
    rows = job.start_rows()
    if states is None or len(states) <= max(rows):
        parent, states = run_reference_job(job.parent())
        start_cache, force_limit = None, parent.path_force_limit
    res = solve_reference(mesh, list(job.nodes), force=path, start_states=np.asarray(states, float)[rows],
                          start_cache=start_cache, force_limit=force_limit, **kw)
    return _outcome(res, job.keep_field), None


def run_release_group(jobs, states=None, force_limit: float | None = None) -> list[ReferenceOutcome]:
    """Force jobs that share one parent (a row's displacement path), in one process.

    The parent's path is computed once if its ``states`` are not given (and
    then its ``path_force_limit`` with it), and each start state's tangent is
    factorised once for all the jobs.
    """
    jobs = list(jobs)
    if jobs[0].parent() is None:
        return [run_reference_job(job)[0] for job in jobs]
    if states is None:
        parent, states = run_reference_job(jobs[0].parent())
        force_limit = parent.path_force_limit
    cache: dict = {}
    return [run_reference_job(job, states, start_cache=cache, force_limit=force_limit)[0] for job in jobs]


def _limit_blas_threads(n: int) -> None:
    """Limit the OpenBLAS libraries already loaded in this process to ``n`` threads (Linux)."""
    try:
        with open("/proc/self/maps") as fh:
            libs = {ln.split()[-1] for ln in fh if "openblas" in ln.lower() and ln.rstrip().endswith(".so")}
    except OSError:
        return
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("openblas_set_num_threads", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "scipy_openblas_set_num_threads64_"):
            if hasattr(lib, name):
                getattr(lib, name)(int(n))


def init_worker() -> None:
    """Initializer of a local worker process.

    One BLAS thread per worker (the workers already use every core), and,
    on Linux, the worker ends when its parent dies: a killed run leaves no
    workers computing in the background.
    """
    import signal
    import sys

    _limit_blas_threads(1)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except OSError:
            pass


class _Bounded(OrderedDict):
    """A dict that keeps its ``maxsize`` most recently used entries."""

    def __init__(self, maxsize: int):
        super().__init__()
        self.maxsize = maxsize

    def get_recent(self, key):
        if key in self:
            self.move_to_end(key)
            return self[key]
        return None

    def put(self, key, value) -> None:
        self[key] = value
        self.move_to_end(key)
        while len(self) > self.maxsize:
            self.popitem(last=False)


class Runner:
    """Runs reference jobs with a disk cache and a bounded memory of displacement paths' states.

    Parameters
    ----------
    n_jobs : int
        Local worker processes (1: in this process).
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``) to
        submit uncached jobs to instead.
    cache_dir : str or Path, optional
        Result cache (None: no disk cache).
    progress : bool
        Show a progress bar.
    max_states : int
        Displacement paths whose states stay in memory (least recently used
        are dropped; they remain on disk when there is a cache).
    """

    def __init__(self, n_jobs: int = 1, scheduler: str | None = None, cache_dir=None, progress: bool = True,
                 max_states: int = 64):
        self.n_jobs, self.scheduler, self.progress = n_jobs, scheduler, progress
        self.cache = DiskCache(cache_dir)
        self.n_saved = 0  # results this runner wrote to the cache
        self.states = _Bounded(max_states)
        self.limits = _Bounded(max_states)  # displacement job key -> its path_force_limit

    def states_of(self, job: ReferenceJob, version: str):
        """The states of displacement job ``job`` from memory or disk, or None."""
        k = job.key(version)
        st = self.states.get_recent(k)
        if st is None:
            st = self.cache.get_states(k)
            if st is not None:
                self.states.put(k, st)
        return st

    def force_limit_of(self, job: ReferenceJob, version: str) -> float | None:
        """The ``path_force_limit`` of displacement job ``job`` from memory or disk (None if unknown)."""
        k = job.key(version)
        if k not in self.limits:
            hit = self.cache.get(k)
            if hit is None:
                return None
            self.limits.put(k, hit.path_force_limit)
        return self.limits.get_recent(k)

    def run(self, jobs, desc: str = "reference") -> list[ReferenceOutcome]:
        """Outcomes of ``jobs`` in input order; cached ones are read, equal ones run once.

        Displacement jobs run first (with the parents of force jobs whose
        states are neither in memory nor on disk), then the force jobs, those
        of one parent together in one process. A job (or a missing parent)
        that another live run on the same cache directory has claimed is not
        run twice: this run does its own jobs, then waits for the other's
        results (and runs those the other did not deliver).

        Raises
        ------
        RunInterrupted
            On Ctrl-C (a ``KeyboardInterrupt``): the workers are stopped at
            once, and the message says how many jobs were saved to the cache.
        """
        version = code_version()
        results: list = [None] * len(jobs)
        todo, twins = [], {}  # twins: key -> indices of equal jobs (run once)
        for i, job in enumerate(jobs):
            k = job.key(version)
            hit = self.cache.get(k, shape=(len(job.path), len(job.nodes)))
            if hit is not None:
                results[i] = hit
            elif k in twins:
                twins[k].append(i)
            else:
                twins[k] = [i]
                todo.append(i)
        log.info("%d jobs: %d cached, %d to run", len(jobs), len(jobs) - sum(map(len, twins.values())), len(todo))
        mine, theirs, claimed = self._claim(jobs, todo, version)
        saved = [0]
        try:
            self._run_todo(jobs, mine, results, version, desc, saved)
        except KeyboardInterrupt:
            if self.cache.dir is None:
                raise RunInterrupted(f"interrupted during {desc}: no cache, nothing saved") from None
            raise RunInterrupted(
                f"interrupted during {desc} ({len(todo) - saved[0]} of its {len(todo)} job(s) not finished): "
                f"{self.n_saved} reference result(s) of this run saved to the cache {self.cache.dir}; "
                "run again to resume") from None
        finally:
            for k in claimed:
                self.cache.release(k)
        if theirs:
            self._wait_for_others(jobs, theirs, results, version)
        for idx in twins.values():
            for i in idx[1:]:
                results[i] = results[idx[0]]
        return results

    def _claim(self, jobs, todo, version):
        """Split ``todo`` into this run's jobs and those another run holds (the job or its missing parent)."""
        mine, theirs, claimed = [], [], []
        for i in todo:
            k = jobs[i].key(version)
            par = jobs[i].parent()
            blocked = par is not None and self.cache.claimed_by_other(par.key(version)) \
                and self.states_of(par, version) is None
            if blocked or not self.cache.claim(k):
                theirs.append(i)
            else:
                mine.append(i)
                claimed.append(k)
        if theirs:
            log.warning("%d job(s) are being computed by another run on the cache %s: this run waits for them",
                        len(theirs), self.cache.dir)
        return mine, theirs, claimed

    def _run_todo(self, jobs, todo, results, version, desc, saved) -> None:
        if not todo:
            return
        first = self._first_phase(jobs, todo, version)
        second = [i for i in todo if jobs[i].loading != "disp"]
        bar = _progress(len(first) + len(second), desc, self.progress)
        try:
            self._run_paths(first, results, version, bar, saved)
            self._run_forces(jobs, second, results, version, bar, saved)
        finally:
            bar.close()

    def _wait_for_others(self, jobs, theirs, results, version, poll_s: float = 1.0) -> None:
        """Wait until the claims of ``theirs`` (and of their parents) are released, then read or run them."""
        keys = set()
        for i in theirs:
            keys.add(jobs[i].key(version))
            if jobs[i].parent() is not None:
                keys.add(jobs[i].parent().key(version))
        try:
            while any(self.cache.claimed_by_other(k) for k in keys):
                time.sleep(poll_s)
        except KeyboardInterrupt:
            raise RunInterrupted(f"interrupted while waiting for {len(theirs)} job(s) of another run on the cache "
                                 f"{self.cache.dir}; run again to resume") from None
        again = self.run([jobs[i] for i in theirs])  # cached now, or computed here if the other run failed
        for i, outcome in zip(theirs, again):
            results[i] = outcome

    def _first_phase(self, jobs, todo, version) -> list:
        """Displacement jobs to run first: (job, index into the results or None for a parent)."""
        first, seen = [], set()
        for i in todo:
            if jobs[i].loading == "disp":
                first.append((jobs[i], i))
                seen.add(jobs[i].key(version))
        for i in todo:
            par = jobs[i].parent()
            if par is not None and par.key(version) not in seen and self.states_of(par, version) is None:
                seen.add(par.key(version))
                first.append((par, None))
        return first

    def _run_paths(self, first, results, version, bar, saved) -> None:
        def done(n, value):
            job, i = first[n]
            outcome, states = value
            k = job.key(version)
            if states is not None:
                self.states.put(k, states)
            self.cache.put(k, outcome, states)
            self.n_saved += self.cache.dir is not None
            self.limits.put(k, outcome.path_force_limit)
            if i is not None:
                results[i] = outcome
                saved[0] += 1
            bar.update(1)

        self._execute([(n, (job,)) for n, (job, _) in enumerate(first)], done, run_reference_job)

    def _run_forces(self, jobs, second, results, version, bar, saved) -> None:
        groups: dict = {}
        for i in second:
            par = jobs[i].parent()
            groups.setdefault(par.key(version) if par is not None else f"alone {i}", []).append(i)
        group_list = list(groups.values())

        def done(g, outcomes):
            for i, outcome in zip(group_list[g], outcomes):
                results[i] = outcome
                self.cache.put(jobs[i].key(version), outcome)
                self.n_saved += self.cache.dir is not None
                saved[0] += 1
                bar.update(1)

        calls = []
        for g, idx in enumerate(group_list):
            par = jobs[idx[0]].parent()
            if par is None:
                calls.append((g, ([jobs[i] for i in idx], None)))
            else:
                calls.append((g, ([jobs[i] for i in idx], self.states_of(par, version),
                                  self.force_limit_of(par, version))))
        self._execute(calls, done, run_release_group)

    def _execute(self, calls, done, fn) -> None:
        """Run ``calls`` [(index, args)] of ``fn``; ``done(index, value)`` as each finishes."""
        if not calls:
            return
        if self.scheduler:
            self._execute_dask(calls, done, fn)
        elif self.n_jobs <= 1 or len(calls) == 1:
            for i, args in calls:
                done(i, fn(*args))
        else:
            import multiprocessing as mp

            pool = ProcessPoolExecutor(max_workers=self.n_jobs, mp_context=mp.get_context("spawn"),
                                       initializer=init_worker)
            try:
                futures = {pool.submit(fn, *args): i for i, args in calls}
                for fut in as_completed(futures):
                    done(futures[fut], fut.result())
            except BaseException:
                # Ctrl-C (or a failed job): stop the running workers now instead of waiting for their jobs
                _terminate(pool)
                raise
            pool.shutdown(wait=True)

    def _execute_dask(self, calls, done, fn) -> None:
        try:
            from distributed import Client, as_completed as dask_completed
        except ImportError:
            raise SchedulerError("--scheduler needs dask.distributed (pip install 'finray[dask]')") from None
        try:
            client = Client(self.scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SchedulerError(f"Dask scheduler {self.scheduler!r} is unreachable within "
                                 f"{SCHEDULER_TIMEOUT_S:g} s: {why}") from None
        with client:
            futures = {client.submit(fn, *args, pure=False): i for i, args in calls}
            try:
                for fut in dask_completed(futures):
                    done(futures[fut], fut.result())
            except BaseException:
                client.cancel(list(futures))
                raise


def _terminate(pool: ProcessPoolExecutor) -> None:
    """End the worker processes of ``pool`` at once and drop its queued calls."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.terminate()
        except (OSError, AttributeError):
            pass
    pool.shutdown(wait=False, cancel_futures=True)


def _progress(total, desc, enabled):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="job", leave=False)


def run_jobs(jobs, n_jobs: int = 1, scheduler: str | None = None, cache_dir=None, progress: bool = True,
             desc: str = "reference") -> list[ReferenceOutcome]:
    """Run ``jobs`` with a new :class:`Runner` (no states kept between calls but on disk)."""
    return Runner(n_jobs, scheduler, cache_dir, progress).run(jobs, desc)
