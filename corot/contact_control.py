"""What "prescribe a contact displacement" means, stated once: :class:`ContactControl`.

A contact control is a finger's contact labels and a contact mode. It owns
the controlled DOFs of the mode, builds the :class:`corot.path.Loading` of
measured displacements (the only place they are interleaved, and, through
the Loading, the only place they are checked), and unpacks a path's result
into the normal and tangential contact forces. :func:`corot.sense`,
:class:`corot.Sensor` and the CLI take it; a new contact mode is one entry
of :data:`MODES` and its branch in :meth:`ContactControl.controlled` and
:meth:`ContactControl.values`.

Modes (:data:`MODES`):

* ``"sliding"``: only the push u_x of each node is prescribed; the node is
  free to slide and rotate (the paper's);
* ``"sticking"``: u_x prescribed and u_y held at its start value;
* ``"xy"``: u_x and u_y both prescribed, as measured (for instance by a
  camera); ``disp`` is then (k, 2) [[u_x, u_y], ...].

Units: displacements [m] (+x into the finger), forces [N] the object exerts
on the finger (+x into the finger).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import FrameModel, ModelError
from .path import Loading

__all__ = ["ContactControl", "MODES", "check_labels", "label_dofs", "ux_of", "uy_of"]

#: the contact modes: which DOFs of a contact node a measured displacement prescribes
MODES = ("sliding", "sticking", "xy")


def ux_of(mode: str, values) -> np.ndarray:
    """(k,) the u_x of each node from the controlled values ``values`` (m,) [m] of contact ``mode``: the one
    un-interleave (the values are u_x alone for "sliding", (u_x, u_y) pairs otherwise)."""
    values = np.asarray(values, dtype=float)
    return values if mode == "sliding" else values[0::2]


def uy_of(mode: str, values) -> np.ndarray | None:
    """(k,) the u_y of each node from the controlled values ``values`` (m,) [m] of contact ``mode``, or None
    where the mode does not prescribe it ("sliding")."""
    return None if mode == "sliding" else np.asarray(values, dtype=float)[1::2]


def check_labels(model: FrameModel, labels) -> np.ndarray:
    """The contact labels ``labels`` (k,) as int64, checked: integers 1..n, none repeated."""
    labels = np.atleast_1d(np.asarray(labels))
    if labels.dtype.kind not in "iuf":  # True is not label 1, nor "5" label 5
        raise ModelError(f"node labels must be integers, got {labels.tolist()!r:.60}")
    n = len(model.contact_nodes)
    if n == 0:
        raise ModelError("this model has no labelled contact nodes (a generic frame): use corot.control directly")
    if labels.size == 0:
        raise ModelError("give at least one contact node label")
    for k in labels:
        if not float(k).is_integer() or not 1 <= int(k) <= n:
            raise ModelError(f"node label {k} does not exist: contact nodes are labelled 1..{n}")
    if len(set(labels.tolist())) != len(labels):
        raise ModelError(f"a contact node label is repeated: {labels.tolist()}")
    return labels.astype(np.int64)


def label_dofs(model: FrameModel, labels: np.ndarray) -> np.ndarray:
    """(k, 2) global (ux, uy) DOF indices of checked contact labels (:func:`check_labels`)."""
    return 3 * model.contact_nodes[labels - 1][:, None] + np.arange(2)


@dataclass(frozen=True, eq=False)
class ContactControl:
    """Measured displacements of the contact points ``labels`` of ``model`` prescribed by ``mode``.

    Attributes
    ----------
    model : FrameModel with labelled contact points
    labels : (k,) contact labels 1..n, in the order of the displacements
    mode : "sliding", "sticking" or "xy" (module docstring)
    dofs : (k, 2) the (ux, uy) DOF indices of the labels (set from the model)
    """

    model: FrameModel
    labels: np.ndarray
    mode: str = "sliding"

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ModelError(f"contact must be one of {MODES}, got {self.mode!r}")
        labels = check_labels(self.model, self.labels)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "dofs", label_dofs(self.model, labels))

    @property
    def controlled(self) -> np.ndarray:
        """(m,) the prescribed DOFs: the ux of each node ("sliding"), or its ux and uy interleaved."""
        return self.dofs[:, 0] if self.mode == "sliding" else self.dofs.ravel()

    @property
    def tangential(self) -> bool:
        """True if the mode holds u_y, so that the nodes carry a tangential force."""
        return self.mode != "sliding"

    def disp_shape(self) -> tuple:
        """The shape of the measured displacements: (k,) of u_x, or (k, 2) of [u_x, u_y] for "xy"."""
        k = len(self.labels)
        return (k, 2) if self.mode == "xy" else (k,)

    def values(self, disp, u0: np.ndarray | None = None) -> np.ndarray:
        """(m,) the prescribed values of the measured ``disp`` [m] from the start state ``u0`` (n_dof,)
        [m, rad] (None: unloaded): the one interleave of u_x with u_y. ModelError for a wrong shape."""
        d = np.asarray(disp, dtype=float)
        shape = self.disp_shape()
        if d.shape != shape and not (self.mode != "xy" and d.size == shape[0]):
            what = "[ux, uy] pairs" if self.mode == "xy" else "displacements"
            raise ModelError(f"{len(self.labels)} node labels but {d.size if self.mode != 'xy' else d.shape} "
                             f"{what} (m)")
        d = d.reshape(shape)
        if self.mode == "sliding":
            return d
        if self.mode == "sticking":
            uy0 = np.zeros(len(self.labels)) if u0 is None else u0[self.dofs[:, 1]]
            return np.column_stack([d, uy0]).ravel()
        return d.ravel()

    def loading(self, disp, u0: np.ndarray | None = None) -> Loading:
        """The :class:`corot.path.Loading` of the measured ``disp`` [m] from ``u0`` (module docstring); the
        Loading refuses non-finite values (the one check of a contact displacement)."""
        zero = np.zeros(self.model.n_dof)
        return Loading(self.controlled, self.values(disp, u0), zero, zero)

    def unpack(self, values: np.ndarray) -> np.ndarray:
        """(k,) the u_x of each node from the controlled values ``values`` (m,) [m] (the one un-interleave)."""
        return ux_of(self.mode, values)

    def forces(self, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(normal (k,), tangential (k,)) [N] of the external forces ``F`` (n_dof,) at the contact points: the
        x-forces, and the y-forces where the mode holds u_y (zeros for "sliding")."""
        normal = F[self.dofs[:, 0]].copy()
        tang = F[self.dofs[:, 1]].copy() if self.tangential else np.zeros(len(self.labels))
        return normal, tang

    def __repr__(self) -> str:
        return f"ContactControl(nodes {self.labels.tolist()}, {self.mode})"
