"""Nonlinear 7-DOF heavy-truck model (MODEL.md, "Vehicle"), pure numpy.

Degrees of freedom ``q = (z_b, theta, phi, z_t1, z_t2, z_t3, z_t4)``: body bounce (m),
pitch (rad), roll (rad) and the four wheel displacements (m), all measured from static
equilibrium, positive downward. Wheels: 1 front-left, 2 rear-left, 3 front-right,
4 rear-right.

Everything here is a pure function of ``(t, state, inputs, params)``: no I/O, no globals,
no FMI. The FMU adapter (:mod:`fmus.vehicle.fmu`) and the monolithic solver both call
these functions, which is what makes co-simulation and the monolithic solution agree to
round-off.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..params import Checker, ParamsMixin
from .roads import ISO8608_CLASSES, ISO8608Road

__all__ = [
    "VehicleParams", "TireForces", "N_DOF", "N_WHEELS", "GRAVITY",
    "lever_arms", "mass_diagonal", "contact_points", "roughness", "static_wheel_loads",
    "suspension_force", "tire_force", "tire_forces", "generalized_forces", "accelerations",
    "stiffness_jacobian", "natural_frequencies",
]

N_DOF = 7
N_WHEELS = 4
ROUGHNESS = ("sine", "iso8608")
TRACK = (0, 0, 1, 1)  # road track under wheels 1..4: 0 = left (1, 2), 1 = right (3, 4)
GRAVITY = 9.81  # m/s^2, only used for the optional static wheel loads

FOUR = tuple[float, float, float, float]


@dataclass(frozen=True)
class VehicleParams(ParamsMixin):
    """Parameters of the truck, with the chapter's values as defaults (SI units).

    Attributes
    ----------
    m_b : float
        Body mass, kg.
    I_p, I_r : float
        Pitch and roll moments of inertia of the body, kg m^2.
    m_t : 4-tuple of float
        Unsprung (wheel) masses, kg, wheels 1..4.
    k_s, c_s : 4-tuple of float
        Linear suspension stiffness (N/m) and damping coefficient (N (s/m)^1.25).
    k_t, c_t : 4-tuple of float
        Linear tire stiffness (N/m) and damping (N s/m).
    l1, l2 : float
        Distance of the front and rear axle from the centre of gravity, m.
    l_f, l_r : float
        Front and rear track widths (full tracks), m.
    beta1 .. beta4 : float
        Quadratic tire stiffness (1/m), quadratic and cubic suspension stiffness
        (1/m, 1/m^2) and damper asymmetry (-).
    v : float
        Forward speed, m/s.
    x0, y0 : float
        Position of the front axle on the plate at t = 0 and of the vehicle's centre line
        across the plate, m.
    B0, L0 : float
        Amplitude (m) and wavelength (m) of the sinusoidal roughness.
    roughness : {"sine", "iso8608"}
        The road profile: the chapter's sinusoid, or an ISO 8608 random road.
    road_class : str
        ISO 8608 class "A" ... "H" (used when ``roughness = "iso8608"``).
    seed : int
        Seed of the random road; left and right tracks are independent.
    nonlinear : bool
        False sets beta1..beta4 to zero and makes the damper linear (exponent 1).
    static_load : bool
        True adds the static wheel loads to the force handed to the pavement.
    tire_liftoff : bool
        True makes the contact unilateral: the total tire force cannot become tensile.
    dt : float
        Internal integration step, s.
    """

    m_b: float = 15280.0
    I_p: float = 3.0e5
    I_r: float = 0.6e5
    m_t: FOUR = (190.0, 380.0, 190.0, 380.0)
    k_s: FOUR = (370e3, 920e3, 370e3, 920e3)
    c_s: FOUR = (12000.0, 30000.0, 12000.0, 30000.0)
    k_t: FOUR = (0.73e6, 1.46e6, 0.73e6, 1.46e6)
    c_t: FOUR = (600.0, 900.0, 600.0, 900.0)
    l1: float = 3.29
    l2: float = 1.48
    l_f: float = 1.90
    l_r: float = 1.80
    beta1: float = 0.01
    beta2: float = 0.1
    beta3: float = 0.6
    beta4: float = 1.0 / 3.0
    v: float = 10.0
    x0: float = 200.0
    y0: float = 12.0
    B0: float = 0.002
    L0: float = 2.3
    roughness: str = "sine"
    road_class: str = "C"
    seed: int = 0
    nonlinear: bool = True
    static_load: bool = False
    tire_liftoff: bool = False
    dt: float = 1e-3

    OWNER = "vehicle"

    ARRAY_FIELDS = ("m_t", "k_s", "c_s", "k_t", "c_t")

    def __post_init__(self):
        # accept lists/arrays for the per-wheel fields, store tuples (hashable, frozen)
        for name in self.ARRAY_FIELDS:
            value = getattr(self, name)
            if isinstance(value, (list, np.ndarray)):
                object.__setattr__(self, name, tuple(float(x) for x in value))

    def problems(self):
        """Return the list of :class:`~fmus.params.Problem` found in these parameters."""
        check = Checker(self)
        for name in self.ARRAY_FIELDS:
            check.length(name, N_WHEELS)
        check.positive("m_b", "I_p", "I_r", "m_t", "k_s", "k_t", "l1", "l2", "l_f", "l_r",
                       "L0", "dt")
        check.non_negative("c_s", "c_t", "B0", "beta1", "beta2", "beta3")
        check.in_range("beta4", 0.0, 1.0, open_high=True)
        check.finite("v", "x0", "y0")
        check.choice("roughness", ROUGHNESS)
        check.choice("road_class", tuple(ISO8608_CLASSES))
        check.integer("seed", 0, 2 ** 63 - 1)
        check.boolean("nonlinear", "static_load", "tire_liftoff")
        return check.problems

    def effective(self) -> "VehicleParams":
        """Return the parameters actually used: betas zeroed when not ``nonlinear``."""
        if self.nonlinear:
            return self
        return dataclasses.replace(self, beta1=0.0, beta2=0.0, beta3=0.0, beta4=0.0)

    @functools.cached_property
    def arrays(self) -> "VehicleArrays":
        """Per-wheel constants as numpy arrays, computed once per parameter object."""
        d_f, d_r = 0.5 * self.l_f, 0.5 * self.l_r
        a = np.array([-self.l1, self.l2, -self.l1, self.l2])
        b = np.array([-d_f, -d_r, d_f, d_r])
        return VehicleArrays(
            np.array(self.k_s, dtype=float), np.array(self.c_s, dtype=float),
            np.array(self.k_t, dtype=float), np.array(self.c_t, dtype=float),
            a, b, np.vstack([np.ones(N_WHEELS), a, b]),
            np.array([self.m_b, self.I_p, self.I_r, *self.m_t], dtype=float),
            np.array([-d_f, -d_r, d_f, d_r]))

    @functools.cached_property
    def road(self) -> ISO8608Road:
        """The ISO 8608 random road of ``road_class`` and ``seed`` (built once)."""
        return ISO8608Road(self.road_class, self.seed)

    @functools.cached_property
    def arrays_static(self) -> np.ndarray:
        """Static wheel loads, N, shape (4,) (see :func:`static_wheel_loads`)."""
        return static_wheel_loads(self)

    @property
    def damper_exponent(self) -> float:
        """Exponent of the suspension damper law: 1.25 when nonlinear, else 1."""
        return 1.25 if self.nonlinear else 1.0

    @property
    def wheelbase(self) -> float:
        """Distance between the front and rear axle, m."""
        return self.l1 + self.l2


class VehicleArrays(NamedTuple):
    """Per-wheel constants of :class:`VehicleParams` as arrays (see ``VehicleParams.arrays``)."""

    k_s: np.ndarray
    c_s: np.ndarray
    k_t: np.ndarray
    c_t: np.ndarray
    a: np.ndarray          # pitch lever arms, m
    b: np.ndarray          # roll lever arms, m
    corner_map: np.ndarray  # (3, 4): rows 1, a, b -- corner = corner_map.T @ (z_b, theta, phi)
    mass: np.ndarray       # (7,) mass-matrix diagonal
    y_offset: np.ndarray   # (4,) contact point across the road relative to y0, m


class TireForces(NamedTuple):
    """Tire forces at one instant, compression positive, N, shape (4,).

    Attributes
    ----------
    on_wheel : ndarray
        Dynamic force acting (upward) on each wheel, used in the equations of motion.
    on_pavement : ndarray
        Force handed to the pavement (dynamic, plus the static loads if ``static_load``).
    """

    on_wheel: np.ndarray
    on_pavement: np.ndarray


def lever_arms(p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Return the pitch and roll lever arms ``(a, b)`` of the four corners, m, shape (4,)."""
    return p.arrays.a.copy(), p.arrays.b.copy()


