"""Where a member leaves its joint: the geometric length of a joint zone, from what meets there.

A Fin-Ray joint is solid: the strips of the members that meet there overlap,
and the joint disc of radius R_node fills the corners (the continuum
outline, ``geometry/outline.py``). The classical rigid end offset of a frame
member (the rigid zone of beam-column joints) runs from the joint's centre to
where the member leaves the joint's solid region, scaled by a rigid-zone
factor below one because the joint panel itself deforms a little. This module
measures that distance, ``d_solid``, for every element end at a physical
joint; :func:`corot.model.from_design` turns it into the rigid arm
``zone_factor · d_solid`` (``BeamSpec.joints = "solid"``).

``d_solid`` of a member end is the distance s along the member's axis from
the joint centre beyond which the member's cross-section (the segment of
half-length h/2 across the axis at s) has no solid attached beyond its own
two faces. Each other solid at the joint gives its own distance, and the
largest counts:

* the joint disc: its chord at s is wider than the member while
  R² − s² > (h/2)², so s = sqrt(R² − (h/2)²) (0 when the disc is buried,
  R <= h/2);
* another member's strip of half-thickness a_k at angle φ to this member:
  s = (a_k + (h/2)|cos φ|)/|sin φ| for a strip through the joint in both
  directions; a strip that ends at the joint (a crossbeam) is measured as
  the rectangle it is, so only the side it lies on counts.

Closed forms on the paper's finger (all walls 1 mm, R_node 0.75 mm): a
crossbeam and the front beam leave their front joints at sqrt(0.75² − 0.5²)
= 0.559 mm (the disc; the other strip alone gives 0.5 mm); at the back
joints the crossbeam leaves the inclined back beam at
(0.5 + 0.5 cos φ)/sin φ = 0.809 mm with φ = atan(H/W); at the tip the front
and back beams overlap over 2.118 mm. ``tests/test_joint_zones.py`` checks
these against the closed forms.
"""

from __future__ import annotations

import numpy as np

__all__ = ["solid_lengths", "strip_exit", "disc_exit"]

#: Scan points along a member's axis before the bisection that locates the exit to round-off.
N_SCAN = 256


def disc_exit(R: float, half: np.ndarray) -> np.ndarray:
    """Distance [m] at which members of half-thickness ``half`` [m] leave a disc of radius ``R`` [m] about
    their axis's point through its centre (0 where the disc is buried in the member)."""
    half = np.asarray(half, float)
    return np.sqrt(np.maximum(R * R - half * half, 0.0))


def _chord(corners: np.ndarray, p: np.ndarray, n: np.ndarray):
    """Interval [lo, hi] of τ where p + τ·n lies in the convex quadrilaterals ``corners`` (m, 4, 2),
    counter-clockwise; p (m, k, 2) points, n (m, 2) directions; lo > hi (m, k) where the line misses it."""
    lo = np.full(p.shape[:2], -np.inf)
    hi = np.full(p.shape[:2], np.inf)
    for i in range(4):
        q0, q1 = corners[:, i], corners[:, (i + 1) % 4]
        nu = np.stack([q1[:, 1] - q0[:, 1], q0[:, 0] - q1[:, 0]], axis=1)  # outward normal (m, 2)
        a = np.einsum("mkd,md->mk", p - q0[:, None], nu)  # inside where a + τ b <= 0
        b = np.einsum("md,md->m", n, nu)[:, None] * np.ones_like(a)
        para = np.abs(b) < 1e-300
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -a / b
        hi = np.where(~para & (b > 0), np.minimum(hi, bound), hi)
        lo = np.where(~para & (b < 0), np.maximum(lo, bound), lo)
        miss = para & (a > 0)
        lo, hi = np.where(miss, np.inf, lo), np.where(miss, -np.inf, hi)
    return lo, hi


