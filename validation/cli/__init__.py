"""The front door: the ``finray`` command line (``app.py`` parses and dispatches; :func:`main`).

corot's own commands (``sense``, ``push``, ``solve``, ``estimate``) are in ``beam.py``, apart from the
studies' commands (``tables.py``, ``designs.py``, ``snap.py``, ``idealisation.py``, ``markers.py``,
``grasp.py``). Every command runs inside one error boundary (``guard.py``). Importing the package loads
only the standard library, so that ``finray sense`` starts fast.
"""
from validation.cli.app import build_parser, main

__all__ = ["main", "build_parser"]
