"""The output transaction (``geometry.outputs``) and the held-off signals (``geometry.interrupts``), by unit.

The claims: a write replaces its target only when complete (a failure leaves the target, a symlink and what
it points to as they were, and no temporary file); the pre-check only stats (a FIFO, a device, a dangling
symlink: nothing opened, created or removed); JSON is strict (never NaN); a signal inside a deferred block
is delivered when it ends, never inside.
"""

from __future__ import annotations

import errno
import json
import math
import os
import signal

import numpy as np
import pytest

from geometry import outputs
from geometry.interrupts import deferred_signals


def _listing(folder):
    return sorted(os.listdir(folder))


def test_a_write_replaces_the_file_a_symlink_points_to_and_keeps_the_link(tmp_path):
    target, link = tmp_path / "t.csv", tmp_path / "l.csv"
    target.write_text("old")
    os.chmod(target, 0o640)
    link.symlink_to(target)
    outputs.write_text(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o640  # its permissions kept
    assert _listing(tmp_path) == ["l.csv", "t.csv"]  # no temporary file left


@pytest.mark.parametrize("errno_, exc", [(errno.ENOSPC, outputs.OutputFailed), (errno.EACCES, PermissionError)])
def test_a_failed_write_leaves_the_target_as_it_was(tmp_path, monkeypatch, errno_, exc):
    target = tmp_path / "r.vtu"
    target.write_text("old content")

    def fail(src, dst):
        raise OSError(errno_, os.strerror(errno_))

    monkeypatch.setattr(outputs.os, "replace", fail)
    with pytest.raises(exc):
        outputs.write_text(target, "x" * 100_000)
    assert target.read_text() == "old content" and _listing(tmp_path) == ["r.vtu"]


def test_an_exception_inside_the_block_leaves_nothing(tmp_path):
    target = tmp_path / "p.png"
    with pytest.raises(KeyboardInterrupt):
        with outputs.replacing(target) as tmp:
            tmp.write_bytes(b"half")
            raise KeyboardInterrupt
    assert _listing(tmp_path) == []


def test_the_pre_check_only_stats(tmp_path):
    dangling = tmp_path / "l.csv"
    dangling.symlink_to(tmp_path / "t.csv")
    outputs.check_output_file(dangling, "--layout", (".csv",))  # writable: a new file where the link points
    assert _listing(tmp_path) == ["l.csv"] and not (tmp_path / "t.csv").exists()
    fifo = tmp_path / "f.png"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="--plot .*FIFO"):  # refused at once: never opened (it would block)
        outputs.check_output_file(fifo, "--plot", (".png",))
    full = tmp_path / "full.png"
    full.symlink_to("/dev/full")
    with pytest.raises(ValueError, match="--plot .*device"):
        outputs.check_output_file(full, "--plot", (".png",))
    for bad, word in (("", "empty"), (str(tmp_path / "no" / "x.png"), "does not exist"), (str(tmp_path), "directory")):
        with pytest.raises(ValueError, match=word):
            outputs.check_output_file(bad, "--plot", None)
    outputs.check_output_file("-", "--layout", (".csv",), stdout_ok=True)  # stdout where the caller takes it
    with pytest.raises(ValueError, match="--out ''"):
        outputs.check_output_dir("", "--out")
    assert sorted(os.listdir(tmp_path)) == ["f.png", "full.png", "l.csv"]


def test_json_is_strict_everywhere():
    text = outputs.dumps_strict({"a": float("nan"), "b": [np.inf, -np.inf, np.float64(1.5)], "c": np.bool_(True),
                                 "d": np.array([[np.nan, 2.0]]), "e": (np.int64(3), None)})
    data = outputs.loads_strict(text)
    assert data == {"a": None, "b": [None, None, 1.5], "c": True, "d": [[None, 2.0]], "e": [3, None]}
    with pytest.raises(ValueError, match="NaN"):
        outputs.loads_strict('{"x": NaN}')
    assert json.loads(outputs.dumps_strict({"p": outputs.Path("/a")})) == {"p": "/a"}
    assert math.isnan(float("nan"))  # (the parser above refused what json.loads would take)


def test_a_signal_inside_a_deferred_block_is_delivered_when_it_ends(sigint_raises):
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_signals() as held:
            signal.raise_signal(signal.SIGINT)
            reached.append("after the signal")  # the block is not broken off
            with deferred_signals() as inner:  # nested: the outer one records
                assert inner is held
            assert held.hit == signal.SIGINT
    assert reached == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Python's handler back
