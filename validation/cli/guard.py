"""The CLI's one error boundary, its output stream and its checks of path and count options.

Every ``finray`` command runs inside :func:`guarded` (called by
:func:`validation.cli.main`), which is the single place where the contract
of the README is kept:

- bad input (a usage error, an unreadable, missing or malformed file, an
  option beyond its limit): one line on stderr naming it, exit 2;
- an output that cannot be written (a full disk, a pipe closed early, a
  closed stdout): one line, exit :data:`EXIT_OUTPUT`; an output file is a
  transaction (``geometry.outputs``: the target is unchanged by a failure);
- the exit code is the cause's: a stderr that is closed or full drops the
  line, never changes the code (:class:`_Quiet`);
- Ctrl-C: one line, exit 130; SIGTERM: one line, exit 143 (claims released
  on the way out, as on Ctrl-C);
- any other exception that escapes a command: one line naming its type, exit 1
  (never a traceback; ``-v`` logs it).

The path options of every command are checked by name before the command
runs (:data:`INPUT_FILES`, :data:`OUTPUT_FILES`, :data:`OUTPUT_DIRS`): an input
is read once (``geometry.inputs``), an output must be creatable (``geometry.outputs``: only ``stat``, a
FIFO or a device refused). ``--stream`` reads stdin by :func:`stdin_lines` (bounded lines). Adding an
option of one of these kinds to a command needs only its name in the list.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import sys
import tempfile
import warnings
from pathlib import Path

__all__ = ["guarded", "OutputError", "check_paths", "stdin_lines", "MAX_LINE_CHARS", "EXIT_OUTPUT",
           "EXIT_INTERRUPTED", "EXIT_TERMINATED", "INPUT_FILES", "OUTPUT_FILES", "OUTPUT_DIRS", "ascii_fallback",
           "ready", "READY_ENV"]

log = logging.getLogger(__name__)

class CliError(Exception):
    """A usage error reported as one line."""


EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM
#: Exit code when the output cannot be written (stdout full, closed, or a pipe closed early).
EXIT_OUTPUT = 1

#: Input file options (argparse dest) and what each file is, for messages.
INPUT_FILES = {"design": "design file", "model": "model file", "markers": "marker file", "cases": "case file",
               "designs": "design file", "frame": "frame file"}
#: Output file options and the file name endings each accepts (None: any).
_IMAGES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp")
OUTPUT_FILES = {"plot": _IMAGES, "vtu": (".vtu",), "write": (".json",), "layout": (".csv",),
                "annotate": (".mp4", ".avi")}
#: Output folder options.
OUTPUT_DIRS = ("out",)

_ASCII = {"θ": "theta", "σ": "sigma", "µ": "u", "μ": "mu", "·": "*", "²": "^2", "³": "^3", "⁴": "^4", "±": "+/-",
          "×": "x", "–": "-", "—": "-", "…": "...", "≤": "<=", "≥": ">=", "≈": "~", "λ": "lambda", "ᵀ": "^T",
          "′": "'", "→": "->", "−": "-", "Δ": "d", "δ": "d", "ε": "eps", "°": "deg"}


class OutputError(Exception):
    """The output stream cannot be written; the message says why (one line)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that cleanups (claims, workers) run as on Ctrl-C."""


def ascii_fallback(text: str, encoding: str | None) -> str:
    """``text`` encodable in ``encoding``: θ, σ, µ and the other symbols of the output spelled in ASCII."""
    try:
        text.encode(encoding or "utf-8")
        return text
    except (UnicodeEncodeError, LookupError):
        text = "".join(_ASCII.get(ch, ch) for ch in text)
        return text.encode(encoding or "ascii", errors="replace").decode(encoding or "ascii", errors="replace")


class _Stream:
    """A text stream whose write errors are :class:`OutputError` and that falls back to ASCII."""

    def __init__(self, stream, name: str):
        self._s, self._name = stream, name

    def _call(self, what, *a):
        if self._s is None or getattr(self._s, "closed", False):
            raise OutputError(f"{self._name} is closed: the output is lost")
        try:
            return getattr(self._s, what)(*a)
        except UnicodeEncodeError:
            return getattr(self._s, what)(ascii_fallback(a[0], getattr(self._s, "encoding", None)))
        except (OSError, ValueError) as exc:
            why = getattr(exc, "strerror", None) or str(exc)
            raise OutputError(f"cannot write to {self._name} ({why}): the output is lost") from None

    def write(self, s):
        return self._call("write", s)

    def flush(self):
        if self._s is not None and not getattr(self._s, "closed", False):
            self._call("flush")

    def __getattr__(self, name):
        return getattr(self._s, name)


class _Quiet(_Stream):
    """stderr: a write that fails (closed, full) is dropped, so that the exit code stays the cause's (a bad
    input is 2 whether or not its line can be shown)."""

    def _call(self, what, *a):
        try:
            return super()._call(what, *a)
        except OutputError:
            return len(a[0]) if a and isinstance(a[0], str) else None


def _occupy_closed_fds() -> None:
    """A closed fd 0, 1 or 2 gets /dev/null, so that no file the run opens takes its place."""
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            os.open(os.devnull, os.O_RDWR)  # the lowest free fd: this one


def _silence_stdout() -> None:
    """After an output error: buffered bytes go nowhere, so that the interpreter's exit flush is quiet."""
    real = sys.__stdout__
    if real is None:
        return
    if sys.stdout is real or isinstance(sys.stdout, _Stream) and sys.stdout._s is real:
        try:
            fd = os.open(os.devnull, os.O_WRONLY)
            os.dup2(fd, real.fileno())
            os.close(fd)
        except (OSError, ValueError):
            pass


