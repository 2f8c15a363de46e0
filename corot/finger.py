"""Finger-level sensing and pushing on labelled contact nodes.

``sense``: displacements of contact nodes -> contact forces (displacement control).
``push``: contact forces -> deformed shape (force control).

Contact is ``"sliding"`` (only the push ux prescribed, the node free to
slide and rotate, as in the paper), ``"sticking"`` (ux prescribed and uy
held at its start value) or ``"xy"`` (ux and uy both prescribed, as
measured): :class:`corot.contact_control.ContactControl` says what each
means, once. Forces are those the object exerts on the finger, +x into the
finger. Both take a :class:`corot.Finger` (or its model) and the control
records of :mod:`corot.controls`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .assembly import evaluate, matvec_elements
from .contact_control import MODES, ContactControl, check_labels, label_dofs, ux_of, uy_of
from .control import solve_displacement_control, solve_path
from .controls import PaperControls, PathControls, WarmStart
from .model import FrameModel, ModelError
from .path import Loading, PathProblem
from .results import SolveResult
from .spec import Finger
from .validity import strain_check

__all__ = ["SenseResult", "PushResult", "sense", "push", "contact_dofs", "check_labels", "label_dofs", "CONTACTS",
           "model_of"]

#: the contact modes (:data:`corot.contact_control.MODES`)
CONTACTS = MODES

#: the increments of a :func:`sense` by default (a short path; cut back where it needs it)
SENSE_N_INC = 2


def model_of(finger) -> FrameModel:
    """The :class:`FrameModel` of a :class:`corot.Finger` (or the model itself)."""
    if isinstance(finger, Finger):
        return finger.model
    if isinstance(finger, FrameModel):
        return finger
    raise ModelError(f"expected a corot.Finger (or its FrameModel), got {type(finger).__name__}")


def contact_dofs(model: FrameModel, labels) -> np.ndarray:
    """(k, 2) global (ux, uy) DOF indices of contact labels."""
    return label_dofs(model, check_labels(model, labels))


@dataclass(frozen=True)
class SenseResult:
    """Contact forces from prescribed contact-node displacements.

    Attributes
    ----------
    labels : (k,) contact node labels
    prescribed_m : (k,) prescribed ux [m]
    achieved_m : (k,) ux reached [m] (equal to ``prescribed_m`` for the exact method)
    forces_N : (k,) x-force the object exerts on the finger at each node [N], or None when
        not converged (``message`` says where and why; ``solve`` holds the last equilibrium)
    tangential_N : (k,) y-force at each node [N] (zero by construction for sliding contact)
    prescribed_uy_m : (k,) the prescribed uy [m] of the "xy" contact, None otherwise
    tensile_labels : labels whose force pulls the finger (force_N < 0): the object would have to stick
    contact, method : options used
    solve : the underlying SolveResult (path of every increment, reactions, residuals)
    """

    labels: np.ndarray
    prescribed_m: np.ndarray
    achieved_m: np.ndarray
    forces_N: np.ndarray
    tangential_N: np.ndarray | None
    tensile_labels: tuple
    contact: str
    method: str
    solve: SolveResult
    model: FrameModel | None = None

    @property
    def converged(self) -> bool:
        return self.solve.converged

    @property
    def stable(self) -> bool | None:
        """The reported state is stable with the contact displacements held (None when not converged)."""
        return self.solve.stable

    @property
    def critical_points(self) -> tuple:
        """The critical points the path passed (:class:`corot.continuation.CriticalPoint`), docs/snap.md."""
        return self.solve.critical_points

    @property
    def snap(self):
        """The snap (:class:`geometry.critical.Snap`) that brought the finger to its branch, or None."""
        return self.solve.snap

    @property
    def post_snap(self) -> bool:
        """The forces are those of a post-snap branch (``snap_displacement_m`` says where it snapped)."""
        return self.solve.snap is not None

    @property
    def snap_displacement_m(self) -> np.ndarray | None:
        """(k,) the contact displacements at which the finger snapped [m], or None."""
        snap = self.solve.snap
        if snap is None:
            return None
        return ux_of(self.contact, snap.displacement_from)

    @property
    def prescribed_uy_m(self) -> np.ndarray | None:
        """(k,) the prescribed uy of each node [m] ("xy" contact), or None."""
        return uy_of(self.contact, self.solve.prescribed) if self.contact == "xy" else None

    def __repr__(self) -> str:
        f = "None" if self.forces_N is None else np.array2string(self.forces_N, precision=5)
        snap = "" if self.snap_displacement_m is None else \
            f", post-snap (snapped at {np.round(self.snap_displacement_m * 1e3, 4).tolist()} mm)"
        return (f"SenseResult(nodes {self.labels.tolist()}, D = {np.round(self.prescribed_m * 1e3, 4).tolist()} mm, "
                f"F = {f} N, {self.contact}, "
                f"{'converged' if self.converged else 'NOT CONVERGED'} in {self.solve.n_inc} increments{snap})")

    def contact_stiffness(self) -> np.ndarray:
        """Tangent contact stiffness dF/dD (k, k) [N/m] at the final state.

        The Schur complement K_cc - K_cf·K_ff⁻¹·K_fc of the tangent on the
        controlled x-DOFs. If it is not positive definite the state lies
        beyond a force limit point: displacement control holds it, but under
        the same forces the finger would snap (force control finds another
        branch or none). Useful too as the plant gain of a force controller.
        """
        if self.model is None:
            raise ModelError("this result carries no model")
        model = self.model
        c = contact_dofs(model, self.labels)[:, 0]
        K_e = evaluate(model, self.solve.u).K_t
        unit = np.zeros((model.n_dof, len(c)))  # unit vectors of the contact DOFs
        unit[c, np.arange(len(c))] = 1.0
        KE = np.column_stack([matvec_elements(model, K_e, unit[:, j]) for j in range(len(c))])
        X = PathProblem.of(model, self.solve.controlled).system.solve(K_e, KE)
        KX = np.column_stack([matvec_elements(model, K_e, X[:, j]) for j in range(len(c))])
        S = KE[c] - KX[c]
        return 0.5 * (S + S.T)

    @property
    def strain(self):
        """The largest member strain of the final state against the model's validity (:mod:`corot.validity`)."""
        return _strain(self.model, self.solve)

    def beyond_force_limit(self) -> bool:
        """True if the contact stiffness is not positive definite (see ``contact_stiffness``)."""
        return bool(np.linalg.eigvalsh(self.contact_stiffness()).min() <= 0)

    @property
    def message(self) -> str:
        return self.solve.message

    def to_json(self) -> dict:
        snap = self.snap
        return {
            "nodes": self.labels.tolist(),
            "prescribed_m": self.prescribed_m.tolist(),
            "achieved_m": self.achieved_m.tolist(),
            "forces_N": None if self.forces_N is None else self.forces_N.tolist(),
            "tangential_forces_N": None if self.tangential_N is None else self.tangential_N.tolist(),
            "converged": bool(self.converged),
            "stable": self.stable,
            "post_snap": self.post_snap,
            "snap_disp_m": None if snap is None else self.snap_displacement_m.tolist(),
            "snap": None if snap is None else snap.to_json(),
            "critical_points": [cp.to_json() for cp in self.critical_points],
            "message": self.message,
            "increments": int(self.solve.n_inc),
            "iterations": self.solve.n_iter.tolist(),
            "tensile_nodes": list(self.tensile_labels),
            "snaps": list(self.solve.snaps),
            "strain": None if self.model is None else self.strain.to_json(),
            "contact": self.contact,
            "method": self.method,
            **({"prescribed_uy_m": self.prescribed_uy_m.tolist()} if self.contact == "xy" else {}),
        }


