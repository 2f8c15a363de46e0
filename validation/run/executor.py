"""The :class:`Runner`: jobs in, outcomes out, cached, in local processes or on a Dask cluster.

Displacement jobs run first (with the parents of force jobs whose states
are neither in memory nor on disk), then the force jobs, those of one
parent together. Jobs another live run has claimed are waited for, not run
twice; Ctrl-C stops the workers at once and raises :class:`RunInterrupted`
saying what was saved. Local workers are spawned processes with one BLAS
thread each (:func:`init_worker`).
"""

from __future__ import annotations

import ctypes
import logging
import time
from collections import OrderedDict
from concurrent.futures import ProcessPoolExecutor, as_completed

from validation.records import ReferenceOutcome
from validation.run import jobs as keys
from validation.run import reference
from validation.run.cache import DiskCache
from validation.run.jobs import ReferenceJob
from validation.run.scheduler import SchedulerError, probe_scheduler

log = logging.getLogger(__name__)


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during :meth:`Runner.run`; the message says what was saved to the cache."""


#: Seconds to wait for a Dask scheduler to answer before reporting it unreachable.
SCHEDULER_TIMEOUT_S = 10.0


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
        version = keys.code_version()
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
        saved, claimed, theirs = [0], [], []
        try:  # the claims inside: an interrupt while claiming releases what this run holds
            mine, theirs = self._claim(jobs, todo, version, claimed)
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

    def _claim(self, jobs, todo, version, claimed: list):
        """Split ``todo`` into this run's jobs and those another run holds (the job or its missing parent).

        Each key is appended to ``claimed`` before it is claimed, so that the caller releases every claim this
        run may hold even if an interrupt lands inside ``DiskCache.claim`` (a release is a no-op for a claim
        of another process)."""
        mine, theirs = [], []
        for i in todo:
            k = jobs[i].key(version)
            par = jobs[i].parent()
            blocked = par is not None and self.cache.claimed_by_other(par.key(version)) \
                and self.states_of(par, version) is None
            if not blocked:
                claimed.append(k)
            if blocked or not self.cache.claim(k):
                theirs.append(i)
            else:
                mine.append(i)
        if theirs:
            log.warning("%d job(s) are being computed by another run on the cache %s: this run waits for them",
                        len(theirs), self.cache.dir)
        return mine, theirs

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

        self._execute([(n, (job,)) for n, (job, _) in enumerate(first)], done, reference.run_reference_job)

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
        self._execute(calls, done, reference.run_release_group)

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
            from distributed import Client
            from distributed import as_completed as dask_completed
        except ImportError:
            raise SchedulerError("--scheduler needs dask.distributed (pip install 'finray[dask]')") from None
        probe_scheduler(self.scheduler, SCHEDULER_TIMEOUT_S)
        try:
            client = Client(self.scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except MemoryError:
            raise SchedulerError(f"{self.scheduler!r} is not a Dask scheduler (its answer is no Dask "
                                 f"handshake)") from None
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
