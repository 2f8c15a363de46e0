"""LAPACK's banded solvers (pbtrf, pbtrs, gbsv) without the import of ``scipy.linalg``.

``from scipy.linalg import lapack`` imports all of scipy.linalg and, through
``scipy._lib._array_api``, parts of numpy.f2py: 0.15-0.2 s on the 2-core test
machine, a third of a one-shot ``finray sense``. The f2py extension
``scipy.linalg._flapack`` that ``scipy.linalg.lapack`` re-exports needs only
numpy, so it is loaded here from its file (the package ``scipy.linalg`` is
not executed). If that fails (another scipy layout), ``scipy.linalg.lapack``
is used.
"""

from __future__ import annotations

import functools

__all__ = ["flapack"]


@functools.cache
def flapack():
    """The module holding ``dpbtrf``, ``dpbtrs`` and ``dgbsv`` (scipy's f2py LAPACK wrappers)."""
    try:
        import glob
        import importlib.machinery
        import importlib.util
        import os

        spec = importlib.util.find_spec("scipy")  # the top-level package only (a few ms), not scipy.linalg
        (path,) = glob.glob(os.path.join(os.path.dirname(spec.origin), "linalg", "_flapack.*"))
        loader = importlib.machinery.ExtensionFileLoader("scipy.linalg._flapack", path)
        mod = importlib.util.module_from_spec(importlib.util.spec_from_file_location(
            "scipy.linalg._flapack", path, loader=loader))
        loader.exec_module(mod)
        if all(hasattr(mod, f) for f in ("dpbtrf", "dpbtrs", "dgbsv")):
            return mod
    except Exception:  # noqa: BLE001 - any other layout: the public module below
        pass
    from scipy.linalg import lapack

    return lapack
