"""Deterministic synthetic camera images: calibration targets and the deformed finger's side face with dots.

A scene is drawn as polygons on a canvas ``SUPERSAMPLE`` times finer than the image (OpenCV's
``fillPoly`` with sub-pixel vertices), averaged down to the image (the pixels' box filter: exact
coverage to 1/SUPERSAMPLE² of a pixel), then seen through the rest of the camera:

1. defocus: a Gaussian blur of ``Look.blur_px`` [px];
2. illumination: the intensity times 1 + g·(u/W − ½) − g/2·(v/H − ½) (g = ``Look.gradient``);
3. pixel noise: Gaussian, σ = ``Look.noise_grey`` grey levels (seeded), rounded to 8 bits;
4. JPEG compression at ``Look.jpeg_quality`` (OpenCV's encoder; 0: none).

Geometry goes through the true camera (:class:`corot.camera.Camera`: perspective and lens
distortion) point by point; each polygon edge is short (a mesh triangle, a sixteenth of a
chessboard square, a 48th of a dot's rim), so the curvature that distortion gives a straight edge
is below a thousandth of a pixel. A dot is a disc of radius r printed on the material: deformed by
the reference's local gradient F (a 2×2 affine map, by central differences of the field 0.1 mm
either side) and then by the camera's local Jacobian, an ellipse centred at the projection of the
dot's deformed centre, which is the truth that detection is scored against.

The finger's side face is the reference mesh's triangles displaced by the P2 field at the
vertices; the object in front of the face (an occluder) is a polygon in the finger plane drawn
last. Pixel centres are at integer coordinates (OpenCV's convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from corot.camera import Camera, rodrigues
from corot.camera.calibrate import Board
from reference_fem.assembly import discretise

__all__ = ["Look", "board_in_plane", "FingerScene", "true_camera", "board_poses", "render_board", "render_finger",
           "occluder_disc", "finger_scene", "SceneMaker", "CLEAN", "NOISY", "SUPERSAMPLE"]

SUPERSAMPLE = 4
SHIFT = 6  # sub-pixel bits of the canvas's polygon vertices (1/64 canvas px)


@dataclass(frozen=True)
class Look:
    """How an image looks: grey levels (0..255) of the background, the finger's face, the dots, the object and
    the target's squares; defocus blur σ [px], illumination gradient [-], noise σ [grey levels], JPEG quality."""

    background: float = 35.0
    face: float = 200.0
    dot: float = 40.0
    obstacle: float = 120.0
    blur_px: float = 0.0
    gradient: float = 0.0
    noise_grey: float = 0.0
    jpeg_quality: int = 0

    def __post_init__(self) -> None:
        for f in ("background", "face", "dot", "obstacle"):
            if not 0 <= getattr(self, f) <= 255:
                raise ValueError(f"Look.{f} must be a grey level 0..255, got {getattr(self, f)!r}")
        if self.blur_px < 0 or self.noise_grey < 0 or not -1 < self.gradient < 1:
            raise ValueError("Look: blur_px (px) and noise_grey (grey levels) must be >= 0, gradient in (-1, 1)")
        if not 0 <= self.jpeg_quality <= 100:
            raise ValueError(f"Look.jpeg_quality must be 0 (none) .. 100, got {self.jpeg_quality!r}")


#: a clean render and the issue's noisy one (σ = 2 grey levels, blur, gradient, JPEG)
CLEAN = Look()
NOISY = Look(blur_px=0.8, gradient=0.3, noise_grey=2.0, jpeg_quality=92)


@dataclass(frozen=True, eq=False)
class FingerScene:
    """The deformed side face in the finger plane [mm]: mesh ``vertices`` (n_v, 2) displaced, ``triangles``
    (n_t, 3), dot centres (n, 2) displaced, their local gradients ``F`` (n, 2, 2), dot radius [mm], and the
    occluder (m, 2) [mm] or None."""

    vertices: np.ndarray
    triangles: np.ndarray
    dots: np.ndarray
    F: np.ndarray
    radius_mm: float
    occluder: np.ndarray | None = None


def _rot(ax: str, deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    if ax == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rvec(R: np.ndarray) -> np.ndarray:
    """Rodrigues vector of a rotation matrix (angles below π)."""
    th = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    if th < 1e-12:
        return np.zeros(3)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * np.sin(th))
    return w * th


