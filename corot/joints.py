"""Where a member leaves its joint: the geometric length of a joint zone, from what meets there.

A Fin-Ray joint is solid: the strips of the members that meet there overlap,
and the joint disc of radius R_node fills the corners (the continuum
outline, ``geometry/outline.py``). The classical rigid end offset of a frame
member (the rigid zone of beam-column joints) runs from the joint's centre to
where the member leaves the joint's solid region. This module measures that
distance, ``d_solid``, for every element end at a physical joint;
:func:`corot.model.joint_arms` turns it into the rigid arm
zone_factor·d²/(d + zone_root·h) (``BeamSpec.joints = "solid"``; docs/joints.md).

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

from geometry.outline import continuum_outline

__all__ = ["solid_lengths", "face_exits", "face_exit", "disc_exit"]

#: Scan points along a member's axis before the bisection that locates the exit to round-off.
N_SCAN = 16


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


def _inside(q, c, R: float, rects, x_face) -> np.ndarray:
    """(m, k) True where the points ``q`` (m, k, 2) lie in the joint disc (centres ``c`` (m, 2), radius ``R``)
    or in one of the strips ``rects`` (m, K, 4, 2), and on the solid side of the clipped front face
    x = ``x_face`` and of the base y = 0."""
    ins = np.hypot(*(q - c[:, None]).transpose(2, 0, 1)) < R
    vertical = np.tile([0.0, 1.0], (len(q), 1))
    for j in range(rects.shape[1]):
        lo, hi = _chord(rects[:, j], q, vertical)
        ins |= (lo <= 0.0) & (hi >= 0.0)
    return ins & (q[..., 0] > x_face) & (q[..., 1] > 0.0)


def face_exit(c, t, tau, R: float, rects, x_face: float, s_max) -> np.ndarray:
    """Distance s [m] along the unit axis ``t`` from the joint centre ``c`` beyond which the member's face
    line c + s·t + tau·n (n the left normal of ``t``) has no solid attached outside it; 0 where it has
    none along the scanned range.

    Batched over m faces: ``c``, ``t`` (m, 2), ``tau``, ``s_max`` (m,) [m] (the search range), ``rects``
    (m, K, 4, 2) the other members' strips at each joint. A scan brackets the exit and bisection locates
    it to round-off (the solids are convex and meet at the joint, so the attached set is one interval).
    """
    c, t = np.asarray(c, float), np.asarray(t, float)
    tau, s_max = np.asarray(tau, float), np.asarray(s_max, float)
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    outward = ((np.abs(tau) + 1e-12) * np.sign(tau))[:, None] * n  # just outside the face (1e-12 m)

    def attached(s):  # (m, k) -> (m, k)
        return _inside(c[:, None] + s[..., None] * t[:, None] + outward[:, None], c, R, rects, x_face)

    s = s_max[:, None] * np.linspace(0.0, 1.0, N_SCAN)[None, :]
    ins = attached(s)
    rows = np.arange(len(c))
    # the last scan point with solid attached: the exit lies between it and the next one. The attached set
    # is an interval, from 0 where the face starts inside the joint; where the clipped front face cuts the
    # joint (the back beam's inner face at the tip) it starts further along
    last = N_SCAN - 1 - np.argmax(ins[:, ::-1], axis=1)
    k = np.minimum(last + 1, N_SCAN - 1)
    a, b = s[rows, last], s[rows, k]
    for _ in range(40):  # s_max/16/2^40 < 1e-15 m
        m = 0.5 * (a + b)
        ok = attached(m[:, None])[:, 0]
        a, b = np.where(ok, m, a), np.where(ok, b, m)
    out = 0.5 * (a + b)
    out[~ins.any(axis=1)] = 0.0
    out[ins[:, -1]] = s_max[ins[:, -1]]
    return out


def solid_lengths(design, frame) -> np.ndarray:
    """``d_solid`` (n_elem, 2) [m]: where the last of the member's two faces leaves the joint's solid
    (the larger of :func:`face_exits`), at every joint end of ``frame`` (0 elsewhere)."""
    return face_exits(design, frame).max(axis=2)


def face_exits(design, frame) -> np.ndarray:
    """(n_elem, 2, 2) [m]: at each joint end of ``frame`` (``design`` on any mesh), where each of the
    member's two faces (left, right of its axis) leaves the joint's solid (:func:`face_exit`); 0 off joints."""
    outline = continuum_outline(design)
    starts = np.array([m.start for m in outline.members], float).reshape(-1, 2)
    stops = np.array([m.end for m in outline.members], float).reshape(-1, 2)
    hs = np.array([m.h for m in outline.members], float)
    axes = (stops - starts) / np.hypot(*(stops - starts).T)[:, None]
    strip_rects = [_rectangle(a, b, h) for a, b, h in zip(starts, stops, hs)]
    far_away = _rectangle((1e3, 1e3), (1e3 + 1.0, 1e3), 1e-3)  # pads the strip lists to one length
    segment_length = _segment_lengths(frame)
    ends = list(zip(*np.nonzero(frame.joint_end)))
    C, T, TAU, S, RECTS = [], [], [], [], []
    for e, end in ends:
        c = frame.X[frame.conn[e, end]]
        far = frame.X[frame.conn[e, 1 - end]]
        t = (far - c) / np.hypot(*(far - c))
        # skip the member's own strip and those that do not meet this joint (all strips at once)
        skip = _on_axes(c, t, starts, axes) | (_distances_to_segments(c, starts, stops) > hs / 2 * (1 + 1e-9))
        rects = [strip_rects[j] for j in np.flatnonzero(~skip)]
        for tau in (frame.h[e] / 2, -frame.h[e] / 2):
            C.append(c), T.append(t), TAU.append(tau), S.append(segment_length[e]), RECTS.append(rects)
    K = max(len(r) for r in RECTS) if RECTS else 0
    RECTS = [r + [far_away] * (K - len(r)) for r in RECTS]
    out = np.zeros((frame.n_elem, 2, 2))
    if ends:
        d = face_exit(np.array(C), np.array(T), np.array(TAU), outline.joint_radius, np.array(RECTS),
                      outline.x_face, np.array(S)).reshape(-1, 2)
        for (e, end), di in zip(ends, d):
            out[e, end] = di
    return out


def _on_axes(c, t, starts, axes) -> np.ndarray:
    """(n_strip,) True where the line through ``c`` along ``t`` is the axis of the strip start + s·axis."""
    d = c - starts
    return (np.abs(t[0] * axes[:, 1] - t[1] * axes[:, 0]) < 1e-9) & (np.abs(d[:, 0] * axes[:, 1] - d[:, 1] * axes[:, 0])
                                                                    < 1e-12)


def _distances_to_segments(p, a, b) -> np.ndarray:
    """(n_strip,) distance [m] of the point ``p`` (2,) to each segment a–b (n_strip, 2) (one pass over all of them:
    a frame's 41 joint ends each meet about 14 strips, and a loop of scalar calls was a third of a build)."""
    ab = b - a
    s = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    return np.hypot(*(p - a - s[:, None] * ab).T)


def _segment_lengths(frame) -> np.ndarray:
    """(n_elem,) length [m] of the physical segment (member between two joints) each element belongs to."""
    L = np.hypot(*(frame.X[frame.conn[:, 1]] - frame.X[frame.conn[:, 0]]).T)
    total: dict = {}
    for name, length in zip(frame.member, L):
        total[name] = total.get(name, 0.0) + length
    return np.array([total[name] for name in frame.member])
