"""Where to put the markers: an optimal design on the estimator's own information.

A camera looking at the finger's side sees every member, so a marker may go
on the front beam, the back beam or any crossbeam. :func:`candidate_points`
lays candidate material points on the members' centre lines; for each of a
representative set of contact loads (:func:`representative_loads`: one
contact along the face, and two contacts 20–36 mm apart), the estimator's
exact Jacobian (:meth:`corot.estimate.MarkerEstimator.sensitivity`) gives
every candidate's 2 × n_p block J_i of the whitened sensitivities, and a
layout S has the Fisher information

    I_c(S) = Σ_{i∈S} J_ciᵀ J_ci + P,      C_c(S) = I_c(S)⁻¹

per load c (P a weak prior that only makes an empty layout's information
invertible: σ = 1 N on a force, 20 mm on a height, at markers of σ = 0.05 mm). The criterion is the
A-optimal design of the covariances scaled by the targets,

    Φ(S) = Σ_c tr(W_c C_c(S) W_c) / n_loads,   W_c = diag(1/(0.05 F), 1/(1 mm), 1/(0.1 F)),

the mean squared standard deviation of each unknown in units of its
target (5 % of a force, 1 mm of a height, a tenth of the normal force for a
tangential force). :func:`place_markers` chooses N markers greedily (each
added marker lowers Φ most) and then exchanges markers one at a time for
better candidates until no exchange lowers Φ (Fedorov's exchange). The noise
σ is the same for every marker: the information is evaluated at
``DESIGN_SIGMA`` (0.05 mm) whatever σ the layout's markers are given, so the
layout does not depend on σ (Φ would scale by σ² but for the weak prior).

The design ignores the beam model's own error against the real finger (the
information assumes the model is exact): the layout is validated against the
continuum reference in ``validation/studies/markers.py``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from .estimate import MarkerEstimator
from .spec import Finger
from .markers import MarkerSet, member_lines
from .model import FrameModel, ModelError

__all__ = ["LoadCase", "Placement", "candidate_points", "representative_loads", "information", "layout_criterion",
           "place_markers", "MAX_MARKERS"]

log = logging.getLogger(__name__)

#: The most markers :func:`place_markers` chooses.
MAX_MARKERS = 60
DESIGN_SIGMA = 0.05e-3  # marker noise at which the information is evaluated [m] (the prior is relative to it)
PRIOR_FORCE_N = 1.0  # prior standard deviation of a force: it only regularises the first greedy picks
PRIOR_HEIGHT_M = 20e-3
TARGET_FORCE = 0.05  # the scale of a force's standard deviation in the criterion: 5 % of the force
TARGET_HEIGHT_M = 1e-3
TARGET_TANGENTIAL = 0.1  # of the normal force


@dataclass(frozen=True)
class LoadCase:
    """Contacts at which the information is evaluated: forces (k,) [N], heights (k,) [m], tangential (k,) [N]."""

    forces_N: tuple
    heights_m: tuple
    tangential_N: tuple = ()

    def __post_init__(self) -> None:
        k = len(self.forces_N)
        if k < 1 or len(self.heights_m) != k or len(self.tangential_N) not in (0, k):
            raise ModelError(f"a load case needs k >= 1 forces (N) and as many heights (m) and tangential forces "
                             f"(N), got {len(self.forces_N)}, {len(self.heights_m)}, {len(self.tangential_N)}")
        if not all(f > 0 for f in self.forces_N):
            raise ModelError(f"the forces of a load case must be > 0 (N), got {self.forces_N}")


@dataclass(frozen=True)
class Placement:
    """A marker layout chosen by :func:`place_markers`.

    Attributes
    ----------
    markers : MarkerSet of the chosen points (zero displacements, the given σ)
    criterion : Φ of the layout (module docstring) [-]
    greedy_criterion : Φ after the greedy pass, before the exchanges [-]
    n_exchanges : exchanges that lowered Φ
    loads : the load cases of the criterion
    force_sigma : (n_loads, k_max) relative standard deviation of each force at each load case [-], the
        Cramér–Rao bound at the markers' σ (NaN padded)
    height_sigma_m : (n_loads, k_max) the same of each height [m] (NaN padded)
    """

    markers: MarkerSet
    criterion: float
    greedy_criterion: float
    n_exchanges: int
    loads: tuple
    force_sigma: np.ndarray = field(repr=False)
    height_sigma_m: np.ndarray = field(repr=False)

    def members(self) -> dict:
        """How many markers each member carries: name -> count."""
        out: dict = {}
        for m in self.markers.member:
            out[m] = out.get(m, 0) + 1
        return out


def candidate_points(design, spacing: float = 2e-3, clearance: float = 2e-3, sigma: float = 0.05e-3) -> MarkerSet:
    """Candidate markers on the centre lines of every member, ``spacing`` apart [m], ``clearance`` [m] from the
    members' ends (the joints, where the beam model's rigid zones stand in for the solid)."""
    if not (np.isfinite(spacing) and spacing > 0 and np.isfinite(clearance) and clearance >= 0):
        raise ModelError(f"spacing must be > 0 and clearance >= 0 (m), got {spacing!r}, {clearance!r}")
    member, s = [], []
    for name, (a, b, _) in member_lines(design).items():
        length = float(np.linalg.norm(b - a))
        if length - 2 * clearance < -1e-9 * length:
            continue
        n = int(np.floor(max(length - 2 * clearance, 0.0) / spacing + 1e-9)) + 1
        pts = np.clip(clearance + (length - 2 * clearance - (n - 1) * spacing) / 2 + spacing * np.arange(n), 0, length)
        member += [name] * n
        s += list(pts)
    n = len(s)
    return MarkerSet(member=tuple(member), s_m=np.array(s), offset_m=np.zeros(n), disp_m=np.zeros((n, 2)),
                     sigma_m=np.full((n, 2), sigma), name="candidates")


def representative_loads(design, friction: bool = False) -> tuple:
    """One contact at 0.4 N every crossbeam spacing along the face (nodes 1–9 and midway), and pairs of
    0.4 and 0.3 N, 20, 28 and 36 mm apart, their lower contact every 6 mm from 8 mm; with ``friction`` a
    tangential force of a quarter of the normal one (half the limit of μ_f = 0.5), +y at the lower contact."""
    lo, hi = design.R_node + 1e-3, design.height - design.R_node - 1e-3
    pitch = design.crossbeam_spacing
    mu = 0.25 if friction else 0.0
    out = []
    for y in np.arange(pitch, hi + 1e-9, pitch / 2):
        out.append(LoadCase((0.4,), (float(y),), (0.4 * mu,) if friction else ()))
    for d in (20e-3, 28e-3, 36e-3):
        for a in np.arange(8e-3, hi - d + 1e-9, 6e-3):
            if a >= lo:
                out.append(LoadCase((0.4, 0.3), (float(a), float(a + d)), (0.4 * mu, -0.3 * mu) if friction else ()))
    return tuple(out)


def information(model: FrameModel, design, candidates: MarkerSet, loads, friction: bool = False) -> list:
    """Per load case, the candidates' whitened sensitivity blocks (n_cand, 2, n_p) per [N, m, N]
    (:meth:`corot.estimate.MarkerEstimator.sensitivity` at the load, the candidates' σ)."""
    est = MarkerEstimator(Finger.of(model), candidates, max_contacts=3, friction=friction)
    out = []
    for c in loads:
        J = est.sensitivity(c.forces_N, c.heights_m, c.tangential_N if friction and c.tangential_N else None)
        out.append(J.reshape(candidates.n, 2, -1))
    return out


def _weights(c: LoadCase, friction: bool) -> np.ndarray:
    F = np.asarray(c.forces_N, float)
    w = [1.0 / (TARGET_FORCE * F), np.full(len(F), 1.0 / TARGET_HEIGHT_M)]
    if friction:
        w.append(1.0 / (TARGET_TANGENTIAL * F))
    return np.concatenate(w)


def _prior(c: LoadCase, friction: bool) -> np.ndarray:
    k = len(c.forces_N)
    v = [np.full(k, PRIOR_FORCE_N ** -2), np.full(k, PRIOR_HEIGHT_M ** -2)] + \
        ([np.full(k, PRIOR_FORCE_N ** -2)] if friction else [])
    return np.diag(np.concatenate(v))


def _blocks(info, loads, friction):
    """Per load: (candidate information blocks (n_cand, n_p, n_p), prior (n_p, n_p), weights (n_p,))."""
    return [(np.einsum("cip,ciq->cpq", J, J), _prior(c, friction), _weights(c, friction))
            for J, c in zip(info, loads)]


def layout_criterion(blocks, chosen) -> float:
    """Φ of the layout ``chosen`` (candidate indices): the mean over loads of tr(W C W) (module docstring)."""
    total = 0.0
    for Ib, P, w in blocks:
        C = np.linalg.inv(Ib[list(chosen)].sum(axis=0) + P)
        total += float(np.sum(np.diag(C) * w**2))
    return total / len(blocks)


def _trial_criteria(blocks, base_sets) -> np.ndarray:
    """Φ of the layout with each candidate added to it (n_cand,) (inf where a candidate is already in)."""
    n_cand = blocks[0][0].shape[0]
    total = np.zeros(n_cand)
    for (Ib, P, w), base in zip(blocks, base_sets):
        C = np.linalg.inv(base[None] + Ib)  # (n_cand, n_p, n_p)
        total += np.einsum("cpp,p->c", C, w**2)
    return total / len(blocks)


def _greedy(blocks, n: int, allowed: np.ndarray) -> list:
    chosen: list = []
    for _ in range(n):
        bases = [Ib[chosen].sum(axis=0) + P for Ib, P, _ in blocks]
        phi = _trial_criteria(blocks, bases)
        phi[~allowed] = np.inf
        phi[chosen] = np.inf
        chosen.append(int(np.argmin(phi)))
    return chosen


def _exchange(blocks, chosen: list, allowed: np.ndarray, max_passes: int = 20):
    """Fedorov's exchange: swap one chosen marker for the candidate that lowers Φ most, until none does."""
    best = layout_criterion(blocks, chosen)
    n_swaps = 0
    for _ in range(max_passes):
        improved = False
        for j in range(len(chosen)):
            rest = chosen[:j] + chosen[j + 1:]
            bases = [Ib[rest].sum(axis=0) + P for Ib, P, _ in blocks]
            phi = _trial_criteria(blocks, bases)
            phi[~allowed] = np.inf
            phi[rest] = np.inf
            i = int(np.argmin(phi))
            if i != chosen[j] and phi[i] < best * (1 - 1e-9):
                chosen[j], best, improved = i, float(phi[i]), True
                n_swaps += 1
        if not improved:
            break
    return chosen, best, n_swaps


def place_markers(model: FrameModel, design, n: int, sigma: float = 0.05e-3, loads=None, candidates=None,
                  friction: bool = False, members=None, model_error_m=None) -> Placement:
    """Choose ``n`` markers among ``candidates`` (default :func:`candidate_points`) that minimise Φ.

    Parameters
    ----------
    model, design : the beam model and its design
    n : number of markers, 2..MAX_MARKERS
    sigma : the standard deviation per component [m] the layout's markers are given (the layout does not
        depend on it: the information is evaluated at ``DESIGN_SIGMA``)
    loads : LoadCase sequence (default :func:`representative_loads`)
    friction : also weigh the tangential forces' covariance
    members : if given, the candidates on these members only ("front", "back", "cross k")
    model_error_m : (n_cand,) the beam model's own error at each candidate [m] per component (e.g. its RMS
        difference from the continuum reference at known loads), if known: a candidate is then weighed
        with the standard deviation sqrt(σ² + e²), as if its model error were noise, so that the design
        shuns the points where the model is least accurate (and the layout depends on σ)

    Returns
    -------
    Placement, its markers ordered by member and position.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 2 <= n <= MAX_MARKERS:
        raise ModelError(f"the number of markers must be an integer in 2..{MAX_MARKERS}, got {n!r}")
    if not (np.isfinite(sigma) and sigma > 0):
        raise ModelError(f"sigma must be a positive length (m), got {sigma!r}")
    cand = candidate_points(design) if candidates is None else candidates
    if model_error_m is None:
        eff = np.full(cand.n, DESIGN_SIGMA)
    else:
        e = np.asarray(model_error_m, float)
        if e.shape != (cand.n,) or not np.all(np.isfinite(e) & (e >= 0)):
            raise ModelError(f"model_error_m must be {cand.n} finite lengths >= 0 (m), one per candidate")
        eff = np.sqrt(sigma**2 + e**2) * (DESIGN_SIGMA / sigma)  # relative to DESIGN_SIGMA, as the prior is
    cand = MarkerSet(cand.member, cand.s_m, cand.offset_m, np.zeros((cand.n, 2)), np.repeat(eff[:, None], 2, 1),
                     name=cand.name)
    allowed = np.ones(cand.n, bool) if members is None else np.isin(np.array(cand.member), list(members))
    if allowed.sum() < n:
        raise ModelError(f"{int(allowed.sum())} candidate points for {n} markers")
    loads = representative_loads(design, friction) if loads is None else tuple(loads)
    blocks = _blocks(information(model, design, cand, loads, friction), loads, friction)
    chosen = _greedy(blocks, n, allowed)
    phi_greedy = layout_criterion(blocks, chosen)
    chosen, phi, n_swaps = _exchange(blocks, chosen, allowed)
    log.info("placement: %d markers, criterion %.4g after the greedy pass, %.4g after %d exchanges", n, phi_greedy,
             phi, n_swaps)
    order = sorted(chosen, key=lambda i: (_member_rank(cand.member[i]), cand.s_m[i]))
    ms = MarkerSet(member=tuple(cand.member[i] for i in order), s_m=cand.s_m[order], offset_m=cand.offset_m[order],
                   disp_m=np.zeros((n, 2)), sigma_m=np.full((n, 2), sigma), name=f"{n} placed markers")
    fs, hs = _sigmas(blocks, chosen, loads)
    fs, hs = fs * (sigma / DESIGN_SIGMA), hs * (sigma / DESIGN_SIGMA)  # the bound scales with the noise
    return Placement(ms, phi, phi_greedy, n_swaps, loads, fs, hs)


def _member_rank(name: str):
    return (0, 0) if name == "front" else (1, 0) if name == "back" else (2, int(name.split()[1]))


def _sigmas(blocks, chosen, loads):
    k_max = max(len(c.forces_N) for c in loads)
    fs, hs = np.full((len(loads), k_max), np.nan), np.full((len(loads), k_max), np.nan)
    for i, ((Ib, P, _), c) in enumerate(zip(blocks, loads)):
        k = len(c.forces_N)
        sd = np.sqrt(np.diag(np.linalg.inv(Ib[chosen].sum(axis=0) + P)))
        fs[i, :k] = sd[:k] / np.asarray(c.forces_N)
        hs[i, :k] = sd[k:2 * k]
    return fs, hs
