"""The camera: OpenCV's pinhole model with lens distortion, and the pose of the finger's side plane.

A point P = (X, Y, 0) of the finger's side plane, in the finger's frame (the design's x, y, in mm),
is seen at camera coordinates P_c = R·P + t (R from the Rodrigues vector ``rvec``, t = ``tvec_mm``),
normalised as (a, b) = (P_c,x / P_c,z, P_c,y / P_c,z), distorted (OpenCV's model, coefficients
k1, k2, p1, p2, k3),

    r² = a² + b²,  a' = a·(1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 a b + p2 (r² + 2a²),
                   b' = b·(1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2b²) + 2 p2 a b,

and imaged at pixel (u, v) = (fx a' + cx, fy b' + cy) (OpenCV's ``projectPoints``, written out so
that a projection needs no OpenCV). The inverse, pixel → plane (:meth:`Camera.to_plane`), undistorts
by Newton's method on the distortion and intersects the ray with the plane Z = 0.

The camera file (JSON, :func:`save_camera`, :func:`load_camera`)::

    {"format": "finray-camera", "version": 1,
     "image_size": [width, height],          # px
     "K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]],   # px
     "dist": [k1, k2, p1, p2, k3],
     "plane": {"rvec": [3 values], "tvec_mm": [3 values]},  # the finger plane's pose, or null
     "reprojection_rms_px": float or null,   # of the calibration, over all its corners
     "plane_rms_px": float or null,          # of the plane's pose, over its corners
     "note": "..."}
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from corot.model import ModelError
from geometry.inputs import InputError, loads_json, read_text
from geometry.outputs import write_json

__all__ = ["Camera", "load_camera", "save_camera", "rodrigues", "CAMERA_FORMAT"]

CAMERA_FORMAT = "finray-camera"


def rodrigues(rvec) -> np.ndarray:
    """The rotation matrix (3, 3) of a Rodrigues vector (3,) [rad] (OpenCV's ``Rodrigues``)."""
    r = np.asarray(rvec, float).reshape(3)
    th = float(np.linalg.norm(r))
    if th < 1e-15:
        return np.eye(3)
    k = r / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * Kx + (1 - math.cos(th)) * Kx @ Kx


@dataclass(frozen=True)
class Camera:
    """A calibrated camera and the pose of the finger's side plane.

    Attributes
    ----------
    K : (3, 3) intrinsic matrix [px]
    dist : (5,) distortion coefficients k1, k2, p1, p2, k3 [-]
    image_size : (width, height) [px]
    rvec : (3,) Rodrigues vector of the plane's rotation into the camera [rad], or None (no plane yet)
    tvec_mm : (3,) the plane origin in camera coordinates [mm], or None
    reprojection_rms_px : RMS reprojection error of the calibration [px] (nan: unknown)
    plane_rms_px : RMS reprojection error of the plane's pose [px] (nan: unknown)
    """

    K: np.ndarray
    dist: np.ndarray
    image_size: tuple
    rvec: np.ndarray | None = None
    tvec_mm: np.ndarray | None = None
    reprojection_rms_px: float = float("nan")
    plane_rms_px: float = float("nan")

    def __post_init__(self) -> None:
        K = np.asarray(self.K, float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ModelError(f"camera K must be a finite 3x3 matrix with fx, fy > 0 (px), got {np.shape(self.K)}")
        d = np.zeros(5)
        dv = np.asarray(self.dist, float).ravel()
        if len(dv) not in (4, 5) or not np.all(np.isfinite(dv)):
            raise ModelError(f"camera dist must be 4 or 5 finite coefficients (k1, k2, p1, p2[, k3]), got {dv.size}")
        d[:len(dv)] = dv
        size = tuple(int(v) for v in self.image_size)
        if len(size) != 2 or min(size) < 8:
            raise ModelError(f"camera image_size must be (width, height) of at least 8 px, got {self.image_size!r}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", d)
        object.__setattr__(self, "image_size", size)
        for name in ("rvec", "tvec_mm"):
            v = getattr(self, name)
            if v is not None:
                v = np.asarray(v, float).reshape(-1)
                if v.shape != (3,) or not np.all(np.isfinite(v)):
                    raise ModelError(f"camera {name} must be 3 finite numbers ({'rad' if name == 'rvec' else 'mm'})")
                object.__setattr__(self, name, v)
        if (self.rvec is None) != (self.tvec_mm is None):
            raise ModelError("camera plane needs both rvec (rad) and tvec_mm (mm), or neither")
        if self.tvec_mm is not None and self.tvec_mm[2] <= 0:
            raise ModelError(f"camera plane must lie in front of the camera (tvec_mm z > 0), got "
                             f"{self.tvec_mm[2]:g} mm")

    @property
    def has_plane(self) -> bool:
        return self.rvec is not None

    def with_plane(self, rvec, tvec_mm, rms_px: float = float("nan")) -> "Camera":
        return replace(self, rvec=rvec, tvec_mm=tvec_mm, plane_rms_px=float(rms_px))

    def _need_plane(self):
        if not self.has_plane:
            raise ModelError("the camera has no finger plane: calibrate it with a target in the plane (--plane-image)")
        return rodrigues(self.rvec), self.tvec_mm

    def distort(self, ab: np.ndarray) -> np.ndarray:
        """Normalised coordinates (n, 2) -> distorted normalised coordinates (n, 2)."""
        k1, k2, p1, p2, k3 = self.dist
        a, b = ab[:, 0], ab[:, 1]
        r2 = a * a + b * b
        rad = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        return np.column_stack([a * rad + 2 * p1 * a * b + p2 * (r2 + 2 * a * a),
                                b * rad + p1 * (r2 + 2 * b * b) + 2 * p2 * a * b])

    def undistort(self, abd: np.ndarray, n_iter: int = 12) -> np.ndarray:
        """Distorted normalised coordinates (n, 2) -> normalised (n, 2), by Newton's method on the distortion
        (its exact Jacobian; to 1e-13 in three or four steps at the distortions of real lenses)."""
        k1, k2, p1, p2, k3 = self.dist
        ab = abd.copy()
        for _ in range(n_iter):
            r = self.distort(ab) - abd
            if np.max(np.abs(r), initial=0.0) < 1e-13:
                break
            a, b = ab[:, 0], ab[:, 1]
            r2 = a * a + b * b
            rad = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            q = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d rad / d r²
            j11 = rad + 2 * a * a * q + 2 * p1 * b + 6 * p2 * a
            j12 = 2 * a * b * q + 2 * p1 * a + 2 * p2 * b
            j22 = rad + 2 * b * b * q + 6 * p1 * b + 2 * p2 * a
            det = j11 * j22 - j12 * j12  # the Jacobian is symmetric: ∂a'/∂b = ∂b'/∂a
            ab = ab - np.column_stack([(j22 * r[:, 0] - j12 * r[:, 1]) / det, (-j12 * r[:, 0] + j11 * r[:, 1]) / det])
        return ab

    def project_points(self, P_mm: np.ndarray, rvec=None, tvec=None) -> np.ndarray:
        """3D points (n, 3) [mm] in a frame posed by (rvec, tvec) (default: the finger plane's) -> pixels (n, 2)."""
        R = rodrigues(self.rvec if rvec is None else rvec)
        t = np.asarray(self.tvec_mm if tvec is None else tvec, float)
        Pc = np.asarray(P_mm, float) @ R.T + t
        ab = self.distort(Pc[:, :2] / Pc[:, 2:3])
        return ab * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]] + ab[:, 1:2] * [self.K[0, 1], 0]

    def project(self, X_mm) -> np.ndarray:
        """Points (n, 2) of the finger plane [mm] -> pixels (n, 2)."""
        self._need_plane()
        X = np.atleast_2d(np.asarray(X_mm, float))
        return self.project_points(np.column_stack([X, np.zeros(len(X))]))

    def to_plane(self, uv) -> np.ndarray:
        """Pixels (n, 2) -> points of the finger plane (n, 2) [mm]: undistorted, the ray met with Z = 0."""
        R, t = self._need_plane()
        uv = np.atleast_2d(np.asarray(uv, float))
        fy, cy = self.K[1, 1], self.K[1, 2]
        b = (uv[:, 1] - cy) / fy
        a = (uv[:, 0] - self.K[0, 2] - self.K[0, 1] * b) / self.K[0, 0]
        ray = np.column_stack([self.undistort(np.column_stack([a, b])), np.ones(len(uv))])  # camera frame
        d = ray @ R  # the rays in the plane's frame (R^T ray)
        o = -R.T @ t  # the camera centre in the plane's frame
        s = -o[2] / d[:, 2]
        return o[:2] + s[:, None] * d[:, :2]

    def plane_jacobian(self, X_mm, h: float = 1e-3) -> np.ndarray:
        """∂(u, v)/∂(X, Y) (n, 2, 2) [px/mm] at plane points (n, 2) [mm] (central differences, h in mm)."""
        X = np.atleast_2d(np.asarray(X_mm, float))
        J = np.empty((len(X), 2, 2))
        for c in range(2):
            e = np.zeros(2)
            e[c] = h
            J[:, :, c] = (self.project(X + e) - self.project(X - e)) / (2 * h)
        return J

    def check_image(self, shape, what: str = "the image") -> None:
        """ModelError unless an image of numpy ``shape`` (h, w[, c]) has this camera's size."""
        h, w = int(shape[0]), int(shape[1])
        if (w, h) != self.image_size:
            raise ModelError(f"{what} is {w}x{h} px but the camera file is for {self.image_size[0]}x"
                             f"{self.image_size[1]} px: calibrate the camera at this resolution")

    def to_json(self) -> dict:
        def fin(v):
            return None if not math.isfinite(v) else float(v)

        return {"format": CAMERA_FORMAT, "version": 1, "image_size": list(self.image_size), "K": self.K.tolist(),
                "dist": self.dist.tolist(),
                "plane": None if not self.has_plane else {"rvec": self.rvec.tolist(), "tvec_mm": self.tvec_mm.tolist()},
                "reprojection_rms_px": fin(self.reprojection_rms_px), "plane_rms_px": fin(self.plane_rms_px),
                "note": "OpenCV pinhole model with distortion (k1, k2, p1, p2, k3); plane: the finger's side plane "
                        "(x, y of the design in mm, z = 0) in camera coordinates, P_c = R(rvec) P + tvec_mm"}


