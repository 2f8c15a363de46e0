"""The front door: the ``finray`` command line (``main.py`` parses and dispatches).

corot's own commands (``sense``, ``push``, ``solve``, ``estimate``) are in ``beam.py``, apart from the
studies' commands (``tables.py``, ``designs.py``, ``snap.py``, ``idealisation.py``, ``markers.py``).
Every command runs inside one error boundary (``guard.py``). The package imports nothing at import
time, so that ``finray sense`` starts fast.
"""
