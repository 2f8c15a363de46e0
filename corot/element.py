"""The 2D co-rotational beam element, evaluated for all elements at once.

Paper Algorithm 1 (current pose, local forces, internal forces) and
Algorithm 2 (tangent stiffness), after Crisfield (1991) Ch. 7 and Yaw (2009).
Two options beyond the paper, both exact in the co-rotated frame:

* rigid end zones of lengths ``arm[:, 0]``, ``arm[:, 1]``: the flexible part
  of length l = L0 - a_i - a_j has end rotations θ' = T·θ_l with
  T = [[1 + a_i/l, a_j/l], [a_i/l, 1 + a_j/l]], so the bending stiffness is
  Tᵀ·D_b·T and the axial stiffness EA/l acts on the elongation L - L0;
* shear flexibility (Timoshenko): φ = 12EI/(κGA·l²),
  D_b = EI/(l(1+φ))·[[4+φ, 2-φ], [2-φ, 4+φ]];
* a neo-Hookean axial law (``axial_nu``): the axial force is the
  uniaxial-stress response of the compressible neo-Hookean solid of the
  continuum reference (:func:`neo_hookean_uniaxial`) at the stretch
  λ = 1 + (L - L0)/l of the flexible part, instead of Hooke's N = EA·(L - L0)/l.
  Bending stays linear. The two agree to first order; at 25 % stretch
  (ν = 0.4) the neo-Hookean force is 17 % lower.

* rigid offsets ``offset`` (n_elem, 2, 2): element end k is joined to its
  node by a rigid arm e_k (global axes at the start) that turns with the
  node, so the beam's end sits at x_node + R(θ)·e_k. This is the exact
  kinematic constraint of a rigid link (no stiff element): the node's
  forces are Tᵀ·f of the beam end's forces f with T = ∂(end)/∂(node), i.e.
  the moment gains r × f, r = R(θ)·e; the tangent is Tᵀ·K·T plus −r·f on the
  node's rotation (the derivative of T itself).

The paper's effective length (Eq. 6) substitutes L0 - Σcut for L0 and
L - Σcut for L everywhere (``cut`` per element end). That substitution is
kept literally, so its tangent is the paper's Algorithm 2 and is not the
exact derivative of its internal force when ``cut`` is non-zero.

Glossary: L0, L initial and current chord length [m]; β0 initial angle
[rad]; c, s cosine and sine of the current chord; θ_l local end rotations
[rad]; q_l = [N, M1, M2] local forces [N, N·m, N·m]; F_int internal force
[N, N·m]; K_t tangent stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ElementConstants",
    "element_constants",
    "ElementState",
    "element_state",
    "bending_matrix",
    "neo_hookean_uniaxial",
]


@dataclass(frozen=True)
class ElementConstants:
    """Per-element constants, arrays of shape (n_elem, ...)."""

    dX: np.ndarray  # (n_elem, 2) X2 - X1 [m]
    L0: np.ndarray  # (n_elem,) [m]
    beta0: np.ndarray  # (n_elem,) [rad]
    cut: np.ndarray  # (n_elem,) total literal shortening (paper Eq. 6) [m]
    EA_l: np.ndarray  # (n_elem,) axial stiffness EA/l [N/m]
    Kb: np.ndarray  # (n_elem, 2, 2) bending stiffness on the local rotations [N·m]
    l: np.ndarray | None = None  # (n_elem,) flexible length [m]
    lame: tuple | None = None  # (λ/E, μ/E) of the neo-Hookean axial law, None for Hooke's law
    offset: np.ndarray | None = None  # (n_off, 2, 2) rigid offsets e_k of the elements ``offset_elems`` [m]
    offset_elems: np.ndarray | None = None  # (n_off,) elements with a rigid offset at an end


def neo_hookean_uniaxial(stretch, nu: float):
    """Nominal uniaxial stress of the compressible neo-Hookean solid, divided by E.

    W = μ/2 (I₁ − 3) − μ ln J + λ/2 (ln J)² (the continuum reference's law)
    under uniaxial stress: both lateral stretches t are free, so
    μ (t² − 1) + λ ln(λ₁ t²) = 0, solved for ln t by Newton's method
    (monotone and convex in ln t). The Kirchhoff stress is then
    τ₁ = μ (λ₁² − t²) and the nominal stress P₁ = τ₁/λ₁.

    Parameters
    ----------
    stretch : array of axial stretches λ₁ > 0 [-]
    nu : Poisson's ratio [-], 0 <= nu < 0.5

    Returns
    -------
    P/E, (dP/dλ₁)/E, t : arrays of the shape of ``stretch``; the slope is
    1 at λ₁ = 1 (Hooke's law to first order).
    """
    lam, mu = _lame_over_E(nu)
    return _nh_uniaxial(np.asarray(stretch, float), lam, mu)


def _lame_over_E(nu: float) -> tuple[float, float]:
    return nu / ((1 + nu) * (1 - 2 * nu)), 1.0 / (2 * (1 + nu))


def _nh_uniaxial(l1, lam, mu):
    # a non-positive stretch (an inverted element) gives NaN: Newton reports it as divergence
    ln1 = np.log(np.where(l1 > 0, l1, np.nan))
    a1 = -lam / (2 * (lam + mu))
    y = ln1 * (a1 - mu * a1 * a1 / (lam + mu) * ln1)  # ln t to second order in ln λ₁ (t = λ₁^-ν to first)
    for _ in range(30):
        t2 = np.exp(2 * y)
        g = mu * (t2 - 1) + lam * (ln1 + 2 * y)
        dy = g / (2 * mu * t2 + 2 * lam)
        y = y - dy
        # Newton's error after a step is below dy²·μ/(μ + λ) <= dy²: |dy| < 1e-8 leaves 1e-16
        if not np.any(np.abs(dy) >= 1e-8):
            break
    t = np.exp(y)
    t2 = t * t
    P = mu * (l1 * l1 - t2) / l1
    dy_dl = -lam / (l1 * (2 * mu * t2 + 2 * lam))
    dP = mu * (1 + t2 / (l1 * l1)) - 2 * mu * t2 * dy_dl / l1
    return P, dP, t


def bending_matrix(EI, l, arm_i, arm_j, kGA=None, root=None) -> np.ndarray:
    """Bending stiffness Tᵀ·D_b·T of shape (n, 2, 2) [N·m].

    Parameters
    ----------
    EI : (n,) flexural rigidity [N·m²]
    l : (n,) flexible length [m]
    arm_i, arm_j : (n,) rigid end-zone lengths [m]
    kGA : (n,) shear rigidity κ·G·A [N], or None for Euler–Bernoulli
    root : (n, 2) rotational compliance [1/(N·m)] of a spring between each end's rigid zone and the
        flexible part (0: none), or None. Springs in series with the flexible part's end rotations:
        D_b becomes (D_b⁻¹ + diag(root))⁻¹, the exact static condensation of the springs' rotations.
    """
    EI, l = np.asarray(EI, float), np.asarray(l, float)
    phi = np.zeros_like(l) if kGA is None else 12.0 * EI / (np.asarray(kGA, float) * l**2)
    k = EI / (l * (1.0 + phi))
    Db = np.empty(l.shape + (2, 2))
    Db[:, 0, 0] = Db[:, 1, 1] = k * (4.0 + phi)
    Db[:, 0, 1] = Db[:, 1, 0] = k * (2.0 - phi)
    if root is not None and np.any(root):
        Db = _with_root_springs(Db, np.asarray(root, float))
    T = np.empty_like(Db)
    T[:, 0, 0] = 1.0 + arm_i / l
    T[:, 0, 1] = arm_j / l
    T[:, 1, 0] = arm_i / l
    T[:, 1, 1] = 1.0 + arm_j / l
    return np.einsum("eki,ekl,elj->eij", T, Db, T)


def _with_root_springs(Db: np.ndarray, root: np.ndarray) -> np.ndarray:
    """(Db⁻¹ + diag(root))⁻¹ for (n, 2, 2) symmetric positive definite Db: with C = Db⁻¹ + diag(root),
    C⁻¹ = Db (I + diag(root) Db)⁻¹, evaluated in closed form for 2 × 2 (no inverse of Db, so a stiff Db
    stays accurate)."""
    M = np.einsum("eij,ejk->eik", root[:, :, None] * np.eye(2), Db) + np.eye(2)  # I + diag(root)·Db
    det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    Minv = np.empty_like(M)
    Minv[:, 0, 0], Minv[:, 1, 1] = M[:, 1, 1] / det, M[:, 0, 0] / det
    Minv[:, 0, 1], Minv[:, 1, 0] = -M[:, 0, 1] / det, -M[:, 1, 0] / det
    out = np.einsum("eij,ejk->eik", Db, Minv)
    return 0.5 * (out + out.transpose(0, 2, 1))  # symmetric to round-off; made exactly so


def element_constants(X, conn, EA, EI, kGA=None, arm=None, cut=None, axial_nu=None, offset=None,
                      root=None) -> ElementConstants:
    """Precompute the per-element constants.

    Parameters
    ----------
    X : (n_node, 2) nodal coordinates [m]
    conn : (n_elem, 2) node indices
    EA, EI : (n_elem,) axial [N] and flexural [N·m²] rigidities
    kGA : (n_elem,) shear rigidity [N], or None (Euler–Bernoulli)
    arm : (n_elem, 2) rigid end-zone lengths [m], or None
    cut : (n_elem, 2) literal shortening at each end (paper Eq. 6) [m], or None
    axial_nu : Poisson's ratio of the neo-Hookean axial law, or None (Hooke's law)
    offset : (n_elem, 2, 2) rigid offset from each end's node to the beam's end [m], or None
    root : (n_elem, 2) rotational compliance of a root spring at each end [1/(N·m)], or None
        (:func:`bending_matrix`)
    """
    n = len(conn)
    dX = X[conn[:, 1]] - X[conn[:, 0]]
    off_e = None
    if offset is not None:
        offset = np.asarray(offset, float)
        dX = dX + offset[:, 1] - offset[:, 0]  # chord between the beam's ends, not the nodes
        off_e = np.flatnonzero(np.any(offset != 0, axis=(1, 2)))
        offset = offset[off_e] if len(off_e) else None
        off_e = off_e if len(off_e) else None
    L0 = np.hypot(dX[:, 0], dX[:, 1])
    beta0 = np.arctan2(dX[:, 1], dX[:, 0])
    arm = np.zeros((n, 2)) if arm is None else np.asarray(arm, float)
    cut = np.zeros((n, 2)) if cut is None else np.asarray(cut, float)
    cut_total = cut.sum(axis=1)
    l = L0 - cut_total - arm.sum(axis=1)
    return ElementConstants(
        dX=dX,
        L0=L0,
        beta0=beta0,
        cut=cut_total,
        EA_l=np.asarray(EA, float) / l,
        Kb=bending_matrix(EI, l, arm[:, 0], arm[:, 1], kGA, root),
        l=l,
        lame=None if axial_nu is None else _lame_over_E(float(axial_nu)),
        offset=offset,
        offset_elems=off_e,
    )


@dataclass(frozen=True)
class ElementState:
    """Current state of all elements (paper Algorithm 1, and K_t of Algorithm 2)."""

    L: np.ndarray  # (n_elem,) current chord length [m]
    c: np.ndarray
    s: np.ndarray
    theta_l: np.ndarray  # (n_elem, 2) local rotations [rad]
    q_l: np.ndarray  # (n_elem, 3) [N, M1, M2]
    F_int: np.ndarray  # (n_elem, 6) element internal forces, global axes
    K_t: np.ndarray | None  # (n_elem, 6, 6) element tangent stiffness, global axes


# Pattern of the closed-form element tangent: entry (i, j) = sign · vals[index],
# vals = [qxx, qyy, qxy, s·h1, c·h1, s·h2, c·h2, k11, k22, k12].
_K_PATTERN = [
    # 0        1        2        3        4        5
    [(0, 1), (2, 1), (3, -1), (0, -1), (2, -1), (5, -1)],  # 0
    [(2, 1), (1, 1), (4, 1), (2, -1), (1, -1), (6, 1)],  # 1
    [(3, -1), (4, 1), (7, 1), (3, 1), (4, -1), (9, 1)],  # 2
    [(0, -1), (2, -1), (3, 1), (0, 1), (2, 1), (5, 1)],  # 3
    [(2, -1), (1, -1), (4, -1), (2, 1), (1, 1), (6, -1)],  # 4
    [(5, -1), (6, 1), (9, 1), (5, 1), (6, -1), (8, 1)],  # 5
]
#: (36,) the closed-form tangent pattern, flattened: K[i, j] = K_SIGN[6i + j] · vals[K_INDEX[6i + j]]
#: (the compiled kernel, :mod:`corot.fast`, assembles the same pattern)
K_INDEX = np.array([[e[0] for e in row] for row in _K_PATTERN]).ravel()
K_SIGN = np.array([[e[1] for e in row] for row in _K_PATTERN], dtype=float).ravel()



def element_state(ec: ElementConstants, p: np.ndarray, tangent: bool = True) -> ElementState:
    """Evaluate every element at element displacements ``p`` (n_elem, 6) of its nodes.

    With rigid offsets (module docstring) the beam is evaluated at its ends'
    displacements and its forces and tangent are carried to the nodes; the
    other fields (L, c, s, θ_l, q_l) are those of the beam.
    """
    if ec.offset is None:
        return _beam_state(ec, p, tangent)
    e, off = ec.offset_elems, ec.offset
    th = p[e][:, 2::3]  # (n_off, 2) node rotations
    cs, sn = np.cos(th), np.sin(th)
    r = np.empty_like(off)  # r = R(θ)·e, the offsets turned with their nodes
    r[..., 0] = cs * off[..., 0] - sn * off[..., 1]
    r[..., 1] = sn * off[..., 0] + cs * off[..., 1]
    pb = p.copy()
    pb[e[:, None], [0, 3]] += r[..., 0] - off[..., 0]
    pb[e[:, None], [1, 4]] += r[..., 1] - off[..., 1]
    st = _beam_state(ec, pb, tangent)
    F, K = st.F_int, st.K_t
    f = F[e]
    # node moment: M + r × f at each end
    F[e[:, None], [2, 5]] += r[..., 0] * f[:, [1, 4]] - r[..., 1] * f[:, [0, 3]]
    if K is not None:
        T = np.broadcast_to(np.eye(6), (len(e), 6, 6)).copy()
        T[:, 0, 2], T[:, 1, 2], T[:, 3, 5], T[:, 4, 5] = -r[:, 0, 1], r[:, 0, 0], -r[:, 1, 1], r[:, 1, 0]
        Kn = np.einsum("eki,ekl,elj->eij", T, K[e], T)
        Kn[:, 2, 2] -= r[:, 0, 0] * f[:, 0] + r[:, 0, 1] * f[:, 1]
        Kn[:, 5, 5] -= r[:, 1, 0] * f[:, 3] + r[:, 1, 1] * f[:, 4]
        K[e] = Kn
    return st


def _beam_state(ec: ElementConstants, p: np.ndarray, tangent: bool = True) -> ElementState:
    """:func:`element_state` of the beams themselves: ``p`` are the beam ends' displacements.

    p = [u1, w1, θ1, u2, w2, θ2] per element (docs/formulas.md). With
    r = [-c, -s, 0, c, s, 0], z = [s, -c, 0, -s, c, 0] and B's rows
    r, e3 - z/L, e6 - z/L, the tangent Bᵀ·D·B + (N/L)·z zᵀ
    + ((M1 + M2)/L²)·(r zᵀ + z rᵀ) is written out in closed form: its
    translational part is [[Q, -Q], [-Q, Q]] with a 2×2 block Q per element
    (on the dense finger, 76 elements, this took one evaluation from 240 µs
    with batched matmul/einsum to about 110 µs on the 2-core test machine).
    """
    dx = ec.dX[:, 0] + p[:, 3] - p[:, 0]
    dy = ec.dX[:, 1] + p[:, 4] - p[:, 1]
    L = np.hypot(dx, dy)
    c, s = dx / L, dy / L
    beta = p[:, 2::3] + ec.beta0[:, None]  # columns 2 and 5 (a view, not a copy)
    sb, cb = np.sin(beta), np.cos(beta)
    # robust local rotation: angle of the rotated node triad relative to the chord
    c2, s2 = c[:, None], s[:, None]
    theta = np.arctan2(c2 * sb - s2 * cb, c2 * cb + s2 * sb)
    u_l = (L * L - ec.L0 * ec.L0) / (L + ec.L0)  # = L - L0, better conditioned
    if ec.lame is None:
        N, a = ec.EA_l * u_l, ec.EA_l
    else:  # neo-Hookean axial law: N = EA·P(λ)/E, dN/du_l = EA/l·P'(λ)/E
        P, dP, _ = _nh_uniaxial(1.0 + u_l / ec.l, *ec.lame)
        N, a = ec.EA_l * ec.l * P, ec.EA_l * dP
    Kb = ec.Kb
    M1 = Kb[:, 0, 0] * theta[:, 0] + Kb[:, 0, 1] * theta[:, 1]
    M2 = Kb[:, 1, 0] * theta[:, 0] + Kb[:, 1, 1] * theta[:, 1]
    n_e = len(L)
    q = np.empty((n_e, 3))
    q[:, 0], q[:, 1], q[:, 2] = N, M1, M2
    Lm = L - ec.cut  # paper Eq. 6: L <- L - 2R_m (zero cut: the true L)
    # F_int = Bᵀq = N·r - (M1 + M2)/L·z + M1·e3 + M2·e6
    t = (M1 + M2) / Lm
    fx = -N * c - t * s
    fy = -N * s + t * c
    F = np.empty((n_e, 6))
    F[:, 0], F[:, 1], F[:, 2], F[:, 3], F[:, 4], F[:, 5] = fx, fy, M1, -fx, -fy, M2
    K = None
    if tangent:
        k11, k12, k22 = Kb[:, 0, 0], Kb[:, 0, 1], Kb[:, 1, 1]
        b = (k11 + 2 * k12 + k22) / Lm**2 + N / Lm
        g = t / Lm
        # Q = a ρρᵀ + b ζζᵀ + g (ρζᵀ + ζρᵀ), ρ = (-c, -s), ζ = (s, -c)
        cc, ss, cs = c * c, s * s, c * s
        qxx = a * cc + b * ss - 2 * g * cs
        qyy = a * ss + b * cc + 2 * g * cs
        qxy = a * cs - b * cs + g * (cc - ss)
        # rotation coupling: -(z pᵀ + p zᵀ)/L with p = (k11 + k12) e3 + (k12 + k22) e6
        h1 = (k11 + k12) / Lm
        h2 = (k12 + k22) / Lm
        vals = np.empty((n_e, 10))
        vals[:, 0], vals[:, 1], vals[:, 2] = qxx, qyy, qxy
        vals[:, 3], vals[:, 4], vals[:, 5], vals[:, 6] = s * h1, c * h1, s * h2, c * h2
        vals[:, 7], vals[:, 8], vals[:, 9] = k11, k22, k12
        K = (vals[:, K_INDEX] * K_SIGN).reshape(-1, 6, 6)
    return ElementState(L=L, c=c, s=s, theta_l=theta, q_l=q, F_int=F, K_t=K)