def mass_diagonal(p: VehicleParams) -> np.ndarray:
    """Return the diagonal of the mass matrix, shape (7,) (kg and kg m^2)."""
    return p.arrays.mass.copy()


def contact_points(p: VehicleParams, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the tire contact points at time ``t``.

    Returns
    -------
    x, y, vx : ndarray, shape (4,)
        Longitudinal and transverse positions on the plate (m) and the speed along x (m/s).
    """
    front = p.x0 + p.v * t
    rear = front - p.wheelbase
    x = np.array([front, rear, front, rear])
    y = p.y0 + p.arrays.y_offset
    vx = np.full(N_WHEELS, float(p.v))
    return x, y, vx


def roughness(p: VehicleParams, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the road roughness under the tires and its slope ``dr/dx``.

    ``roughness = "sine"``: the chapter's ``r(x) = B0 sin(2 pi x / L0)`` on both tracks;
    ``"iso8608"``: the random road of :mod:`fmus.vehicle.roads`, wheels 1 and 2 on the
    left track, 3 and 4 on the right.

    Parameters
    ----------
    x : ndarray, shape (4,)
        Contact positions along the road, m.

    Returns
    -------
    r : ndarray, shape (4,)
        Roughness elevation (positive downward, m).
    slope : ndarray, shape (4,)
        ``dr/dx`` (-).
    """
    if p.roughness == "iso8608":
        return p.road.evaluate(x, TRACK if len(x) == N_WHEELS else 0)
    k = 2.0 * math.pi / p.L0
    phase = k * np.asarray(x, dtype=float)
    return p.B0 * np.sin(phase), (p.B0 * k) * np.cos(phase)


def static_wheel_loads(p: VehicleParams) -> np.ndarray:
    """Return the static wheel loads of the vehicle's weight, N, shape (4,)."""
    front_axle = p.m_b * GRAVITY * p.l2 / p.wheelbase
    rear_axle = p.m_b * GRAVITY * p.l1 / p.wheelbase
    body = np.array([front_axle, rear_axle, front_axle, rear_axle]) / 2.0
    return body + np.asarray(p.m_t) * GRAVITY


def suspension_force(p: VehicleParams, s: np.ndarray, s_dot: np.ndarray) -> np.ndarray:
    """Return the suspension forces (up on the body, down on the wheel), N, shape (4,).

    ``F_s = k_s s (1 + beta2 s + beta3 s^2) + c_s (1 + beta4 sgn(s')) sgn(s') |s'|^e``
    with ``e = 1.25`` (nonlinear) or ``1`` (linear).

    Parameters
    ----------
    s, s_dot : ndarray, shape (4,)
        Suspension compression ``z_c - z_t`` (m) and its rate (m/s).
    """
    k_s, c_s = p.arrays.k_s, p.arrays.c_s
    sign = np.sign(s_dot)
    spring = k_s * s * (1.0 + p.beta2 * s + p.beta3 * s * s)
    damper = c_s * (1.0 + p.beta4 * sign) * sign * np.abs(s_dot) ** p.damper_exponent
    return spring + damper


def tire_force(p: VehicleParams, delta: np.ndarray, delta_dot: np.ndarray) -> np.ndarray:
    """Return the dynamic tire forces ``k_t delta (1 + beta1 delta) + c_t delta'``, N.

    Parameters
    ----------
    delta, delta_dot : ndarray, shape (4,)
        Tire compression ``z_t - r - w`` (m) and its rate (m/s).
    """
    k_t, c_t = p.arrays.k_t, p.arrays.c_t
    return k_t * delta * (1.0 + p.beta1 * delta) + c_t * delta_dot


def tire_forces(p: VehicleParams, t: float, q: np.ndarray, v: np.ndarray,
                w: np.ndarray, w_dot: np.ndarray, contact=None) -> TireForces:
    """Return the tire forces at time ``t`` for the state ``(q, v)`` and pavement inputs.

    Parameters
    ----------
    p : VehicleParams
        Effective parameters (see :meth:`VehicleParams.effective`).
    t : float
        Time, s.
    q, v : ndarray, shape (7,)
        Generalised displacements and velocities.
    w, w_dot : ndarray, shape (4,)
        Pavement deflection under each tire (m) and its rate along the contact path (m/s).
    contact : tuple of ndarray, optional
        ``contact_points(p, t)`` if the caller already has it.
    """
    x, _, vx = contact if contact is not None else contact_points(p, t)
    r, slope = roughness(p, x)
    delta = q[3:] - r - w
    delta_dot = v[3:] - vx * slope - w_dot
    dynamic = tire_force(p, delta, delta_dot)
    static = p.arrays_static if (p.static_load or p.tire_liftoff) else None
    if p.tire_liftoff:
        dynamic = np.maximum(dynamic + static, 0.0) - static
    on_pavement = dynamic + static if p.static_load else dynamic
    return TireForces(dynamic, on_pavement)


def generalized_forces(p: VehicleParams, q: np.ndarray, v: np.ndarray,
                       wheel_force: np.ndarray) -> np.ndarray:
    """Return the right-hand side ``M q''`` of the equations of motion, shape (7,).

    Parameters
    ----------
    q, v : ndarray, shape (7,)
        Generalised displacements and velocities.
    wheel_force : ndarray, shape (4,)
        Dynamic tire force acting on each wheel (compression positive), N.
    """
    corner_map = p.arrays.corner_map
    f_s = suspension_force(p, q[:3] @ corner_map - q[3:], v[:3] @ corner_map - v[3:])
    return np.concatenate((-(corner_map @ f_s), f_s - wheel_force))


def accelerations(p: VehicleParams, t: float, q: np.ndarray, v: np.ndarray,
                  w: np.ndarray, w_dot: np.ndarray, contact=None) -> tuple[np.ndarray, TireForces]:
    """Return the accelerations (shape (7,)) and the tire forces at time ``t``."""
    forces = tire_forces(p, t, q, v, w, w_dot, contact)
    return generalized_forces(p, q, v, forces.on_wheel) / p.arrays.mass, forces


def stiffness_jacobian(p: VehicleParams, eps: float = 1e-7) -> np.ndarray:
    """Return ``K = -d(M q'')/dq`` at rest on a rigid, smooth road, shape (7, 7).

    Central differences of the model's own force function (:func:`generalized_forces`
    with the tire forces of :func:`tire_forces`), so it linearises exactly the equations
    that are integrated.
    """
    flat = p.replace(B0=0.0, roughness="sine", tire_liftoff=False).effective()
    zeros4 = np.zeros(N_WHEELS)
    vel = np.zeros(N_DOF)

    def force(q):
        tires = tire_forces(flat, 0.0, q, vel, zeros4, zeros4)
        return generalized_forces(flat, q, vel, tires.on_wheel)

    jac = np.empty((N_DOF, N_DOF))
    for j in range(N_DOF):
        dq = np.zeros(N_DOF)
        dq[j] = eps
        jac[:, j] = -(force(dq) - force(-dq)) / (2.0 * eps)
    return jac


def natural_frequencies(p: VehicleParams) -> np.ndarray:
    """Return the undamped linear natural frequencies on a rigid road, Hz, ascending."""
    from scipy.linalg import eigh

    stiffness = stiffness_jacobian(p)
    stiffness = 0.5 * (stiffness + stiffness.T)
    omega2 = eigh(stiffness, np.diag(mass_diagonal(p)), eigvals_only=True)
    return np.sqrt(np.clip(omega2, 0.0, None)) / (2.0 * math.pi)