def _say(command: str, message: str) -> None:
    """One line on stderr; a long quoted value is cut to its start, a line to at most 600 characters."""
    line = f"finray {command}: {message}".splitlines()[0] if message else f"finray {command}"
    if len(line) > 600:
        line = re.sub(r"'([^']{40})[^']{20,}'", "'\\1…'", line)
        line = line if len(line) <= 600 else f"{line[:300]}…{line[-300:]}"
    try:
        sys.stderr.write(ascii_fallback(line, getattr(sys.stderr, "encoding", None)) + "\n")
        sys.stderr.flush()
    except Exception:  # noqa: BLE001 - stderr closed or full: the exit code still says it
        pass


_TERMINATED = [False]  # SIGTERM arrived during this run (a cleanup may re-raise it as another interrupt)
#: Ctrl-C arrived during this run: an exception that follows it (a module half imported when it came, then
#: imported again: pybind11's "already registered") is the interruption's, exit 130.
_INTERRUPTED = [False]
_LOST = [0]  # the signal of a KeyboardInterrupt raised inside a finalizer (Python drops those), 0 if none
_ACTIVE = [False]  # the guard's handlers are in force


@contextlib.contextmanager
def _signals():
    """While the command runs (restored after): SIGTERM raises :class:`Terminated` in the main thread, Ctrl-C
    KeyboardInterrupt as Python's own handler does and is remembered (an error it causes is still exit 130),
    and one that lands in a finalizer (which Python prints and drops) is sent again once it has returned."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_term(signum, frame):
        _TERMINATED[0] = True
        raise Terminated("terminated (SIGTERM)")

    def on_int(signum, frame):  # Python's own, and it remembers: an error a Ctrl-C caused is an interruption
        _INTERRUPTED[0] = True
        raise KeyboardInterrupt

    main_id = threading.main_thread().ident

    def again(sig):
        if _LOST[0] and _ACTIVE[0]:
            signal.pthread_kill(main_id, sig)

    def lost(hook):  # a signal that landed in a finalizer (the GC's): not printed and lost, but sent again once
        if issubclass(hook.exc_type, KeyboardInterrupt):  # the finalizer has returned, and remembered (exit 130)
            sig = signal.SIGTERM if issubclass(hook.exc_type, Terminated) else signal.SIGINT
            _LOST[0] = sig
            _TERMINATED[0] = _TERMINATED[0] or sig == signal.SIGTERM
            threading.Timer(0.05, again, (sig,)).start()
        else:
            old_hook(hook)

    old_hook, sys.unraisablehook = sys.unraisablehook, lost
    _ACTIVE[0] = True
    old = signal.signal(signal.SIGTERM, on_term)
    old_int = signal.getsignal(signal.SIGINT)
    if old_int is signal.default_int_handler:
        signal.signal(signal.SIGINT, on_int)
    try:
        yield
    finally:
        _ACTIVE[0] = False
        sys.unraisablehook = old_hook
        signal.signal(signal.SIGTERM, old)
        if old_int is signal.default_int_handler:
            signal.signal(signal.SIGINT, old_int)


def guarded(command: str, run, bad_input) -> int:
    """Run ``run()`` (returns the exit code) under the CLI's contract (see the module); ``bad_input()``:
    the exception types that are bad input (exit 2, their message)."""
    try:
        from geometry.inputs import read_once
        from geometry.outputs import OutputFailed, is_output_failure
    except KeyboardInterrupt:  # Ctrl-C while the first packages load: one line as always
        _say(command, "interrupted (Ctrl-C)")
        return EXIT_INTERRUPTED
    _occupy_closed_fds()
    _TERMINATED[0] = _INTERRUPTED[0] = False
    _LOST[0] = 0
    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _Stream(out, "stdout"), _Quiet(err, "stderr")
    try:
        with _signals(), read_once(), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy's: the results carry their own flags
            code = int(run())
            sys.stdout.flush()
            if _LOST[0]:  # a Ctrl-C or SIGTERM landed in a finalizer and the run went on to its end
                raise Terminated("terminated (SIGTERM)") if _LOST[0] == signal.SIGTERM else KeyboardInterrupt
            return code
    except OutputError as exc:
        _silence_stdout()
        _say(command, f"error: {exc}")
        return EXIT_OUTPUT
    except OutputFailed as exc:  # an output file: the disk is full (the file is unchanged)
        _say(command, f"error: {exc}")
        return EXIT_OUTPUT
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (Terminated, or what a cleanup made of it)
        if _TERMINATED[0]:
            text = str(exc) if isinstance(exc, Terminated) else f"terminated (SIGTERM): {exc}".rstrip(": ")
            _say(command, text)
            return EXIT_TERMINATED
        _say(command, str(exc) or "interrupted (Ctrl-C)")
        return EXIT_INTERRUPTED
    except SystemExit as exc:  # argparse inside a command, or sys.exit
        return int(exc.code or 0) if isinstance(exc.code, (int, type(None))) else 2
    except (OSError, UnicodeError, RecursionError, MemoryError) as exc:
        if _INTERRUPTED[0] or _TERMINATED[0]:  # what a Ctrl-C or SIGTERM left half done
            _say(command, "terminated (SIGTERM)" if _TERMINATED[0] else "interrupted (Ctrl-C)")
            return EXIT_TERMINATED if _TERMINATED[0] else EXIT_INTERRUPTED
        _say(command, f"error: {_os_message(exc)}")
        return EXIT_OUTPUT if is_output_failure(exc) else 2
    except Exception as exc:  # noqa: BLE001 - the boundary: one line, never a traceback
        if _interrupted(exc) or _INTERRUPTED[0] or _TERMINATED[0]:  # Ctrl-C inside a library that wrapped it
            _say(command, "terminated (SIGTERM)" if _TERMINATED[0] else "interrupted (Ctrl-C)")
            return EXIT_TERMINATED if _TERMINATED[0] else EXIT_INTERRUPTED
        if isinstance(exc, bad_input()):
            _say(command, f"error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}")
            return 2
        log.debug("unexpected error", exc_info=True)
        _say(command, f"failed: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
        return 1
    finally:
        sys.stdout, sys.stderr = out, err


#: Environment variable naming a file to which :func:`ready` appends the stage a command has reached.
READY_ENV = "FINRAY_READY_FILE"


def ready(stage: str) -> None:
    """Append ``stage`` (one line) to the file named by ``$FINRAY_READY_FILE``, if set; else nothing.

    A readiness signal for whoever drives the command (the suite's signal tests send Ctrl-C when the command
    says it is waiting on stdin or has started its work, instead of after a guessed sleep). A file that cannot
    be written is ignored: the signal is an aid, never a failure of the command.
    """
    path = os.environ.get(READY_ENV)
    if not path:
        return
    try:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(stage + "\n")
    except OSError:
        pass


#: The longest ``--stream`` line read [characters] (1 MiB; a frame of 60 markers is about 2 kB).
MAX_LINE_CHARS = 2**20


def stdin_lines(limit: int = MAX_LINE_CHARS):
    """The lines of stdin as (number, text, error): ``error`` is None, or, for a line longer than ``limit``
    characters, the one-line reason naming the line and the limit (the last item: the stream stops there,
    since what follows cannot be told apart from the rest of that line). CliError if stdin is closed."""
    stream = sys.stdin
    if stream is None or getattr(stream, "closed", False):
        raise CliError("stdin is closed: --stream reads one sample per line from stdin (give it a pipe or a file)")
    k = 0
    while True:
        try:
            line = stream.readline(limit + 1)
        except UnicodeDecodeError as exc:
            raise CliError(f"stdin line {k + 1} is not UTF-8 text ({exc.reason})") from None
        except (OSError, ValueError) as exc:
            raise CliError(f"stdin cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
        if not line:
            return
        k += 1
        if len(line) > limit:
            yield k, "", f"line {k} is longer than the limit of {limit} characters ({limit // 2**20} MiB): the stream " \
                         f"stops here"
            return
        yield k, line, None


def _interrupted(exc: BaseException) -> bool:
    """True if a KeyboardInterrupt is among the causes of ``exc``."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _os_message(exc: BaseException) -> str:
    from geometry.inputs import show_path

    if isinstance(exc, OSError):
        where = f"{show_path(exc.filename)}: " if getattr(exc, "filename", None) else ""
        return f"{where}{exc.strerror or exc}"
    if isinstance(exc, RecursionError):
        return "input nested too deeply (recursion limit)"
    if isinstance(exc, MemoryError):
        return "out of memory: the input asks for more work than this machine holds"
    return str(exc).splitlines()[0][:300]