def _rectangle(start, end, h) -> np.ndarray:
    """Corners (4, 2) [m], counter-clockwise, of the strip of thickness ``h`` about the segment start-end."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    t = (end - start) / np.hypot(*(end - start))
    n = np.array([-t[1], t[0]]) * h / 2
    return np.array([start - n, end - n, end + n, start + n])


def strip_exit(c, t, half, corners, s_max) -> np.ndarray:
    """Distance s [m] along the unit axis ``t`` from the joint centre ``c`` beyond which the member's
    cross-section of half-length ``half`` [m] has none of the strip ``corners`` attached past its faces.

    Batched over m member ends: ``c``, ``t`` (m, 2), ``half``, ``s_max`` (m,) [m] (the search range),
    ``corners`` (m, 4, 2). Returns (m,) [m]; 0 where the strip adds nothing already at the centre. The
    set of s with solid attached is an interval from 0 (the strip is convex): a scan brackets its end,
    bisection locates it to round-off.
    """
    c, t = np.atleast_2d(np.asarray(c, float)), np.atleast_2d(np.asarray(t, float))
    half = np.atleast_1d(np.asarray(half, float))
    corners = np.asarray(corners, float).reshape(-1, 4, 2)
    s_max = np.atleast_1d(np.asarray(s_max, float)) * np.ones(len(c))
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    tol = 1e-9 * half[:, None]

    def extra(s):  # s (m, k) -> (m, k) bool
        lo, hi = _chord(corners, c[:, None] + s[..., None] * t[:, None], n)
        attached = (lo <= hi) & (lo <= half[:, None] + tol) & (hi >= -half[:, None] - tol)
        return attached & ((lo < -half[:, None] - tol) | (hi > half[:, None] + tol))

    s = s_max[:, None] * np.linspace(0.0, 1.0, N_SCAN)[None, :]
    inside = extra(s)
    k = np.where(inside.all(axis=1), N_SCAN - 1, np.argmin(inside, axis=1))  # first scan point outside
    a = s[np.arange(len(c)), np.maximum(k - 1, 0)]
    b = s[np.arange(len(c)), k]
    for _ in range(60):
        m = 0.5 * (a + b)
        ok = extra(m[:, None])[:, 0]
        a, b = np.where(ok, m, a), np.where(ok, b, m)
    out = 0.5 * (a + b)
    out[~inside[:, 0]] = 0.0
    out[inside.all(axis=1)] = s_max[inside.all(axis=1)]
    return out


def solid_lengths(design, frame) -> np.ndarray:
    """``d_solid`` (n_elem, 2) [m] at every element end of ``frame`` that sits at a physical joint (0 elsewhere).

    Parameters
    ----------
    design : geometry.FinRayDesign
    frame : geometry.BeamFrame of ``design`` (any mesh)
    """
    from geometry import continuum_outline

    outline = continuum_outline(design)
    strips = [(np.asarray(m.start, float), np.asarray(m.end, float), m.h) for m in outline.members]
    segment_length = _segment_lengths(frame)
    out = np.zeros((frame.n_elem, 2))
    ends = list(zip(*np.nonzero(frame.joint_end)))
    pairs = []  # (end index, c, t, half, corners, s_max)
    for q, (e, end) in enumerate(ends):
        c = frame.X[frame.conn[e, end]]
        far = frame.X[frame.conn[e, 1 - end]]
        t = (far - c) / np.hypot(*(far - c))
        out[e, end] = float(disc_exit(outline.joint_radius, frame.h[e] / 2))
        for start, stop, h in strips:
            axis = (stop - start) / np.hypot(*(stop - start))
            if _on_axis(c, t, start, axis) or _distance_to_segment(c, start, stop) > h / 2 * (1 + 1e-9):
                continue  # the member's own strip, or one that does not meet this joint
            pairs.append((q, c, t, frame.h[e] / 2, _rectangle(start, stop, h), segment_length[e]))
    if pairs:
        q, c, t, half, corners, s_max = (np.array(x) for x in zip(*pairs))
        d = strip_exit(c, t, half, corners, s_max)
        for qi, di in zip(q, d):
            e, end = ends[qi]
            out[e, end] = max(out[e, end], di)
    return out


def _on_axis(c, t, start, axis) -> bool:
    """True when the line through ``c`` along ``t`` is the axis of the strip start + s·axis."""
    return abs(t[0] * axis[1] - t[1] * axis[0]) < 1e-9 and abs(
        (c - start)[0] * axis[1] - (c - start)[1] * axis[0]) < 1e-12


def _distance_to_segment(p, a, b) -> float:
    ab = b - a
    s = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return float(np.hypot(*(p - a - s * ab)))


def _segment_lengths(frame) -> np.ndarray:
    """(n_elem,) length [m] of the physical segment (member between two joints) each element belongs to."""
    L = np.hypot(*(frame.X[frame.conn[:, 1]] - frame.X[frame.conn[:, 0]]).T)
    total: dict = {}
    for name, length in zip(frame.member, L):
        total[name] = total.get(name, 0.0) + length
    return np.array([total[name] for name in frame.member])