def sense(
    finger,
    labels,
    disp,
    contact: str = "sliding",
    method: str = "exact",
    start: SenseResult | None = None,
    controls: PathControls | PaperControls | None = None,
    **legacy,
) -> SenseResult:
    """Contact forces at contact nodes ``labels`` of ``finger`` pushed by ``disp`` [m] in +x.

    Parameters
    ----------
    finger : :class:`corot.Finger` (or its FrameModel)
    labels : (k,) contact labels 1..n
    disp : (k,) the push u_x of each node [m]; (k, 2) [[u_x, u_y], ...] for ``contact="xy"``
    contact : "sliding", "sticking" or "xy" (:class:`corot.ContactControl`)
    method : "exact" (Dirichlet data, round-off) or "paper" (Eqs. 29–42 literally)
    start : a previous SenseResult on the same nodes and contact to continue from (a warm start, as in a
        control loop); the increments then run from its equilibrium to the new displacements
    controls : :class:`corot.PathControls` (default ``n_inc=2``), or :class:`corot.PaperControls` for
        ``method="paper"``
    legacy : the old keyword form (``n_inc=``, ``tol=``, ``backend=`` ...), kept for one release with a
        DeprecationWarning
    """
    model = model_of(finger)
    control = ContactControl(model, labels, contact)
    if legacy:
        warnings.warn("sense(..., n_inc=..., tol=..., backend=...) is deprecated and goes in the next release: "
                      "pass controls=corot.PathControls(...) (PaperControls for method='paper')",
                      DeprecationWarning, stacklevel=2)
        legacy.setdefault("n_inc", SENSE_N_INC)
        controls = PaperControls.of(**legacy) if method == "paper" else PathControls.of(controls, **legacy)
    u0 = factor = None
    if start is not None:
        if not np.array_equal(start.labels, control.labels) or start.contact != contact:
            raise ModelError("a warm start must come from a result on the same nodes and contact")
        u0, factor = start.solve.u, start.solve.factor
    loading = control.loading(disp, u0)
    if method == "paper":
        res = solve_displacement_control(model, loading.c, loading.v, controls or PaperControls(n_inc=SENSE_N_INC),
                                         method="paper", start=None if u0 is None else WarmStart(u0))
    elif method == "exact":
        res = solve_path(model, loading, controls or PathControls(n_inc=SENSE_N_INC),
                         None if u0 is None else WarmStart(u0, factor))
    else:
        raise ModelError(f"method must be 'exact' or 'paper', got {method!r}")
    forces, tang = control.forces(res.F_ext)
    if not res.converged:  # no value: where and why are in the message, the last equilibrium in ``solve``
        forces = tang = None
    return SenseResult(
        labels=control.labels,
        prescribed_m=control.unpack(loading.v),
        achieved_m=res.u[control.dofs[:, 0]],
        forces_N=forces,
        tangential_N=tang,
        tensile_labels=() if forces is None else tuple(int(k) for k, f in zip(control.labels, forces) if f < 0),
        contact=contact,
        method=method,
        solve=res,
        model=model,
    )


