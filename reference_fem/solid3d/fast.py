"""Compiled (numba) kernels of the 3D assembly: the lower-triangle pattern of Tᵀ K T and its scatter.

``assembly.lower_pattern`` and ``LowerPattern.data`` call these when numba is
installed (``pip install finray[fast]``) and fall back to their numpy forms
otherwise; both give the same pattern (the same CSC ``indptr``/``indices``,
the same entries in the same order, so the same sums to round-off).

Measured on the quick finger with 2 layers (7 954 wedges, 130 570 free
unknowns, 10.6 M element entries kept): the pattern 2.7–3.9 s (numpy:
np.unique of the keys) against 0.8–1.6 s here (a counting sort by column,
then a sort of each column's rows); the scatter of one tangent 0.27 s
(np.bincount) against 0.06–0.11 s. One shared core; timings vary 2× with the
machine's load.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["pattern_entries", "compress_columns", "scatter"]


@numba.njit(cache=True)
def _entry_count(edofs, t_ptr):
    n = 0
    ne, nl = edofs.shape
    for e in range(ne):
        for a in range(nl):
            da = t_ptr[edofs[e, a] + 1] - t_ptr[edofs[e, a]]
            if da == 0:
                continue
            for b in range(nl):
                n += da * (t_ptr[edofs[e, b] + 1] - t_ptr[edofs[e, b]])
    return n


@numba.njit(cache=True)
def pattern_entries(edofs, t_ptr, t_idx, t_val):
    """Every element entry of Tᵀ K T in the lower triangle.

    edofs : (n_elem, n_loc) full DOFs; t_ptr, t_idx, t_val : T (n_dof × n_red) in sorted CSR.
    Returns (rows, cols, src, coef), each (n_entry,): reduced row >= column, the index of
    the element entry in ``Ke.ravel()`` and the product of the two T coefficients.
    """
    n = _entry_count(edofs, t_ptr)
    rows = np.empty(n, np.int64)
    cols = np.empty(n, np.int64)
    src = np.empty(n, np.int64)
    coef = np.empty(n, np.float64)
    ne, nl = edofs.shape
    k = 0
    for e in range(ne):
        for a in range(nl):
            ra = edofs[e, a]
            for b in range(nl):
                rb = edofs[e, b]
                s = (e * nl + a) * nl + b
                for i in range(t_ptr[ra], t_ptr[ra + 1]):
                    for j in range(t_ptr[rb], t_ptr[rb + 1]):
                        if t_idx[i] >= t_idx[j]:
                            rows[k] = t_idx[i]
                            cols[k] = t_idx[j]
                            src[k] = s
                            coef[k] = t_val[i] * t_val[j]
                            k += 1
    return rows[:k], cols[:k], src[:k], coef[:k]


@numba.njit(cache=True)
def compress_columns(rows, cols, n_red):
    """CSC pattern of the entries (rows, cols) and each entry's slot in it.

    Returns (indptr (n_red + 1,), indices (nnz,), slot (n_entry,)): rows sorted within each
    column, duplicates merged, ``slot[k]`` the position of entry k in ``indices``.
    """
    n = len(rows)
    count = np.zeros(n_red + 1, np.int64)
    for k in range(n):
        count[cols[k] + 1] += 1
    start = np.cumsum(count)
    order = np.empty(n, np.int64)
    fill = start[:-1].copy()
    for k in range(n):
        c = cols[k]
        order[fill[c]] = k
        fill[c] += 1
    indptr = np.zeros(n_red + 1, np.int64)
    indices = np.empty(n, np.int32)
    slot = np.empty(n, np.int64)
    nnz = 0
    for c in range(n_red):
        seg = order[start[c]:start[c + 1]]
        if len(seg) > 0:
            perm = np.argsort(rows[seg], kind="mergesort")
            last = -1
            for p in perm:
                k = seg[p]
                if rows[k] != last:
                    last = rows[k]
                    indices[nnz] = last
                    nnz += 1
                slot[k] = nnz - 1
        indptr[c + 1] = nnz
    return indptr, indices[:nnz].copy(), slot


@numba.njit(cache=True)
def scatter(slot, coef, src, ke_flat, nnz):
    """data[slot[k]] += coef[k]·ke_flat[src[k]]: the CSC values (nnz,) from the element tangents."""
    data = np.zeros(nnz)
    for k in range(len(slot)):
        data[slot[k]] += coef[k] * ke_flat[src[k]]
    return data
