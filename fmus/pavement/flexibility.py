"""Converged static flexibility of the simply supported plate on a Winkler foundation.

Two parts: :class:`FullFlexibility`, the elastic one (closed form along the road), and
:class:`ViscousExtra`, what the topping's Burgers relaxation adds to the modes left out
under loads moving at a constant speed (numerical integral along the road).

The static deflection at ``(x, y)`` of a uniform rectangular patch load ``a x b`` of unit
total force centred on ``(xi, eta)`` is the Navier series (MODEL.md, "Contact patch")::

    w = sum_mn 4/(L B) sin(am x) sin(am xi) s_m sin(gn y) sin(gn eta) s_n / (D (am^2+gn^2)^2 + K)

with the patch factors ``s_m = sinc(am a/2)``, ``s_n = sinc(gn b/2)``. Converging it for a
tire (characteristic length ``(D/K)^(1/4) = 0.52 m`` on a 600 m plate) takes ~10^8 terms.
The sum over ``m`` is done here in closed form instead (Levy's method): for each ``n`` it
is the static response of the beam-like ODE ``D (d2/dx2 - gn^2)^2 W + K W = box(x)`` on the
simply supported interval ``[0, L]``, i.e. the infinite-line Green's function plus its odd
images at ``-xi + 2kL`` and ``xi + 2kL``. With ``lam^4 = K/D`` and
``q = sqrt(gn^2 - i lam^2)`` (``Re q > 0``), the infinite-line response to a unit point
force is ``Im(exp(-q|u|)/q) / (2 D lam^2)`` (residues of its Fourier integral), which
integrates over the box in closed form. What is left is one sum over ``n`` (a few 10^4
terms), cheap enough to run at start-up and whenever the loads' relative positions change.

Only the isotropic plate (``D_y1 + D_xy1 = D_x1``, true for every Poisson ratio of the
double-layer section) and the linear foundation are covered: this is the *linear, elastic*
flexibility that the static correction of :mod:`vrcosim.fmus.pavement.model` needs.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ["Influence", "FullFlexibility", "ViscousExtra", "CreepResidual", "image_distance",
           "shared"]

#: relative size of the last image kept (exp(-Re(q) d) with Re(q) >= lam/sqrt(2))
IMAGE_DECAY = 40.0
#: positions are quantised to this step (m) so that the flexibility is a pure function
#: of the key it is cached under (bit-identical after a state restore)
QUANTUM = 1e-6
CACHE_SIZE = 64

#: the flexibilities made by :func:`shared`, by class and arguments
_SHARED: dict = {}


def shared(cls, *args):
    """``cls(*args)`` made once per process (per copy of this module) for the same
    arguments and shared: the flexibilities are pure functions of their arguments and of
    the load geometry (their caches hold values, not state), so every pavement of the
    same parameters may use one, and the set-up (~0.1-0.4 s) is paid once."""
    key = (cls.__name__, args)
    found = _SHARED.get(key)
    if found is None:
        if len(_SHARED) >= 8:
            _SHARED.clear()
        found = _SHARED[key] = cls(*args)
    return found


class Influence(NamedTuple):
    """Static influence matrices ``[i, j]``: response at point i to a unit load on patch j.

    Attributes
    ----------
    w : ndarray, shape (n, n)
        Deflection, m/N.
    w_xi, w_xj : ndarray, shape (n, n)
        Its derivatives with respect to ``x_i`` and ``x_j`` (1/N), for rates along paths.
    w_xx, w_yy, w_xy : ndarray, shape (n, n)
        Curvatures at point i, 1/(m N).
    """

    w: np.ndarray
    w_xi: np.ndarray
    w_xj: np.ndarray
    w_xx: np.ndarray
    w_yy: np.ndarray
    w_xy: np.ndarray


def image_distance(D: float, K: float) -> float:
    """Return the distance from an edge (m) beyond which the images are negligible."""
    lam = (K / D) ** 0.25
    return IMAGE_DECAY * math.sqrt(2.0) / lam


class FullFlexibility:
    """Converged static influence matrices of the finite plate, by Levy's method.

    Parameters
    ----------
    D, K : float
        Bending stiffness (N m) and foundation modulus (N/m^3).
    L, B : float
        Plate length and width, m.
    patch_length, patch_width : float
        Patch of every load, m (0: point load along that direction).
    gamma_max : float, optional
        Largest wavenumber ``gn`` kept across the plate, 1/m. Default: large enough for
        the deflection and, with a patch, the curvatures to converge to ~1e-6.
    """

    def __init__(self, D: float, K: float, L: float, B: float, patch_length: float,
                 patch_width: float, gamma_max: float | None = None):
        self.D, self.K, self.L, self.B = float(D), float(K), float(L), float(B)
        self.a, self.b = float(patch_length), float(patch_width)
        self.lam2 = math.sqrt(self.K / self.D)                      # lam^2, 1/m^2
        lam = math.sqrt(self.lam2)
        if gamma_max is None:
            smallest = min([s for s in (self.a, self.b) if s > 0.0], default=0.0)
            gamma_max = max(200.0 * lam, 400.0 / smallest if smallest > 0 else 0.0)
        n_terms = max(1, int(math.ceil(gamma_max * self.B / math.pi)))
        self.gamma = np.arange(1, n_terms + 1) * (math.pi / self.B)
        self.q = np.sqrt(self.gamma ** 2 - 1j * self.lam2)          # Re q > 0
        half = 0.5 * self.gamma * self.b
        self.patch_y = np.sinc(half / math.pi) if self.b > 0 else np.ones_like(self.gamma)
        self.edge_distance = image_distance(self.D, self.K)
        self._cache: dict = {}

    # ----------------------------------------------------------- 1-D closed forms
    def _line(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``W, dW/du, d2W/du2`` of the box load of the line ODE at offsets ``u``.

        ``u`` has shape ``(...,)``; results have shape ``(..., n_terms)``.
        """
        q = self.q
        scale = 1.0 / (2.0 * self.D * self.lam2)
        u = np.asarray(u, dtype=float)[..., None]
        if self.a == 0.0:
            e = np.exp(-q * np.abs(u))
            return ((e / q).imag * scale, (-np.sign(u) * e).imag * scale, (q * e).imag * scale)
        hi, lo = u + 0.5 * self.a, u - 0.5 * self.a
        e_hi, e_lo = np.exp(-q * np.abs(hi)), np.exp(-q * np.abs(lo))
        prim = (np.sign(hi) * (1.0 - e_hi) - np.sign(lo) * (1.0 - e_lo)) / (q * q)
        first = (e_hi - e_lo) / q
        second = -np.sign(hi) * e_hi + np.sign(lo) * e_lo
        scale = scale / self.a
        return prim.imag * scale, first.imag * scale, second.imag * scale

    def _line_at(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_line` at the offsets ``u``, evaluated once per distinct value: a vehicle's
        left and right wheels share their ``x``, so most offsets repeat (a 2-axle truck's
        16 are 3 values). The same elementwise operations on the same values: the results
        are those of ``_line(u)`` bit for bit."""
        values, where = np.unique(u, return_inverse=True)
        return tuple(v[where.reshape(u.shape)] for v in self._line(values))

    def _evaluate(self, x: np.ndarray, y: np.ndarray, images: bool) -> Influence:
        n = len(x)
        xi, xj = x[:, None], x[None, :]
        if n == 0:
            empty = np.zeros((0, 0))
            return Influence(empty, empty, empty, empty, empty, empty)
        if images:
            k_max = int(math.ceil(self.edge_distance / (2.0 * self.L))) + 1
            shifts = 2.0 * self.L * np.arange(-k_max, k_max + 1)
        else:
            shifts = np.zeros(1)
        # direct terms u = xi - xj - 2kL (sign +1), reflected u = xi + xj - 2kL (sign -1)
        direct = (xi - xj)[..., None] - shifts
        W_d, W1_d, W2_d = (v.sum(axis=2) for v in self._line_at(direct))
        if images:
            mirror = (xi + xj)[..., None] - shifts
            W_r, W1_r, W2_r = (v.sum(axis=2) for v in self._line_at(mirror))
            W, W1_i, W1_j, W2 = W_d - W_r, W1_d - W1_r, -W1_d - W1_r, W2_d - W2_r
        else:
            W, W1_i, W1_j, W2 = W_d, W1_d, -W1_d, W2_d
        g = self.gamma
        sin_i, sin_j = np.sin(np.outer(y, g)), np.sin(np.outer(y, g)) * self.patch_y
        cos_i = np.cos(np.outer(y, g)) * g
        across = (2.0 / self.B) * sin_i[:, None, :] * sin_j[None, :, :]     # (n, n, N)
        slope = (2.0 / self.B) * cos_i[:, None, :] * sin_j[None, :, :]
        return Influence(w=(across * W).sum(axis=2),
                         w_xi=(across * W1_i).sum(axis=2),
                         w_xj=(across * W1_j).sum(axis=2),
                         w_xx=(across * W2).sum(axis=2),
                         w_yy=-(across * g ** 2 * W).sum(axis=2),
                         w_xy=(slope * W1_i).sum(axis=2))

    # ----------------------------------------------------------------- public
    def at(self, x: np.ndarray, y: np.ndarray) -> Influence:
        """Return the influence matrices of the loads at ``(x, y)`` (m), cached.

        Away from the plate's ends (farther than :func:`image_distance`) the flexibility
        depends on the loads' separations along x only; the key is then the quantised
        separations, so a vehicle moving as a rigid body computes it once.
        """
        x = np.asarray(x, dtype=float)
        yq = np.round(np.asarray(y, dtype=float) / QUANTUM) * QUANTUM
        near_end = bool(np.any(np.minimum(x, self.L - x) < self.edge_distance))
        if near_end:
            pos = np.round(x / QUANTUM) * QUANTUM
            key = ("edge", pos.tobytes(), yq.tobytes())
        else:
            pos = np.round((x - x[0]) / QUANTUM) * QUANTUM
            key = ("interior", pos.tobytes(), yq.tobytes())
        found = self._cache.get(key)
        if found is None:
            if len(self._cache) >= CACHE_SIZE:
                self._cache.clear()
            found = self._cache[key] = self._evaluate(pos, yq, near_end)
        return found


#: below this speed (m/s) the steady moving-load state is not reached in the time a load
#: dwells on a point; the viscous extra is then left out (glassy residual)
V_MIN = 0.5


def _k_nodes(k_max: float = 60.0):
    """Gauss-Legendre nodes and weights on [1e-5, k_max] 1/m: geometric below 1, 0.5 wide above."""
    edges = np.concatenate((np.geomspace(1e-5, 1.0, 31), np.arange(1.5, k_max + 0.25, 0.5)))
    g, wg = np.polynomial.legendre.leggauss(8)
    lo, hi = edges[:-1, None], edges[1:, None]
    k = (0.5 * (hi - lo) * g + 0.5 * (hi + lo)).ravel()
    w = (0.5 * (hi - lo) * wg).ravel()
    return k, w


class ViscousExtra:
    """Extra static flexibility of the modes left out from the topping's relaxation, for
    loads moving at a constant speed (steady state in the moving frame).

    A mode of wavenumber ``k`` along the road under a load moving at ``v`` is forced at
    ``omega = k v``; quasi-statically it answers with the complex stiffness
    ``D*(omega) kappa^4 + K``, ``D* = D - D_top + D_top E*(omega)/E1`` and the Burgers
    complex modulus ``E*(omega) = sum_j c_j i omega / (lambda_j + i omega)`` (the internal
    variables of MODEL.md at frequency omega). The deflection at offset ``u`` from the
    load is ``(1/pi) int_0^inf Re[H(k v) exp(-i k u)] sinc(k a/2) dk`` for each ``gamma_n``;
    this class integrates the difference to the elastic ``H`` numerically (the elastic part
    is :class:`FullFlexibility`'s closed form) and leaves out the retained modes'
    region ``k < (NM + 1/2) pi/L`` for ``n <= NN``.

    Parameters
    ----------
    D, D_top : float
        Bending stiffness of the section and the topping's share, N m.
    K, B : float
        Foundation modulus (N/m^3) and plate width (m).
    burgers : sequence of (rate, modulus)
        ``(lambda_j, c_j)`` of the relaxation function, 1/s and Pa (sum c_j = E1).
    patch_length, patch_width : float
        Patch, m.
    retained : (int, int, float)
        ``(NM, NN, L)``: the retained modes and the plate length.
    gamma_max : float
        Largest ``gamma_n`` kept, 1/m.
    """

    def __init__(self, D, D_top, K, B, burgers, patch_length, patch_width, retained,
                 gamma_max: float = 200.0):
        self.D, self.D_top, self.K, self.B = D, D_top, K, B
        self.rates = np.array([b[0] for b in burgers])
        self.moduli = np.array([b[1] for b in burgers])
        self.E1 = float(self.moduli.sum())
        NM, NN, L = retained
        self.gamma = np.arange(1, int(math.ceil(gamma_max * B / math.pi)) + 1) * (math.pi / B)
        self.patch_y = np.sinc(self.gamma * patch_width / (2 * math.pi))
        k, w = _k_nodes()
        self.k = k
        self.weights = (w * np.sinc(k * patch_length / (2 * math.pi)) / math.pi)[None, :] \
            * np.ones((len(self.gamma), 1))
        self.weights[:NN, k < (NM + 0.5) * math.pi / L] = 0.0
        kap4 = (k[None, :] ** 2 + self.gamma[:, None] ** 2) ** 2
        self.kap4 = kap4
        self.h_elastic = 1.0 / (D * kap4 + K)
        self._cache: dict = {}
        self._weighted: dict = {}

    def _weighted_delta_h(self, v: float) -> np.ndarray:
        """Quadrature-weighted ``H_v - H_elastic``, shape (N_n, N_k), cached per speed."""
        found = self._weighted.get(v)
        if found is None:
            if len(self._weighted) >= CACHE_SIZE:
                self._weighted.clear()
            found = self._weighted[v] = self._delta_h(v) * self.weights
        return found

    def _delta_h(self, v: float) -> np.ndarray:
        omega = self.k * v
        ratio = (self.moduli[:, None] * 1j * omega / (self.rates[:, None] + 1j * omega)).sum(axis=0) / self.E1
        D_star = self.D - self.D_top + self.D_top * ratio
        return 1.0 / (D_star[None, :] * self.kap4 + self.K) - self.h_elastic

    def at(self, x, y, vx) -> Influence:
        """Return the extra influence matrices ``[i, j]`` (load j moving at ``vx[j]``)."""
        x = np.asarray(x, dtype=float)
        rel = np.round((x - x[0]) / QUANTUM) * QUANTUM
        yq = np.round(np.asarray(y, dtype=float) / QUANTUM) * QUANTUM
        vq = np.round(np.asarray(vx, dtype=float) * 1e3) / 1e3
        key = (rel.tobytes(), yq.tobytes(), vq.tobytes())
        found = self._cache.get(key)
        if found is None:
            if len(self._cache) >= CACHE_SIZE:
                self._cache.clear()
            found = self._cache[key] = self._evaluate(rel, yq, vq)
        return found

    def _evaluate(self, x, y, v) -> Influence:
        n = len(x)
        zero = np.zeros((n, n))
        fields = {name: zero.copy() for name in Influence._fields}
        u = x[:, None] - x[None, :]
        sin_i = np.sin(np.outer(y, self.gamma))
        cos_i = np.cos(np.outer(y, self.gamma)) * self.gamma
        sin_j = sin_i * self.patch_y
        g2 = self.gamma ** 2
        along: dict = {}     # (x_j, v_j) -> W0, W1, W2: a left and a right wheel share them
        for j in range(n):
            if abs(v[j]) < V_MIN:
                continue
            key = (float(x[j]), float(v[j]))
            if key not in along:
                dh = self._weighted_delta_h(float(v[j]))                  # (N_n, N_k)
                phase = np.exp(-1j * np.outer(self.k, u[:, j]))           # (N_k, n)
                along[key] = ((dh @ phase).real,                          # (N_n, n_i)
                              (dh @ (-1j * self.k[:, None] * phase)).real,
                              (dh @ (-(self.k[:, None] ** 2) * phase)).real)
            W0, W1, W2 = along[key]
            across = (2.0 / self.B) * sin_i * sin_j[j]                    # (n_i, N_n)
            slope = (2.0 / self.B) * cos_i * sin_j[j]
            fields["w"][:, j] = (across * W0.T).sum(axis=1)
            fields["w_xi"][:, j] = (across * W1.T).sum(axis=1)
            fields["w_xj"][:, j] = -fields["w_xi"][:, j]
            fields["w_xx"][:, j] = (across * W2.T).sum(axis=1)
            fields["w_yy"][:, j] = -(across * g2 * W0.T).sum(axis=1)
            fields["w_xy"][:, j] = (slope * W1.T).sum(axis=1)
        return Influence(**fields)


#: pseudo-modes of the creep of the modes left out (nodes in rho = k_top/k_base)
CREEP_NODES = 3
#: plate stiffness factors e (D = D_base + e D_top) the left-out flexibility is sampled at
#: the forgetting rate of a moving load's creep, a = CREEP_FORGET |v| kappa_b (1/s)
CREEP_FORGET = 0.8
CREEP_SAMPLES = (1.0,) + tuple(0.5 * (1.0 - math.cos(math.pi * (k + 0.5) / 3)) for k in range(3))


class CreepResidual:
    """Burgers creep of the modes left out, as a few pseudo-modes per load.

    Each left-out mode answers quasi-statically (MODEL.md's internal variables with the
    mode's inertia and damping dropped) with the compliance ``1 / (k_b (1 + rho e(s)))`` in
    the Laplace domain: ``k_b = D_b kappa^4 + K`` its elastic part (base and foundation),
    ``rho = D_top kappa^4 / k_b`` in ``[0, D_top/D_b)``, ``e(s) = E*(s)/E1`` the topping's
    normalised Burgers modulus (1 glassy, 0 relaxed). Grouping the modes by ``rho``, the
    left-out flexibility is ``G(e) = sum over modes of w / (1 + rho e)``; it is replaced by
    :data:`CREEP_NODES` pseudo-modes at Gauss-Legendre nodes ``rho_b`` whose weights
    ``W_b`` (influence matrices) are fitted, by least squares, to the flexibility of the
    elastic plate of stiffness ``D_b + e D_top`` at :data:`CREEP_SAMPLES` (the glassy
    ``e = 1`` among them) minus the retained modes' part. Each pseudo-mode and load
    ``j`` carries two internal variables (the two Burgers terms)::

        y = (F_j - X_1 - X_2) / (1 + rho_b)
        X_i' = -(lambda_i + a_j) X_i - lambda_i (c_i/E1) rho_b y

    integrated exactly over a step with ``F_j`` held; ``a_j = |v_j| kappa_b`` forgets the
    history as a load moves on (the material under it is loaded anew; ``kappa_b`` the
    pseudo-mode's wavenumber). What the creep adds to the glassy response is
    ``-sum_b W_b Z_b``, ``Z_b = (X_1 + X_2)/(1 + rho_b)``.

    Parameters
    ----------
    D, D_top : float
        Bending stiffness of the section and the topping's share, N m.
    K, L, B : float
        Foundation modulus (N/m^3), plate length and width (m).
    patch_length, patch_width : float
        Patch of every load, m.
    burgers : sequence of (rate, modulus)
        ``(lambda_i, c_i)`` of the relaxation function, 1/s and Pa (sum c_i = E1).
    dt : float
        Step the internal variables are advanced by, s.
    glassy : FullFlexibility
        The flexibility of ``D`` (the sample ``e = 1``), shared with the model.
    """

    def __init__(self, D, D_top, K, L, B, patch_length, patch_width, burgers, dt, glassy):
        self.D_b, self.D_top, self.K = float(D - D_top), float(D_top), float(K)
        self.rates = np.array([b[0] for b in burgers], dtype=float)
        self.moduli = np.array([b[1] for b in burgers], dtype=float)
        self.E1 = float(self.moduli.sum())
        rho_max = self.D_top / self.D_b
        x, _ = np.polynomial.legendre.leggauss(CREEP_NODES)
        self.rho = 0.5 * rho_max * (x + 1.0)
        self.kappa = (K * self.rho / (self.D_top - self.rho * self.D_b)) ** 0.25   # 1/m
        self.samples = np.array(CREEP_SAMPLES)
        design = 1.0 / (1.0 + self.rho[None, :] * self.samples[:, None])
        #: W_b = sum_k P[b, k] (G(e_k) - retained(e_k))
        self.P = np.linalg.pinv(design)
        self.flex = [glassy if e == 1.0 else
                     FullFlexibility(self.D_b + e * self.D_top, K, L, B, patch_length, patch_width)
                     for e in self.samples]
        self.dt = float(dt)
        self._beta = (self.rates[None, :] * self.moduli[None, :] / self.E1
                      * (self.rho / (1.0 + self.rho))[:, None])                 # (N_b, 2)
        self._steps: dict = {}
        self._loads: tuple = (None, None)
        self._weights: dict = {}
        self.L = float(L)
        self.edge_distance = max(f.edge_distance for f in self.flex)

    def initial_state(self, n: int) -> np.ndarray:
        """Internal variables of ``n`` loads at rest, shape ``(CREEP_NODES, 2, n)``, N."""
        return np.zeros((CREEP_NODES, 2, n))

    def _matrix(self, a: float) -> np.ndarray:
        """``A`` of every pseudo-mode for the forgetting rate ``a`` (1/s), (N_b, 2, 2)."""
        A = np.empty((CREEP_NODES, 2, 2))
        A[:, :, 0] = self._beta
        A[:, :, 1] = self._beta
        for i in range(2):
            A[:, i, i] -= self.rates[i] + a
        return A

    def _step_of(self, speed: float):
        """``(Phi, Gamma, A)`` of every pseudo-mode for a load moving at ``speed`` (m/s):
        ``X(t + dt) = Phi X(t) + Gamma F`` exactly with ``F`` held, ``X' = A X - beta F``."""
        found = self._steps.get(speed)
        if found is None:
            # imported here, not at the top: scipy.linalg costs 0.38 s of import in every
            # process that loads the pavement (an FMU's, measured), and only the creep
            # residual at a new speed needs it
            from scipy.linalg import expm

            A = np.stack([self._matrix(CREEP_FORGET * speed * self.kappa[b])[b]
                          for b in range(CREEP_NODES)])
            Phi = np.stack([expm(a * self.dt) for a in A])
            Gam = np.stack([np.linalg.solve(A[b], (Phi[b] - np.eye(2)) @ -self._beta[b])
                            for b in range(CREEP_NODES)])
            if len(self._steps) >= CACHE_SIZE:
                self._steps.clear()
            found = self._steps[speed] = (Phi, Gam, A)
        return found

    @staticmethod
    def _speed(v) -> float:
        return float(np.round(abs(float(v)) * 1e3) / 1e3)

    def _per_load(self, vx: np.ndarray) -> tuple:
        """``(Phi, Gamma, A)`` stacked per load, shapes (n, N_b, 2, 2), (n, N_b, 2), ...
        (the last speeds' kept: the step and the outputs ask for the same)."""
        key = vx.tobytes()
        if self._loads[0] != key:
            parts = [self._step_of(self._speed(v)) for v in vx.tolist()]
            self._loads = (key, tuple(np.stack([part[i] for part in parts]) for i in range(3)))
        return self._loads[1]

    def step(self, X: np.ndarray, force: np.ndarray, vx: np.ndarray) -> np.ndarray:
        """Advance the internal variables by one step with the loads ``force`` (N) held,
        the loads moving at ``vx`` (m/s); returns the new array."""
        Phi, Gam, _ = self._per_load(vx)
        Xj = X.transpose(2, 0, 1)[..., None]                           # (n, N_b, 2, 1)
        return ((Phi @ Xj)[..., 0] + Gam * force[:, None, None]).transpose(1, 2, 0)

    def Z(self, X: np.ndarray) -> np.ndarray:
        """``Z_b = (X_1 + X_2)/(1 + rho_b)`` of every load, N, shape (N_b, n)."""
        return X.sum(axis=1) / (1.0 + self.rho)[:, None]

    def Z_rate(self, X: np.ndarray, force: np.ndarray, vx: np.ndarray) -> np.ndarray:
        """``dZ_b/dt`` (N/s) from the state and the held loads, shape (N_b, n)."""
        _, _, A = self._per_load(vx)
        rate = ((A @ X.transpose(2, 0, 1)[..., None])[..., 0].transpose(1, 2, 0)
                - self._beta[:, :, None] * force[None, None, :])
        return rate.sum(axis=1) / (1.0 + self.rho)[:, None]

    def full_weights(self, x: np.ndarray, y: np.ndarray) -> list:
        """``sum_k P[b, k] G(e_k)`` of the whole plate at the loads, one Influence per b
        (the retained modes' part is taken off modally by the caller), cached.

        The key is :meth:`FullFlexibility.at`'s with the largest image distance of the
        samples, so it determines every sample's own key (bit-identical after a restore).
        """
        x = np.asarray(x, dtype=float)
        yq = np.round(np.asarray(y, dtype=float) / QUANTUM) * QUANTUM
        near_end = bool(np.any(np.minimum(x, self.L - x) < self.edge_distance))
        origin = 0.0 if near_end else x[0]
        key = (near_end, (np.round((x - origin) / QUANTUM) * QUANTUM).tobytes(), yq.tobytes())
        found = self._weights.get(key)
        if found is None:
            samples = [f.at(x, y) for f in self.flex]
            found = [Influence(*(sum(self.P[b, k] * getattr(samples[k], name)
                                     for k in range(len(samples))) for name in Influence._fields))
                     for b in range(CREEP_NODES)]
            if len(self._weights) >= CACHE_SIZE:
                self._weights.clear()
            self._weights[key] = found
        return found

    def retained_compliance(self, k_linear: np.ndarray, k_top: np.ndarray) -> np.ndarray:
        """``C_b = sum_k P[b, k] / k(e_k)`` of the retained modes, (N_b, NM, NN), m/N;
        ``k(e) = k_linear - (1 - e) k_top``."""
        return np.stack([sum(self.P[b, k] / (k_linear - (1.0 - e) * k_top)
                             for k, e in enumerate(self.samples)) for b in range(CREEP_NODES)])
