"""A killed run leaves no reference workers computing in the background (Linux)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")

CHILD = textwrap.dedent("""
    import multiprocessing as mp, os, sys, time
    from concurrent.futures import ProcessPoolExecutor
    from validation.run.executor import init_worker

    def work(x):
        print(os.getpid(), flush=True)  # the readiness signal: this worker is computing
        time.sleep(60)

    if __name__ == "__main__":
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn"), initializer=init_worker) as pool:
            futures = [pool.submit(work, i) for i in range(2)]
            time.sleep(120)
""")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:  # a zombie is dead too
        return fh.read().split()[2] != "Z"


def test_workers_end_when_the_parent_is_killed(tmp_path):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, cwd=root,
                            env={**os.environ, "PYTHONPATH": root})
    try:
        pids = [int(proc.stdout.readline()) for _ in range(2)]  # each worker says when it computes
        assert len(set(pids)) == 2 and all(_alive(p) for p in pids)
    finally:
        proc.send_signal(signal.SIGKILL)  # no clean shutdown of the pool
        proc.wait()
    deadline = time.monotonic() + 60  # PR_SET_PDEATHSIG acts at once; the bound only keeps a failure finite
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.02)
    assert not any(_alive(p) for p in pids)


BLAS_CHILD = textwrap.dedent("""
    import ctypes, json, numpy
    from validation.run.executor import init_worker

    def threads():
        libs = {ln.split()[-1] for ln in open("/proc/self/maps") if "openblas" in ln and ln.rstrip().endswith(".so")}
        counts = []
        for path in libs:
            lib = ctypes.CDLL(path)
            for name in ("openblas_get_num_threads", "scipy_openblas_get_num_threads",
                         "openblas_get_num_threads64_", "scipy_openblas_get_num_threads64_"):
                if hasattr(lib, name):
                    counts.append(getattr(lib, name)())
        return counts

    before = threads()
    init_worker()
    print(json.dumps([before, threads()]))
""")


def test_a_worker_limits_its_blas_to_one_thread_without_the_environment(tmp_path):
    # the pool no longer needs OMP_NUM_THREADS in os.environ: each worker limits the BLAS it has loaded
    script = tmp_path / "blas.py"
    script.write_text(BLAS_CHILD)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=root,
                         env={**env, "PYTHONPATH": root}, check=True).stdout
    before, after = json.loads(out)
    if not before or max(before) <= 1:
        pytest.skip("one core, or no OpenBLAS: nothing to limit")
    assert after and max(after) == 1
