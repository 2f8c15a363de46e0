"""Result objects of the co-rotational solvers (in the style of scipy's OptimizeResult)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SolveResult"]


@dataclass(frozen=True)
class SolveResult:
    """Outcome of a load or displacement path.

    Attributes
    ----------
    converged : every increment reached equilibrium
    message : what happened; on failure, where (increment, load level) and why
    u : (n_dof,) displacements at the last equilibrium [m, rad]
    F_ext : (n_dof,) external forces at the last equilibrium: applied loads,
        forces at controlled DOFs and support reactions, i.e. F_int at
        equilibrium [N, N·m]
    lam : load level (0..1) of the last equilibrium along the requested path
    n_inc : number of converged increments (after any cut-back)
    n_iter : (n_inc,) Newton corrector iterations of each increment
    residual_norms : per increment, the residual norm after each iteration [N]
    path_lam : (n_inc + 1,) load level of every equilibrium, starting at 0
    path_u : (n_inc + 1, n_dof) displacements of every equilibrium
    path_F : (n_inc + 1, n_dof) external forces of every equilibrium
    controlled : (m,) controlled DOF indices (displacement control), else empty
    prescribed : (m,) prescribed values at ``controlled`` [m or rad]
    method : "force", "exact" or "paper"
    snaps : where the connected path ended at a singular point (a member
        buckled) and the structure snapped to a stable equilibrium; empty
        when the path was followed continuously
    n_indefinite : factorisations of the free tangent K_ff that were not
        positive definite (Cholesky failed, LU used): zero along a path
        that stayed stable under its control
    factor : the last Cholesky factor of the compiled path
        (:class:`corot.path.WarmFactor`) for a warm start, or None
    strain : :class:`corot.validity.StrainCheck` of the last equilibrium (the
        largest member strain against the model's validity), where the caller
        computed it (:func:`corot.solve_frame` does), else None
    critical_points : the critical points the displacement-controlled path
        passed (:class:`corot.continuation.CriticalPoint`: kind, load level,
        controlled displacement, members holding the mode), docs/snap.md
    snap : the snap (:class:`geometry.critical.Snap`: from which controlled
        displacement, reactions before and after, the force drop), or None
        when the path reached its end without one
    stable : the reported state is stable under its control (K_ff positive
        definite); None where not checked (force control)
    q_l : (n_elem, 3) local forces [N, N·m] at the final state where the compiled kernel
        returned them (a strain check without another evaluation, :class:`corot.Sensor`), else None
    """

    converged: bool
    message: str
    u: np.ndarray
    F_ext: np.ndarray
    lam: float
    n_inc: int
    n_iter: np.ndarray
    residual_norms: tuple
    path_lam: np.ndarray
    path_u: np.ndarray
    path_F: np.ndarray
    controlled: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    prescribed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    method: str = "force"
    snaps: tuple = ()
    n_indefinite: int = 0
    factor: object = field(default=None, repr=False, compare=False)
    strain: object = field(default=None, repr=False, compare=False)
    critical_points: tuple = ()
    snap: object = None
    stable: bool | None = None
    q_l: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __repr__(self) -> str:
        return (f"SolveResult({'converged' if self.converged else 'NOT CONVERGED'}: {self.message[:120]}; "
                f"{self.method}, {self.n_inc} increments, {int(self.n_iter.sum())} corrector iterations, "
                f"lam = {self.lam:.6g}, {len(self.u)} DOFs{', post-snap' if self.snap is not None else ''})")

    @property
    def post_snap(self) -> bool:
        """The state lies on a branch the path reached through a snap (``snap`` says where)."""
        return self.snap is not None

    @property
    def achieved(self) -> np.ndarray:
        """Displacements reached at the controlled DOFs [m or rad]."""
        return self.u[self.controlled]
