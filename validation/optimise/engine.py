"""How the design evaluations are computed: cached, in local processes or on a Dask cluster, with progress.

An :class:`Evaluator` is called with a batch of points (n, n_var) and returns their
:class:`~validation.optimise.objectives.Evaluation`\\ s in order. Each one is first looked up in the
evaluation cache: one JSON-lines file per question (``<cache>/optimise/<context>.jsonl``, the
context the sha256 of the question, the box, the beam model and the code of ``corot``, ``geometry``
and the evaluation's modules of this room, :func:`evaluation_code`), one line per point appended as it is computed, so an interrupted run
resumes where it stopped (a damaged line is skipped with a warning and computed again). The points
not cached are split into chunks and evaluated in local worker processes (spawned, one BLAS thread
each, ending with their parent: ``validation.run.executor.init_worker``) or, with ``scheduler``, on
the Dask cluster of ``finray designs --scheduler`` (the same calls, the workers need no shared
disk). The pool or the client lives as long as the evaluator (:meth:`Evaluator.close`).
"""

from __future__ import annotations

import hashlib
import json
import logging
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from validation.optimise.objectives import Evaluation, evaluate_point
from validation.run.executor import SCHEDULER_TIMEOUT_S, SchedulerError, init_worker
from validation.run.jobs import code_version

__all__ = ["Evaluator", "context_key", "point_key", "evaluate_chunk", "evaluation_code"]

log = logging.getLogger(__name__)

#: Packages whose code changes an evaluation, and the modules of this room that do.
CODE_ROOTS = ("corot", "geometry")
CODE_MODULES = ("problem.py", "grip.py", "objectives.py")


