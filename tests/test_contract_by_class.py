"""The README's contract, by class of failure (issue #25), over every command and file option a class touches.

The contract: bad input prints one line on stderr naming the field, file, option or node and exits 2; no
solution prints one line and exits 1; an output that cannot be written prints one line and exits non-zero;
Ctrl-C prints one line and exits 130; never a traceback; nothing wrong exits 0. Each class is a
parametrised test over a list of ``_contract_cases``: a new command or option is covered by one line there.
Runs are in-process (``main(argv)``) except where a class needs a real process (a shell's redirections,
signals, the environment).
"""

from __future__ import annotations

import io
import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import _contract_cases as C
import pytest

from validation.cli.app import build_parser, main
from validation.run import cache
from corot import PathControls

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

_FRAME = json.loads((EXAMPLES / "cantilever.json").read_text())
_MARKERS = (EXAMPLES / "markers_36mm.csv").read_text()
_MARKER_ROWS = [ln for ln in _MARKERS.splitlines() if ln and not ln.startswith("#")][1:]
N_MARKERS = len(_MARKER_ROWS)


def _frame(**changes):
    return json.dumps({**_FRAME, **changes})


def _long_frame():
    n = 200
    return json.dumps({"nodes": [[i / n, 0.0] for i in range(n + 1)], "elements": [[i, i + 1] for i in range(n)],
                       "E": 2e11, "A": 1e-4, "I": 1e-8, "supports": [[0, [1, 1, 1]]],
                       "loads": [[n, [0, -2000.0, 0]]], "steps": 10000})


def _markers_json(**changes):
    return json.dumps({"markers": [{"member": "front", "s_mm": 4, "ux_mm": 0.3, "uy_mm": 0.0, "sigma_mm": 0.05,
                                    **changes}]})


def _deep(n):
    return "[" * n + "]" * n


def _design_text():
    from geometry import FinRayDesign

    return json.dumps(FinRayDesign().to_dict())


def _model_text(**changes):
    from corot.spec import DEFAULT

    return json.dumps({**DEFAULT.to_dict(), **changes})


_CSV_HEAD = "member,s_mm,offset_mm,ux_mm,uy_mm,sigma_x_mm,sigma_y_mm"

#: The files the cases name as {name}: text (str or bytes); None: a folder.
FILES = {
    "a_folder": None,
    "a_file.txt": "I am a file",
    "latin1.json": b'{"E": 1e6, "name": "caf\xe9"}',
    "deep.json": _deep(100_000),
    "big.csv": _CSV_HEAD + "\nfront," + "1" * (17 * 2**20) + ",0,0,0,1,1\n",
    "empty.json": "",
    "design.json": _design_text,
    "model.json": _model_text,
    "markers.csv": _MARKERS,
    "cam.json": json.dumps({"format": "finray-camera", "version": 1, "image_size": [640, 480],
                            "K": [[1600, 0, 320], [0, 1600, 240], [0, 0, 1]], "dist": [0, 0, 0, 0, 0],
                            "plane": {"rvec": [0, 0, 0], "tvec_mm": [0, 0, 250]}}),
    "frame.json": json.dumps(_FRAME),
    "long_frame.json": _long_frame,
    "cases.json": (EXAMPLES / "cases_small.json").read_text(),
    "cases_II.json": json.dumps({"tables": [{"id": "II", "rows": [{"group": "single", "nodes": [5],
                                                                    "columns": [[2], [6]]}]}], "studies": []}),
    "frame_steps_huge.json": _frame(steps=100_000_000),
    "frame_steps_10001.json": _frame(steps=10_001),
    "frame_steps_digits.json": _frame()[:-1] + ', "steps": ' + "9" * 5000 + "}",
    "design_digits.json": '{"E": ' + "9" * 5000 + "}",
    "model_digits.json": '{"mu": ' + "9" * 5000 + "}",
    "cases_digits.json": '{"tables": [{"id": "X", "rows": [{"group": "g", "nodes": [5], "columns": [[' + "9" * 5000
                         + "]]}]}]}",
    "markers_digits.csv": _CSV_HEAD + "\nfront," + "9" * 5000 + ",0,0.1,0,0.05,0.05\n",
    "design_deep65.json": '{"E": ' + _deep(65) + "}",
    "frame_deep65.json": _frame()[:-1] + ', "x": ' + _deep(65) + "}",
    "cases_deep65.json": '{"tables": ' + _deep(65) + "}",
    "markers_bad_line5.csv": "# a comment\n" + _CSV_HEAD + "\n# another\n" + _MARKER_ROWS[0] + "\nfront,abc,0,0.1,0,0.05,0.05\n",
    "markers_extra_line4.csv": "# a comment\n" + _CSV_HEAD + "\n" + _MARKER_ROWS[0] + "\n" + _MARKER_ROWS[1] + ",7\n",
    "markers_short_line3.csv": _CSV_HEAD + "\n" + _MARKER_ROWS[0] + "\nfront,10,0,0.1\n",
    "model_mu_abc.json": _model_text(mu="abc"),
    "model_mu_true.json": _model_text(mu=True),
    "design_E_abc.json": '{"E": "abc"}',
    "design_nu_true.json": '{"nu": true}',
    "frame_E_abc.json": _frame(E="abc"),
    "frame_A_true.json": _frame(A=True),
    "design_E_1M_digits.json": '{"E": ' + "9" * 1_000_000 + "}",
    "frame_E_1M_digits.json": _frame()[:-1].replace('"E": 200000000000.0', '"E": ' + "9" * 1_000_000) + "}",
    "markers_latin1.csv": (_CSV_HEAD + "\nfront,4,0,0.3,0,0.05,0.05 # caf").encode() + b"\xe9\n",
    "markers_s_true.json": _markers_json(s_mm=True),
    "markers_sigma_false.json": _markers_json(sigma_mm=False),
    "markers_sigma_tiny.csv": _CSV_HEAD + "\n" + "\n".join(r.rsplit(",", 2)[0] + ",1e-300,1e-300" for r in _MARKER_ROWS)
                              + "\n",
}

