"""A damaged cache is recomputed, never served; concurrent runs share work; Ctrl-C says what was saved.

The reference solve is replaced by a stub that records its calls: what is
claimed is which jobs run, which files are rewritten and what the warning
names, not a reference result.
"""

import json
import logging
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from validation.records import ReferenceOutcome
from validation.run import cache, executor, reference
from validation.run import jobs as keys
from validation.run.pipeline import RunConfig

CFG = RunConfig(quick=True)
DISP = CFG.job([5], "disp", [[1e-3], [2e-3]])
FORCE = CFG.job([5], "force", [[0.1], [0.2]], start_disp=DISP.path)
STATES = np.arange(6.0).reshape(2, 3)  # the stub's path states (2 waypoints, 3 unknowns)


@pytest.fixture
def calls(monkeypatch):
    made = []

    def fake(job, states=None, **kw):
        made.append(job.loading)
        out = ReferenceOutcome([[0.1], [0.2]], [[1e-3], [2e-3]], True, "stub", n_reached=2,
                               waypoint_messages=("", ""))
        return out, (STATES.copy() if job.loading == "disp" else None)

    monkeypatch.setattr(reference, "run_reference_job", fake)
    return made


def _run(cache, jobs=(DISP,)):
    return executor.run_jobs(list(jobs), cache_dir=cache, progress=False)


def _json(cache, job=DISP):
    return cache / f"{job.key(keys.code_version())}.json"


def _states(cache):
    return cache / f"{DISP.key(keys.code_version())}.states.npy"


def _truncate(p):
    p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2])


def _random(p):
    p.write_bytes(os.urandom(300))


def _edit_number(p):
    env = json.loads(p.read_text())
    env["outcome"]["forces_N"][0][0] = 0.15  # a changed value with the old checksum
    p.write_text(json.dumps(env))


def _wrong_shape(p):
    env = json.loads(p.read_text())
    env["outcome"] = {"forces_N": "many", "displacements_m": [], "converged": "yes", "message": 3}
    env["sha256"] = cache._payload_digest(env["outcome"])  # a consistent but malformed entry
    p.write_text(json.dumps(env))


def _other_waypoints(p):
    env = json.loads(p.read_text())
    env["outcome"]["forces_N"] = [[0.1]]
    env["outcome"]["displacements_m"] = [[1e-3]]
    env["outcome"]["n_reached"] = 1
    env["outcome"]["waypoint_messages"] = [""]
    env["sha256"] = cache._payload_digest(env["outcome"])
    p.write_text(json.dumps(env))


def _old_format(p):
    p.write_text(json.dumps(json.loads(p.read_text())["outcome"]))  # an entry of RESULT_FORMAT 3: no envelope


def _foreign(p):
    other = p.parent / "other"
    other.mkdir()
    cache.DiskCache(other).put("0" * 32, ReferenceOutcome([[9.0], [9.0]], [[1e-3], [2e-3]], True, "foreign"))
    shutil.copy(other / f"{'0' * 32}.json", p)  # another job's entry under this job's name


def _json_list(p):
    p.write_text("[1, 2, 3]")


DAMAGE_JSON = [
    (_truncate, "not JSON"),
    (_random, "unreadable"),
    (_edit_number, "checksum mismatch"),
    (_wrong_shape, "wrong shape"),
    (_other_waypoints, "the job has (2, 1)"),
    (_old_format, "not a cache entry"),
    (_foreign, "holds the entry of key"),
    (_json_list, "not a cache entry"),
]


@pytest.mark.parametrize("damage, why", DAMAGE_JSON, ids=[d.__name__.strip("_") for d, _ in DAMAGE_JSON])
def test_a_damaged_result_file_is_recomputed_with_a_warning_naming_it(tmp_path, calls, caplog, damage, why):
    first = _run(tmp_path)[0]
    damage(_json(tmp_path))
    with caplog.at_level(logging.WARNING, logger="validation.run.cache"):
        again = _run(tmp_path)[0]
    assert calls == ["disp", "disp"]  # computed again, not served
    assert again.to_json() == first.to_json()
    (msg,) = [r.getMessage() for r in caplog.records]
    assert str(_json(tmp_path)) in msg and why in msg
    caplog.clear()
    _run(tmp_path)  # the entry was rewritten: a clean hit
    assert calls == ["disp", "disp"] and not caplog.records


