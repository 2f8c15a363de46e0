"""The rigid shapes of ``geometry.obstacles`` (both models touch them): g, n = ∇g, H = ∂n/∂x against central
finite differences, |g| against a brute-force closest point on a densely sampled surface, the sign inside, and
the mirrored shape against the shape evaluated at the mirrored point."""

import math

import numpy as np
import pytest

from geometry.obstacles import (BoxCorner, Cylinder, Ellipse, Mirrored, Pose, RoundedBox, plate_between,
                                spatial_gap)

SHAPES = {
    "cylinder": Cylinder(12e-3),
    "box corner": BoxCorner(2e-3),
    "rounded box": RoundedBox(30e-3, 20e-3, 4e-3),
    "sharp box": RoundedBox(30e-3, 20e-3, 0.0),
    "plate": plate_between(4e-3, 40e-3),
    "ellipse wide": Ellipse(20e-3, 8e-3),
    "ellipse tall": Ellipse(6e-3, 15e-3),
    "mirrored ellipse": Mirrored(Ellipse(20e-3, 8e-3)),
    "mirrored corner": Mirrored(BoxCorner(2e-3)),
}


def _dense_surface(shape, n=100_000, arm=0.03) -> np.ndarray:
    """The surface sampled by a parametrisation written here (not the shapes' outlines); a box corner's faces to
    ``arm`` [m] from its edge."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    if isinstance(shape, Mirrored):
        return _dense_surface(shape.shape, n, arm) * np.array([-1.0, 1.0])
    if isinstance(shape, Cylinder):
        return shape.radius * np.column_stack([np.cos(t), np.sin(t)])
    if isinstance(shape, Ellipse):
        return np.column_stack([shape.a * np.cos(t), shape.b * np.sin(t)])
    if isinstance(shape, RoundedBox):
        r, A, B = shape.radius, 0.5 * shape.width - shape.radius, 0.5 * shape.height - shape.radius
        s = np.linspace(-1, 1, n // 2)  # <= 1 um apart on a 40 mm face
        faces = [np.column_stack([np.full_like(s, A + r), B * s]), np.column_stack([-(A + r) + 0 * s, B * s]),
                 np.column_stack([A * s, np.full_like(s, B + r)]), np.column_stack([A * s, -(B + r) + 0 * s])]
        a = np.linspace(0, np.pi / 2, n // 8)
        arcs = [np.column_stack([sx * A + r * np.cos(a + q), sy * B + r * np.sin(a + q)]) for q, sx, sy in ((0, 1, 1), (np.pi / 2, -1, 1), (np.pi, -1, -1), (1.5 * np.pi, 1, -1))]
        return np.vstack(faces + arcs)
    if isinstance(shape, BoxCorner):
        r, s2 = shape.radius, 1 / math.sqrt(2)
        core = np.array([-r, 0.0])  # the rounded edge's apex at the origin
        a = np.linspace(-np.pi / 4, np.pi / 4, n // 4)
        arc = core + r * np.column_stack([np.cos(a), np.sin(a)])
        L = np.linspace(0, arm, n // 4)[:, None]
        return np.vstack([arc, arc[-1] + L * np.array([-s2, s2]), arc[0] + L * np.array([-s2, -s2])])
    raise AssertionError(shape)


def _points(shape, rng, n=60) -> np.ndarray:
    """Points within ±1.5 mm of the surface (a small band: the closest point is unique there on every shape)."""
    surf = _dense_surface(shape, 20_000, arm=0.02)  # a box corner's faces sampled to 30 mm by the brute force
    base = surf[rng.integers(0, len(surf), n)]
    return base + rng.uniform(-1.5e-3, 1.5e-3, (n, 2))


def _smooth(shape, x, h) -> np.ndarray:
    """Points whose neighbourhood of size 4h does not cross a kink of g (a medial axis or a sharp edge's fan)."""
    g0, n0, _ = shape.body_gap(x)
    ok = np.ones(len(x), bool)
    for d in ((4 * h, 0), (-4 * h, 0), (0, 4 * h), (0, -4 * h)):
        _, n1, _ = shape.body_gap(x + np.array(d))
        ok &= np.linalg.norm(n1 - n0, axis=1) < 1e-2
    return ok


@pytest.mark.parametrize("name", list(SHAPES))
def test_normal_and_curvature_are_the_derivatives_of_the_gap(name):
    shape, rng, h = SHAPES[name], np.random.default_rng(3), 1e-7
    x = _points(shape, rng)
    x = x[_smooth(shape, x, h)]
    assert len(x) > 30
    g, n, H = shape.body_gap(x)
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        gp, np_, _ = shape.body_gap(x + e)
        gm, nm, _ = shape.body_gap(x - e)
        # central differences: truncation O(h² g''') ~ 1e-14/r² and round-off 1e-16·r/h ~ 1e-11
        assert np.allclose((gp - gm) / (2 * h), n[:, k], atol=1e-6)
        assert np.allclose((np_ - nm) / (2 * h), H[:, :, k], atol=1e-6 * np.abs(H).max() + 1e-3)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("name", list(SHAPES))
def test_gap_is_the_distance_to_the_closest_surface_point(name):
    shape, rng = SHAPES[name], np.random.default_rng(5)
    x = _points(shape, rng, 20)
    g, n, _ = shape.body_gap(x)
    surf = _dense_surface(shape)
    d = np.array([np.min(np.linalg.norm(surf - p, axis=1)) for p in x])
    # the dense sampling (spacing ds <= 1.3 um) overestimates a distance d by at most (ds/2)²/(2d) <= 2e-13 m²/d
    assert np.all(np.abs(np.abs(g) - d) <= 1e-10 + 2.2e-13 / d)
    # the closest point lies back along the normal: the brute-force foot point, to the sampling's spacing (<= 1 um)
    foot = x - g[:, None] * n
    brute = np.array([surf[np.argmin(np.linalg.norm(surf - p, axis=1))] for p in x])
    assert np.linalg.norm(foot - brute, axis=1).max() < 2e-6


def test_inside_is_negative_and_the_apex_is_on_the_surface():
    for name, shape in SHAPES.items():
        g, n, _ = shape.body_gap(shape.apex()[None])
        assert abs(g[0]) < 1e-12, name
        inward = shape.apex()[None] - 1e-4 * n
        assert shape.body_gap(inward)[0][0] < 0, name


def test_ellipse_closest_point_on_the_major_axis_inside_the_evolute():
    """A point on the major axis near the centre: the foot point leaves the axis (two symmetric ones)."""
    e = Ellipse(20e-3, 8e-3)
    x = np.array([[5e-3, 0.0]])
    p = e.closest_point(x)[0]
    t = np.linspace(0, 2 * np.pi, 1_000_001)
    surf = np.column_stack([e.a * np.cos(t), e.b * np.sin(t)])
    assert np.isclose(np.linalg.norm(p - x[0]), np.min(np.linalg.norm(surf - x[0], axis=1)), atol=1e-9)


def test_mirrored_shape_is_the_shape_at_the_mirrored_point():
    shape = BoxCorner(2e-3)
    m = Mirrored(shape)
    x = _points(shape, np.random.default_rng(1)) * np.array([-1.0, 1.0])
    g, n, H = m.body_gap(x)
    g0, n0, H0 = shape.body_gap(x * np.array([-1.0, 1.0]))
    assert np.array_equal(g, g0)
    assert np.allclose(n, n0 * np.array([-1, 1]))
    assert np.allclose(H[:, 0, 1], -H0[:, 0, 1]) and np.allclose(H[:, 1, 1], H0[:, 1, 1])
    assert m.radius == shape.radius and m.name == shape.name


def test_spatial_gap_at_a_pose_moves_with_the_pose():
    """g at a rotated, translated pose equals g of the body point; n, H rotate with the pose (FD in space)."""
    e, pose, h = Ellipse(20e-3, 8e-3), Pose((0.01, 0.03), 0.4), 1e-7
    xb = _points(e, np.random.default_rng(2), 30)
    xb = xb[_smooth(e, xb, h)]
    x = pose.to_space(xb)
    g, n, H = spatial_gap(e, pose, x)
    assert np.allclose(g, e.body_gap(xb)[0])
    for k in range(2):
        d = np.zeros(2)
        d[k] = h
        gp, np_, _ = spatial_gap(e, pose, x + d)
        gm, nm, _ = spatial_gap(e, pose, x - d)
        assert np.allclose((gp - gm) / (2 * h), n[:, k], atol=1e-6)
        assert np.allclose((np_ - nm) / (2 * h), H[:, :, k], atol=1e-6 * np.abs(H).max() + 1e-3)


@pytest.mark.parametrize("bad", [dict(width=-1.0, height=0.01), dict(width=0.01, height=0.01, radius=0.006),
                                 dict(width=0.01, height=float("nan"))])
def test_rounded_box_rejects_bad_sizes(bad):
    with pytest.raises(ValueError, match="m"):
        RoundedBox(**bad)


def test_ellipse_rejects_bad_axes():
    with pytest.raises(ValueError, match="a must be a positive length in m"):
        Ellipse(0.0, 1e-3)
