"""Near-tip poles of the several-crack Trefftz model (issue 23): a tip near another crack's faces.

Where crack ``k``'s tip lies within :data:`NEAR_GAP` ``L`` of crack ``j``'s segment, crack
``k``'s field loads ``j``'s faces with a traction peaked on the scale of that gap, which
crack ``j``'s polynomials (times ``R_j``) do not resolve at any degree (measured on the
count study's two internal cracks of configuration 10, the tip 0.027 L from the other's
face: F = 1.9e-3 against the reference FE at degrees 28 and 36, the faces' traction misfit
6 %).

The correction crack ``j`` needs is the field of a crack under that face load. In crack
``j``'s plane ``w = (z_hat + R_j) / a_j`` (Joukowski's: the physical plane is ``|w| > 1``, its
faces the unit circle, the second sheet of ``R_j`` the unit disk) the load continued off the
faces is singular where crack ``k``'s field is, at the tip ``z_hat_T`` and at its conjugate
(stresses hold both ``phi'`` and its conjugate), so the correction is singular on the
second sheet at both their preimages there, ``1 / w_T`` and ``1 / conj(w_T)``, ``w_T =
w(z_hat_T)``: beside the two faces at the tip's abscissa. Crack ``k``'s field is a square
root's at its tip, so, as for a corner in the lightning method (Gopal and Trefethen), the
poles are the images of :data:`NEAR_POLES` points of crack ``k`` clustered toward its tip
(within :data:`NEAR_SPAN` of its length, at ``exp(-NEAR_SIGMA (sqrt(n) - sqrt(i)) /
sqrt(n))`` of it), each at both preimages. Each pole ``p`` gives ``1 / (w(z_hat) - p)``,
holomorphic in the plate, unpaired in ``phi_hat`` and in ``omega_hat`` (four real unknowns
a pole). Its functions are sharp on the faces on the scale of the gap, so crack ``j``'s
faces are collocated at :data:`NEAR_NODES` times the nodes (at the default nodes the
collocation fits between them: F 0.3-0.5 with 12-16 points).

Measured (the reference FE on the grid, degree 28): the shipped ``near_tip``
(:mod:`holocrack.multi_cases`; the count study's two internal cracks of configuration 10, the
tip 0.027 L from the face), F 1.85e-3 -> 4.1e-7, the SIFs 8.5 % -> 7e-5 off (of the
largest), the largest traction on the faces (5-95 % of each) 0.32 -> 5e-4 of the load;
the count's configuration 5 (0.063 L), F 2.8e-5 -> 1.8e-7 (the FE's own convergence:
halving its elements changes its strains by 2.1e-7). The same at degrees 24-36. Eight
points a tip clustered at 4 instead of 10 at 5: the same F, the faces' traction 8e-3.

An edge crack ``j`` (its frame's ``R_j = sqrt(z_hat)``, faces on the negative axis) takes
``w = sqrt(z_hat)`` instead: the plate is ``Re w > 0``, the second sheet ``Re w < 0``, and
the preimages there ``-w_T`` and ``-conj(w_T)``. Measured on the shipped ``edge_near_face``
(an edge crack from the left side, 0.5 L deep, an internal crack's tip 0.03 L below its
face; the grid, degree 28): F 5.8e-3 -> 3.4e-8, the SIFs 11 % -> 1.1e-4 off, the faces'
traction 0.25 -> 1.0e-3 of the load (at the near tip's own face).

Where the poles start the strains step: a tip moved along the other crack's normal (the
count's configuration 10, degree 28), the fits with and without them differ by F = 7.2e-8 at
0.099 L (a chi-square of 0.23 at 1 % noise: more than a clean fit's at the truth, 0.01-0.06),
2.1e-10 at 0.149 L (5.6e-4), 7.4e-12 at 0.199 L; hence :data:`NEAR_GAP`. A pair's fit with
the poles costs 1.6 to 4 times one without (``make bench``).

SIFs: near crack ``j``'s tips ``w = +-1`` and ``1 / (w - p)`` holds a square root of the
distance, so a pole's ``phi_hat`` part adds ``-c / (a_j (w_tip - p)^2)`` to ``chi_j`` there
(:func:`chi_at_tips`); at an edge crack's tip ``w = 0``, ``-c / p^2``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .edge import EdgeCrack
from .potentials import rice, stresses_from_potentials
from .problem import Crack
from .trefftz_edge import root

__all__ = ["NEAR_GAP", "NEAR_NODES", "NEAR_POLES", "NEAR_SIGMA", "NEAR_SPAN", "chi_at_tips",
           "joukowski", "near_basis", "near_columns", "near_poles", "sheet_map"]

#: A tip this near another crack's segment (times L) gives that crack near-tip poles (module
#: notes: the step in the strains where they start).
NEAR_GAP = 0.15
#: Points of the near crack per near tip (each gives two poles).
NEAR_POLES = 10
#: Their clustering toward the tip, and their span (times the near crack's length).
NEAR_SIGMA, NEAR_SPAN = 5.0, 0.3
#: The face nodes of a crack with near-tip poles, times the model's.
NEAR_NODES = 3


def joukowski(zh: np.ndarray, a: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``w = (z_hat + R) / a`` and its first two derivatives at crack-frame points ``zh``."""
    R, dR, ddR = rice(zh, a, np)
    return (zh + R) / a, (1.0 + dR) / a, ddR / a