def true_camera(size=(1280, 960), distance_mm: float = 250.0, field_mm: float = 100.0, tilt_deg=(8.0, -6.0),
                centre_mm=(15.0, 40.0)) -> Camera:
    """The renderer's camera: ``field_mm`` of the finger's height across the image width at ``distance_mm``, the
    finger lying along the image (its base on the left), tilted by ``tilt_deg`` about the camera's x and y axes,
    a mild barrel distortion; the finger point ``centre_mm`` [mm] at the image centre."""
    w, h = int(size[0]), int(size[1])
    f = w * distance_mm / field_mm
    K = np.array([[f, 0, w / 2 + 0.0029 * w], [0, f * 1.0008, h / 2 - 0.0022 * h], [0, 0, 1]])
    M = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # plane x -> image down, y -> image right
    R = _rot("x", tilt_deg[0]) @ _rot("y", tilt_deg[1]) @ M
    t = np.array([0.0, 0.0, distance_mm]) - R @ np.array([centre_mm[0], centre_mm[1], 0.0])
    return Camera(K=K, dist=[-0.12, 0.08, 6e-4, -4e-4, 0.0], image_size=(w, h), rvec=_rvec(R), tvec_mm=t)


def board_poses(camera: Camera, board: Board, n: int = 12, distance_mm: float = 250.0,
                max_tilt_deg: float = 40.0) -> list:
    """``n`` deterministic poses (rvec, tvec) of the board that keep it inside the image: tilted up to ±max_tilt_deg
    about two axes, at 85..115 % of ``distance_mm``, spread over the field."""
    c = board.corners()
    mid = c.mean(axis=0)
    rng = np.random.default_rng(1234)
    poses = []
    fx = camera.K[0, 0]
    w, h = camera.image_size
    while len(poses) < n:
        R = _rot("x", rng.uniform(-max_tilt_deg, max_tilt_deg)) @ _rot("y", rng.uniform(-max_tilt_deg, max_tilt_deg))
        z = distance_mm * rng.uniform(0.85, 1.15)
        du, dv = rng.uniform(-0.22, 0.22) * w, rng.uniform(-0.2, 0.2) * h
        t = np.array([du * z / fx, dv * z / fx, z]) - R @ mid  # the board's middle du, dv px off the centre
        c1, r1 = board.cols + 1, board.rows + 1
        outline = np.array([[-2, -2, 0], [c1, -2, 0], [c1, r1, 0], [-2, r1, 0]], float) * board.square_mm
        uv = camera.project_points(outline, _rvec(R), t)
        if np.all(uv > 8) and np.all(uv < [w - 9, h - 9]):
            poses.append((_rvec(R), t))
    return poses


def board_in_plane(camera: Camera, origin_mm, axes: np.ndarray):
    """The pose (rvec, tvec) [rad, mm] of a board lying in the finger plane: its first inner corner at ``origin_mm``,
    its x and y axes along the finger-plane directions ``axes`` (2, 2) (columns), its face toward the camera."""
    A = np.eye(3)
    A[:2, :2] = axes
    A[2, 2] = np.linalg.det(axes)  # the board's z: a proper rotation from the board to the finger's frame
    R = rodrigues(camera.rvec)
    if (R @ A)[2, 2] < 0:
        raise ValueError("board_in_plane: with these axes the board faces away from the camera")
    return _rvec(R @ A), R @ np.array([origin_mm[0], origin_mm[1], 0.0]) + camera.tvec_mm


def _to_canvas(uv: np.ndarray) -> np.ndarray:
    """Image pixels -> the canvas's fixed-point coordinates (image pixel u covers canvas pixels s·u .. s·u+s−1)."""
    s = SUPERSAMPLE
    return np.round((uv * s + (s - 1) / 2) * (1 << SHIFT)).astype(np.int32)


def _fill(canvas, polys_uv, level: float) -> None:
    import cv2

    if len(polys_uv):
        cv2.fillPoly(canvas, [_to_canvas(p) for p in polys_uv], float(level), lineType=cv2.LINE_8, shift=SHIFT)


def _canvas(camera: Camera, level: float) -> np.ndarray:
    w, h = camera.image_size
    return np.full((h * SUPERSAMPLE, w * SUPERSAMPLE), level, np.float32)


def _finish_image(img: np.ndarray, look: Look, seed) -> np.ndarray:
    """Defocus, illumination, noise, 8 bits and JPEG (module docstring) of an ideal image (h, w) of grey levels."""
    import cv2

    h, w = img.shape
    if look.blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), look.blur_px)
    if look.gradient:
        u = np.arange(w) / w - 0.5
        v = np.arange(h) / h - 0.5
        img = img * (1 + look.gradient * u[None, :] - 0.5 * look.gradient * v[:, None])
    if look.noise_grey > 0:
        img = img + np.random.default_rng(seed).normal(0.0, look.noise_grey, img.shape)
    out = np.clip(np.round(img), 0, 255).astype(np.uint8)
    if look.jpeg_quality:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(look.jpeg_quality)])
        out = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
    return out


