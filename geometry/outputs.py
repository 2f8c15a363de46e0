"""Writing the user's output files: one rule for every file and every command (the twin of ``geometry.inputs``).

Every output (a figure, a VTU mesh, a CSV or JSON file, a marker layout, a
model written by ``--write``, each file of a report folder) is a transaction:

- it is written to a temporary file in the folder of its target and renamed
  over the target (``os.replace``) only when complete, so a failed run
  (a full disk, an error, Ctrl-C) leaves the target exactly as it was. A
  symlink is followed: the file it points to is replaced, the link kept.
- :func:`check_output_file` and :func:`check_output_dir`, the pre-checks of
  the CLI's path options, never create, truncate, delete or open anything:
  they ``stat`` only. A target that exists and is not a regular file (a FIFO,
  a device such as ``/dev/full``, a socket) is refused with one line, so
  that no run blocks on opening it. ``-`` (stdout) is accepted where the
  caller says so (``stdout_ok``); the writers then write to ``sys.stdout``.
- a write that fails (a full disk, a quota, an I/O error) raises
  :class:`OutputFailed` naming the file: the CLI's exit code 1 (an output
  failure, not bad input).

JSON is strict everywhere (:func:`dumps_strict`): a non-finite number is
``null`` (the record says why beside it), never ``NaN``; numpy scalars and
arrays become plain numbers and lists.

The API (for every command and study):

- ``check_output_file(path, option, endings=None, stdout_ok=False)``,
  ``check_output_dir(path, option)``: ValueError naming the option;
- ``replacing(path)``: a context manager yielding the temporary path to write
  (with the target's ending, so that matplotlib and meshio see the format);
- ``write_text``, ``write_bytes``, ``write_json``, ``save_figure``,
  ``open_text`` (a context manager yielding a text file): the writers;
- ``dumps_strict``, ``loads_strict``: strict JSON out and in.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import stat
import sys
import tempfile
from pathlib import Path

__all__ = ["OutputFailed", "check_output_file", "check_output_dir", "replacing", "write_text", "write_bytes",
           "write_json", "save_figure", "open_text", "dumps_strict", "loads_strict", "json_values",
           "is_output_failure", "STDOUT"]

#: The name that means stdout where a caller accepts it.
STDOUT = "-"

#: errno values of a write that failed for lack of room or a broken device: an output failure (exit 1).
_FULL = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO}

#: Folders whose files are not outputs (kernel and device file systems).
_PSEUDO = ("/proc", "/sys", "/dev")


class OutputFailed(Exception):
    """An output file could not be written (a full disk, an I/O error); the target is unchanged."""


def is_output_failure(exc: BaseException) -> bool:
    """True if ``exc`` is a write that failed for lack of room or a broken device (not a bad path)."""
    return isinstance(exc, OutputFailed) or isinstance(exc, OSError) and exc.errno in _FULL


def _shown(path) -> str:
    s = os.fsdecode(path) if isinstance(path, (bytes, os.PathLike)) else str(path)
    return s if len(s) <= 160 else f"{s[:80]}…{s[-80:]}"


def _target(path) -> Path:
    """The file a write of ``path`` replaces: ``path``, or what its symlinks point to (dangling: where)."""
    p = Path(os.fspath(path))
    try:
        return Path(os.path.realpath(p))
    except (OSError, ValueError):
        return p


def _is_pseudo(p: Path) -> bool:
    s = str(p)
    return any(s == root or s.startswith(root + "/") for root in _PSEUDO)


def check_output_file(path, option: str, endings=None, stdout_ok: bool = False) -> None:
    """ValueError naming ``option`` unless ``path`` can be written as a file: a name (ending in one of
    ``endings`` when given) in an existing writable folder, and, if it exists (after its symlinks), a regular
    file. Only ``stat``: nothing is created, opened, truncated or removed."""
    if path is None:
        return
    text = os.fsdecode(path) if isinstance(path, (bytes, os.PathLike)) else str(path)
    if text == STDOUT and stdout_ok:
        return
    shown = _shown(text)
    if not text.strip():
        raise ValueError(f"{option} '{text}': give a file name (an empty name is no file)")
    p = Path(text)
    if endings and p.suffix.lower() not in endings:
        raise ValueError(f"{option} {shown}: give a file name ending in {', '.join(endings)}")
    try:
        if any(len(os.fsencode(part)) > 255 for part in p.parts):
            raise OSError(errno.ENAMETOOLONG, "File name too long")
        target = _target(p)
        if target.is_dir():
            raise ValueError(f"{option} {shown} is a directory; give a file name")
        if not target.parent.is_dir():
            folder = p.parent if target.parent == p.parent else target.parent
            raise ValueError(f"{option} {shown}: folder {_shown(folder.name or folder)} does not exist")
        if target.exists():
            mode = target.stat().st_mode
            if not stat.S_ISREG(mode):
                raise ValueError(f"{option} {shown} is {_kind(mode)}, not a regular file: give a file name")
        if _is_pseudo(target):
            raise ValueError(f"{option} {shown}: under /proc, /sys or /dev, not a place for an output file")
        if not os.access(target.parent, os.W_OK | os.X_OK) or target.exists() and not os.access(target, os.W_OK):
            raise OSError(errno.EACCES, "Permission denied")  # a read-only file is not replaced either
    except OSError as exc:
        raise ValueError(f"{option} {shown} cannot be written: {exc.strerror or exc}") from None


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_output_dir(path, option: str) -> None:
    """ValueError naming ``option`` unless ``path`` is a writable folder or can be created as one under a
    writable folder. Only ``stat``: nothing is created or removed."""
    text = os.fsdecode(path) if isinstance(path, (bytes, os.PathLike)) else str(path)
    shown = _shown(text)
    if not text.strip():
        raise ValueError(f"{option} '{text}': give a folder name (an empty name would be the current folder)")
    p = Path(text)
    try:
        if p.exists() and not p.is_dir():
            raise ValueError(f"{option} {shown} is a file, not a folder")
        if any(len(os.fsencode(part)) > 255 for part in p.parts):
            raise OSError(errno.ENAMETOOLONG, "File name too long")
        ancestor = p
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise OSError(errno.ENOTDIR, f"{ancestor.name} is not a folder")
        if _is_pseudo(_target(ancestor)):
            raise OSError(errno.EACCES, f"{_target(ancestor)} is a kernel or device folder")
        if not os.access(ancestor, os.W_OK | os.X_OK):
            raise OSError(errno.EACCES, "Permission denied")
    except OSError as exc:
        raise ValueError(f"{option} {shown}: the folder cannot be written ({exc.strerror or exc})") from None


@contextlib.contextmanager
def replacing(path):
    """Yield a temporary path beside ``path``'s target (same ending); on success it replaces the target, on
    any failure it is removed and the target left as it was. OSError of a full disk: :class:`OutputFailed`."""
    target = _target(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name[:60]}.", suffix=f".tmp{target.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _mode(target))
        os.replace(tmp, target)
    except OSError as exc:
        _remove(tmp)
        if exc.errno in _FULL:
            raise OutputFailed(f"{_shown(path)} could not be written ({exc.strerror or exc}): the file is "
                               f"unchanged") from None
        raise
    except BaseException:
        _remove(tmp)
        raise


def _remove(tmp) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass


def _mode(target: Path) -> int:
    """The permissions of the written file: the target's own if it exists, else the umask's default."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def open_text(path, newline=None):
    """A text file (UTF-8) that replaces ``path`` when the block ends without error (``-``: stdout)."""
    if os.fspath(path) == STDOUT:
        yield sys.stdout
        return
    with replacing(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline=newline) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` as a transaction (see the module); the path."""
    with open_text(path) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` as a transaction; the path."""
    with replacing(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def write_json(path, obj, **kw) -> Path:
    """Write ``obj`` as strict JSON (:func:`dumps_strict`) to ``path`` as a transaction; the path."""
    return write_text(path, dumps_strict(obj, **kw) + "\n")


def save_figure(fig, path, **kw) -> Path:
    """``fig.savefig`` to ``path`` as a transaction (the format from the target's ending)."""
    with replacing(path) as tmp:
        fig.savefig(str(tmp), **kw)
    return Path(path)


def json_values(obj, default=None):
    """``obj`` with every non-finite float as None and numpy values, tuples and paths made plain; an object
    JSON does not know is given to ``default`` (its result made plain in turn)."""
    if isinstance(obj, dict):
        return {k if isinstance(k, (str, int, float, bool)) or k is None else str(k): json_values(v, default)
                for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_values(v, default) for v in obj]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):  # a numpy array or scalar (numba's bools too)
        return json_values(obj.tolist(), default)
    if obj is None or isinstance(obj, (str, bool, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if default is not None:
        return json_values(default(obj), None)
    return obj


def dumps_strict(obj, default=None, **kw) -> str:
    """JSON text of ``obj``: NaN and ±inf as null, numpy values plain (numba's bools included); never
    ``NaN``. ``default`` turns what JSON does not know into what it does (else TypeError)."""
    return json.dumps(json_values(obj, default), allow_nan=False, **kw)


def _no_constant(name):
    raise ValueError(f"{name} is not JSON (RFC 8259 has no {name})")


def loads_strict(text: str):
    """``text`` parsed as strict JSON: ``NaN``, ``Infinity`` and ``-Infinity`` are refused (ValueError)."""
    return json.loads(text, parse_constant=_no_constant)
