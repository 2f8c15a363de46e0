"""Camera calibration with OpenCV: intrinsics and distortion from chessboard views, the finger plane's pose.

1. Each view's inner corners: ``cv2.findChessboardCorners``, refined to sub-pixel by
   ``cv2.cornerSubPix`` (an 11 × 11 window: the saddle point's least-squares fit).
2. Intrinsics and distortion: ``cv2.calibrateCamera`` on every view whose corners were found
   (Zhang's method with Levenberg–Marquardt on the reprojection error), k3 held at 0 unless asked
   (over a narrow field k3 trades with k1, k2 and the principal point without improving the fit).
3. The finger plane: a view of the same board lying in the finger's side plane (or glued to the
   finger's fixed base in that plane) with its first inner corner at ``plane_origin_mm`` of the
   finger's frame and its axes along two of the finger's (``axes``, e.g. "+x,-y"); ``cv2.solvePnP``
   with the calibrated intrinsics gives the plane's pose. The board's first inner corner is the one
   whose outer diagonal square is black (OpenCV may list the corners turned by 180°: the order is
   fixed by the squares' colours, which needs one odd and one even count of inner corners).

The reprojection errors are RMS over all corners [px] (``reprojection_rms_px``) and over the plane
view's corners (``plane_rms_px``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from corot.model import ModelError

from .detect import to_gray
from .model import Camera

__all__ = ["Board", "Calibration", "find_corners", "calibrate", "plane_pose", "plane_axes"]


@dataclass(frozen=True)
class Board:
    """A chessboard target: ``cols`` × ``rows`` inner corners, squares of ``square_mm`` [mm]. Unequal parities
    (one count odd, one even) fix its orientation."""

    cols: int = 9
    rows: int = 6
    square_mm: float = 5.0

    def __post_init__(self) -> None:
        if not (isinstance(self.cols, int) and isinstance(self.rows, int) and self.cols >= 3 and self.rows >= 3):
            raise ModelError(f"--board must be COLSxROWS inner corners, each at least 3, got {self.cols}x{self.rows}")
        if not (math.isfinite(self.square_mm) and self.square_mm > 0):
            raise ModelError(f"--square must be a positive length (mm), got {self.square_mm!r}")

    def corners(self) -> np.ndarray:
        """(rows·cols, 3) inner corners in the board's frame [mm], row by row (OpenCV's order)."""
        j, i = np.mgrid[0:self.rows, 0:self.cols]
        return np.column_stack([i.ravel() * self.square_mm, j.ravel() * self.square_mm, np.zeros(i.size)])


@dataclass(frozen=True)
class Calibration:
    """The result of :func:`calibrate`: ``camera`` (None unless converged), RMS reprojection errors [px] overall
    and per view (nan where a view's corners were not found), the views used, ``converged``, ``message``."""

    camera: Camera | None
    converged: bool
    message: str
    reprojection_rms_px: float
    view_rms_px: tuple
    n_views: int
    plane_rms_px: float = float("nan")


def find_corners(image, board: Board):
    """The board's inner corners (cols·rows, 2) [px] in OpenCV's order, sub-pixel, or None if not found."""
    import cv2

    g = np.clip(to_gray(image), 0, 255).astype(np.uint8)
    ok, c = cv2.findChessboardCorners(g, (board.cols, board.rows),
                                      flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not ok:
        return None
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)
    return cv2.cornerSubPix(g, c, (11, 11), (-1, -1), crit).reshape(-1, 2).astype(float)


def calibrate(images, board: Board, fix_k3: bool = True) -> Calibration:
    """Intrinsics and distortion from views of ``board`` (a list of images of one size); at least 3 views with
    their corners found, else not converged with the reason."""
    import cv2

    size, obj, pts, found = None, [], [], []
    for k, im in enumerate(images):
        g = to_gray(im)
        if size is None:
            size = (g.shape[1], g.shape[0])
        elif (g.shape[1], g.shape[0]) != size:
            raise ModelError(f"calibration image {k + 1} is {g.shape[1]}x{g.shape[0]} px, the first {size[0]}x"
                             f"{size[1]} px: one camera, one resolution")
        c = find_corners(g, board)
        found.append(c is not None)
        if c is not None:
            obj.append(board.corners().astype(np.float32))
            pts.append(c.astype(np.float32))
    nan = float("nan")
    if len(pts) < 3:
        return Calibration(None, False, f"the board's {board.cols}x{board.rows} inner corners were found in "
                           f"{len(pts)} of {len(found)} images: at least 3 views are needed", nan,
                           tuple(nan for _ in found), len(pts))
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rms, K, dist, rv, tv = cv2.calibrateCamera(obj, pts, size, None, None, flags=flags)
    per, it = [], iter(range(len(pts)))
    for ok in found:
        if not ok:
            per.append(nan)
            continue
        i = next(it)
        uv, _ = cv2.projectPoints(obj[i], rv[i], tv[i], K, dist)
        per.append(float(np.sqrt(np.mean(np.sum((uv.reshape(-1, 2) - pts[i]) ** 2, axis=1)))))
    cam = Camera(K=K, dist=dist.ravel()[:5], image_size=size, reprojection_rms_px=float(rms))
    return Calibration(cam, True, f"{len(pts)} of {len(found)} views, RMS reprojection error {rms:.4f} px",
                       float(rms), tuple(per), len(pts))


def _first_corner_at_black(image, board: Board, c: np.ndarray) -> np.ndarray:
    """The corners in the board's order: OpenCV may return them turned by 180°; the first inner corner is the one
    whose outer diagonal square is black (cols + rows odd: the last one's is then white)."""
    import cv2

    if (board.cols + board.rows) % 2 == 0:
        raise ModelError(f"--board {board.cols}x{board.rows}: the plane's board needs one odd and one even count of "
                         "inner corners (else its orientation is ambiguous)")
    H, _ = cv2.findHomography(board.corners()[:, :2], c)
    s = board.square_mm
    probe = np.array([[-0.5 * s, -0.5 * s], [(board.cols - 0.5) * s, (board.rows - 0.5) * s]])
    q = cv2.perspectiveTransform(probe.reshape(-1, 1, 2), H).reshape(-1, 2)
    g = to_gray(image)
    h, w = g.shape
    iq = np.clip(np.round(q).astype(int), 0, [w - 1, h - 1])
    first, last = g[iq[0, 1], iq[0, 0]], g[iq[1, 1], iq[1, 0]]
    return c if first <= last else c[::-1].copy()


def plane_axes(text: str) -> np.ndarray:
    """The finger-plane directions (2, 2) (columns) of the board's x and y axes from "+x,-y" style text (the board's
    x along the finger's +x, its y along the finger's -y); ModelError unless two perpendicular axes."""
    names = {"+x": (1.0, 0.0), "x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "y": (0.0, 1.0),
             "-y": (0.0, -1.0)}
    parts = [p.strip().lower() for p in str(text).split(",")]
    if len(parts) != 2 or any(p not in names for p in parts) or parts[0][-1] == parts[1][-1]:
        raise ModelError(f"--plane-axes must name the finger's directions of the board's x and y axes, e.g. +x,-y or "
                         f"+y,+x, got {text!r}")
    return np.array([names[parts[0]], names[parts[1]]]).T


def plane_pose(camera: Camera, image, board: Board, plane_origin_mm=(0.0, 0.0), axes="+x,-y"):
    """``camera`` with the finger plane's pose from a view of ``board`` lying in that plane (module docstring):
    its first inner corner at ``plane_origin_mm`` of the finger's frame, its axes along the finger's ``axes``
    (:func:`plane_axes`; the default +x,-y: the board read from the face that the finger's z leaves); ModelError
    if its corners are not found or the image is not the camera's size."""
    import cv2

    camera.check_image(np.shape(image), "the plane image")
    c = find_corners(image, board)
    if c is None:
        raise ModelError(f"--plane-image: the board's {board.cols}x{board.rows} inner corners are not found")
    c = _first_corner_at_black(image, board, c)
    R2 = plane_axes(axes) if isinstance(axes, str) else np.asarray(axes, float)
    P = board.corners()
    X = np.column_stack([P[:, :2] @ R2.T + np.asarray(plane_origin_mm, float), np.zeros(len(P))])
    ok, rvec, tvec = cv2.solvePnP(X, c, camera.K, camera.dist, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise ModelError("--plane-image: the plane's pose was not found (cv2.solvePnP)")
    if float(tvec.ravel()[2]) <= 0:
        raise ModelError("--plane-image: the board's pose puts the plane behind the camera (mirrored corner order?)")
    cam = camera.with_plane(rvec.ravel(), tvec.ravel())
    rms = float(np.sqrt(np.mean(np.sum((cam.project(X[:, :2]) - c) ** 2, axis=1))))
    return camera.with_plane(rvec.ravel(), tvec.ravel(), rms)