_PAIRS = [[0.0, 0.0]] * N_MARKERS
LINES = {
    "frame_line": json.dumps({"disp_mm": [[0.01, 0.0]] * N_MARKERS}),
    "bool_frame_line": json.dumps({"disp_mm": [[True, 0.0]] * N_MARKERS}),
    "sigma_true_frame_line": json.dumps({"disp_mm": _PAIRS, "sigma_mm": True}),
    "sigma_tiny_frame_line": json.dumps({"disp_mm": _PAIRS, "sigma_mm": 1e-300}),
    "huge_frame_line": json.dumps({"disp_mm": [[1e300, 0.0]] * N_MARKERS}),
    "string_frame_line": json.dumps({"disp_mm": [["0.01", "0"]] * N_MARKERS}),
    "string_sigma_frame_line": json.dumps({"disp_mm": _PAIRS, "sigma_mm": "0.05"}),
    "long": "1" * (2**20 + 10),  # over the stream's line limit, no newline
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("contract")
    paths = {"tmp": str(tmp)}
    for name, text in FILES.items():
        p = tmp / name
        text = text() if callable(text) else text
        if text is None:
            p.mkdir()
        else:
            p.write_bytes(text if isinstance(text, bytes) else text.encode())
        paths[name] = str(p)
    os.symlink("loop.json", tmp / "loop.json")
    paths["loop.json"] = str(tmp / "loop.json")
    return paths


def _fill(text: str, files: dict, **extra) -> str:
    """``text`` with its {name} placeholders put in (files, stream lines, ``extra``) and {9x5000} expanded."""
    for name, value in {**files, **LINES, **extra}.items():
        text = text.replace("{" + name + "}", value)
    return re.sub(r"\{(\w)x(\d+)\}", lambda m: m[1] * int(m[2]), text)


def _argv(line: str, files: dict, **extra) -> list[str]:
    """The arguments of the command ``line``: split as a shell does, then the placeholders put in."""
    return [_fill(a, files, **extra) for a in shlex.split(line)]


def _run(capsys, argv, stdin=None):
    old = sys.stdin
    sys.stdin = io.StringIO(stdin) if isinstance(stdin, str) else (stdin or io.StringIO(""))
    try:
        code = main(argv)
    finally:
        sys.stdin = old
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> bool:
    return len(err.strip().splitlines()) == 1


def assert_bad_input(code, out, err, word=""):
    """Exit 2, exactly one line on stderr holding ``word``, no traceback."""
    assert code == 2, (code, out[-300:], err[-600:])
    assert "Traceback" not in err and _one_line(err), err[-600:]
    assert word in err, err


def assert_stream_bad_line(code, out, err):
    """A --stream run with a bad line: a JSON line with "error" for it, exit 2, nothing on stderr."""
    assert code == 2, (code, out, err)
    assert "Traceback" not in err
    rows = [json.loads(x) for x in out.splitlines()]
    assert rows and "error" in rows[-1], rows


# ====================================================================== 1. the error boundary
@pytest.mark.parametrize("kind, bad, word", C.BAD_FILES, ids=[k for k, _, _ in C.BAD_FILES])
@pytest.mark.parametrize("line", C.INPUT_OPTIONS)
def test_a_bad_input_file_is_one_line_naming_it(capsys, files, line, kind, bad, word):
    path = _fill(bad, files)
    code, out, err = _run(capsys, _argv(line, files, f=path))
    assert_bad_input(code, out, err, word)
    assert os.path.basename(path)[-40:] in err  # the file is named


@pytest.mark.parametrize("kind, bad", C.BAD_DIRS, ids=[k for k, _ in C.BAD_DIRS])
@pytest.mark.parametrize("line", C.OUTPUT_DIRS)
def test_an_output_folder_that_cannot_be_written_is_refused_first(capsys, files, line, kind, bad):
    code, out, err = _run(capsys, _argv(line, files, f=_fill(bad, files)))
    assert_bad_input(code, out, err, "--out")


@pytest.mark.parametrize("kind, bad", C.BAD_OUTPUT_FILES, ids=[k for k, _ in C.BAD_OUTPUT_FILES])
@pytest.mark.parametrize("line, ext", C.OUTPUT_FILES)
def test_an_output_file_that_cannot_be_written_is_refused_first(capsys, files, line, ext, kind, bad):
    option = next(w for w in line.split() if w.startswith("--") and "{f}" in line.split(w, 1)[1][:5])
    code, out, err = _run(capsys, _argv(line, files, f=_fill(bad, files, ext=ext)))
    assert_bad_input(code, out, err, option)


# ====================================================================== 2. output that cannot be written
class _Broken(io.TextIOBase):
    """A stdout that fails as ``kind`` does."""

    def __init__(self, kind):
        self.kind = kind

    @property
    def closed(self):
        return self.kind == "closed"

    def write(self, s):
        if self.kind == "full":
            raise OSError(28, "No space left on device")
        if self.kind == "broken pipe":
            raise BrokenPipeError(32, "Broken pipe")
        raise ValueError("I/O operation on closed file.")


@pytest.mark.parametrize("kind", C.BROKEN_STDOUTS)
@pytest.mark.parametrize("line, stdin", C.OUTPUT_COMMANDS)
def test_output_that_cannot_be_written_is_one_line_and_not_exit_0(capsys, monkeypatch, files, line, stdin, kind):
    monkeypatch.setattr(sys, "stdout", None if kind == "none" else _Broken(kind))
    code, _, err = _run(capsys, _argv(line, files), stdin=_fill(stdin, files) if stdin else None)
    assert code not in (0, 2), err
    assert "Traceback" not in err and _one_line(err) and "stdout" in err, err


def _finray(line, files, **kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.update(kw.pop("env", {}))
    return subprocess.run([sys.executable, "-m", "validation", *_argv(line, files)], env=env, capture_output=True,
                          text=True, timeout=60, **kw)


@pytest.mark.parametrize("how", C.REAL_BROKEN)
@pytest.mark.parametrize("line", C.REAL_OUTPUT_COMMANDS)
def test_a_real_broken_stdout_is_one_line_and_not_exit_0(files, line, how):
    cmd = [sys.executable, "-m", "validation", *_argv(line, files)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    stdin = subprocess.PIPE
    if how == "/dev/full":
        with open("/dev/full", "w") as full:
            p = subprocess.Popen(cmd, stdin=stdin, stdout=full, stderr=subprocess.PIPE, env=env, text=True)
    elif how == "read end closed":
        r, w = os.pipe()
        os.close(r)
        p = subprocess.Popen(cmd, stdin=stdin, stdout=w, stderr=subprocess.PIPE, env=env, text=True)
        os.close(w)
    else:  # finray ... >&-
        p = subprocess.Popen(["bash", "-c", 'exec "$@" >&-', "bash", *cmd], stdin=stdin, stderr=subprocess.PIPE,
                             env=env, text=True)
    _, err = p.communicate("[0.002]\n", timeout=60)
    assert p.returncode not in (0, 2) and p.returncode > 0, err
    assert "Traceback" not in err and "Exception ignored" not in err and _one_line(err), err


# ====================================================================== 3. Ctrl-C
INTERRUPT_S = 0.3  # the in-process commands below run for minutes: a Ctrl-C at 0.3 s lands inside their work


class _CtrlCOnRead(io.StringIO):
    """A stdin that is pressed Ctrl-C the moment the command waits on it (its first read): the readiness
    signal is the read itself, not a guessed delay."""

    def _wait(self, *_args):
        signal.raise_signal(signal.SIGINT)  # the handler raises KeyboardInterrupt here
        raise AssertionError("Ctrl-C did not interrupt the read")

    read = readline = __next__ = _wait

    def __iter__(self):
        return self


def _interrupt_after(seconds):
    main_id = threading.main_thread().ident
    t = threading.Timer(seconds, signal.pthread_kill, (main_id, signal.SIGINT))
    t.start()
    return t


@pytest.mark.parametrize("line, stdin", C.INTERRUPT_COMMANDS)
def test_ctrl_c_is_one_line_and_exit_130(capsys, files, sigint_raises, line, stdin):
    if "numba" in line:  # compiled (or its cache loaded) before the clock starts
        assert main(["sense", "--node", "5", "--disp", "1mm", "--backend", "numba"]) == 0
    timer = None
    if stdin == "block":
        stdin = _CtrlCOnRead()
    else:
        timer = _interrupt_after(INTERRUPT_S)
    t0 = time.perf_counter()
    try:
        code, out, err = _run(capsys, _argv(line, files), stdin=stdin)
    finally:
        if timer is not None:
            timer.cancel()
    stopped = time.perf_counter() - t0
    assert code == 130, (code, err[-500:])
    assert "Traceback" not in err and _one_line(err), err
    assert stopped < INTERRUPT_S + 10, stopped  # at once, not at the end of the work


def _sigint_default() -> None:  # in the child, before exec: Ctrl-C is not inherited as ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_stage(p, ready: Path, stage: str, limit_s: float = 120.0) -> None:
    """Until the command has written ``stage`` to its readiness file (``validation.cli.guard.ready``)."""
    deadline = time.monotonic() + limit_s
    while not (ready.exists() and stage in ready.read_text().split("\n")):
        if p.poll() is not None:
            pytest.fail(f"the command ended (exit {p.returncode}) before it reached {stage!r}")
        if time.monotonic() > deadline:
            p.kill()
            pytest.fail(f"the command did not reach {stage!r} within {limit_s:g} s")
        time.sleep(0.02)  # a poll interval: the outcome is decided by the stage, not by this


@pytest.mark.parametrize("line, stdin, stage", [
    ("sense --node 5 --stream", "block", "stdin"),  # waiting on stdin
    ("solve {long_frame.json}", None, "solve"),  # a long frame (it used to end in a segfault)
    ("sense --node 5 --stream --backend numba --steps 10000", "[0.01]\n", "sample 1"),  # a long compiled march
])
def test_a_real_ctrl_c_is_one_line_and_exit_130(files, tmp_path, line, stdin, stage):
    ready = tmp_path / "ready"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "FINRAY_READY_FILE": str(ready)}
    p = subprocess.Popen([sys.executable, "-m", "validation", *_argv(line, files)], stdin=subprocess.PIPE,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, text=True,
                         preexec_fn=_sigint_default)
    try:
        if stdin not in ("block", None):
            p.stdin.write(stdin)
            p.stdin.flush()
        _wait_for_stage(p, ready, stage)
        p.send_signal(signal.SIGINT)
        t0 = time.perf_counter()
        _, err = p.communicate(timeout=60)
        stopped = time.perf_counter() - t0
    finally:
        p.kill()
    assert p.returncode == 130, (p.returncode, err)
    assert stopped < 10, stopped  # at once: the work it interrupts lasts minutes
    assert "Traceback" not in err and _one_line(err), err


def test_a_compiled_march_in_chunks_is_bit_identical_to_one_call(monkeypatch):
    # every chunk one increment attempt (the resumed state carried between calls) against one call
    import numpy as np

    from corot import fast, from_design, sense
    from geometry import FinRayDesign

    model = from_design(FinRayDesign())
    whole = sense(model, [9], [10e-3], controls=PathControls.of(backend="numba", n_inc=40))  # cut-backs and a snap on the way
    monkeypatch.setattr(fast, "CHUNK", 1)
    monkeypatch.setattr(fast, "CHUNK_S", 0.0)
    chunked = sense(model, [9], [10e-3], controls=PathControls.of(backend="numba", n_inc=40))
    for a, b in ((whole.solve.path_u, chunked.solve.path_u), (whole.forces_N, chunked.forces_N)):
        assert np.array_equal(a, b)
    assert whole.message == chunked.message


# ====================================================================== 4. bounded work
@pytest.mark.parametrize("line, stdin, word", C.BOUNDS, ids=[f"{i:02d}" for i in range(len(C.BOUNDS))])
def test_every_amount_of_work_has_a_stated_bound(capsys, files, line, stdin, word):
    code, out, err = _run(capsys, _argv(line, files), stdin=stdin)
    assert_bad_input(code, out, err, word)
    assert len(err) < 1000  # the value is not echoed whole


@pytest.mark.parametrize("line, bad", C.STREAM_BOUNDS, ids=["deep", "digits", "deep frame"])
def test_a_stream_line_beyond_a_bound_is_an_error_line(capsys, files, line, bad):
    assert_stream_bad_line(*_run(capsys, _argv(line, files), stdin=bad + "\n"))


# ====================================================================== 5. errors name what the user typed
@pytest.mark.parametrize("line, word", C.NAMES)
def test_an_error_names_what_the_user_typed(capsys, files, line, word):
    code, out, err = _run(capsys, _argv(line, files), stdin="[0.001]\n")
    assert_bad_input(code, out, err, word)


# ====================================================================== 6. strict parsing
@pytest.mark.parametrize("line, stdin, word", C.STRICT)
def test_each_field_is_parsed_strictly(capsys, files, line, stdin, word):
    assert_bad_input(*_run(capsys, _argv(line, files), stdin=stdin), word)


@pytest.mark.parametrize("line, bad", C.STRICT_STREAM)
def test_a_stream_sample_is_checked_as_the_option_is(capsys, files, line, bad):
    assert_stream_bad_line(*_run(capsys, _argv(line, files), stdin=_fill(bad, files) + "\n"))


# ====================================================================== 7. inputs read once
@pytest.mark.parametrize("line, code, word", C.READ_ONCE)
def test_an_input_through_a_pipe_is_read_once(capsys, files, line, code, word):
    pipes = []
    for name in [w[6:-1] for w in line.split() if w.startswith("{pipe:")]:
        r, w = os.pipe()
        data = Path(files[name]).read_bytes()
        assert len(data) < 60_000  # fits the pipe: written before the run
        os.write(w, data)
        os.close(w)
        pipes.append(r)
        line = line.replace("{pipe:" + name + "}", f"/dev/fd/{r}")
    try:
        got, out, err = _run(capsys, _argv(line, files), stdin="[0.001]\n")
    finally:
        for r in pipes:
            os.close(r)
    assert got == code, (got, err)
    assert "Traceback" not in err and word in out + err


# ====================================================================== 8. live caches
@pytest.fixture
def processes():
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    yield {"sleeper": str(sleeper.pid), "dead": str(dead.pid), "host": socket.gethostname()}
    sleeper.kill()
    sleeper.wait()


@pytest.mark.parametrize("kind, text, age", C.ABANDONED_CLAIMS, ids=[k for k, _, _ in C.ABANDONED_CLAIMS])
def test_an_abandoned_claim_is_taken_over_with_a_warning(tmp_path, caplog, processes, kind, text, age):
    store = cache.DiskCache(tmp_path)
    path = tmp_path / "k.claim"
    for name, value in processes.items():
        text = text.replace("{" + name + "}", value)
    path.write_text(text)
    os.utime(path, (time.time() - age, time.time() - age))
    assert not store.claimed_by_other("k")
    assert store.claim("k")
    assert json.loads(path.read_text())["pid"] == os.getpid()
    assert any("taken over" in r.getMessage() for r in caplog.records)


def test_a_claim_of_a_live_finray_run_is_respected(tmp_path, processes):
    pid = int(processes["sleeper"])
    (tmp_path / "k.claim").write_text(json.dumps({"pid": pid, "host": processes["host"], "run": "finray",
                                                  "started": cache._process_start(pid)}))
    assert cache.DiskCache(tmp_path).claimed_by_other("k") and not cache.DiskCache(tmp_path).claim("k")


def test_a_folder_in_place_of_an_entry_is_recomputed(tmp_path, caplog):
    from validation.records import ReferenceOutcome

    store = cache.DiskCache(tmp_path)
    (tmp_path / "k.json").mkdir()
    assert store.get("k") is None
    value = ReferenceOutcome([[0.3]], [[1e-3]], True, "ok", n_reached=1)
    store.put("k", value)
    assert store.get("k").message == "ok" and not list(tmp_path.glob("*.tmp"))
    assert any("folder" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("line", C.CACHE_COMMANDS)
def test_an_empty_finray_cache_is_refused(capsys, monkeypatch, files, line):
    monkeypatch.setenv("FINRAY_CACHE", "")
    assert_bad_input(*_run(capsys, _argv(line, files)), "FINRAY_CACHE")


def test_sigterm_removes_the_runs_own_claims(files, tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([sys.executable, "-m", "validation", *_argv(
        "tables --out {tmp}/tt --cases {cases.json} --quick --no-progress --jobs 1 --cache " + str(cache), files)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, text=True)
    deadline = time.monotonic() + 120
    while not list(cache.glob("*.claim")):  # the readiness signal: it holds its claims
        assert p.poll() is None and time.monotonic() < deadline, "the run ended or took no claim within 120 s"
        time.sleep(0.02)  # a poll interval, not a decision
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 143 and _one_line(err) and "Traceback" not in err, err
    assert not list(cache.glob("*.claim"))


# ====================================================================== 9. environment
@pytest.mark.parametrize("line, word", C.ASCII_COMMANDS)
def test_an_ascii_terminal_gets_ascii_fallbacks(files, line, word):
    res = _finray(line, files, env={"PYTHONIOENCODING": "ascii", "FINRAY_BACKEND": "numpy"})
    assert "Traceback" not in res.stderr and "UnicodeEncodeError" not in res.stderr, res.stderr
    assert res.returncode in (0, 2) and word in res.stdout + res.stderr
    assert res.returncode == 0 or _one_line(res.stderr)


def test_numba_caches_in_a_temporary_folder_when_nothing_is_writable(monkeypatch):
    from validation.cli import guard as cli_guard

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    folder = cli_guard.numba_cache_dir(writable=lambda path: False)
    assert folder is not None and Path(folder).is_dir() and os.access(folder, os.W_OK)
    assert cli_guard.numba_cache_dir(writable=lambda path: True) is None
    asked = []
    cli_guard.numba_cache_dir(writable=lambda path: asked.append(path) or True)
    assert asked and all(p.parent.is_dir() for p in asked), asked  # it asks about the packages' own folders


# ====================================================================== 10. nothing foreign in the output
@pytest.mark.parametrize("line, word", C.FOREIGN)
def test_inputs_that_would_reach_lapack_or_meshio_are_refused_first(capsys, files, line, word):
    t0 = time.perf_counter()
    code, out, err = _run(capsys, _argv(line, files))
    assert_bad_input(code, out, err, word)
    assert "On entry" not in out + err and time.perf_counter() - t0 < 5  # before any solve


def test_numpy_warnings_never_reach_the_user(capsys, monkeypatch):
    import numpy as np

    from validation.cli import beam

    real = beam.exit_code

    def noisy(*a):
        np.log(np.zeros(1))  # a RuntimeWarning inside a command
        return real(*a)

    monkeypatch.setattr(beam, "exit_code", noisy)
    with warnings.catch_warnings(record=True) as shown:  # what a user's terminal would print
        warnings.simplefilter("always")
        code, out, err = _run(capsys, ["sense", "--node", "5", "--disp", "2mm"])
    assert code == 0 and err == ""
    assert not [w for w in shown if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in shown]


# ====================================================================== 11. every subcommand runs
def test_every_subcommand_has_a_smoke_run():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == set(C.SMOKE) | set(C.SMOKE_ELSEWHERE)
    for module, test in C.SMOKE_ELSEWHERE.values():
        assert callable(getattr(__import__(module), test))


@pytest.mark.parametrize("command", list(C.SMOKE))
def test_the_quickest_real_run_of_every_subcommand(capsys, files, tmp_path, command):
    line, code, outputs = C.SMOKE[command]
    got, out, err = _run(capsys, _argv(line.replace("{tmp}", str(tmp_path)), files))
    assert got == code, (got, err[-800:])
    assert "Traceback" not in err
    if "--json" in line:
        json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in the JSON output"))
    else:
        assert out.strip()
    for name in outputs:
        assert (tmp_path / name).stat().st_size > 0, name


def test_the_battery_has_at_least_250_cases():
    n = (len(C.INPUT_OPTIONS) * len(C.BAD_FILES) + len(C.OUTPUT_DIRS) * len(C.BAD_DIRS)
         + len(C.OUTPUT_FILES) * len(C.BAD_OUTPUT_FILES) + len(C.OUTPUT_COMMANDS) * len(C.BROKEN_STDOUTS)
         + len(C.REAL_OUTPUT_COMMANDS) * len(C.REAL_BROKEN) + len(C.INTERRUPT_COMMANDS) + 4 + len(C.BOUNDS)
         + len(C.STREAM_BOUNDS) + len(C.NAMES) + len(C.STRICT) + len(C.STRICT_STREAM) + len(C.READ_ONCE)
         + len(C.ABANDONED_CLAIMS) + 2 + len(C.CACHE_COMMANDS) + 1 + len(C.ASCII_COMMANDS) + 1 + len(C.FOREIGN) + 1
         + len(C.SMOKE))
    assert n >= 250


# ====================================================================== 12. outputs are transactions (issue #33)
def _targets(tmp_path, ext):
    """An existing file, and a dangling symlink (with where it points): the two kinds of target a run must keep."""
    old = tmp_path / f"old{ext}"
    old.write_bytes(b"the user's file")
    link = tmp_path / f"link{ext}"
    link.symlink_to(tmp_path / f"pointed{ext}")
    return old, link


@pytest.mark.parametrize("line, ext", C.FAILED_RUNS)
def test_a_failed_run_leaves_every_output_as_it_was(capsys, files, tmp_path, line, ext):
    old, link = _targets(tmp_path, ext)
    for target in (old, link):
        code, out, err = _run(capsys, _argv(line, files, f=str(target)))
        assert_bad_input(code, out, err)
    assert old.read_bytes() == b"the user's file" and link.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([old.name, link.name])  # nothing created


@pytest.mark.parametrize("line, ext", C.FULL_DISK_RUNS)
def test_a_full_disk_is_exit_1_and_the_file_unchanged(capsys, monkeypatch, files, tmp_path, line, ext):
    from geometry import outputs

    old, _ = _targets(tmp_path, ext)

    def full(src, dst):  # the disk fills as the output is completed
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs.os, "replace", full)
    code, out, err = _run(capsys, _argv(line, files, f=str(old)))
    assert code == 1 and _one_line(err) and "No space left" in err and "Traceback" not in err, (code, err)
    assert old.read_bytes() == b"the user's file"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([old.name, f"link{ext}"])  # no partial file


def _not_regular(tmp_path, kind, ext):
    if kind == "/dev/null":
        return "/dev/null"
    p = tmp_path / f"x{ext}"
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "symlink to a fifo":
        os.mkfifo(tmp_path / "fifo")
        p.symlink_to(tmp_path / "fifo")
    else:
        p.symlink_to("/dev/full")
    return str(p)


@pytest.mark.parametrize("kind", C.NOT_REGULAR)
@pytest.mark.parametrize("line, ext", C.OUTPUT_FILES + [("estimate --place 4 --layout {f}", ".csv")])
def test_an_output_that_is_no_regular_file_is_refused_at_once(capsys, files, tmp_path, line, ext, kind):
    option = next(w for w in line.split() if w.startswith("--") and "{f}" in line.split(w, 1)[1][:5])
    t0 = time.perf_counter()
    code, out, err = _run(capsys, _argv(line, files, f=_not_regular(tmp_path, kind, ext)))
    assert_bad_input(code, out, err, option)
    assert ("regular file" in err or kind == "/dev/null") and time.perf_counter() - t0 < 10  # never opened


# ====================================================================== 13. streams are bounded (issue #33)
@pytest.mark.parametrize("line, stdin, where", C.LONG_LINES)
def test_a_stream_line_over_the_limit_is_refused_with_its_number(capsys, files, line, stdin, where):
    code, out, err = _run(capsys, _argv(line, files), stdin=_fill(stdin, files))
    assert_stream_bad_line(code, out, err)
    last = json.loads(out.splitlines()[-1])
    assert where in last["error"] and "limit" in last["error"]


@pytest.mark.parametrize("line", C.CLOSED_STDIN)
def test_a_closed_stdin_is_one_line(capsys, monkeypatch, files, line):
    old = sys.stdin
    monkeypatch.setattr(sys, "stdin", None)  # what Python makes of a closed fd 0 (<&-)
    try:
        code = main(_argv(line, files))
    finally:
        sys.stdin = old
    out, err = capsys.readouterr()
    assert_bad_input(code, out, err, "stdin is closed")


@pytest.mark.parametrize("line, bad", C.STRING_STREAM)
def test_a_string_is_never_a_number_in_a_stream(capsys, files, line, bad):
    assert_stream_bad_line(*_run(capsys, _argv(line, files), stdin=_fill(bad, files) + "\n"))


# ====================================================================== 14. exit codes by cause (issue #33)
@pytest.mark.parametrize("kind", C.BROKEN_STDERRS)
@pytest.mark.parametrize("line", C.BAD_WITH_BROKEN_STDERR)
def test_bad_input_is_exit_2_whatever_stderr_is(capsys, monkeypatch, files, line, kind):
    monkeypatch.setattr(sys, "stderr", None if kind == "none" else _Broken(kind))
    assert main(_argv(line, files)) == 2


def test_a_cache_that_cannot_be_written_is_one_warning_and_the_run_goes_on(tmp_path, monkeypatch, caplog):
    from validation.records import ReferenceOutcome

    store = cache.DiskCache(tmp_path)

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cache.tempfile, "mkstemp", full)
    monkeypatch.setattr(cache.os, "open", full)
    value = ReferenceOutcome([[0.3]], [[1e-3]], True, "ok", n_reached=1)
    for key in ("a", "b", "c"):
        assert store.claim(key)  # computed here, uncached
        store.put(key, value)
        assert store.get(key) is None
    warned = [r for r in caplog.records if "continues uncached" in r.getMessage()]
    assert len(warned) == 1 and "No space left" in warned[0].getMessage()


# ====================================================================== 15. strict JSON (issue #33)
@pytest.mark.parametrize("line, stdin", C.JSON_OUTPUTS)
def test_every_json_output_parses_strictly(capsys, files, line, stdin):
    from geometry.outputs import loads_strict

    code, out, err = _run(capsys, _argv(line, files), stdin=_fill(stdin, files) if stdin else None)
    assert code in (0, 1, 2) and "Traceback" not in err, err
    rows = [out] if "--stream" not in line else out.splitlines()
    assert rows and all(loads_strict(r) is not None for r in rows)  # NaN, Infinity refused


# ====================================================================== 16. a scheduler that is none (issue #33)
def _listener(answer: bytes | None):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    held = []

    def serve():
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            held.append(conn)
            if answer is not None:
                conn.sendall(answer)

    threading.Thread(target=serve, daemon=True).start()
    return srv, held


@pytest.mark.parametrize("answer, word", [(None, "does not answer within 1 s"),
                                          (b"HTTP/1.1 400 Bad Request\r\n\r\n", "not a Dask scheduler"),
                                          (b"", "not a Dask scheduler")])
def test_a_scheduler_that_is_none_is_named_within_its_timeout(answer, word):
    from validation.run.scheduler import SchedulerError, probe_scheduler

    srv, held = _listener(answer)
    if answer == b"":  # accepts, then closes
        srv.close()
        srv, held = _listener(None)
        threading.Timer(0.2, lambda: [c.close() for c in held]).start()
    address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    t0 = time.perf_counter()
    try:
        with pytest.raises(SchedulerError, match=word) as info:
            probe_scheduler(address, 1.0)
    finally:
        srv.close()
    assert f"--scheduler {address}" in str(info.value) and time.perf_counter() - t0 < 5


# ====================================================================== 17. Ctrl-C inside compiled code (issue #33)
@pytest.mark.slow
def test_snap_under_ctrl_c_never_dies_of_a_signal(files, tmp_path):
    # the case of the intermittent exit 139: 50 runs, each interrupted at a spread of moments of its work
    # (imports, meshing, numba kernels, CHOLMOD factors); each must say so in one line and exit 130
    import random

    rng = random.Random(33)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    codes = []
    for k in range(50):
        p = subprocess.Popen([sys.executable, "-m", "validation", "snap", "--out", str(tmp_path / f"s{k}"),
                              "--mesh-size", "1mm", "--case", "9"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, env=env, text=True, preexec_fn=_sigint_default)
        try:
            p.communicate(timeout=rng.uniform(0.5, 8.0))
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        codes.append(p.returncode)
        assert p.returncode in (0, 130), (k, p.returncode, err[-2000:])
        assert "Traceback" not in err and (p.returncode == 0 or _one_line(err)), err[-2000:]
    assert codes.count(130) >= 25, codes  # most runs were interrupted mid-way