def sheet_map(zh: np.ndarray, a: float, edge: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plane ``w`` of a crack's second sheet (module notes) and its first two derivatives
    at frame points ``zh``: Joukowski's for an internal crack, ``sqrt`` for an edge crack."""
    return root(zh) if edge else joukowski(zh, a)


def _second_sheet(w: np.ndarray, edge: bool) -> list[complex]:
    """The preimages on the second sheet of the points of ``w`` and of their conjugates (of
    those off the real axis: on it, a point's is its conjugate's)."""
    off = w[np.abs(w.imag) > 1e-12 * np.abs(w)]
    return [*(-w), *(-np.conj(off))] if edge else [*(1.0 / w), *(1.0 / np.conj(off))]


def _tips(c: Crack | EdgeCrack) -> list[tuple[complex, complex]]:
    """Each tip of ``c`` and the other end of its segment."""
    if isinstance(c, EdgeCrack):
        return [(c.tip, c.mouth)]
    return [(c.tip_plus, c.tip_minus), (c.tip_minus, c.tip_plus)]


def near_poles(cracks: Sequence[Crack | EdgeCrack], L: float, gap: float = NEAR_GAP) -> dict[int, np.ndarray]:
    """The near-tip poles (module notes) of each crack ``j`` of ``cracks`` that another's tip
    nears (within ``gap L``; ``L`` the plate's half width): ``{j: poles in crack j's w-plane
    (dimensionless; at most 2 NEAR_POLES a near tip,)}``, none when no tip is near."""
    i = np.arange(1, NEAR_POLES + 1)
    spread = np.exp(-NEAR_SIGMA * (np.sqrt(NEAR_POLES) - np.sqrt(i)) / np.sqrt(NEAR_POLES))
    out: dict[int, list] = {}
    for j, c in enumerate(cracks):
        edge, rot = isinstance(c, EdgeCrack), np.exp(-1j * c.alpha)
        origin = c.tip if edge else c.z_c
        for k, other in enumerate(cracks):
            for tip, end in _tips(other) if k != j else []:
                if c.distance(np.array([tip]))[0] > gap * L:
                    continue
                points = tip + (end - tip) * NEAR_SPAN * spread
                w = sheet_map(rot * (points - origin), c.a, edge)[0]
                out.setdefault(j, []).extend(_second_sheet(w, edge))
    return {j: np.array(p, dtype=complex) for j, p in out.items()}


def near_basis(zh: np.ndarray, a: float, edge: bool, poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first two derivatives (J, P) in ``z_hat`` of each pole's ``1 / (w - p)`` at frame
    points ``zh`` (P,) of a crack of half length ``a`` (an ``edge`` crack's: its depth)."""
    w, dw, ddw = sheet_map(zh, a, edge)
    u = 1.0 / (w[None, :] - poles[:, None])
    return -u * u * dw, 2.0 * u**3 * dw**2 - u * u * ddw


def near_columns(term: str, rot: complex, zc: complex, basis: tuple[np.ndarray, np.ndarray],
                 z: np.ndarray, zh: np.ndarray) -> np.ndarray:  # fmt: skip
    """Stresses ``(sxx, syy, sxy)`` (3, 2 J, P) at global points ``z`` (frame points ``zh``)
    of the real then imaginary part of each pole's coefficient in ``phi_hat`` (``term``
    ``"near_phi"``) or in ``omega_hat`` (``"near_omega"``) of the frame ``rot, zc``, from
    the poles' :func:`near_basis` there."""
    if term not in ("near_phi", "near_omega"):
        raise ValueError(f"term must be 'near_phi' or 'near_omega', got {term!r}")
    du, ddu = basis
    zero = np.zeros_like(du)
    if term == "near_phi":
        variants = ((du, ddu, zero), (1j * du, 1j * ddu, zero))
    else:
        variants = ((zero, zero, du), (zero, zero, 1j * du))
    cols = [np.stack(stresses_from_potentials(z, zh, rot, zc, *v)) for v in variants]
    return np.stack(cols, axis=-2).reshape(3, 2 * du.shape[0], z.size)


def chi_at_tips(coefficients: np.ndarray, poles: np.ndarray, a: float, edge: bool) -> np.ndarray:
    """What the ``phi_hat`` part of the poles (complex ``coefficients`` (J,)) adds to ``chi``
    at the tips (module notes): ``z_hat = a`` and ``-a`` (2,), an edge crack's one (1,)."""
    if edge:
        return np.array([-np.sum(coefficients / poles**2)])
    tips = np.array([1.0, -1.0])
    return -np.sum(coefficients[:, None] / (a * (tips[None, :] - poles[:, None]) ** 2), axis=0)
