"""Reference jobs: plain data naming one reference path, and the key of its result.

A :class:`ReferenceJob` is one reference path: a design, a mesh, loaded pads
and a path of force or displacement waypoints. Its key
(:meth:`ReferenceJob.key`) is the sha256 of every field and of
:func:`code_version`, the source of every package and subpackage whose code
can change a reference result, so a result of other code is never reused.
A force job with ``start_disp`` has a *parent*: the displacement job of its
row, whose states start each force waypoint (``docs/architecture.md``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path

from geometry.depth import DEFAULT_PLANE

log = logging.getLogger(__name__)


#: Version of the cached result format (``ReferenceOutcome.to_json`` in a checked envelope,
#: ``DiskCache``); part of every cache key.
RESULT_FORMAT = 6


#: Packages whose source determines a reference result (their ``cli.py`` does not).
CODE_PACKAGES = ("geometry", "reference_fem")


def code_version(roots=None) -> str:
    """Hash of the code that determines a reference result, and of :data:`RESULT_FORMAT`.

    ``roots`` are package directories (default: those of
    :data:`CODE_PACKAGES`); every ``*.py`` in them and their subpackages
    (``reference_fem/solid3d/`` among them) but a ``cli.py`` is hashed.
    Results of other code or another format are never reused.
    """
    if roots is None:
        import importlib

        roots = [Path(importlib.import_module(p).__file__).parent for p in CODE_PACKAGES]
    h = hashlib.sha256(f"format {RESULT_FORMAT}".encode())
    for root in map(Path, roots):
        for p in sorted(root.rglob("*.py")):
            if p.name == "cli.py":
                continue
            h.update(f"{root.name}/{p.relative_to(root).as_posix()}".encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def record_key(payload: dict, n_hex: int = 32) -> str:
    """Cache key of a study's own record: ``payload`` (JSON-ready: the case, the mesh, the study's format)
    with the :func:`code_version` of the code that produced it.

    Every cache outside :class:`ReferenceJob` (the marker study's fields, the 3D dataset's parts, the grasp
    records) is keyed here, so that no cached result outlives the code that produced it.
    """
    blob = json.dumps({"payload": payload, "code": code_version()}, sort_keys=True, default=float)
    return hashlib.sha256(blob.encode()).hexdigest()[:n_hex]


@dataclass(frozen=True)
class ReferenceJob:
    """One reference path.

    ``path`` is (n_way, n_pad) in N (``loading="force"``) or m (``"disp"``).
    A force job with ``start_disp`` (the displacement rows of its parent)
    starts waypoint j from the parent's state at row ``waypoints[j]``
    (default j). ``keep_field`` keeps the displacement field of the last
    reached waypoint in the outcome (for figures). With ``layers`` the job
    is a displacement path of the 3D solid (``reference_fem.solid3d``): the
    2D mesh extruded through the depth, no ``plane``.
    """

    design: dict
    quick: bool
    mesh_size: float | None
    nodes: tuple
    loading: str
    path: tuple
    material: str = "neo-hookean"
    plane: str = DEFAULT_PLANE
    strain_weight: float | None = None  # the idealisation's plane-strain weight f (geometry.depth)
    contact: str = "point"
    rtol: float = 1e-6
    max_iter: int = 40
    max_cutbacks: int = 6
    max_substeps: int = 60
    start_disp: tuple | None = None
    waypoints: tuple | None = None
    keep_field: bool = False
    layers: int | None = None  # None: the 2D reference; n: the 3D solid, n element layers over b/2
    grading: float = 3.0  # the 3D layers' grading towards the faces (reference_fem.solid3d.extrude)

    def key(self, version: str) -> str:
        """Cache key of this job's result under code ``version``."""
        blob = json.dumps({**dataclasses.asdict(self), "version": version}, sort_keys=True, default=float)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]

    def parent(self) -> "ReferenceJob | None":
        """The displacement job whose states start this force job (None if it has none)."""
        if self.loading != "force" or self.start_disp is None:
            return None
        return dataclasses.replace(self, loading="disp", path=self.start_disp, start_disp=None, waypoints=None,
                                   keep_field=False)

    def start_rows(self) -> list[int]:
        """Rows of the parent's states that start the waypoints."""
        return list(self.waypoints) if self.waypoints is not None else list(range(len(self.path)))
