"""The tip cases past their snap in both models: ``finray snap --out DIR [--quick]``.

Nodes 9, 8+9 and 7+8+9 pushed to 10 mm pass critical points on both
models' displacement paths (docs/snap.md). For each case this solves the
packaged beam model (``corot.sense``, arc length through the critical points)
and the continuum reference (``reference_fem.solve_reference``, the same rule),
and writes

* ``snap.md``: per case and model, the snap displacement, the forces before
  and after it, the post-snap forces at 10 mm and their difference;
* ``snap_<nodes>_path.png``: the pad or contact force against the push along
  both paths (every accepted step of the continuation);
* ``snap_<nodes>_shapes.png``: the deformed finger just before the snap and
  at 10 mm, the beam model over the reference.

Reference solves take 5–30 s each on the default mesh (``--quick``: the
coarse one).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import corot
from corot import sense
from geometry import FinRayDesign
from geometry.depth import DEFAULT_PLANE
from geometry.outputs import save_figure, write_text
from reference_fem import build_mesh, solve_reference
from validation.fit.depth_fit import idealisation_note
from validation.report.figures import draw_frame, pyplot

#: the tip cases: contact labels, all pushed to ``D_END`` [m]
CASES = ((9,), (8, 9), (7, 8, 9))


D_END = 10e-3


#: [m] the "before" state: this far short of the beam model's snap displacement
BEFORE = 0.1e-3


def _beam(model, nodes):

    res = sense(model, list(nodes), [D_END] * len(nodes))
    if not res.converged or res.snap is None:
        raise RuntimeError(f"beam model, nodes {nodes}: no post-snap state ({res.message})")
    c = res.solve.controlled
    path_D, path_F = res.solve.path_u[:, c], res.solve.path_F[:, c]
    d_snap = float(np.max(res.snap.displacement_from))
    before = sense(model, list(nodes), [d_snap - BEFORE] * len(nodes))
    return res, path_D, path_F, d_snap, before


def _reference(mesh, nodes, d):

    res = solve_reference(mesh, list(nodes), disp=[[d] * len(nodes)])
    if not res.converged:
        raise RuntimeError(f"reference, nodes {nodes} at {d * 1e3:g} mm: {res.message}")
    return res


def _plot_path(nodes, beam_D, beam_F, ref, path) -> None:

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, label in enumerate(nodes):
        ax.plot(beam_D[:, k] * 1e3, beam_F[:, k], "-", color=f"C{k}", lw=1.2, label=f"beam model, node {label}")
        ax.plot(ref.substep_loads[:, k] * 1e3, ref.substep_forces_N[:, k], ".", ms=2.5, color=f"C{k}",
                label=f"reference, node {label}")
    ax.axvline(D_END * 1e3, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("push of the contact point(s) [mm]")
    ax.set_ylabel("contact force [N]")
    ax.set_title(f"nodes {'+'.join(map(str, nodes))}: the path through its critical points")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)


def _plot_shapes(model, nodes, states, path) -> None:
    """``states``: ((title, beam u, reference result), ...) side by side."""
    import matplotlib.tri as mtri


    plt = pyplot()
    fig, axes = plt.subplots(1, len(states), figsize=(4.2 * len(states), 6))
    for ax, (title, u, ref) in zip(np.atleast_1d(axes), states):
        x = (ref.points[:, :2] + ref.vertex_displacements) * 1e3
        tri = mtri.Triangulation(x[:, 0], x[:, 1], ref.triangles[:, :3])
        ax.triplot(tri, color="0.75", lw=0.2)
        draw_frame(ax, model, None, colors="0.6", linewidths=0.8, linestyles="--")
        draw_frame(ax, model, u, colors="C3", linewidths=1.5)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x [mm]")
    fig.suptitle(f"nodes {'+'.join(map(str, nodes))}: reference mesh (grey), beam model (red), undeformed (dashed)",
                 fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)


def _fmt(v) -> str:
    return " / ".join(f"{x:.4f}" for x in np.atleast_1d(v))


def run_snap_study(out, quick: bool = False, cases=CASES, mesh_size: float | None = None) -> list[str]:
    """Solve the tip cases (``cases``, default :data:`CASES`) in both models, write ``out/snap.md`` and the
    figures; returns the report's lines."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model = corot.from_design(FinRayDesign())
    mesh = build_mesh(quick=quick) if mesh_size is None else build_mesh(mesh_size=mesh_size)
    lines = ["# The tip cases past their snap", "",
             f"Beam model: {model.description}. Reference: "
             f"{'quick' if quick and mesh_size is None else 'default' if mesh_size is None else f'{mesh_size * 1e3:g} mm'}"
             " mesh, pads. "
             "Forces in N per node, pushes in mm; the rule is docs/snap.md.", "",
             f"Reference {idealisation_note(FinRayDesign(), DEFAULT_PLANE)}.", "",
             "| nodes | model | snaps at [mm] | force before → after the snap | at 10 mm | stable |",
             "|---|---|---:|---|---|---|"]
    for nodes in cases:
        name = "+".join(map(str, nodes))
        beam, bD, bF, d_snap, before = _beam(model, nodes)
        ref = _reference(mesh, nodes, D_END)
        ref_before = _reference(mesh, nodes, d_snap - BEFORE)
        s = beam.snap
        lines.append(f"| {name} | beam | {d_snap * 1e3:.3f} | {_fmt(s.reactions_before)} → {_fmt(s.reactions_after)} "
                     f"| {_fmt(beam.forces_N)} | {beam.stable} |")
        rs = ref.snaps[0] if ref.snaps else None
        snap_ref = "—" if rs is None else f"{max(rs.displacement_from) * 1e3:.3f}"
        jump = "—" if rs is None else f"{_fmt(rs.reactions_before)} → {_fmt(rs.reactions_after)}"
        lines.append(f"| {name} | reference | {snap_ref} | {jump} | {_fmt(ref.forces_N[-1])} | {ref.stable} |")
        diff = (beam.forces_N - ref.forces_N[-1]) / np.max(np.abs(ref.forces_N[-1]))
        lines.append(f"| {name} | (beam − ref) / max ref | | | {' / '.join(f'{x:+.2%}' for x in diff)} | |")
        _plot_path(nodes, bD, bF, ref, out / f"snap_{name}_path.png")
        _plot_shapes(model, nodes, [(f"{(d_snap - BEFORE) * 1e3:.2f} mm, before the snap", before.solve.u, ref_before),
                                    ("10 mm, after the snap", beam.solve.u, ref)], out / f"snap_{name}_shapes.png")
    write_text((out / "snap.md"), "\n".join(lines) + "\n")
    return lines
