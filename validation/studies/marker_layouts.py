"""The marker layouts of the marker study, and the beam model's own error at candidate marker points.

Three kinds of layout, each keyed (layout, n):

- ``("front", n)``: n markers evenly spaced on the front beam's centre line, 4 mm from its ends;
- ``("side", n)``: n markers on the centre lines of every member, placed by the estimator's covariance
  alone (:func:`corot.placement.place_markers`; what ``finray estimate --place N`` writes);
- ``("side-me", n)``: the same design with each candidate weighed by its noise and the beam model's own
  error there, sqrt(σ² + e²) (:func:`model_error_map`): the design then shuns the points where the beam
  model is least accurate.

The model error e of a candidate is the RMS over calibration cases of the difference between the continuum
reference's displacement there and the beam model's under the reference's own pad forces (true loads, no
fit), per component. The calibration cases (:data:`CALIBRATION`) are single pads at heights and pushes
that none of the study's cases uses (a quarter of the crossbeam spacing above nodes 2-7, pushed 3 and 7 mm),
and no pair: the study's pairs are out of the calibration's sample.
"""

from __future__ import annotations

import numpy as np

from corot.markers import MarkerSet
from corot.placement import place_markers
from reference_fem.assembly import discretise
from validation.studies.marker_friction import ContactTruth

__all__ = ["front_markers", "model_error_map", "calibration_cases", "marker_layouts"]


def front_markers(design, n: int, sigma: float, offset: float = 0.0) -> MarkerSet:
    """``n`` markers evenly spaced on the front beam's centre line (or ``offset`` from it), 4 mm from its ends."""
    s = np.linspace(4e-3, design.height - 4e-3, n)
    return MarkerSet(member=("front",) * n, s_m=s, offset_m=np.full(n, offset), disp_m=np.zeros((n, 2)),
                     sigma_m=np.full((n, 2), sigma), name=f"{n} front markers")


def calibration_cases(design, case_type) -> list:
    """Single pads a quarter of the crossbeam spacing above nodes 2-7, pushed 3 and 7 mm (``case_type``: the
    study's StudyCase)."""
    pitch = design.crossbeam_spacing
    return [case_type((float((k + 0.25) * pitch),), (3e-3, 7e-3), f"calibration at {(k + 0.25) * pitch * 1e3:.4g} mm")
            for k in range(2, 8)]


def model_error_map(mesh, model, design, candidates: MarkerSet, solved: list, sample_field, sampler) -> np.ndarray:
    """(n_cand,) the beam model's RMS error per component at each candidate [m] over the ``solved`` reference
    cases, a list of (case, solution) (``sample_field`` interpolates the reference, ``sampler(truth)`` gives the
    beam model's displacements of a MarkerSet under a :class:`validation.studies.marker_friction.ContactTruth`)."""
    X = candidates.material_points(design)
    sq, n = np.zeros(candidates.n), 0
    for case, sol in solved:
        for j in range(case.path.shape[0]):
            F = sol["forces"][j]
            if not np.all(np.isfinite(F)):
                continue
            ref = sample_field(mesh, sol["u"][j], X)
            beam = sampler(ContactTruth(tuple(F), (0.0,) * len(F), case.heights_m))(candidates)
            sq += ((ref - beam) ** 2).sum(axis=1) / 2
            n += 1
    if n == 0:
        raise ValueError("no calibration case of the reference converged: no model error map")
    return np.sqrt(sq / n)


def marker_layouts(model, design, counts, side_counts, me_counts=(), error_map=None) -> dict:
    """The layouts of the module docstring: front for ``counts``, side for ``side_counts`` and side-me for
    ``me_counts`` (given ``error_map`` [m] for the default candidates, designed at σ = 0.05 mm); markers with
    σ = 1 (set per noise level)."""
    out = {("front", n): front_markers(design, n, 1.0) for n in counts}
    for n in side_counts:
        out[("side", n)] = _unit(place_markers(model, design, n).markers)
    if me_counts and error_map is None:
        raise ValueError("side-me layouts need the beam model's error map")
    for n in me_counts:
        out[("side-me", n)] = _unit(place_markers(model, design, n, model_error_m=error_map).markers)
    return out


def _unit(ms: MarkerSet) -> MarkerSet:
    return ms.with_observations(ms.disp_m, np.ones((ms.n, 2)))


def sample_field(mesh, u: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The P2 displacement ``u`` (n_dof,) of ``mesh`` at material points (n, 2) [m] -> (n, 2) [m].

    Points on the boundary (a face marker) are moved 1e-4 of the mesh size into
    the solid along x or y as needed, so that the element search finds them.
    """
    disc = discretise(mesh)
    pts = np.array(points, float)
    on_face = np.abs(pts[:, 0] - mesh.x_face) < 1e-9
    pts[on_face, 0] += 1e-4 * mesh.mesh_size
    P = disc.basis.probes(pts.T)
    return np.column_stack([P @ u[0::2], P @ u[1::2]])
