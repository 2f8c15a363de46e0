"""The design-family report: one typed record per cell, per-design summaries, tables, a figure.

For every design of a family and every cell (a loaded node of one column of
one row, :func:`validation.family.design_cases`) a :class:`DesignCell` holds
the reference force F_ref(D), the force of the beam model under test
(``new``) and of the model it is compared with (``old``), their force errors
(:func:`validation.fit.joint_fit.scaled_force_error`), and the paper's error
ratio e = (u_ref − D)/D of the model under test, u_ref the reference's pad
displacement under that model's forces. :func:`summarise_designs` gives per
design the mean and max |force error| of both models and the mean and max
|e|; the writers render them (``finray designs``).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from geometry.outputs import open_text, save_figure, write_text
from validation.fit.joint_fit import reference_post_snap, scaled_force_error

__all__ = ["DesignCell", "DesignSummary", "cells_of", "summarise_designs", "write_design_table",
           "write_summary", "write_cells_csv", "plot_errors_vs_parameters", "PARAMETERS"]

#: The design parameters the figure plots the error against: (field, label, scale to the plotted unit).
PARAMETERS = (("h_front", "front beam h [mm]", 1e3), ("h_back", "back beam h [mm]", 1e3),
              ("h_cross", "crossbeam h [mm]", 1e3), ("R_node", "node radius [mm]", 1e3),
              ("n_crossbeams", "crossbeams", 1.0), ("alpha", "crossbeam angle [rad]", 1.0),
              ("height", "height [mm]", 1e3), ("width", "width [mm]", 1e3))


@dataclass(frozen=True)
class DesignCell:
    """One cell of one design: forces [N], errors [%], displacements [mm]; NaN where not available."""

    design: str
    split: str
    group: str
    nodes: str
    column: int
    node: int
    D_mm: float
    F_ref_N: float
    F_new_N: float
    F_old_N: float
    force_error_new_pct: float
    force_error_old_pct: float
    u_ref_mm: float
    e_new_pct: float
    reason: str


@dataclass(frozen=True)
class DesignSummary:
    """Per design: mean and max |force error| of both models and |e| of the new one [%], over its cells."""

    design: str
    split: str
    changes: str
    n_cells: int
    n_available: int
    mean_force_new: float
    max_force_new: float
    mean_force_old: float
    max_force_old: float
    mean_e_new: float
    max_e_new: float


def cells_of(target, F_new, F_old, u_ref, e_reasons, snapped=None) -> list[DesignCell]:
    """The cells of one design (a :class:`validation.fit.joint_fit.DesignTarget`).

    ``F_new``, ``F_old``, ``u_ref`` are per row (n_col, n_node) arrays [N], [N], [m]; ``e_reasons`` per
    row the reason a column has no u_ref ("" where it has); ``snapped`` = (new, old), per row (n_col,)
    bool, the columns each beam model reached through a snap (:func:`validation.run.beam.beam_row`).

    A cell where a beam model and the reference lie on different sides of a snap (one has snapped, the
    other not yet) compares two branches, not two stiffnesses: that model's force error (and e) is N.A.
    there, with the reason, and stays out of the design's mean and max.
    """
    out = []
    for r, row in enumerate(target.rows):
        F_ref = target.F_ref[r]
        ref_post = reference_post_snap(row, target.outcomes[r])
        none = np.zeros(len(row.columns), dtype=bool)
        sides = (none, none) if snapped is None else tuple(np.asarray(s[r]) != ref_post for s in snapped)
        err_new = np.where(sides[0][:, None], np.nan, scaled_force_error(F_new[r], F_ref))
        err_old = np.where(sides[1][:, None], np.nan, scaled_force_error(F_old[r], F_ref))
        for j, D in enumerate(row.columns):
            ref_msg = target.outcomes[r].waypoint_message(j) if not np.all(np.isfinite(F_ref[j])) else ""
            side_msg = _side_message(ref_post[j], sides[0][j], sides[1][j])
            for i, (node, d) in enumerate(zip(row.nodes, D)):
                u = float(u_ref[r][j, i]) if not sides[0][j] else math.nan
                reason = "; ".join(m for m in (ref_msg and f"reference by displacement: {ref_msg}", side_msg,
                                               e_reasons[r][j]) if m)
                out.append(DesignCell(
                    design=target.id, split=target.split, group=row.group, nodes=row.name, column=j, node=int(node),
                    D_mm=d * 1e3, F_ref_N=float(F_ref[j, i]), F_new_N=float(F_new[r][j, i]),
                    F_old_N=float(F_old[r][j, i]), force_error_new_pct=float(err_new[j, i]),
                    force_error_old_pct=float(err_old[j, i]), u_ref_mm=u * 1e3,
                    e_new_pct=float((u - d) / d * 100.0) if math.isfinite(u) else math.nan, reason=reason))
    return out


def _side_message(ref_post: bool, new_differs: bool, old_differs: bool) -> str:
    """Why a cell compares two branches of a snap (docs/snap.md), or ""."""
    who = " and ".join(n for n, d in (("new", new_differs), ("old", old_differs)) if d)
    if not who:
        return ""
    if ref_post:
        return f"the reference's path has snapped before this push and the {who} model's has not: N.A."
    return f"the {who} model's path has snapped before this push and the reference's has not: N.A."


def _stats(values) -> tuple[float, float]:
    a = np.abs(np.asarray(values, float))
    a = a[np.isfinite(a)]
    return (float(a.mean()), float(a.max())) if a.size else (math.nan, math.nan)


def summarise_designs(cells, family) -> list[DesignSummary]:
    """Per design of ``family`` (a :class:`validation.family.DesignFamily`), in file order."""
    out = []
    for fd in family.designs:
        mine = [c for c in cells if c.design == fd.id]
        mf_new, xf_new = _stats([c.force_error_new_pct for c in mine])
        mf_old, xf_old = _stats([c.force_error_old_pct for c in mine])
        me, xe = _stats([c.e_new_pct for c in mine])
        out.append(DesignSummary(
            design=fd.id, split=fd.split, changes=", ".join(f"{k} = {v:g}" for k, v in fd.changes.items()) or "none",
            n_cells=len(mine), n_available=sum(math.isfinite(c.force_error_new_pct) for c in mine),
            mean_force_new=mf_new, max_force_new=xf_new, mean_force_old=mf_old, max_force_old=xf_old,
            mean_e_new=me, max_e_new=xe))
    return out


def fmt(v: float, digits: int = 2) -> str:
    return "N.A." if not math.isfinite(v) else f"{v:.{digits}f}"


def write_design_table(path, design_id: str, cells, new_label: str, old_label: str) -> Path:
    """A Markdown table of one design's cells (forces, force errors of both models, u_ref and e)."""
    lines = [f"# Design {design_id}", "", f"- new: {new_label}", f"- old: {old_label}",
             "- force error: (F − F_ref)/max|F_ref| of the column [%] (the relative force error on one node)",
             "- e = (u_ref − D)/D [%], u_ref the reference's pad displacement under the new model's forces", "",
             "| nodes | D [mm] | node | F_ref [N] | F new [N] | err new [%] | F old [N] | err old [%] "
             "| u_ref [mm] | e new [%] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    notes = []
    for c in cells:
        mark = ""
        if c.reason:
            notes.append(c.reason)
            mark = f" ({len(notes)})"
        lines.append(f"| {c.nodes} | {c.D_mm:g} | {c.node} | {fmt(c.F_ref_N, 4)} | {fmt(c.F_new_N, 4)} | "
                     f"{fmt(c.force_error_new_pct)} | {fmt(c.F_old_N, 4)} | {fmt(c.force_error_old_pct)} | "
                     f"{fmt(c.u_ref_mm, 4)} | {fmt(c.e_new_pct)}{mark} |")
    if notes:
        lines += ["", "N.A. and marked cells:"] + [f"{k}. {n}" for k, n in enumerate(notes, start=1)]
    path = Path(path)
    write_text(path, "\n".join(lines) + "\n")
    return path


def aggregate(summaries, split: str) -> dict:
    mine = [s for s in summaries if s.split == split]
    if not mine:
        return {}

    def worst(attr):
        v = [getattr(s, attr) for s in mine if math.isfinite(getattr(s, attr))]
        return max(v) if v else math.nan

    return {"designs": len(mine), "worst_mean_force_new": worst("mean_force_new"),
            "worst_max_force_new": worst("max_force_new"), "worst_mean_force_old": worst("mean_force_old"),
            "worst_max_force_old": worst("max_force_old"), "worst_mean_e_new": worst("mean_e_new"),
            "worst_max_e_new": worst("max_e_new")}


def write_summary(out, summaries, setup: str) -> tuple[Path, Path]:
    """``summary.md`` (per design, training and held-out apart) and ``summary.json`` (null for N.A.)."""
    out = Path(out)
    lines = ["# Design family: beam model against the reference", "", setup, "",
             "Errors in %: force error (F − F_ref)/max|F_ref| of the column (relative force error on one node), "
             "mean and max of |.| over the design's cells; e = (u_ref − D)/D of the new model.", ""]
    for split in ("training", "held-out"):
        mine = [s for s in summaries if s.split == split]
        if not mine:
            continue
        lines += [f"## {split} designs", "",
                  "| design | changes | cells | force new mean | max | force old mean | max | e new mean | max |",
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
        for s in mine:
            lines.append(f"| [{s.design}]({s.design}.md) | {s.changes} | {s.n_available}/{s.n_cells} | "
                         f"{fmt(s.mean_force_new)} | {fmt(s.max_force_new)} | {fmt(s.mean_force_old)} | "
                         f"{fmt(s.max_force_old)} | {fmt(s.mean_e_new)} | {fmt(s.max_e_new)} |")
        agg = aggregate(summaries, split)
        lines += ["", f"Worst design ({split}): mean |force error| {fmt(agg['worst_mean_force_new'])} % new, "
                      f"{fmt(agg['worst_mean_force_old'])} % old; max {fmt(agg['worst_max_force_new'])} % new, "
                      f"{fmt(agg['worst_max_force_old'])} % old.", ""]
    lines += ["![error against each design parameter](errors_vs_parameters.png)", ""]
    md = out / "summary.md"
    write_text(md, "\n".join(lines))

    def clean(v):
        return None if isinstance(v, float) and not math.isfinite(v) else v

    data = {"designs": [{k: clean(v) for k, v in asdict(s).items()} for s in summaries],
            "aggregate": {sp: {k: clean(v) for k, v in aggregate(summaries, sp).items()} for sp in
                          ("training", "held-out")}}
    js = out / "summary.json"
    write_text(js, json.dumps(data, indent=1, allow_nan=False) + "\n")
    return md, js


def write_cells_csv(path, cells) -> Path:
    """Every cell, one CSV line each (empty for N.A.)."""
    path = Path(path)
    names = [f.name for f in fields(DesignCell)]
    with open_text(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for c in cells:
            w.writerow(["" if isinstance(v, float) and not math.isfinite(v) else v for v in astuple_cell(c)])
    return path


def astuple_cell(c: DesignCell) -> tuple:
    return tuple(getattr(c, f.name) for f in fields(DesignCell))


def plot_errors_vs_parameters(path, summaries, family) -> Path:
    """Mean |force error| per design against each design parameter (new filled, old open; held-out red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(13, 6), sharey=True)
    by_id = {fd.id: fd.design for fd in family.designs}
    for ax, (field, label, scale) in zip(axes.ravel(), PARAMETERS):
        for s in summaries:
            x = getattr(by_id[s.design], field) * scale
            colour = "tab:red" if s.split == "held-out" else "tab:blue"
            ax.plot(x, s.mean_force_new, "o", color=colour, ms=6)
            ax.plot(x, s.mean_force_old, "o", mfc="none", color=colour, ms=6)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("mean |force error| [%]")
    axes[0, 0].plot([], [], "o", color="tab:blue", label="training, new")
    axes[0, 0].plot([], [], "o", color="tab:red", label="held-out, new")
    axes[0, 0].plot([], [], "o", mfc="none", color="gray", label="old rule")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Beam model against the reference over the design family")
    fig.tight_layout()
    path = Path(path)
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
