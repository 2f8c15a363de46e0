"""Printed dots in an image, at sub-pixel accuracy, and their match to predicted positions.

Detection (:func:`detect_dots`) of dark dots on the finger's light face:

1. the local face level by a grey-level closing (dilation, then erosion) with a disc of
   ``kernel_px`` (at least twice a dot's diameter): it fills every dark feature narrower than the
   disc, the dots, and leaves the face, its edges and the background's wide gaps;
2. the dots' depth below it, d = closing − image (≥ 0), thresholded at ``threshold`` times its
   largest value (the darkest dot's depth after a 1 px smoothing) and at least 5 noise deviations;
3. connected components of the thresholded image, kept when their area lies in
   [``min_area_px``, ``max_area_px``], their bounding box's aspect is at most 3 and they fill at
   least 40 % of it (a dot, not the corner of a gap or an edge of the object);
4. the centre: the intensity-weighted centroid of d over the component's bounding box grown by
   2 px (without the pixels of other components), the weights d − ½·threshold clipped at 0 (a
   symmetric dot gives a symmetric weight: no bias from the clipping; the half threshold keeps the
   noise of the surrounding face out). Its standard deviation
   per axis, σ_px = σ_n·sqrt(Σ (x − x̄)²)/Σ w over the weighted pixels, with σ_n the image noise
   (1.4826 × the median absolute deviation of the image minus its 3 × 3 median).

Measured on renders (``benchmarks/bench_camera.py``, docs/camera.md): this centroid against an
ellipse fit of the component's outline (``cv2.fitEllipse``), the centroid was the more accurate.

Matching (:func:`match`): the assignment of detected dots to predicted positions that minimises the
sum of squared distances (``scipy.optimize.linear_sum_assignment``), pairs farther apart than the
gate dropped (a hidden dot is not guessed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from corot.model import ModelError

__all__ = ["Dots", "detect_dots", "match", "to_gray"]


@dataclass(frozen=True)
class Dots:
    """Dots found in one image: centres ``uv`` (n, 2) [px], their standard deviations ``sigma_px`` (n, 2) [px],
    areas above the threshold ``area_px`` (n,) [px²], depths below the face ``depth`` (n,) [grey levels]."""

    uv: np.ndarray
    sigma_px: np.ndarray
    area_px: np.ndarray
    depth: np.ndarray
    noise_grey: float = float("nan")

    @property
    def n(self) -> int:
        return len(self.uv)


def to_gray(image) -> np.ndarray:
    """An image (h, w) or (h, w, 3) of 8 or 16 bits, or float -> float32 grey levels (h, w)."""
    import cv2

    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY if a.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if a.ndim != 2 or min(a.shape) < 8:
        raise ModelError(f"an image must be (h, w) grey or (h, w, 3) colour, at least 8 px, got shape {a.shape}")
    return a.astype(np.float32)


def _noise(g: np.ndarray) -> float:
    """The image noise [grey levels]: 1.4826 × the median absolute deviation of the image minus its 3 × 3 median,
    on every 4th row and column (the median of a quarter of a megapixel costs more than the detection)."""
    import cv2

    m = cv2.medianBlur(np.clip(g, 0, 255).astype(np.uint8), 3).astype(np.float32)
    r = (g - m)[1:-1:4, 1:-1:4].ravel()
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def detect_dots(image, kernel_px: int = 9, threshold: float = 0.35, min_area_px: float = 3.0,
                max_area_px: float = 400.0) -> Dots:
    """The dark dots of ``image`` (module docstring): kernel_px the closing's disc [px] (odd, at least twice a
    dot's diameter), threshold the fraction of the darkest dot's depth, the accepted component areas [px²]."""
    import cv2

    g = to_gray(image)
    k = int(kernel_px) | 1
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    d = cv2.morphologyEx(g, cv2.MORPH_CLOSE, disc) - g
    sig_n = _noise(g)
    peak = float(cv2.blur(d, (3, 3)).max())
    T = max(threshold * peak, 5.0 * sig_n, 1e-6)
    n, labels, stats, _ = cv2.connectedComponentsWithStats((d > T).astype(np.uint8), connectivity=8)
    x0, y0, bw, bh, a = (stats[1:, c] for c in range(5))
    keep = np.flatnonzero((a >= min_area_px) & (a <= max_area_px) & (np.maximum(bw, bh) <= 3 * np.minimum(bw, bh))
                          & (a >= 0.4 * bw * bh)) + 1
    uv, sd, area, depth = [], [], [], []
    h, w = g.shape
    for i in keep:
        x0, y0, bw, bh, a = stats[i]
        xa, ya, xb, yb = max(x0 - 2, 0), max(y0 - 2, 0), min(x0 + bw + 2, w), min(y0 + bh + 2, h)
        lab = labels[ya:yb, xa:xb]
        win = d[ya:yb, xa:xb]
        # the component and the face around it (2 px), not a neighbouring component
        wt = np.where((lab == i) | (lab == 0), np.clip(win - 0.5 * T, 0.0, None), 0.0).astype(np.float64)
        s = wt.sum()
        if s <= 0:
            continue
        yy, xx = np.mgrid[ya:yb, xa:xb]
        cx, cy = (wt * xx).sum() / s, (wt * yy).sum() / s
        on = wt > 0
        uv.append((cx, cy))
        sd.append((sig_n * np.sqrt(((xx[on] - cx) ** 2).sum()) / s, sig_n * np.sqrt(((yy[on] - cy) ** 2).sum()) / s))
        area.append(float(a))
        depth.append(float(win.max()))
    return Dots(np.array(uv, float).reshape(-1, 2), np.array(sd, float).reshape(-1, 2), np.array(area, float),
                np.array(depth, float), sig_n)


def match(predicted_uv: np.ndarray, found_uv: np.ndarray, gate_px) -> np.ndarray:
    """For each predicted position (n, 2) [px] the index of its detected dot in ``found_uv`` (m, 2), or −1: the
    assignment of least total squared distance, pairs farther than ``gate_px`` (scalar or (n,)) dropped."""
    P = np.asarray(predicted_uv, float)
    out = np.full(len(P), -1, int)
    Q = np.asarray(found_uv, float)
    if not len(P) or not len(Q):
        return out
    gate = np.broadcast_to(np.asarray(gate_px, float), (len(P),))
    d2 = ((P[:, None, :] - Q[None, :, :]) ** 2).sum(axis=2)
    far = d2 > gate[:, None] ** 2
    cost = np.where(far, 1e12, d2)  # a pair beyond the gate costs more than any set of gated pairs
    rows, cols = linear_sum_assignment(cost)
    ok = ~far[rows, cols]
    out[rows[ok]] = cols[ok]
    return out
