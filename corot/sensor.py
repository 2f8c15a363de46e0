"""A streaming contact-force sensor: one warm-started displacement-control update per sample.

:class:`Sensor` keeps the last equilibrium of the finger and the Cholesky
factor of its tangent; :meth:`Sensor.update` takes the measured
displacements of the contact points and returns the contact forces as a
:class:`Reading`, solved from the previous equilibrium in ``n_inc``
increments (one by default: samples of a control loop are close). With the
compiled backend an update is one call of :func:`corot.fast.path_kernel`,
cut-backs included; an update it cannot finish is rerun through
:func:`corot.control.solve_path`, which says where and why the path ends
(a singular point, a snap). A failed update leaves the state at the last
equilibrium, so the next sample continues from there.

Units: displacements [m] of the contact points in +x (into the finger),
forces [N] the object exerts on the finger, +x positive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .backend import fast_module, use_fast
from .control import solve_path
from .finger import CONTACTS, check_labels, label_dofs
from .model import FrameModel, ModelError
from .path import DEFAULT_TOL, Loading, Newton, PathProblem, WarmFactor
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
    """Contact forces at the contact points ``labels`` of ``model``, updated sample by sample.

    Parameters
    ----------
    model : FrameModel with labelled contact points
    labels : contact labels 1..n, in the order of the displacements given to :meth:`update`
    contact : "sliding" (only ux prescribed) or "sticking" (uy held at its start value, 0)
    n_inc : increments per update (cut back automatically where the path needs it)
    tol, atol, max_iter, max_correction, max_cutbacks, backend : as in :func:`corot.solve_path`

    The sensor is stateful by design (it holds the last equilibrium ``u``
    and its factor); :meth:`reset` returns it to the unloaded finger.
    """

    def __init__(self, model: FrameModel, labels, contact: str = "sliding", n_inc: int = 1,
                 tol: float = DEFAULT_TOL, atol: float | None = None, max_iter: int = 100,
                 max_correction: float = 1.0, max_cutbacks: int = 8, backend: str = "auto"):
        if contact not in CONTACTS:
            raise ModelError(f"contact must be one of {CONTACTS}, got {contact!r}")
        if isinstance(n_inc, bool) or not isinstance(n_inc, (int, np.integer)) or n_inc < 1:
            raise ModelError(f"n_inc (increments per update) must be a positive integer, got {n_inc!r}")
        self.model = model
        self.labels = check_labels(model, labels)
        self.contact = contact
        dofs = label_dofs(model, self.labels)
        self._x = dofs[:, 0]
        self._y = dofs[:, 1]
        self._c = np.ascontiguousarray(dofs[:, 0] if contact == "sliding" else dofs.ravel(), dtype=np.int64)
        self._n_inc = int(n_inc)
        # the problem's system is the one solve_path finds for these controls: its warm factors fit both
        self._problem = PathProblem.of(model, self._c)
        self._newton = Newton(tol=float(tol), atol=self._problem.tolerance(atol), max_iter=int(max_iter),
                              max_correction=float(max_correction), max_cutbacks=int(max_cutbacks))
        self._backend = backend
        self._fast = use_fast(backend) and not model.fd_tangent
        if self._fast:
            self._problem = PathProblem.of(model, self._c, compiled=True)
        self._zero = np.zeros(model.n_dof)
        self.reset()

    def reset(self) -> None:
        """Back to the unloaded finger (zero displacements, no factor)."""
        self.u = np.zeros(self.model.n_dof)
        self._factor = None
        self._values = np.zeros(len(self._c))
        self._snap_disp = None  # where the state's branch was reached through a snap (docs/snap.md)

    def __repr__(self) -> str:
        return (f"Sensor(nodes {self.labels.tolist()}, {self.contact} contact, "
                f"{'numba' if self._fast else 'numpy'} backend, {self.model.n_dof} DOFs)")

    def update(self, displacements) -> Reading:
        """Forces at the sample's contact displacements ``displacements`` (k,) [m], from the last equilibrium."""
        d = np.asarray(displacements, dtype=float).ravel()
        if d.shape != self.labels.shape:
            raise ModelError(f"{len(self.labels)} contact points but {d.size} displacements (m)")
        if not np.all(np.isfinite(d)):
            raise ModelError("contact displacements must be finite numbers (m)")
        v = d if self.contact == "sliding" else np.column_stack([d, self.u[self._y]]).ravel()
        if self._fast:
            f = self._factor if self._factor is not None and self._factor.kind == "numba" else None
            K0, F0 = (None, None) if f is None else f.state_at(self.u)
            ok, n_done, _, path_u, path_F, n_iter, _, C, fac_ok, n_indef, K_eq, q_eq = self._fs_solve(
                v, None if f is None else f.C, K0, F0)
            if ok:
                self.u = path_u[n_done].copy()
                self._factor = WarmFactor(self._problem.system, C, "numba", self.u, K_eq, path_F[n_done]) \
                    if fac_ok else None
                # a rejected trial increment can count an indefinite factorisation: then check the state itself
                stable = n_indef == 0 or self._problem.is_stable(self.u, self._factor)
                return self._reading(d, path_F[n_done], True, False, stable, "converged",
                                     int(n_iter[:n_done].sum()), q_l=q_eq)
        o = self._newton
        res = solve_path(self.model, controlled=self._c, values=v, u0=self.u, atol=o.atol, backend=self._backend,
                         factor=self._factor, n_inc=self._n_inc, tol=o.tol, max_iter=o.max_iter,
                         max_correction=o.max_correction, max_cutbacks=o.max_cutbacks)
        if not res.converged:
            # the state stays at the last equilibrium of the sample before (the next one continues from there)
            return self._reading(d, None, False, False, res.n_indefinite == 0, res.message,
                                 int(res.n_iter.sum()), res.critical_points)
        self.u = res.u.copy()
        self._factor = res.factor
        if res.snap is not None:
            self._snap_disp = res.snap.displacement_from[: len(d)] if self.contact == "sliding" else \
                res.snap.displacement_from[0::2]
        stable = res.stable if res.stable is not None else res.n_indefinite == 0
        return self._reading(d, res.F_ext, True, res.snap is not None, stable, res.message,
                             int(res.n_iter.sum()), res.critical_points)

    def _fs_solve(self, v, fac0, K0, F0):
        """One compiled update (:func:`corot.fast.solve`) from the sensor's state to the controlled values ``v``."""
        return fast_module().solve(self._problem.fast, self.u, Loading(self._c, v, self._zero, self._zero),
                                   self._newton, self._n_inc, (fac0, K0, F0))

    def _reading(self, d, F, converged, snapped, stable, message, n_iter, critical_points=(), q_l=None) -> Reading:
        """The Reading of the state; ``q_l`` the local forces there where the compiled kernel returned them."""
        forces = None if F is None else F[self._x].copy()
        tang = None if F is None else (F[self._y].copy() if self.contact == "sticking" else np.zeros(len(d)))
        strain = None
        if converged and q_l is not None:  # the compiled kernel's local forces at the state
            strain = check_at(self.model, *fast_module().max_strain(q_l, *section_factors(self.model)))
        elif converged:
            strain = strain_check(self.model, self.u)
        return Reading(labels=self.labels, displacements_m=d, forces_N=forces, tangential_N=tang,
                       converged=converged, snapped=snapped, stable=stable, message=message, n_iter=n_iter,
                       post_snap=self._snap_disp is not None, snap_disp_m=self._snap_disp,
                       critical_points=tuple(critical_points), strain=strain)
