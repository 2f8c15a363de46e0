"""Reading the user's input files: one rule for every file and every command.

Every input file (a design, a model, a frame, a marker or a case file) is
read by :func:`read_text` and every JSON text (a file or a ``--stream`` line)
parsed by :func:`loads_json`, so that each limit below holds everywhere and
each error is one line naming the file:

- a file is read at most :data:`MAX_INPUT_BYTES` bytes, once per CLI run
  (:func:`read_once`: ``--design <(cat d.json)`` and FIFOs work), and must be
  UTF-8 text;
- JSON may nest at most :data:`MAX_JSON_DEPTH` levels; an integer of more than
  :data:`MAX_INT_DIGITS` digits is read as a float (``inf`` past 1e308), so the
  field that takes it refuses it by name instead of Python's digit limit.

Errors are :class:`InputError` (a ``ValueError``); the loaders re-raise them as
their own error types with the same one-line message.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import stat

import numpy as np

__all__ = ["InputError", "read_text", "loads_json", "read_once", "show_path", "Count", "MAX_INPUT_BYTES",
           "MAX_JSON_DEPTH", "MAX_INT_DIGITS"]

#: The largest input file read [bytes] (16 MiB; the packaged files are a few kB).
MAX_INPUT_BYTES = 16 * 2**20
#: The deepest JSON nesting accepted (objects and lists; the formats need 4).
MAX_JSON_DEPTH = 64
#: Integers with more digits than this are read as floats (and refused by the field that takes them).
MAX_INT_DIGITS = 30


class InputError(ValueError):
    """An input file that cannot be read or parsed; the message is one line naming the file."""


_MEMO: dict | None = None  # path -> text, while read_once() is active


@contextlib.contextmanager
def read_once():
    """Within this context every file is read once: a second read of a path returns the first's text."""
    global _MEMO
    outer, _MEMO = _MEMO, {}
    try:
        yield
    finally:
        _MEMO = outer


def show_path(path, limit: int = 160) -> str:
    """``path`` as text for a message, its middle cut out when longer than ``limit`` characters."""
    s = os.fsdecode(path) if isinstance(path, (bytes, os.PathLike)) else str(path)
    return s if len(s) <= limit else f"{s[:limit // 2]}…{s[-limit // 2:]}"


def read_text(path, what: str = "input file") -> str:
    """The UTF-8 text of the file ``path`` (``what`` names it in messages: "design file", ...).

    Raises InputError: missing, a folder, unreadable (OS error, symlink loop, name too long), larger
    than :data:`MAX_INPUT_BYTES`, or not UTF-8. Reads the file once within :func:`read_once`.
    """
    key = os.fspath(path)
    if _MEMO is not None and key in _MEMO:
        return _MEMO[key]
    name = f"{what} {show_path(key)}"
    try:
        with open(key, "rb") as fh:
            st = os.fstat(fh.fileno())
            if stat.S_ISDIR(st.st_mode):
                raise IsADirectoryError(21, "Is a directory", key)
            data = fh.read(MAX_INPUT_BYTES + 1)
    except FileNotFoundError:
        raise InputError(f"{name} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"{name} is a directory, not a file") from None
    except OSError as exc:
        raise InputError(f"{name} cannot be read: {exc.strerror or exc}") from None
    if len(data) > MAX_INPUT_BYTES:
        raise InputError(f"{name} is larger than the limit of {MAX_INPUT_BYTES // 2**20} MiB")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{name} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})") from None
    if _MEMO is not None:
        _MEMO[key] = text
    return text


_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)


def _depth(text: str) -> int:
    """The deepest nesting of ``[``/``{`` in the JSON ``text`` (strings left out)."""
    b = np.frombuffer(_STRING.sub('""', text).encode("utf-8", "surrogatepass"), dtype=np.uint8)
    if not len(b):
        return 0
    step = (b == ord("[")).astype(np.int64) + (b == ord("{")) - (b == ord("]")) - (b == ord("}"))
    return int(np.cumsum(step).max(initial=0))


def _int(s: str):
    return int(s) if len(s.lstrip("-")) <= MAX_INT_DIGITS else float(s)


def loads_json(text: str, source: str):
    """``text`` parsed as JSON; InputError naming ``source`` ("design file d.json", "line 3") if it is not
    JSON or nests deeper than :data:`MAX_JSON_DEPTH`. Long integers are floats (see the module)."""
    depth = _depth(text)
    if depth > MAX_JSON_DEPTH:
        raise InputError(f"{source}: JSON nested {depth} levels deep, beyond the limit of {MAX_JSON_DEPTH}")
    try:
        return json.loads(text, parse_int=_int)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source} is not valid JSON: {exc}") from None
    except (ValueError, RecursionError) as exc:
        raise InputError(f"{source} is not valid JSON: {str(exc).splitlines()[0][:200]}") from None


class Count:
    """An argparse type: an integer option within ``lo..hi`` (its bound is stated in the error)."""

    _INT = re.compile(r"^\s*[-+]?\d{1,18}\s*$")

    def __init__(self, option: str, lo: int, hi: int):
        self.option, self.lo, self.hi = option, lo, hi
        self.__name__ = f"{option} count"

    def __call__(self, text: str) -> int:
        if not self._INT.match(text):
            raise argparse.ArgumentTypeError(f"{self.option} must be an integer in {self.lo}..{self.hi}, got "
                                             f"{text[:40]!r}")
        v = int(text)
        if v < self.lo:
            raise argparse.ArgumentTypeError(f"{self.option} must be at least {self.lo} (an integer in "
                                             f"{self.lo}..{self.hi}), got {v}")
        if v > self.hi:
            raise argparse.ArgumentTypeError(f"{self.option} must be at most {self.hi} (the limit), got {v}")
        return v