def evaluation_code() -> str:
    """The sha256 (16 hex digits) of the code an evaluation runs: corot, geometry and :data:`CODE_MODULES`
    (the optimiser, the checks and the report do not change an evaluation, so their edits keep the cache)."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256(code_version([here.parents[1] / r for r in CODE_ROOTS]).encode())
    for name in CODE_MODULES:
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


def context_key(question, box, spec) -> str:
    """The sha256 (24 hex digits) of everything but the point that can change an evaluation."""
    blob = json.dumps({"question": question.to_json(), "box": box.to_json(), "spec": spec.to_dict(),
                       "code": evaluation_code()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def point_key(x) -> str:
    """The cache key of a point: its values to 12 significant digits (far below any design tolerance)."""
    return ",".join(f"{float(v):.12g}" for v in x)


def evaluate_chunk(question, box, spec, points) -> list:
    """Evaluations of ``points`` (a list of (n_var,) tuples) as JSON dicts: the call a worker runs."""
    return [evaluate_point(question, box, spec, x).to_json() for x in points]


class Evaluator:
    """Cached, parallel evaluations of a question on the beam model (module docstring).

    Parameters
    ----------
    question, box, spec : the design question, its box and the beam model (``corot.BeamSpec``)
    n_jobs : local worker processes (1: in this process)
    scheduler : a Dask scheduler's address (``tcp://host:8786``) to evaluate on instead
    cache_dir : folder of the evaluation cache (None: no cache)
    progress : a tqdm bar over the evaluations
    total : the bar's total (the run's budget of evaluations)
    """

    def __init__(self, question, box, spec, n_jobs: int = 1, scheduler: str | None = None, cache_dir=None,
                 progress: bool = False, total: int | None = None):
        self.question, self.box, self.spec = question, box, spec
        self.n_jobs, self.scheduler = int(n_jobs), scheduler
        self.path = None
        self.known: dict = {}
        if cache_dir is not None:
            self.path = Path(cache_dir) / "optimise" / f"{context_key(question, box, spec)}.jsonl"
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.known = _read_cache(self.path)
        self.n_cached = self.n_computed = 0
        self.compute_s = 0.0  # the evaluations' wall seconds, summed over workers
        self.cpu_s = 0.0  # their CPU seconds
        self._pool = self._client = None
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc="designs", unit="eval", disable=not progress, leave=False)

    def __call__(self, X) -> list:
        X = [tuple(float(v) for v in self.box.snap_to_grid(x)) for x in np.atleast_2d(X)]
        out: list = [None] * len(X)
        todo: dict = {}
        for i, x in enumerate(X):
            k = point_key(x)
            if k in self.known:
                out[i] = self.known[k]
                self.n_cached += 1
            else:
                todo.setdefault(k, []).append(i)
        self.bar.update(len(X) - sum(map(len, todo.values())))
        points = [X[idx[0]] for idx in todo.values()]
        for ev in self._compute(points):
            k = point_key(ev.x)
            self.known[k] = ev
            for i in todo.get(k, ()):
                out[i] = ev
            self.bar.update(len(todo.get(k, ())))
        missing = [i for i, ev in enumerate(out) if ev is None]
        if missing:  # a point whose key changed on the way (it cannot: the points were snapped first)
            raise RuntimeError(f"{len(missing)} evaluations were not returned")
        return out

    def _compute(self, points):
        """Yield the Evaluations of ``points`` as they finish, appending each to the cache."""
        if not points:
            return
        fh = open(self.path, "a") if self.path is not None else None
        try:
            for batch in self._batches(points):
                for d in batch:
                    ev = Evaluation.from_json(d)
                    self.n_computed += 1
                    self.compute_s += ev.seconds
                    self.cpu_s += ev.cpu_s
                    if fh is not None:
                        fh.write(json.dumps({"key": point_key(ev.x), "evaluation": d}) + "\n")
                    yield ev
                if fh is not None:
                    fh.flush()
        finally:
            if fh is not None:
                fh.close()

    def _batches(self, points):
        workers = self.n_jobs if not self.scheduler else max(self.n_jobs, 2)
        if not self.scheduler and (self.n_jobs <= 1 or len(points) == 1):
            for x in points:
                yield evaluate_chunk(self.question, self.box, self.spec, [x])
            return
        size = max(1, int(np.ceil(len(points) / (4 * workers))))
        chunks = [points[i:i + size] for i in range(0, len(points), size)]
        if self.scheduler:
            yield from self._dask(chunks)
            return
        pool = self._local_pool()
        futures = [pool.submit(evaluate_chunk, self.question, self.box, self.spec, c) for c in chunks]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:
            self.close(terminate=True)
            raise

    def _local_pool(self):
        if self._pool is None:
            import multiprocessing as mp

            self._pool = ProcessPoolExecutor(max_workers=self.n_jobs, mp_context=mp.get_context("spawn"),
                                             initializer=init_worker)
        return self._pool

    def _dask(self, chunks):
        if self._client is None:
            try:
                from distributed import Client
            except ImportError:
                raise SchedulerError("--scheduler needs dask.distributed (pip install 'finray[dask]')") from None
            try:
                self._client = Client(self.scheduler, timeout=SCHEDULER_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise SchedulerError(f"Dask scheduler {self.scheduler!r} is unreachable within "
                                     f"{SCHEDULER_TIMEOUT_S:g} s: {why}") from None
        from distributed import as_completed as dask_completed

        futures = [self._client.submit(evaluate_chunk, self.question, self.box, self.spec, c, pure=False)
                   for c in chunks]
        try:
            for fut in dask_completed(futures):
                yield fut.result()
        except BaseException:
            self._client.cancel(futures)
            raise

    def close(self, terminate: bool = False) -> None:
        """End the worker pool (at once with ``terminate``) or the Dask client, and the progress bar."""
        if self._pool is not None:
            if terminate:
                for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
                    try:
                        proc.terminate()
                    except (OSError, AttributeError):
                        pass
                self._pool.shutdown(wait=False, cancel_futures=True)
            else:
                self._pool.shutdown(wait=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None
        self.bar.close()


def _read_cache(path: Path) -> dict:
    """The evaluations of a cache file by point key; damaged lines are skipped with a warning."""
    known: dict = {}
    if not path.exists():
        return known
    bad = 0
    for line in path.read_text().splitlines():
        try:
            d = json.loads(line)
            ev = Evaluation.from_json(d["evaluation"])
            if d["key"] != point_key(ev.x):
                raise ValueError("key does not match the point")
        except (ValueError, KeyError, TypeError):
            bad += 1
            continue
        known[d["key"]] = ev
    if bad:
        log.warning("%s: %d damaged line(s) skipped (computed again)", path, bad)
    return known