def _pixel_grid(camera: Camera) -> np.ndarray:
    w, h = camera.image_size
    v, u = np.mgrid[0:h, 0:w]
    return np.column_stack([u.ravel(), v.ravel()]).astype(float)


def _board_coords(camera: Camera, rvec, tvec, uv: np.ndarray) -> np.ndarray:
    """Pixels (n, 2) -> the board plane's points (n, 2) [mm] (the camera's inverse with the board's pose)."""
    return camera.with_plane(rvec, tvec).to_plane(uv)


def _square_wave(t: np.ndarray, width: np.ndarray) -> np.ndarray:
    """The box-filtered square wave (−1)^floor(t) (period 2) over a box of ``width`` (< 1) centred at t."""
    n = np.round(t)
    sign = 1.0 - 2.0 * (np.mod(n, 2.0) != 0)
    return sign * np.clip(2.0 * (t - n) / np.maximum(width, 1e-9), -1.0, 1.0)


def _step(t: np.ndarray, width: np.ndarray) -> np.ndarray:
    """The box-filtered step 1{t > 0} over a box of ``width``."""
    return np.clip(0.5 + t / np.maximum(width, 1e-9), 0.0, 1.0)


def render_board(camera: Camera, board: Board, rvec, tvec, look: Look = CLEAN, seed=0):
    """The board posed by (rvec, tvec) [rad, mm]: (image (h, w) uint8, true inner corners (n, 2) px).

    Each pixel is evaluated at its centre's board point with the box filter of its footprint on the board
    (the pixel's extent along the board's axes, from the map's Jacobian), separably: the squares' edges are
    exact to the footprint's shape and each corner, the saddle of the product, is exact."""
    w, h = camera.image_size
    uv = _pixel_grid(camera)
    X = _board_coords(camera, rvec, tvec, uv).reshape(h, w, 2)
    fx = np.abs(np.gradient(X[..., 0], axis=1)) + np.abs(np.gradient(X[..., 0], axis=0))  # footprint along x [mm]
    fy = np.abs(np.gradient(X[..., 1], axis=1)) + np.abs(np.gradient(X[..., 1], axis=0))
    s = board.square_mm
    tx, ty = X[..., 0] / s + 1.0, X[..., 1] / s + 1.0  # the corner (0, 0) sits between squares 0 and 1
    checker = _square_wave(tx, fx / s) * _square_wave(ty, fy / s)
    inside = (_step(tx, fx / s) * _step(board.cols + 1 - tx, fx / s) * _step(ty, fy / s)
              * _step(board.rows + 1 - ty, fy / s))
    margin = (_step(tx + 1, fx / s) * _step(board.cols + 2 - tx, fx / s) * _step(ty + 1, fy / s)
              * _step(board.rows + 2 - ty, fy / s))
    white, black = 230.0, 25.0
    face = inside * (0.5 * (white + black) - 0.5 * (white - black) * checker) + (1 - inside) * white
    img = margin * face + (1 - margin) * look.background
    return _finish_image(img.astype(np.float64), look, seed), camera.project_points(board.corners(), rvec, tvec)


def _dot_coverage(camera: Camera, scene: FingerScene, n_sub: int = 8):
    """Per dot the pixel window's coverage by its deformed ellipse: (windows' top-left (n, 2) int, coverage
    (n, m, m)), n_sub × n_sub samples per pixel (the ellipse: the local affine map of the field, then the
    camera's Jacobian, centred at the projection of the deformed centre)."""
    c = camera.project(scene.dots)
    A = np.einsum("nij,njk->nik", camera.plane_jacobian(scene.dots), scene.F) * scene.radius_mm  # px per unit
    half = int(np.ceil(np.max(np.linalg.norm(A, axis=(1, 2)))) + 2)
    m = 2 * half + 1
    top = np.round(c).astype(int) - half
    off = (np.arange(n_sub) + 0.5) / n_sub - 0.5
    g = np.arange(m)
    sub = (g[:, None] + off[None, :]).ravel()  # (m·n_sub,) sample offsets in the window
    Ainv = np.linalg.inv(A)
    du = top[:, 0, None] + sub[None, :] - c[:, 0, None]  # (n, m·n_sub)
    dv = top[:, 1, None] + sub[None, :] - c[:, 1, None]
    a = Ainv[:, 0, 0, None, None] * du[:, None, :] + Ainv[:, 0, 1, None, None] * dv[:, :, None]
    b = Ainv[:, 1, 0, None, None] * du[:, None, :] + Ainv[:, 1, 1, None, None] * dv[:, :, None]
    inside = (a * a + b * b <= 1.0).astype(float)  # (n, rows (v), cols (u)) of samples
    cov = inside.reshape(len(c), m, n_sub, m, n_sub).mean(axis=(2, 4))
    return top, cov


