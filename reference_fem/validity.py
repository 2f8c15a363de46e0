"""Whether a reference state lies within what its material law represents: the largest principal strain.

The reference's compressible neo-Hookean law is a model of a rubbery solid
at moderate strains: fitted by its two small-strain constants (E, ν), it
says nothing certain about a material stretched several times its length
or squashed to a fraction of it. A converged state strained that far is a
solution of the equations, not of the finger, so it is flagged.

The measure is the largest principal logarithmic strain |ln λ| over every
quadrature point: λ² the eigenvalues of the right Cauchy–Green tensor
C = FᵀF (in 2D the two in-plane stretches and, in plane stress, the
out-of-plane stretch λ₃ as well; in 3D the three). It is a point value:
at the corners of the clamp it grows slowly as the mesh is refined (node 1
pushed 10 mm: 0.750 on the quick mesh, 0.767 on the default one, both at
the front beam's root).

``STRAIN_LIMIT`` = ln 2.5 = 0.916: stretched beyond 2.5 times or squashed
below 0.4 of a length. It matches the beam model's limit
(:mod:`corot.validity`: a linear surface strain of 1.5, a wall's surface
stretched 2.5 times), and it lies above every cell of the paper's tables,
whose largest is node 1 pushed 10 mm.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["STRAIN_LIMIT", "max_log_strain", "strain_message"]

#: [-] principal logarithmic strain beyond which a reference state is outside its law's validity
STRAIN_LIMIT = math.log(2.5)


def max_log_strain(F: np.ndarray, lam3: np.ndarray | None = None) -> tuple[float, int]:
    """(largest |ln λ| [-], element index) over deformation gradients ``F`` (n_elem, n_qp, d, d).

    ``lam3`` (n_elem, n_qp): the out-of-plane stretch of a plane-stress state
    (None or ones for plane strain and 3D). A non-finite or non-positive
    stretch gives an infinite strain at the first element holding one.
    """
    C = np.einsum("...ki,...kj->...ij", F, F)
    lam2 = np.linalg.eigvalsh(C)  # (n_elem, n_qp, d) squared principal stretches
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.abs(0.5 * np.log(lam2)).max(axis=-1)
        if lam3 is not None:
            e = np.maximum(e, np.abs(np.log(np.asarray(lam3, dtype=float))))
    e = np.where(np.isfinite(e), e, np.inf).max(axis=-1)  # (n_elem,) largest per element
    k = int(np.argmax(e))
    return float(e[k]), k


def strain_message(strain: float, where_mm, limit: float = STRAIN_LIMIT) -> str:
    """One line on a state's largest strain ``strain`` [-] at ``where_mm`` (x, y) [mm] against ``limit``."""
    at = f"at ({where_mm[0]:.1f}, {where_mm[1]:.1f}) mm"
    if np.isfinite(strain) and strain <= limit:
        return f"largest principal strain |ln λ| = {strain:.3f} {at}, within the material law's {limit:.3f}"
    return (f"largest principal strain |ln λ| = {strain:.3g} {at} lies beyond the material law's validity "
            f"(|ln λ| <= {limit:.3f}: stretched at most 2.5 times or squashed to 0.4): the load is more than "
            f"the finger can carry as modelled")
