"""The marker study's summaries and its report on the issue's targets, per marker layout.

A record of the study (``validation/studies/markers.py``) is one (layout, σ, case, waypoint) with the scores
of its noisy frames; a layout is named by a key (layout, n): ``("front", 12)`` for 12 markers evenly spaced on
the front beam, ``("side", 24)`` for 24 markers on every member placed by the estimator's covariance
(:mod:`corot.placement`).

The targets (issue #24, σ = 0.05 mm): two contacts 20–36 mm apart, each force within 5 % in at least 80 % of
frames and the 1σ interval covering the true force in 60–75 % of them; one contact, force RMS at most 3 % and
the height within 1 mm.
"""

from __future__ import annotations

import numpy as np

__all__ = ["select", "summarise", "nanmax", "targets_section", "layouts_section", "TARGETS"]

#: The issue's targets at σ = 0.05 mm (fractions; height in m).
TARGETS = {"pair_within_5": 0.80, "pair_cover": (0.60, 0.75), "single_f_rms": 0.03, "single_y": 1e-3}


def select(results, key, sigma, pairs=None) -> list:
    """The records of layout ``key`` = (layout, n) at noise ``sigma`` [m] (and with ``pairs`` contacts)."""
    return [r for r in results if (r.get("layout", "front"), r["n"]) == tuple(key) and r["sigma"] == sigma
            and (pairs is None or r["pairs"] == pairs)]


def summarise(rows) -> dict:
    """Aggregate scores of trials: RMS and max errors, coverage, contact-count rate, timings."""
    tr = [t for r in rows for t in r["trials"]]
    good = [t for t in tr if t["count_ok"]]
    if not good:
        return {"n": len(tr), "count_rate": 0.0}
    fe = np.concatenate([t["f_err"] for t in good])
    ye = np.concatenate([t["y_err"] for t in good])
    fc = np.concatenate([t["f_cov"] for t in good])
    yc = np.concatenate([t["y_cov"] for t in good])
    clean = [r["clean"] for r in rows if r["clean"]["count_ok"]]
    cfe = np.concatenate([c["f_err"] for c in clean]) if clean else np.array([np.nan])
    cye = np.concatenate([c["y_err"] for c in clean]) if clean else np.array([np.nan])
    times = np.array([t["time"] for t in tr])
    f_tol = 0.02 if rows[0]["pairs"] == 1 else 0.05  # the issue's targets: 2 % (one contact), 5 % (two)
    within = [t["count_ok"] and bool(np.all(np.abs(t["f_err"]) <= f_tol) and np.all(np.abs(t["y_err"]) <= 1e-3))
              for t in tr]
    within_f = [t["count_ok"] and bool(np.all(np.abs(t["f_err"]) <= f_tol)) for t in tr]
    within_y = [t["count_ok"] and bool(np.all(np.abs(t["y_err"]) <= 1e-3)) for t in tr]
    return {"n": len(tr), "count_rate": len(good) / len(tr), "f_rms": float(np.sqrt(np.mean(fe**2))),
            "within": float(np.mean(within)), "within_f": float(np.mean(within_f)),
            "within_y": float(np.mean(within_y)), "f_p95": float(np.percentile(np.abs(fe), 95)),
            "y_p95": float(np.percentile(np.abs(ye), 95)),
            "f_max": float(np.abs(fe).max()), "y_rms": float(np.sqrt(np.mean(ye**2))), "y_max": float(np.abs(ye).max()),
            "f_cov": float(fc.mean()), "y_cov": float(yc.mean()),
            "f_sig": float(np.median(np.concatenate([t["f_sig"] for t in good]))),
            "clean_f_max": nanmax(cfe), "clean_y_max": nanmax(cye),
            "consistent": float(np.mean([t["consistent"] for t in tr])),
            "t_median_ms": float(np.median(times) * 1e3), "t_p95_ms": float(np.percentile(times, 95) * 1e3)}


def nanmax(a) -> float:
    """Largest |a| over its finite entries, NaN when there are none (no noise-free frame found the count)."""
    a = np.abs(np.asarray(a, float))
    return float(a[np.isfinite(a)].max()) if np.isfinite(a).any() else float("nan")


def targets_section(results, keys, sigma) -> list[str]:
    """Markdown: every layout at noise ``sigma`` [m] against the issue's targets (module docstring)."""
    lines = ["## The targets at σ = %g mm, every layout measured in the same run" % (sigma * 1e3), "",
             "Two contacts: the share of frames with the right count and each force within 5 % (the target: 80 %), "
             "and of forces whose 1σ interval covers the truth (the target: 60-75 %). One contact: the force's "
             "RMS error (the target: 3 %) and the share of frames with the height within 1 mm.", "",
             "| layout | markers | two: each force within 5 % | two: 1σ covers F | two: right count | "
             "two: force RMS [%] | one: force RMS [%] | one: height RMS / max [mm] | one: height within 1 mm | "
             "targets missed |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for key in keys:
        two, one = summarise(select(results, key, sigma, 2)), summarise(select(results, key, sigma, 1))
        if "f_rms" not in two or "f_rms" not in one:
            lines.append(f"| {key[0]} | {key[1]} | no frame with the right count | | | | | | | |")
            continue
        lo, hi = TARGETS["pair_cover"]
        missed = [name for name, ok in (("two: 80 %", two["within_f"] >= TARGETS["pair_within_5"]),
                                        ("two: coverage", lo <= two["f_cov"] <= hi),
                                        ("one: force RMS", one["f_rms"] <= TARGETS["single_f_rms"]),
                                        ("one: every height within 1 mm", one["y_max"] <= TARGETS["single_y"]))
                  if not ok]
        lines.append(f"| {key[0]} | {key[1]} | {100 * two['within_f']:.1f} % | {100 * two['f_cov']:.1f} % | "
                     f"{100 * two['count_rate']:.1f} % | {100 * two['f_rms']:.2f} | {100 * one['f_rms']:.2f} | "
                     f"{one['y_rms'] * 1e3:.3f} / {one['y_max'] * 1e3:.3f} | {100 * one['within_y']:.1f} % | "
                     f"{', '.join(missed) or 'none'} |")
    return lines + [""]


def layouts_section(design, keys, layouts=None) -> list[str]:
    """Markdown: where the markers of the side-face layouts are (member: positions along it, mm)."""
    if layouts is None:
        return []
    lines = ["", "## The side-face layouts (centre lines; s from the member's start, mm)", ""]
    for key in keys:
        if key[0] == "front":
            continue
        ms = layouts[key]
        by: dict = {}
        for m, s in zip(ms.member, ms.s_m):
            by.setdefault(m, []).append(f"{s * 1e3:.3g}")
        lines.append(f"- {key[0]}, {key[1]} markers: " + "; ".join(f"{m}: {', '.join(v)}" for m, v in by.items()))
    return lines
