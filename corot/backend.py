"""The backend choice: the numpy stepping (:mod:`corot.stepping`) or the compiled kernel (:mod:`corot.fast`).

With numba installed (``pip install finray[fast]``), :func:`corot.control.solve_path`
runs the whole path in one compiled call, cut-backs included. ``backend="numpy"``
(or the environment variable ``FINRAY_BACKEND=numpy`` under the default
``backend="auto"``) keeps the numpy code. :mod:`corot.fast` imports numba
when it is imported, which costs a one-shot call about 0.3 s: it is imported
here, late, by :func:`fast_module`, the one place that does, so that
``finray sense`` (numpy for one call) starts without it.
"""

from __future__ import annotations

import functools
import os

from .model import ModelError

__all__ = ["BACKENDS", "fast_module", "use_fast"]

BACKENDS = ("auto", "numpy", "numba")


@functools.cache
def fast_module():
    """:mod:`corot.fast`, or None when numba cannot be imported."""
    try:
        from . import fast  # the optional heavy dependency (numba), imported late on purpose
    except ImportError:
        return None
    return fast


def use_fast(backend: str) -> bool:
    """True if ``backend`` ("auto", "numpy" or "numba"; "auto" reads ``FINRAY_BACKEND``) selects the
    compiled kernel; a ModelError names a backend that does not exist or that needs numba."""
    if backend not in BACKENDS:
        raise ModelError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        backend = os.environ.get("FINRAY_BACKEND", "auto").strip().lower() or "auto"
        if backend not in BACKENDS:
            raise ModelError(f"FINRAY_BACKEND must be one of {BACKENDS}, got {backend!r}")
        if backend == "auto":
            return fast_module() is not None
    if backend == "numpy":
        return False
    if fast_module() is None:
        raise ModelError("backend 'numba' needs numba: pip install finray[fast]")
    return True
