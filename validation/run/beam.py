"""The beam side of every study: one function, one set of settings.

A case row is a push: its columns are displacement levels of the same nodes, in the order the finger is
pushed. :func:`beam_path` follows the row as the finger would be pushed, each column continued from the
previous column's equilibrium (a warm start, :func:`corot.sense` with ``start``) in
:data:`N_INC_PER_COLUMN` increments to the tolerance :data:`TOL`, so that a column past a snap is
reached through it and says so (``post_snap``, ``docs/snap.md``).

The paper's method (Algorithm 4 as printed, ``method="paper"``) is run as the paper runs it: each column
from the unloaded finger, in :data:`PAPER_N_INC` increments. It does not enforce the prescribed
displacements exactly; along a warm chain the drift of one column would be the start of the next and
accumulate, so its columns are not chained. :func:`beam_row` collects the path into
the :class:`~validation.records.BeamRow` a study's records are made from. The tables, the calibration,
the design family, the joint fit and the tables' figures all call these two, so one cell has one beam
force whichever study asks for it.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from corot import NewtonControls, PaperControls, PathControls, sense
from validation.cases import Row
from validation.records import BeamRow

__all__ = ["N_INC_PER_COLUMN", "PAPER_N_INC", "TOL", "beam_path", "beam_row"]

log = logging.getLogger(__name__)

#: Load increments from one column's equilibrium to the next (and from the unloaded finger to the first).
N_INC_PER_COLUMN = 2
#: Load increments of the paper's method, each column from the unloaded finger.
PAPER_N_INC = 10
#: Residual tolerance of the beam model's Newton iterations (relative, ``corot.sense``'s ``tol``): far below
#: the accuracy the studies report (0.01 %).
TOL = 1e-9


#: the exact method's controls of every column
EXACT = PathControls(n_inc=N_INC_PER_COLUMN, newton=NewtonControls(tol=TOL))


def beam_path(model, row: Row, method: str = "exact"):
    """Yield the :class:`corot.SenseResult` of each column of ``row`` in order, until one fails.

    The exact method's failed column (``converged`` False, with its message) is the last one yielded; the
    columns after it are not reached (a push stops where the finger cannot follow it). The paper's method
    solves every column on its own, so each has its own result.
    """
    if method == "paper":  # every column from the unloaded finger (module docstring)
        for D in row.columns:
            yield sense(model, row.nodes, D, method=method, controls=PaperControls(n_inc=PAPER_N_INC, tol=TOL))
        return
    prev = None
    for D in row.columns:
        r = sense(model, row.nodes, D, method=method, start=prev, controls=EXACT)
        yield r
        if not r.converged:
            log.info("beam model stops at %s: %s", row.name, r.message)
            return
        prev = r


def beam_row(model, row: Row, method: str = "exact") -> BeamRow:
    """The beam model's forces, reached displacements and flags for every column of ``row`` (NaN where the
    path did not reach a column; its message says why)."""
    n_col, k = len(row.columns), len(row.nodes)
    F = np.full((n_col, k), np.nan)
    A = np.full((n_col, k), np.nan)
    conv = np.zeros(n_col, bool)
    lim = np.zeros(n_col, bool)
    post = np.zeros(n_col, bool)
    msgs = ["not reached: the push stopped at an earlier column"] * n_col
    t0 = time.perf_counter()
    for j, r in enumerate(beam_path(model, row, method)):
        conv[j], msgs[j] = r.converged, r.message
        if r.converged:
            F[j], A[j] = r.forces_N, r.achieved_m
            lim[j], post[j] = r.beyond_force_limit(), bool(r.post_snap)
    return BeamRow(F, A, conv, tuple(msgs), lim, time.perf_counter() - t0, post)