def render_finger(camera: Camera, scene: FingerScene, look: Look = CLEAN, seed=0):
    """The side face of ``scene`` seen by ``camera``: (image (h, w) uint8, true dot centres (n, 2) px)."""
    import cv2

    w, h = camera.image_size
    canvas = _canvas(camera, 0.0)
    _fill(canvas, camera.project(scene.vertices)[scene.triangles], 1.0)
    body = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA).astype(np.float64)
    img = look.background + (look.face - look.background) * body
    top, cov = _dot_coverage(camera, scene)
    m = cov.shape[1]
    for (u0, v0), c in zip(top, cov):
        if u0 < 0 or v0 < 0 or u0 + m > w or v0 + m > h:
            continue  # a dot at the image's edge: not drawn (out of frame)
        win = img[v0:v0 + m, u0:u0 + m]
        img[v0:v0 + m, u0:u0 + m] = win * (1 - c) + look.dot * c
    if scene.occluder is not None:
        canvas[:] = 0.0
        _fill(canvas, camera.project(np.asarray(scene.occluder, float))[None], 1.0)
        occ = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA).astype(np.float64)
        img = img * (1 - occ) + look.obstacle * occ
    return _finish_image(img, look, seed), camera.project(scene.dots)


def occluder_disc(centre_mm, radius_mm: float, n: int = 96) -> np.ndarray:
    """A disc in the finger plane (n, 2) [mm]: the silhouette of the object in front of the face."""
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.asarray(centre_mm, float) + radius_mm * np.column_stack([np.cos(th), np.sin(th)])



class SceneMaker:
    """Scenes of one mesh and layout for many fields: the P2 field's probes at the mesh vertices, the dots and the
    dots ± ``h_mm`` (for F) built once (``basis.probes``, as :func:`validation.studies.marker_layouts.sample_field`,
    face points moved 1e-4 of the mesh size into the solid), each scene then a few sparse products."""

    def __init__(self, mesh, markers, design, radius_mm: float = 0.35, h_mm: float = 0.1):
        self.mesh, self.radius_mm, self.h = mesh, float(radius_mm), h_mm * 1e-3
        self.V = np.asarray(mesh.points, float)
        self.X = markers.material_points(design)
        e = np.eye(2) * self.h
        pts = [self.V, self.X] + [self.X + s * e[c] for c in range(2) for s in (1, -1)]
        self.split = np.cumsum([len(p) for p in pts])[:-1]
        allp = np.concatenate(pts)
        allp[np.abs(allp[:, 0] - mesh.x_face) < 1e-9, 0] += 1e-4 * mesh.mesh_size
        self.P = discretise(mesh).basis.probes(allp.T)

    def scene(self, u, occluder=None) -> FingerScene:
        """The :class:`FingerScene` of the P2 displacement ``u`` (n_dof,) [m] (None: the unloaded finger)."""
        n = len(self.X)
        if u is None:
            dV, dX, F = np.zeros_like(self.V), np.zeros_like(self.X), np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
        else:
            d = np.column_stack([self.P @ u[0::2], self.P @ u[1::2]])
            dV, dX, xp, xm, yp, ym = np.split(d, self.split)
            F = np.eye(2) + np.stack([(xp - xm), (yp - ym)], axis=2) / (2 * self.h)
        return FingerScene(vertices=(self.V + dV) * 1e3, triangles=np.asarray(self.mesh.triangles, int),
                           dots=(self.X + dX) * 1e3, F=F, radius_mm=self.radius_mm, occluder=occluder)


def finger_scene(mesh, u, markers, design, radius_mm: float = 0.35, occluder=None) -> FingerScene:
    """One :class:`FingerScene` (:meth:`SceneMaker.scene`): dots of ``radius_mm`` at ``markers``' material points."""
    return SceneMaker(mesh, markers, design, radius_mm).scene(u, occluder)
