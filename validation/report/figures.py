"""Figures: the finger under contact forces, error lines per node, deformed shapes over the reference.

matplotlib is imported inside each function (Agg backend), never at module import.
"""

from __future__ import annotations

import textwrap

import numpy as np

from geometry.outputs import save_figure
from validation.paper import paper_errors

__all__ = ["draw_frame", "plot_finger", "plot_error_lines", "plot_deformed_overlay"]


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_frame(ax, model, u=None, **style):
    """Draw the beam frame (undeformed if ``u`` is None) on ``ax``; coordinates in mm."""
    X = model.X if u is None else model.X + u.reshape(-1, 3)[:, :2]
    seg = X[model.conn] * 1e3
    from matplotlib.collections import LineCollection

    ax.add_collection(LineCollection(seg, **style))
    return X


def plot_finger(model, u, labels, forces, path, title: str = "") -> None:
    """Undeformed and deformed finger with force arrows and node labels, written to ``path`` (PNG).

    Parameters
    ----------
    model : corot.FrameModel with labelled contact nodes
    u : (n_dof,) displacements [m, rad]
    labels : (k,) loaded contact labels; forces : (k,) x-forces on the finger [N]
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 7))
    draw_frame(ax, model, None, colors="0.75", linewidths=1.0, label="undeformed")
    X = draw_frame(ax, model, u, colors="C0", linewidths=1.8, label="deformed")
    Xc = X[model.contact_nodes] * 1e3
    for k, (x, y) in enumerate(Xc, start=1):
        ax.annotate(str(k), (x, y), textcoords="offset points", xytext=(-12, 0), fontsize=8, color="0.3")
    fmax = max(float(np.max(np.abs(forces))), 1e-30)
    for k, f in zip(labels, forces):
        x, y = Xc[k - 1]
        length = 8.0 * f / fmax  # mm
        ax.annotate("", xy=(x, y), xytext=(x - length, y),
                    arrowprops=dict(arrowstyle="->", color="C3" if f >= 0 else "C1", lw=1.5))
        ax.text(x - length - 1, y + 1.2, f"{f:.3g} N", fontsize=8, color="C3", ha="right")
    ax.set_aspect("equal")
    ax.autoscale()
    ax.margins(0.15)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title or "Fin-Ray finger: co-rotational model")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)


def _select(records, table, models, method):
    """Records of ``table`` and ``method`` for ``models`` (all, in order of appearance, if None)."""
    sel = [r for r in records if r.table == str(table) and r.method == method]
    names = list(dict.fromkeys(r.model for r in sel))
    if models is not None:
        missing = [m for m in models if m not in names]
        if missing:
            raise ValueError(f"no records of table {table!r}, method {method!r} for models {missing}; have {names}")
        names = list(models)
    if not names:
        raise ValueError(f"no records of table {table!r}, method {method!r}")
    return [r for r in sel if r.model in names], names


def _case_label(recs) -> str:
    """The displacements of a column for a legend: "10 mm", "4/4 mm" or "2/2, 2/10 mm" (rows differ)."""
    cases = list(dict.fromkeys(r.case for r in recs))
    return f"{', '.join(cases)} mm" if len(cases) <= 3 else f"column {recs[0].column + 1}"


def plot_error_lines(records, path, table: str = "II", models=None, method: str = "exact", title: str = "",
                     paper_table: str | None = None, max_per_panel: int = 1) -> None:
    """Error ratio per contact node, one line per displacement level (paper Figs. 9 and 10).

    x is the contact label 1..n, y the error ratio e = (u_ref − D)/D [%];
    colour encodes the displacement column. Each model gets its own panel
    (titled by its short name, ``ErrorRecord.model_short``) when there are
    more than ``max_per_panel`` models; in a shared panel the line style
    tells the models apart. One legend for the figure, below the panels.
    Unavailable values (NaN) leave a gap. The paper's published error
    ratios are drawn as grey crosses where it has them. A table of multi-node
    rows (where one node belongs to several rows) gets markers without lines.

    Parameters
    ----------
    records : list of ErrorRecord
    path : str or Path
        Output PNG.
    table : str
        Table id of the records ("II", "mesh", "radius", ...).
    models : list of str, optional
        Model names to draw, in this order; default all.
    method : str
        "exact" or "paper".
    title : str
        Figure title; default names the table.
    paper_table : str, optional
        Paper table whose published values to draw; default ``table``
        (pass "II" for the studies, which reuse Table II's cases).
    max_per_panel : int
        Models drawn in one panel before each gets its own.
    """
    plt = pyplot()
    sel, names = _select(records, table, models, method)
    columns = sorted({r.column for r in sel})
    cmap = plt.get_cmap("viridis")
    colours = {j: cmap(0.9 * k / max(len(columns) - 1, 1)) for k, j in enumerate(columns)}
    panels = [[n] for n in names] if len(names) > max_per_panel else [names]
    n_cols = min(len(panels), 3)
    n_rows = -(-len(panels) // n_cols)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(4.2 * n_cols + 0.6, 3.4 * n_rows + 1.0), squeeze=False,
                             sharex=True, layout="constrained")
    ptab = table if paper_table is None else paper_table
    wanted = {(r.nodes, r.case, r.node) for r in sel}
    paper = np.array([(key[3], v) for key, (v, _) in paper_errors().items()
                      if key[0] == ptab and key[1:] in wanted and np.isfinite(v)]).reshape(-1, 2)
    short = {r.model: r.model_short for r in sel}
    describe = {r.model: r.model_description for r in sel}
    multi = any("+" in r.nodes for r in sel)
    handles = {}
    for ax, panel in zip(axes.ravel(), panels):
        ax.axhline(0.0, color="0.4", ls="--", lw=0.8)
        for m_i, name in enumerate(panel):
            for j in columns:
                recs = [r for r in sel if r.model == name and r.column == j]
                if not recs:
                    continue
                x, y = np.array(sorted((r.node, r.error_pct) for r in recs)).T
                label = _case_label(recs) + (f", {short[name]}" if len(panel) > 1 else "")
                style = "none" if multi else ("-", "--", "-.", ":")[m_i % 4]
                (h,) = ax.plot(x, y, ls=style, marker="o", ms=3.5, lw=1.2, color=colours[j], label=label)
                handles.setdefault(label, h)
        if len(paper):
            (h,) = ax.plot(paper[:, 0], paper[:, 1], ls="none", marker="x", ms=5, color="0.55",
                           label=f"paper, Table {ptab}")
            handles.setdefault(h.get_label(), h)
        if len(panel) == 1:
            ax.set_title(f"{short[panel[0]]}\n" + textwrap.shorten(describe[panel[0]], 70, placeholder=" …"),
                         fontsize=8)
        ax.set_xticks(sorted({r.node for r in sel}))
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("contact node")
    for ax in axes[:, 0]:
        ax.set_ylabel("error ratio e [%]")
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(title or f"Error ratio (u_ref − D)/D per node: table {table}, method {method}", fontsize=10)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", fontsize=8,
               ncol=min(len(handles), 6), frameon=False)
    save_figure(fig, path, dpi=130)
    plt.close(fig)


def plot_deformed_overlay(model, u_beam, ref_points, ref_triangles, ref_vertex_displacements, path, labels=None,
                          forces=None, title: str = "") -> None:
    """The beam model's deformed centre lines drawn over the reference's deformed mesh (paper Figs. 6, 11–15).

    Parameters
    ----------
    model : corot.FrameModel
        Beam model (``X (n_node, 2)`` [m], ``conn (n_elem, 2)``, ``contact_nodes``).
    u_beam : (n_dof,) array
        Beam displacements [m, rad], three DOFs per node.
    ref_points : (n_pt, 2) array
        Reference mesh points, undeformed [m].
    ref_triangles : (n_tri, 3) or (n_tri, 6) int array
        Triangles (the corner vertices are the first three columns).
    ref_vertex_displacements : (n_pt, 2) array
        Reference displacements at the points [m].
    path : str or Path
        Output PNG.
    labels : (k,) int array, optional
        Loaded contact labels (1..n); with ``forces`` an arrow per load.
    forces : (k,) array, optional
        x-forces on the finger [N].
    title : str
        Figure title.
    """
    import matplotlib.tri as mtri

    plt = pyplot()
    P = np.asarray(ref_points, float)[:, :2]
    U = np.asarray(ref_vertex_displacements, float)[:, :2]
    T = np.asarray(ref_triangles, int)[:, :3]
    if P.shape != U.shape:
        raise ValueError(f"ref_vertex_displacements has shape {U.shape}, ref_points {P.shape}: one (x, y) per point")
    x = (P + U) * 1e3
    tri = mtri.Triangulation(x[:, 0], x[:, 1], T)
    fig, ax = plt.subplots(figsize=(5, 7))
    ax.tripcolor(tri, facecolors=np.ones(len(T)), cmap="Blues", vmin=0.0, vmax=2.5, alpha=0.6,
                 edgecolors="none")
    ax.triplot(tri, color="0.7", lw=0.2)
    ax.plot([], [], color=plt.get_cmap("Blues")(0.35), lw=4, label="reference (deformed)")
    draw_frame(ax, model, None, colors="0.6", linewidths=0.8, linestyles="--", label="beam model (undeformed)")
    X = draw_frame(ax, model, np.asarray(u_beam, float), colors="C3", linewidths=1.6, label="beam model (deformed)")
    Xc = X[model.contact_nodes] * 1e3
    ax.plot(Xc[:, 0], Xc[:, 1], "o", ms=3, color="C3")
    if labels is not None and forces is not None:
        forces = np.asarray(forces, float)
        fmax = max(float(np.max(np.abs(forces))), 1e-30)
        for k, f in zip(labels, forces):
            xk, yk = Xc[int(k) - 1]
            length = 8.0 * f / fmax  # mm
            ax.annotate("", xy=(xk, yk), xytext=(xk - length, yk),
                        arrowprops=dict(arrowstyle="->", color="k", lw=1.2))
            ax.text(xk - length - 1, yk + 1.2, f"{f:.3g} N", fontsize=8, ha="right")
            ax.update_datalim([(xk - length - 6.0, yk)])  # keep arrow and label inside the axes
    ax.set_aspect("equal")
    ax.autoscale()
    ax.margins(0.1)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title or "Beam model over the reference (deformed)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)
