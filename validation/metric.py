"""The paper's error metric and its summaries (docs/metric.md).

Error ratio e = (u_ref − D)/D × 100 %: D is the prescribed displacement of a
node, the co-rotational model turns D into a force F, F is applied to the
reference, and u_ref is the reference displacement of that node. Reported
signed per node; averages are means of |e| and SDs are population standard
deviations of |e|, as the paper prints them. The direct force error is
(F_corot − F_ref(D))/F_ref(D) × 100 % with F_ref(D) from displacement loading
of the reference.
"""

from __future__ import annotations

import numpy as np

__all__ = ["error_ratio", "force_error", "summarise"]


def error_ratio(u_ref, D):
    """(u_ref − D)/D × 100 [%], elementwise."""
    u_ref, D = np.asarray(u_ref, float), np.asarray(D, float)
    return (u_ref - D) / D * 100.0


def force_error(F_corot, F_ref):
    """(F_corot − F_ref)/F_ref × 100 [%], elementwise."""
    F_corot, F_ref = np.asarray(F_corot, float), np.asarray(F_ref, float)
    return (F_corot - F_ref) / F_ref * 100.0


def summarise(values) -> dict:
    """Mean and population SD of |e| over the finite values, with the count (NaN when none)."""
    a = np.abs(np.asarray(values, float))
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"mean_abs": float("nan"), "sd": float("nan"), "n": 0}
    return {"mean_abs": float(a.mean()), "sd": float(a.std()), "n": int(a.size)}
