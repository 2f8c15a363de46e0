"""A streaming contact-force sensor: one warm-started displacement-control update per sample.

:class:`Sensor` keeps the last equilibrium of the finger and the Cholesky
factor of its tangent; :meth:`Sensor.update` takes the measured
displacements of the contact points and returns the contact forces as a
:class:`Reading`, solved from the previous equilibrium in ``n_inc``
increments (one by default: samples of a control loop are close). An
update is one :func:`corot.control.solve_path` from the last equilibrium
and its factor (a :class:`corot.WarmStart`): with the compiled backend one
call of :func:`corot.fast.path_kernel`, cut-backs included, and where it
cannot finish the numpy code, which says where and why the path ends (a
singular point, a snap). What a measured displacement prescribes is the
sensor's :class:`corot.ContactControl`. A failed update leaves the state at
the last equilibrium, so the next sample continues from there.

Units: displacements [m] of the contact points in +x (into the finger),
forces [N] the object exerts on the finger, +x positive.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .backend import fast_module, use_fast
from .contact_control import ContactControl, ux_of
from .control import solve_path
from .controls import PathControls, WarmStart
from .finger import model_of
from .model import ModelError
from .validity import check_at, section_factors, strain_check

__all__ = ["Sensor", "Reading"]


@dataclass(frozen=True)
class Reading:
    """The outcome of one :meth:`Sensor.update`.

    Attributes
    ----------
    labels : (k,) contact labels
    displacements_m : (k,) the sample's prescribed ux [m]
    forces_N : (k,) x-forces at equilibrium [N], or None when not converged
    tangential_N : (k,) y-forces [N] (zeros for sliding contact), or None
    converged : the sample's displacements were reached on the connected path
    snapped : the path passed a singular point and the finger snapped (``message`` says where)
    stable : every factorisation of the update was positive definite (Cholesky):
        False means the state lies past a stability limit under displacement control
    message : "converged", or where and why the update failed
    n_iter : corrector iterations of the update (all increments)
    post_snap : the state lies on a branch reached through a snap, in this update or an earlier one
        since the last :meth:`Sensor.reset` (docs/snap.md)
    snap_disp_m : (k,) the contact displacements at which it snapped [m], or None
    critical_points : the critical points this update's path passed (:class:`corot.continuation.CriticalPoint`)
    strain : :class:`corot.validity.StrainCheck` of the state (its largest member strain against the
        model's validity), or None when not converged; ``valid`` is False beyond it
    """

    labels: np.ndarray
    displacements_m: np.ndarray
    forces_N: np.ndarray | None
    tangential_N: np.ndarray | None
    converged: bool
    snapped: bool
    stable: bool
    message: str
    n_iter: int
    post_snap: bool = False
    snap_disp_m: np.ndarray | None = None
    critical_points: tuple = ()
    strain: object = None

    @property
    def valid(self) -> bool:
        """Converged and within the beam model's validity (:mod:`corot.validity`): forces to act on."""
        return bool(self.converged and self.strain is not None and self.strain.ok)

    def __repr__(self) -> str:
        f = "None" if self.forces_N is None else np.array2string(self.forces_N, precision=5)
        return (f"Reading(nodes {self.labels.tolist()}, D = {np.round(self.displacements_m * 1e3, 4).tolist()} mm, "
                f"F = {f} N, {'converged' if self.converged else 'NOT CONVERGED'}"
                f"{', snapped' if self.snapped else ''}{', post-snap' if self.post_snap and not self.snapped else ''}"
                f"{'' if self.stable else ', unstable'}{'' if self.valid or not self.converged else ', beyond validity'})")

    def to_json(self) -> dict:
        return {
            "nodes": self.labels.tolist(),
            "disp_m": self.displacements_m.tolist(),
            "forces_N": None if self.forces_N is None else self.forces_N.tolist(),
            "tangential_forces_N": None if self.tangential_N is None else self.tangential_N.tolist(),
            "converged": self.converged,
            "snapped": self.snapped,
            "stable": self.stable,
            "message": self.message,
            "iterations": self.n_iter,
            "post_snap": self.post_snap,
            "snap_disp_m": None if self.snap_disp_m is None else self.snap_disp_m.tolist(),
            "critical_points": [cp.to_json() for cp in self.critical_points],
            "strain": None if self.strain is None else self.strain.to_json(),
        }


class Sensor:
    """Contact forces at the contact points ``labels`` of ``finger``, updated sample by sample.

    Parameters
    ----------
    finger : :class:`corot.Finger` (or its FrameModel) with labelled contact points
    labels : contact labels 1..n, in the order of the displacements given to :meth:`update`
    contact : "sliding" (only ux prescribed), "sticking" (uy held at its start value, 0) or "xy" (ux and uy
        both measured: :meth:`update` takes (k, 2) pairs), :class:`corot.ContactControl`
    controls : :class:`corot.PathControls` of each update (default ``n_inc=1``: samples are close), passed
        to :func:`corot.solve_path` unchanged
    legacy : the old keyword form (``n_inc``, ``tol``, ``atol``, ``max_iter``, ``max_correction``,
        ``max_cutbacks``, ``backend``), kept for one release with a DeprecationWarning

    The sensor is stateful by design (it holds the last equilibrium ``u``
    and its factor); :meth:`reset` returns it to the unloaded finger.
    """

    def __init__(self, finger, labels, contact: str = "sliding", controls: PathControls | None = None, **legacy):
        model = model_of(finger)
        self.control = ContactControl(model, labels, contact)
        if legacy:
            warnings.warn("Sensor(..., n_inc=..., tol=..., backend=...) is deprecated and goes in the next "
                          "release: pass controls=corot.PathControls(...)", DeprecationWarning, stacklevel=2)
            controls = PathControls.of(controls or PathControls(n_inc=1), **legacy)
        self.controls = PathControls(n_inc=1) if controls is None else controls
        if not isinstance(self.controls, PathControls):
            raise ModelError(f"controls must be a corot.PathControls, got {type(self.controls).__name__}")
        self.model = model
        self.labels = self.control.labels
        self.contact = contact
        self.reset()

    def reset(self) -> None:
        """Back to the unloaded finger (zero displacements, no factor)."""
        self.u = np.zeros(self.model.n_dof)
        self._factor = None
        self._snap_disp = None  # where the state's branch was reached through a snap (docs/snap.md)

    def __repr__(self) -> str:
        fast = use_fast(self.controls.backend) and not self.model.fd_tangent
        return (f"Sensor(nodes {self.labels.tolist()}, {self.contact} contact, "
                f"{'numba' if fast else 'numpy'} backend, {self.model.n_dof} DOFs)")

    def update(self, displacements) -> Reading:
        """Forces at the sample's contact displacements ``displacements`` [m], from the last equilibrium:
        (k,) u_x, or (k, 2) [u_x, u_y] pairs for the "xy" contact."""
        loading = self.control.loading(displacements, self.u)
        d = ux_of(self.contact, loading.v)
        res = solve_path(self.model, loading, self.controls, WarmStart(self.u, self._factor))
        if not res.converged:
            # the state stays at the last equilibrium of the sample before (the next one continues from there)
            return self._reading(d, None, False, False, res.n_indefinite == 0, res.message,
                                 int(res.n_iter.sum()), res.critical_points)
        self.u = res.u.copy()
        self._factor = res.factor
        if res.snap is not None:
            self._snap_disp = ux_of(self.contact, res.snap.displacement_from)
        stable = res.stable if res.stable is not None else res.n_indefinite == 0
        strain = None
        if res.q_l is not None:  # the compiled kernel's local forces at the state: no other evaluation
            strain = check_at(self.model, *fast_module().max_strain(res.q_l, *section_factors(self.model)))
        return self._reading(d, res.F_ext, True, res.snap is not None, stable, res.message,
                             int(res.n_iter.sum()), res.critical_points, strain)

    def _reading(self, d, F, converged, snapped, stable, message, n_iter, critical_points=(), strain=None) -> Reading:
        """The Reading of the state; ``strain`` its check where the path computed it."""
        forces = tang = None
        if F is not None:
            forces, tang = self.control.forces(F)
        if converged and strain is None:
            strain = strain_check(self.model, self.u)
        return Reading(labels=self.labels, displacements_m=d, forces_N=forces, tangential_N=tang,
                       converged=converged, snapped=snapped, stable=stable, message=message, n_iter=n_iter,
                       post_snap=self._snap_disp is not None, snap_disp_m=self._snap_disp,
                       critical_points=tuple(critical_points), strain=strain if converged else None)