def _writable(path: Path) -> bool:
    """True if ``path`` (or, if absent, its nearest existing folder) can be written."""
    p = Path(path)
    while not p.exists() and p != p.parent:
        p = p.parent
    return os.access(p, os.W_OK)


def numba_cache_dir(writable=_writable) -> str | None:
    """A temporary folder for numba's on-disk cache (``NUMBA_CACHE_DIR``) when it has no writable place:
    neither next to the compiled modules (a read-only install) nor under ``~/.cache`` (no writable HOME),
    where numba would raise at import. The compiled code is then cached for this run only. None when
    numba has a place (or ``NUMBA_CACHE_DIR`` is set)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    root = Path(__file__).resolve().parents[2]  # the folder that holds the packages
    if all(writable(root / pkg / "__pycache__") for pkg in ("corot", "reference_fem", "reference_fem/solid3d")):
        return None
    try:
        if writable(Path.home() / ".cache"):
            return None
    except (RuntimeError, KeyError):  # no HOME and no passwd entry
        pass
    return tempfile.mkdtemp(prefix="finray-numba-")


def check_paths(args) -> None:
    """ValueError naming the option for a path option of ``args`` that cannot be used: every input file is
    read now (once, bounded: ``geometry.inputs``), every output file and folder must be creatable
    (``geometry.outputs``: only ``stat``, nothing created or opened; a FIFO or a device refused)."""
    from geometry.inputs import InputError, read_text
    from geometry.outputs import check_output_dir, check_output_file

    for dest, what in INPUT_FILES.items():
        path = getattr(args, dest, None)
        if isinstance(path, str):
            try:
                read_text(path, what)
            except InputError as exc:
                raise ValueError(f"{'--' + dest if dest != 'frame' else 'FRAME'}: {exc}") from None
    for dest, endings in OUTPUT_FILES.items():
        path = getattr(args, dest, None)
        if isinstance(path, str):
            check_output_file(path, f"--{dest}", endings)
    for dest in OUTPUT_DIRS:
        path = getattr(args, dest, None)
        if isinstance(path, str):
            check_output_dir(path, f"--{dest}")