def save_camera(camera: Camera, path) -> None:
    write_json(path, camera.to_json(), indent=2)


def load_camera(path) -> Camera:
    """A camera file (module docstring) -> Camera; ModelError naming the file and the field when it is not one."""
    try:
        d = loads_json(read_text(path, "camera file"), f"camera file {path}")
    except InputError as exc:
        raise ModelError(f"--camera: {exc}") from None
    if not isinstance(d, dict) or d.get("format") != CAMERA_FORMAT:
        raise ModelError(f"--camera {path}: not a camera file (no \"format\": \"{CAMERA_FORMAT}\"); write one with "
                         f"finray camera calibrate")
    try:
        plane = d.get("plane")
        nan = float("nan")
        return Camera(K=d["K"], dist=d["dist"], image_size=tuple(d["image_size"]),
                      rvec=None if plane is None else plane["rvec"],
                      tvec_mm=None if plane is None else plane["tvec_mm"],
                      reprojection_rms_px=nan if d.get("reprojection_rms_px") is None else d["reprojection_rms_px"],
                      plane_rms_px=nan if d.get("plane_rms_px") is None else d["plane_rms_px"])
    except KeyError as exc:
        raise ModelError(f"--camera {path}: the camera file has no {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise ModelError(f"--camera {path}: {exc}") from None
