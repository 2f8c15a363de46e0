"""From camera images to marker observations: calibration, dot detection, tracking, and the streaming pipeline.

Glossary: (u, v) pixel coordinates [px] (pixel centres at integers, OpenCV's convention); K the
intrinsic matrix [px]; dist the distortion coefficients (k1, k2, p1, p2, k3) [-]; (X, Y) the finger's
side plane in the design's frame [mm]; rvec, tvec_mm the plane's pose in the camera [rad, mm]; σ_px a
dot centroid's standard deviation [px]; r the printed dots' radius [mm].

OpenCV (``opencv-python-headless``, the ``camera`` extra) is imported inside the functions that need it:
``import corot.camera`` and a projection (:class:`Camera`) work without it.
"""

from .calibrate import Board, Calibration, calibrate, find_corners, plane_pose
from .detect import Dots, detect_dots, match
from .frames import Annotator, open_frames
from .model import CAMERA_FORMAT, Camera, load_camera, rodrigues, save_camera
from .pipeline import CameraReading, See, SeeOptions
from .track import Tracker

__all__ = ["Camera", "load_camera", "save_camera", "rodrigues", "CAMERA_FORMAT", "Board", "Calibration",
           "calibrate", "find_corners", "plane_pose", "Dots", "detect_dots", "match", "Tracker", "See", "SeeOptions",
           "CameraReading", "open_frames", "Annotator"]