def _npy_wrong_shape(p):
    np.save(p, np.zeros((3, 3)))


def _npy_other_values(p):
    np.save(p, STATES + 1.0)


def _npy_missing_record(p):
    js = p.parent / p.name.replace(".states.npy", ".json")
    env = json.loads(js.read_text())
    env["states"] = None
    js.write_text(json.dumps(env))


DAMAGE_STATES = [
    (_truncate, "not a readable .npy"),
    (_random, "not a readable .npy"),
    (_npy_wrong_shape, "its entry records float64 [2, 3]"),
    (_npy_other_values, "checksum mismatch"),
    (_npy_missing_record, "records no states"),
]


@pytest.mark.parametrize("damage, why", DAMAGE_STATES, ids=[d.__name__.strip("_") for d, _ in DAMAGE_STATES])
def test_damaged_path_states_are_recomputed_before_a_force_job_uses_them(tmp_path, calls, caplog, damage, why):
    _run(tmp_path)
    damage(_states(tmp_path))
    with caplog.at_level(logging.WARNING, logger="validation.run.cache"):
        _run(tmp_path, [FORCE])
    # the parent path is solved again (its damaged states never start a force job), then the force job
    assert calls == ["disp", "disp", "force"]
    assert any(str(_states(tmp_path)) in r.getMessage() and why in r.getMessage() for r in caplog.records)
    assert np.array_equal(cache.DiskCache(tmp_path).get_states(DISP.key(keys.code_version())), STATES)


def test_a_claim_held_by_a_live_run_is_waited_for_not_repeated(tmp_path, calls, monkeypatch):
    # another run (a live process of this host) holds the claim of the job; while this run waits (its first
    # poll), the other delivers the result and ends: this run reads that result instead of computing it
    store = cache.DiskCache(tmp_path)
    key = DISP.key(keys.code_version())
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    theirs = ReferenceOutcome([[0.3], [0.4]], [[1e-3], [2e-3]], True, "from the other run", n_reached=2)
    polls = []

    def deliver(seconds):
        polls.append(seconds)
        if len(polls) == 1:
            store.put(key, theirs, STATES)
            other.kill()
            other.wait()

    try:
        (tmp_path / f"{key}.claim").write_text(json.dumps({"pid": other.pid, "host": cache.socket.gethostname(),
                                                           "run": "finray", "started": cache._process_start(other.pid)}))
        monkeypatch.setattr(executor.time, "sleep", deliver)
        got = executor.Runner(cache_dir=tmp_path, progress=False).run([DISP])[0]
    finally:
        other.kill()
    assert polls  # it waited for the claim
    assert calls == []  # nothing computed here
    assert got.message == "from the other run"


def test_a_claim_of_a_dead_run_is_taken_over(tmp_path, calls):
    key = DISP.key(keys.code_version())
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f"{key}.claim").write_text(json.dumps({"pid": dead.pid, "host": cache.socket.gethostname()}))
    _run(tmp_path)
    assert calls == ["disp"]
    assert not list(tmp_path.glob("*.claim"))  # released after the run


def test_ctrl_c_stops_the_run_and_says_what_was_saved(tmp_path, monkeypatch):
    jobs = [CFG.job([k], "disp", [[1e-3]]) for k in (3, 4, 5)]
    done = []

    def fake(job, states=None, **kw):
        if len(done) == 1:
            raise KeyboardInterrupt
        done.append(job.nodes)
        return ReferenceOutcome([[0.1]], [[1e-3]], True, "stub", n_reached=1), np.zeros((1, 3))

    monkeypatch.setattr(reference, "run_reference_job", fake)
    with pytest.raises(executor.RunInterrupted) as info:
        executor.run_jobs(jobs, cache_dir=tmp_path, progress=False, desc="reference by displacement")
    msg = str(info.value)
    assert "1 reference result(s) of this run saved" in msg and str(tmp_path) in msg and "2 of its 3" in msg
    assert not list(tmp_path.glob("*.claim")) and not list(tmp_path.glob("*.tmp"))
    assert len(list(tmp_path.glob("*.json"))) == 1  # what was finished is on disk: a new run resumes from it
