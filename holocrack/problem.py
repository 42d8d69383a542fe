"""The plate problem of the paper: geometry, material, load, crack, sensors, search space.

Everything the forward models (HNN, XFEM, reference FE) and the genetic search share is
defined here, numpy-first, with validation in the constructors: a bad value raises a
``ValueError`` that names the parameter.

Conventions (paper, sections "Complex representation" and "Numerical experiments"):

* the plate is the square ``[-L, L]^2`` (``L`` is the *half* side), centred at the origin;
* uniform traction of magnitude ``traction`` pulls the top and bottom edges apart
  (``t0 = (0, +traction)`` on ``y = L``, ``(0, -traction)`` on ``y = -L``); the sides and the
  crack faces are traction free;
* points are complex numbers ``z = x + i y``;
* strains are ``(eps_xx, eps_yy, gamma_xy)`` with the *engineering* shear ``gamma_xy = 2 eps_xy``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .loads import Loads
from .rosettes import Rosettes, arm_ends

__all__ = [
    "Crack",
    "Plate",
    "Problem",
    "SearchSpace",
    "Sensors",
    "MIN_GAP",
    "ON_CRACK_TOL",
    "SEARCH_HALF",
    "SEARCH_MIN_LENGTH",
    "strain_from_stress",
]

PLANES = ("stress", "strain")
#: Points closer than this to a crack (times ``L``) are on it: the fields jump across a crack,
#: so no model has a value there (the one rule of every model and entrance).
ON_CRACK_TOL = 1e-9
#: The least distance of an internal crack's tip from the plate's boundary (times ``L``):
#: nearer, no model resolves the ligament (a crack of tips at +-0.999 L gives the Trefftz
#: model no converged fit and the HNN a K_II of 0.2 for a symmetric mode-I crack); a crack
#: through the boundary is an edge crack (:class:`holocrack.edge.EdgeCrack`).
MIN_GAP = 0.02
#: The paper's search space: the box ``[-0.8L, 0.8L]^2`` ...
SEARCH_HALF = 0.8
#: ... and the minimum crack length ``0.1L`` (section "Numerical experiments").
SEARCH_MIN_LENGTH = 0.1


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")


def _positive(name: str, value: float) -> None:
    _finite(name, value)
    if value <= 0:
        raise ValueError(f"{name} must be positive, got {value!r}")


@dataclass(frozen=True)
class Crack:
    """A straight crack given by its two tips ``z+`` and ``z-`` (complex, length units).

    The derived quantities follow the paper's equation below eq. (crossover)::

        a = |z+ - z-| / 2,   z_c = (z+ + z-) / 2,   alpha = arg(z+ - z-)

    so the crack-local frame (eq. (8)) has ``z+`` at ``x_hat = +a`` and ``z-`` at ``-a``.
    """

    tip_plus: complex
    tip_minus: complex

    def __post_init__(self) -> None:
        object.__setattr__(self, "tip_plus", complex(self.tip_plus))
        object.__setattr__(self, "tip_minus", complex(self.tip_minus))
        _finite("Crack.tip_plus", self.tip_plus.real, self.tip_plus.imag)
        _finite("Crack.tip_minus", self.tip_minus.real, self.tip_minus.imag)
        if abs(self.tip_plus - self.tip_minus) == 0.0:
            raise ValueError(
                f"Crack has zero length: tip_plus == tip_minus == {self.tip_plus}"
            )

    @classmethod
    def from_center(cls, center: complex, a: float, alpha: float) -> Crack:
        """Crack of half length ``a`` centred at ``center``, rotated by ``alpha`` (rad)."""
        _positive("a", a)
        _finite("alpha", alpha)
        d = a * complex(math.cos(alpha), math.sin(alpha))
        return cls(complex(center) + d, complex(center) - d)

    @classmethod
    def from_array(cls, p: np.ndarray | list[float]) -> Crack:
        """Crack from the genes ``[x+, y+, x-, y-]``."""
        x1, y1, x2, y2 = (float(v) for v in p)
        return cls(complex(x1, y1), complex(x2, y2))

    def as_array(self) -> np.ndarray:
        """The genes ``[x+, y+, x-, y-]``, shape (4,)."""
        return np.array(
            [self.tip_plus.real, self.tip_plus.imag, self.tip_minus.real, self.tip_minus.imag]
        )

    @property
    def a(self) -> float:
        """Half length."""
        return abs(self.tip_plus - self.tip_minus) / 2.0

    @property
    def z_c(self) -> complex:
        """Centre."""
        return (self.tip_plus + self.tip_minus) / 2.0

    @property
    def alpha(self) -> float:
        """Orientation (rad), angle of ``z+ - z-`` with the x axis."""
        d = self.tip_plus - self.tip_minus
        return math.atan2(d.imag, d.real)

    def to_local(self, z: np.ndarray) -> np.ndarray:
        """Crack-local coordinate ``z_hat = exp(-i alpha) (z - z_c)`` (eq. (8))."""
        return np.exp(-1j * self.alpha) * (np.asarray(z) - self.z_c)

    def distance(self, z: np.ndarray) -> np.ndarray:
        """Euclidean distance of points ``z`` to the crack segment."""
        zh = self.to_local(z)
        x = np.clip(zh.real, -self.a, self.a)
        return np.abs(zh - x)


@dataclass(frozen=True)
class Plate:
    """Rectangular plate ``[-L, L] x [-H, H]`` of isotropic linear elastic material; the
    paper's is the square (``H = L``) under tension on its top and bottom edges.

    Parameters
    ----------
    L : plate half width (length); the paper's half side.
    lam, mu : Lame parameters (stress).
    plane : ``"stress"`` (default, as the authors' published data and code) or ``"strain"``.
    traction : magnitude of the uniform traction on the top and bottom edges (stress);
        ``None`` means ``lam``, as the paper's "Numerical experiments"; with ``loads``
        given, ``None`` (the loads say it all) and set to :attr:`stress_scale`.
    H : plate half height (length), default ``L`` (beyond the paper, issue 21).
    loads : the load on every edge (:class:`holocrack.loads.Loads`: tractions, grips),
        default ``None``: the paper's tension ``traction`` on top and bottom.
    """

    L: float = 1.0
    lam: float = 1.0
    mu: float = 1.0
    plane: str = "stress"
    traction: float | None = None
    H: float | None = None
    loads: Loads | None = None

    def __post_init__(self) -> None:
        _positive("Plate.L", self.L)
        if self.H is None:
            object.__setattr__(self, "H", float(self.L))
        _positive("Plate.H", self.H)
        _finite("Plate.lam", self.lam)
        _positive("Plate.mu", self.mu)
        if self.plane not in PLANES:
            raise ValueError(f"Plate.plane must be one of {PLANES}, got {self.plane!r}")
        if 3.0 * self.lam + 2.0 * self.mu <= 0.0:
            raise ValueError(f"Plate.lam={self.lam} with mu={self.mu} is not an elastic material: "
                             f"its bulk modulus lam + 2 mu / 3 is not positive (Poisson's ratio "
                             f"outside (-1, 0.5)); expected lam > -2 mu / 3")
        if self.loads is not None:
            if not isinstance(self.loads, Loads):
                raise ValueError(f"Plate.loads must be a holocrack.loads.Loads, got {self.loads!r}")
            if self.traction is not None:
                raise ValueError("Plate: give either traction (the paper's tension on top and "
                                 "bottom) or loads (every edge), not both")
            self.loads.check(self.L, self.H)
            object.__setattr__(self, "traction", self.loads.stress_scale(self.L, self.H, self.E))
        if self.traction is None:
            object.__setattr__(self, "traction", float(self.lam))
        _finite("Plate.traction", self.traction)

    @property
    def lam_tilde(self) -> float:
        """In-plane first Lame parameter: ``lam`` (plane strain), ``2 lam mu/(lam+2mu)`` (stress).

        Paper, eq. (1).
        """
        if self.plane == "strain":
            return self.lam
        return 2.0 * self.lam * self.mu / (self.lam + 2.0 * self.mu)

    @property
    def kappa(self) -> float:
        """Kolosov constant ``(lam_tilde + 3 mu) / (lam_tilde + mu)`` (eq. (3))."""
        return (self.lam_tilde + 3.0 * self.mu) / (self.lam_tilde + self.mu)

    @property
    def E(self) -> float:
        """Young's modulus ``mu (3 lam + 2 mu) / (lam + mu)``."""
        return self.mu * (3.0 * self.lam + 2.0 * self.mu) / (self.lam + self.mu)

    @property
    def nu(self) -> float:
        """Poisson's ratio ``lam / (2 (lam + mu))``."""
        return self.lam / (2.0 * (self.lam + self.mu))

    @property
    def E_prime(self) -> float:
        """Effective modulus for K-J relations: ``E`` (stress) or ``E/(1-nu^2)`` (strain)."""
        return self.E if self.plane == "stress" else self.E / (1.0 - self.nu**2)

    @property
    def is_paper(self) -> bool:
        """Whether this is the paper's plate: a square under tension on top and bottom."""
        return self.H == self.L and self.loads is None

    @property
    def edge_loads(self) -> Loads:
        """The load on every edge (the paper's tension when :attr:`loads` is not given)."""
        return Loads.tension(self.traction) if self.loads is None else self.loads

    @property
    def stress_scale(self) -> float:
        """A positive stress the plate's stresses are of the order of: ``|traction|`` for the
        paper's load (:meth:`holocrack.loads.Loads.stress_scale` otherwise)."""
        return abs(self.traction)

    def check_paper(self, what: str) -> None:
        """Refuse, naming ``what``, a plate other than the paper's square under tension."""
        if not self.is_paper:
            raise ValueError(
                f"{what} models the paper's plate only (a square under tension on top and "
                f"bottom); this plate is {2 * self.L:g} x {2 * self.H:g} with loads "
                f"{self.edge_loads.to_dict()}: use the Trefftz model (model='trefftz'), the XFEM "
                f"or the reference FE")

    def contains(self, z: np.ndarray, tol: float = 1e-12) -> np.ndarray:
        """True for points inside or on the plate."""
        z = np.asarray(z)
        return (np.abs(z.real) <= self.L * (1.0 + tol)) & (np.abs(z.imag) <= self.H * (1.0 + tol))

    def to_dict(self) -> dict:
        """The plate's fields; ``H`` and ``loads`` only where they are not the paper's (so the
        paper's plate keeps its stored keys)."""
        out = {"L": self.L, "lam": self.lam, "mu": self.mu, "plane": self.plane,
               "traction": self.traction}
        if self.H != self.L:
            out["H"] = self.H
        if self.loads is not None:
            out["traction"] = None
            out["loads"] = self.loads.to_dict()
        return out

    @classmethod
    def from_dict(cls, body: dict) -> Plate:
        """The inverse of :meth:`to_dict`."""
        body = dict(body)
        if body.get("loads") is not None:
            body["loads"] = Loads.from_dict(body["loads"])
        return cls(**body)


def strain_from_stress(plate: Plate, sxx: np.ndarray, syy: np.ndarray, sxy: np.ndarray):
    """In-plane strains from in-plane stresses by the plate's compliance.

    ``eps = (sigma - lam_tilde / (2 (lam_tilde + mu)) tr(sigma) I) / (2 mu)`` inverts
    eq. (1) in plane stress and plane strain alike. Works on numpy arrays and
    torch tensors. Returns ``(eps_xx, eps_yy, gamma_xy)`` with engineering shear.
    """
    c = plate.lam_tilde / (2.0 * (plate.lam_tilde + plate.mu))
    tr = sxx + syy
    inv2mu = 1.0 / (2.0 * plate.mu)
    return (sxx - c * tr) * inv2mu, (syy - c * tr) * inv2mu, sxy / plate.mu


@dataclass(frozen=True)
class SearchSpace:
    """Convex box ``P = [x_min, x_max] x [y_min, y_max]`` for the crack tips (paper eq.
    (12)) and the minimum admissible crack length ``min_length``."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    min_length: float

    def __post_init__(self) -> None:
        _finite("SearchSpace", self.x_min, self.x_max, self.y_min, self.y_max)
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError(f"SearchSpace is empty: {self}")
        _positive("SearchSpace.min_length", self.min_length)
        diagonal = math.hypot(self.x_max - self.x_min, self.y_max - self.y_min)
        if diagonal < self.min_length:
            raise ValueError(
                f"SearchSpace holds no crack of min_length {self.min_length}: the box's diagonal "
                f"is {diagonal:g}"
            )

    @classmethod
    def square(cls, half: float, min_length: float) -> SearchSpace:
        return cls(-half, half, -half, half, min_length)

    @classmethod
    def default(cls, L: float, H: float | None = None) -> SearchSpace:
        """The paper's search space for a plate of half side ``L`` (``SEARCH_HALF``,
        ``SEARCH_MIN_LENGTH``); for a rectangle of half height ``H``, the box
        ``[-0.8L, 0.8L] x [-0.8H, 0.8H]``."""
        if H is None or H == L:
            return cls.square(SEARCH_HALF * L, SEARCH_MIN_LENGTH * L)
        x, y = SEARCH_HALF * L, SEARCH_HALF * H
        return cls(-x, x, -y, y, SEARCH_MIN_LENGTH * L)

    def contains_point(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z)
        return (
            (z.real >= self.x_min)
            & (z.real <= self.x_max)
            & (z.imag >= self.y_min)
            & (z.imag <= self.y_max)
        )

    def admits(self, crack: Crack) -> bool:
        """Both tips inside ``P`` and length at least ``min_length``."""
        return bool(
            self.contains_point(crack.tip_plus)
            and self.contains_point(crack.tip_minus)
            and 2.0 * crack.a >= self.min_length
        )

    def to_dict(self) -> dict:
        return {
            "x_min": self.x_min,
            "x_max": self.x_max,
            "y_min": self.y_min,
            "y_max": self.y_max,
            "min_length": self.min_length,
        }


@dataclass(frozen=True)
class Sensors:
    """Sensor points and, optionally, what they measured.

    Parameters
    ----------
    z : complex positions, shape (n_s,).
    strains : measured ``(eps_xx, eps_yy, gamma_xy)``, shape (n_s, 3), or ``None``.
    displacements : measured ``(u_x, u_y)``, shape (n_s, 2), or ``None``.
    """

    z: np.ndarray
    strains: np.ndarray | None = None
    displacements: np.ndarray | None = None

    def __post_init__(self) -> None:
        z = np.atleast_1d(np.asarray(self.z, dtype=complex))
        if z.ndim != 1 or z.size == 0:
            raise ValueError(f"Sensors.z must be a non-empty 1-D array, got shape {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError(f"Sensors.z has non-finite entries at {np.where(~np.isfinite(z))[0]}")
        object.__setattr__(self, "z", z)
        for name, width in (("strains", 3), ("displacements", 2)):
            v = getattr(self, name)
            if v is None:
                continue
            v = np.asarray(v, dtype=float)
            if v.shape != (z.size, width):
                raise ValueError(f"Sensors.{name} must have shape ({z.size}, {width}), got {v.shape}")
            if not np.all(np.isfinite(v)):
                bad = np.argwhere(~np.isfinite(v))[0]
                raise ValueError(f"Sensors.{name} is not finite at sensor {bad[0]}, column {bad[1]}")
            object.__setattr__(self, name, v)

    @property
    def n(self) -> int:
        return int(self.z.size)


@dataclass(frozen=True)
class Problem:
    """A crack detection problem: plate, sensors and search space; ``rosettes``, when the
    sensors are strain-gauge rosettes of finite length (:class:`holocrack.rosettes.Rosettes`:
    every model then reports what they read, :mod:`holocrack.gauge_model`)."""

    plate: Plate = field(default_factory=Plate)
    sensors: Sensors = field(default_factory=lambda: Sensors(np.array([0.0j])))
    search: SearchSpace | None = None
    rosettes: Rosettes | None = None

    def __post_init__(self) -> None:
        inside = self.plate.contains(self.sensors.z)
        if not np.all(inside):
            i = int(np.where(~inside)[0][0])
            raise ValueError(
                f"sensor {i} at {self.sensors.z[i]} lies outside the plate {self.plate_box}"
            )
        if self.rosettes is not None:
            start, end = arm_ends(self.sensors.z, self.rosettes)
            outside = ~(self.plate.contains(start) & self.plate.contains(end))
            if np.any(outside):
                i = int(np.argwhere(outside)[0, 0])
                raise ValueError(
                    f"the gauges of sensor {i} at ({self.sensors.z[i].real:g}, "
                    f"{self.sensors.z[i].imag:g}), {self.rosettes.length:g} long, reach outside "
                    f"the plate {self.plate_box}")
        if self.search is None:
            object.__setattr__(self, "search", SearchSpace.default(self.plate.L, self.plate.H))

    @property
    def plate_box(self) -> str:
        """The plate's extent in words: ``[-L, L]^2`` or ``[-L, L] x [-H, H]``."""
        L, H = self.plate.L, self.plate.H
        return f"[-{L}, {L}]^2" if H == L else f"[-{L}, {L}] x [-{H}, {H}]"

    def check_crack(self, crack: Crack, name: str = "crack") -> None:
        """Raise ``ValueError`` unless the crack lies inside the plate, each tip at least
        :data:`MIN_GAP` ``L`` from its boundary."""
        L, H = self.plate.L, self.plate.H
        for tip in (crack.tip_plus, crack.tip_minus):
            if not (abs(tip.real) < L and abs(tip.imag) < H):
                raise ValueError(f"{name} tip {tip} is not strictly inside the plate "
                                 f"{self.plate_box}")
            gap = min(L - abs(tip.real), H - abs(tip.imag))
            if gap < MIN_GAP * L:
                raise ValueError(
                    f"{name} tip {tip} is {gap:.3g} from the plate's boundary, less than "
                    f"{MIN_GAP:g} L: no model resolves so thin a ligament; a crack through the "
                    f"boundary is an edge crack (holocrack.edge.EdgeCrack)")

    def on_crack(self, crack: Crack, points: np.ndarray | None = None) -> np.ndarray:
        """True for the points (default: the sensors) within ``ON_CRACK_TOL * L`` of the crack."""
        z = self.sensors.z if points is None else np.atleast_1d(np.asarray(points, complex))
        return crack.distance(z) <= ON_CRACK_TOL * self.plate.L

    def check_off_crack(self, crack: Crack, points: np.ndarray | None = None,
                        name: str = "crack") -> None:
        """Raise ``ValueError`` if a point (default: a sensor) lies on the crack
        (:meth:`on_crack`): the strains jump across a crack, so no model has a value there."""
        z = self.sensors.z if points is None else np.atleast_1d(np.asarray(points, complex))
        on = self.on_crack(crack, z)
        if np.any(on):
            i = int(np.argmax(on))
            what = "sensor" if points is None else "point"
            raise ValueError(
                f"{what} {i} at ({z[i].real:g}, {z[i].imag:g}) lies on the {name} {crack}: the "
                f"strains jump across a crack, so no model has a value there"
            )

    def check_in_search(self, crack: Crack, name: str = "crack") -> None:
        """Raise ``ValueError`` unless the crack is admissible in the search space."""
        self.check_crack(crack, name)
        if not self.search.admits(crack):
            raise ValueError(
                f"{name} {crack} is outside the search space {self.search} "
                f"(or shorter than its minimum length)"
            )
