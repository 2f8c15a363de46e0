"""Each printed dot's identity from frame to frame: predicted positions, an assignment, and two stated tests.

A frame's dots are matched to the layout's material points at their predicted image positions
(:func:`corot.camera.detect.match`, the least-squares assignment of ``linear_sum_assignment``).
The prediction is the estimator's own: the beam model's deformed finger of the previous frame's
estimate (its equilibrium u through the markers' kinematics, :func:`corot.markers.marker_kinematics`),
projected by the camera; on the first frame the undeformed layout (the :class:`Tracker` then
re-predicts from the first estimate and matches again).

Tests (stated):

- the gate: a dot farther from its prediction than ``gate`` times the distance from that prediction
  to the nearest other prediction is not matched (no assignment can reach a neighbour's dot);
- the area test: a matched dot's area over its expected area (π r² abs(det J), J the camera's
  Jacobian at the dot, px/mm) is compared with the median ratio of the frame's matches; more than
  ``area_tolerance`` away (a dot partly hidden by the object's edge, a merged blob) it is dropped;
- after the estimate, the outlier test of :mod:`corot.camera.pipeline` (the marker's χ² of its
  residual against the fitted model above the 99.9 % quantile of χ² with 2 degrees of freedom).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from corot.markers import locate, marker_kinematics

from .detect import Dots, match
from .model import Camera

__all__ = ["Tracker", "Matches"]


@dataclass(frozen=True)
class Matches:
    """The layout's dots in one frame: ``index`` (n,) of the detected dot or −1 (hidden, out of frame or
    rejected), ``uv`` (n, 2) [px] (nan where −1), ``sigma_px`` (n, 2), and how many the area test rejected."""

    index: np.ndarray
    uv: np.ndarray
    sigma_px: np.ndarray
    n_rejected: int

    @property
    def visible(self) -> np.ndarray:
        return self.index >= 0


class Tracker:
    """Predicts the layout's dots in the image and matches a frame's detections to them.

    Parameters
    ----------
    camera : Camera with its finger plane
    model, markers, design : the beam model, the layout (a MarkerSet), the design
    radius_mm : the printed dots' radius [mm]
    gate : fraction of the distance to the nearest other prediction a match may be away
    area_tolerance : the area test's allowed relative deviation from the frame's median ratio
    """

    def __init__(self, camera: Camera, model, markers, design, radius_mm: float = 0.35, gate: float = 0.45,
                 area_tolerance: float = 0.35):
        self.camera, self.model, self.design = camera, model, design
        self.X_mm = markers.material_points(design) * 1e3
        self.mm = locate(model, markers, design)
        J = camera.plane_jacobian(self.X_mm)
        self.expected_area = np.pi * radius_mm**2 * np.abs(np.linalg.det(J))
        self.px_per_mm = np.sqrt(np.abs(np.linalg.det(J)))
        self.gate, self.area_tolerance = float(gate), float(area_tolerance)
        self.reset()

    def reset(self) -> None:
        self.predicted_uv = self.camera.project(self.X_mm)

    def predict_from(self, u: np.ndarray) -> np.ndarray:
        """The dots' image positions (n, 2) [px] on the beam model's equilibrium u (the estimate's), kept."""
        x, _ = marker_kinematics(self.model, self.mm, u, jacobian=False)
        self.predicted_uv = self.camera.project(x * 1e3)
        return self.predicted_uv

    def keep(self, uv: np.ndarray, visible: np.ndarray) -> None:
        """Without an estimate: the observed positions where seen, the last predictions elsewhere."""
        self.predicted_uv = np.where(visible[:, None], uv, self.predicted_uv)

    def match(self, dots: Dots) -> Matches:
        P = self.predicted_uv
        d = np.sqrt(((P[:, None, :] - P[None, :, :]) ** 2).sum(axis=2))
        np.fill_diagonal(d, np.inf)
        idx = match(P, dots.uv, self.gate * d.min(axis=1))
        ok = idx >= 0
        n_rej = 0
        if ok.sum() >= 3:
            ratio = np.full(len(P), np.nan)
            ratio[ok] = dots.area_px[idx[ok]] / self.expected_area[ok]
            med = np.nanmedian(ratio)
            bad = ok & (np.abs(ratio / med - 1.0) > self.area_tolerance)
            n_rej = int(bad.sum())
            idx = np.where(bad, -1, idx)
            ok = idx >= 0
        uv = np.full((len(P), 2), np.nan)
        sd = np.full((len(P), 2), np.nan)
        uv[ok] = dots.uv[idx[ok]]
        sd[ok] = dots.sigma_px[idx[ok]]
        return Matches(idx, uv, sd, n_rej)