@dataclass(frozen=True)
class PushResult:
    """Deformed shape from contact forces.

    labels : (k,) contact labels; forces_N : (k,) applied x-forces [N];
    displacements_m : (k, 2) (ux, uy) of each loaded node [m];
    tip_displacement_m : (2,) (ux, uy) of the tip [m]; solve : SolveResult;
    model : the FrameModel solved.
    """

    labels: np.ndarray
    forces_N: np.ndarray
    displacements_m: np.ndarray
    tip_displacement_m: np.ndarray
    solve: SolveResult
    model: FrameModel | None = None

    @property
    def strain(self):
        """The largest member strain of the final state against the model's validity (:mod:`corot.validity`)."""
        return _strain(self.model, self.solve)

    @property
    def converged(self) -> bool:
        return self.solve.converged

    def __repr__(self) -> str:
        return (f"PushResult(nodes {self.labels.tolist()}, F = {np.array2string(self.forces_N, precision=5)} N, "
                f"ux = {np.round(self.displacements_m[:, 0] * 1e3, 4).tolist()} mm, "
                f"{'converged' if self.converged else 'NOT CONVERGED'})")

    @property
    def message(self) -> str:
        return self.solve.message

    def to_json(self) -> dict:
        return {
            "nodes": self.labels.tolist(),
            "forces_N": self.forces_N.tolist(),
            "displacements_m": self.displacements_m.tolist(),
            "tip_displacement_m": None if self.tip_displacement_m is None else self.tip_displacement_m.tolist(),
            "converged": bool(self.converged),
            "message": self.message,
            "increments": int(self.solve.n_inc),
            "iterations": self.solve.n_iter.tolist(),
            "strain": None if self.model is None else self.strain.to_json(),
        }


def _strain(model: FrameModel | None, res: SolveResult):
    if model is None:
        raise ModelError("this result carries no model")
    return res.strain if res.strain is not None else strain_check(model, res.u)


def push(finger, labels, forces, tangential=None, controls: PathControls | None = None,
         start: WarmStart | None = None, **legacy) -> PushResult:
    """Deformed finger under x-forces ``forces`` [N] at contact points ``labels`` (force control).

    ``tangential``: y-forces [N] at the same points (for instance the
    ``tangential_N`` of a sticking-contact :func:`sense`), zero by default.
    ``controls``: :class:`corot.PathControls` (default ``n_inc=10``); ``legacy``: the old keyword form
    (``n_inc=``, ``tol=`` ...), kept for one release with a DeprecationWarning.
    """
    model = model_of(finger)
    labels = check_labels(model, labels)
    forces = np.atleast_1d(np.asarray(forces, dtype=float))
    if forces.shape != labels.shape:
        raise ModelError(f"{len(labels)} node labels but {forces.size} forces (N)")
    if not np.all(np.isfinite(forces)):
        raise ModelError("contact forces must be finite numbers (N)")
    tang = np.zeros(len(labels)) if tangential is None else np.atleast_1d(np.asarray(tangential, dtype=float))
    if tang.shape != labels.shape or not np.all(np.isfinite(tang)):
        raise ModelError(f"tangential forces must be {len(labels)} finite numbers (N), one per node label")
    if legacy:
        warnings.warn("push(..., n_inc=..., tol=..., backend=...) is deprecated and goes in the next release: "
                      "pass controls=corot.PathControls(...)", DeprecationWarning, stacklevel=2)
        controls = PathControls.of(controls, **legacy)
    dofs = label_dofs(model, labels)
    F = np.zeros(model.n_dof)
    F[dofs[:, 0]] = forces
    F[dofs[:, 1]] = tang
    res = solve_path(model, Loading.of(model, loads=F), controls, start)
    tip = model.tip_node  # the frame's numbering (geometry.BeamFrame.tip); None for a generic frame
    return PushResult(
        labels=labels,
        forces_N=forces,
        displacements_m=res.u[dofs],
        tip_displacement_m=None if tip is None else res.u[3 * tip : 3 * tip + 2],
        solve=res,
        model=model,
    )
