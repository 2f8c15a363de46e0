"""The one cache of reference results: :class:`DiskCache`, its checked entries and its claims.

One JSON file per job (a displacement path's states as ``.npy`` beside),
written atomically (a temporary file, then ``os.replace``), so an
interrupted run resumes and no job is computed twice. Each entry carries
its key, format and checksum, checked on every read: a damaged or foreign
entry is recomputed with a warning naming the file. Claim files let
concurrent runs on one cache directory share the work.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

from validation.records import ReferenceOutcome
from validation.run import jobs as keys

log = logging.getLogger(__name__)


def default_cache_dir() -> Path:
    """``$FINRAY_CACHE`` if set, else ``~/.cache/finray``; CacheDirError if ``FINRAY_CACHE`` is set but empty
    (it would be the current folder)."""
    env = os.environ.get("FINRAY_CACHE")
    if env is not None and not env.strip():
        raise CacheDirError("FINRAY_CACHE is set but empty: give a folder, or unset it for ~/.cache/finray")
    return Path(env) if env is not None else Path.home() / ".cache" / "finray"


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

    Every entry carries its key, :data:`keys.RESULT_FORMAT` and the sha256 of its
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
        self.unwritable = False  # a write failed (a full disk, a read-only folder): the run goes on uncached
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
        if env["format"] != keys.RESULT_FORMAT:
            raise CacheEntryError(f"result format {env['format']!r}, this code reads {keys.RESULT_FORMAT}")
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
        self._put_payload(key, value.to_json(), meta)

    def _put_payload(self, key: str, payload, states_meta) -> None:
        env = {"key": key, "format": keys.RESULT_FORMAT, "sha256": _payload_digest(payload), "states": states_meta,
               "outcome": payload}
        self._write(f"{key}.json", lambda fh: fh.write(json.dumps(env).encode()))

    def get_record(self, key: str) -> dict | None:
        """A study's own JSON record under ``key`` (a result that is not a reference job's outcome, e.g. a
        grasp), checked as every entry is (key, format, checksum); None if absent or damaged (then a warning
        names the file)."""
        if self.dir is None:
            return None
        try:
            env = self._entry(key)
        except CacheEntryError as exc:
            log.warning("cache entry %s ignored and recomputed: %s", self.dir / f"{key}.json", exc)
            return None
        if env is not None and not isinstance(env["outcome"], dict):
            log.warning("cache entry %s ignored and recomputed: not a record", self.dir / f"{key}.json")
            return None
        return None if env is None else env["outcome"]

    def put_record(self, key: str, record: dict) -> None:
        """Cache a study's own JSON-ready ``record`` under ``key`` (atomically, with its checksum)."""
        if self.dir is not None:
            self._put_payload(key, record, None)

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
        if self.unwritable:
            return True
        # the claim is written whole to a temporary file and linked into place (atomic and exclusive), so that
        # it is never seen empty, and an interrupt leaves either no claim or a complete one its owner releases
        try:
            fd, tmp = tempfile.mkstemp(dir=self.dir, suffix=".tmp")
        except OSError as exc:  # the folder cannot be written: compute it here, uncached
            self._give_up(exc)
            return True
        try:
            try:
                with os.fdopen(fd, "w") as fh:
                    json.dump({"pid": os.getpid(), "host": socket.gethostname(), "run": "finray",
                               "started": _process_start(os.getpid())}, fh)
            except OSError as exc:
                self._give_up(exc)
                return True
            for _ in range(2):
                try:
                    os.link(tmp, path)
                    return True
                except FileExistsError:
                    if self.claimed_by_other(key):
                        return False
                    log.warning("claim %s taken over: %s", path, self._why_abandoned)
                    path.unlink(missing_ok=True)  # abandoned: take it over
                except OSError as exc:  # no hard links here, or the folder turned unwritable: uncached
                    self._give_up(exc)
                    return True
            return False
        finally:
            Path(tmp).unlink(missing_ok=True)

    def _give_up(self, exc: OSError) -> None:
        """After a write that failed: one warning, then no more writes (the run continues uncached)."""
        if not self.unwritable:
            log.warning("cache folder %s cannot be written (%s): the run continues uncached", self.dir,
                        exc.strerror or exc)
        self.unwritable = True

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
        """Write the entry ``name`` atomically (a temporary file renamed); a folder in its place is removed. A
        write that fails (a full disk, a read-only folder) is one warning, and the run continues uncached."""
        target = self.dir / name
        if self.unwritable:
            return
        if target.is_dir() and not target.is_symlink():
            log.warning("cache entry %s is a folder: removed and rewritten", target)
            shutil.rmtree(target, ignore_errors=True)
        try:
            fd, tmp = tempfile.mkstemp(dir=self.dir, suffix=".tmp")
        except OSError as exc:
            self._give_up(exc)
            return
        try:
            with os.fdopen(fd, "wb") as fh:
                write(fh)
            os.replace(tmp, self.dir / name)
        except OSError as exc:  # a full disk or a read-only folder: one warning, the run continues uncached
            Path(tmp).unlink(missing_ok=True)
            self._give_up(exc)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
