"""From camera images to marker observations: calibration, dot detection, tracking, and the streaming pipeline.

Glossary: (u, v) pixel coordinates [px] (pixel centres at integers, OpenCV's convention); K the
intrinsic matrix [px]; dist the distortion coefficients (k1, k2, p1, p2, k3) [-]; (X, Y) the finger's
side plane in the design's frame [mm]; rvec, tvec_mm the plane's pose in the camera [rad, mm]; σ_px a
dot centroid's standard deviation [px]; r the printed dots' radius [mm].

OpenCV (``opencv-python-headless``, the ``camera`` extra) is imported inside the functions that need it:
``import corot.camera`` and a projection (:class:`Camera`) work without it.
"""

from .model import CAMERA_FORMAT, Camera, load_camera, rodrigues, save_camera

__all__ = ["Camera", "load_camera", "save_camera", "rodrigues", "CAMERA_FORMAT"]
