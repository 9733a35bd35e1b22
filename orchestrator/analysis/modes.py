"""Linear natural frequencies and the step stability limit (MODEL.md eq. 9.66).

Arrays in, numbers out: the linearised models come from :mod:`vrcosim.fmus.linear`
(``vehicle_linear``, ``plate_linear``, ``coupled_linear``, gathered beside the models from
their parameters). The vehicle's frequencies come from the Jacobian of its own force
function on a rigid road; the pavement's from its diagonal linear modal stiffness; the
stability limit ``2/omega_max`` from the linearised *coupled* system, whose stiffness
couples the wheels and the plate modes through the tire springs at the contact points at
``t = 0``.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["vehicle_frequencies", "vehicle_mode_labels", "pavement_frequencies",
           "coupled_omega_max", "stability_limit", "modes_report"]

#: above this many degrees of freedom, omega_max comes from inertia bisection (no dense matrix)
DENSE_LIMIT = 800


def vehicle_frequencies(vehicle) -> np.ndarray:
    """Return the undamped linear natural frequencies on a rigid road, Hz, ascending.

    ``vehicle``: a :class:`~vrcosim.fmus.linear.VehicleLinear` (its ``stiffness`` and
    ``mass``)."""
    from scipy.linalg import eigh     # the generalized problem; scipy.linalg: 0.2 s to import

    stiffness = vehicle.stiffness
    stiffness = 0.5 * (stiffness + stiffness.T)
    omega2 = eigh(stiffness, vehicle.mass, eigvals_only=True)
    return np.sqrt(np.clip(omega2, 0.0, None)) / (2.0 * math.pi)


def vehicle_mode_labels(vehicle) -> list[str]:
    """Name each linear mode of :func:`vehicle_frequencies` (same order) by its shape.

    ``vehicle``: a :class:`~vrcosim.fmus.linear.VehicleLinear`. The kinetic-energy share
    of each degree of freedom in the mode shape, ``m_i phi_i^2``: a mode with most of it in
    the body is ``bounce``, ``pitch`` or ``roll`` (the body coordinate with the largest
    share); otherwise ``axle a wheel hop`` for the wheel with the largest share, ``in
    phase`` or ``anti-phase`` when the other wheel of its axle moves as much (at least a
    third of the energy each), ``left``/``right`` otherwise.
    """
    from scipy.linalg import eigh     # the generalized problem; scipy.linalg: 0.2 s to import

    stiffness = vehicle.stiffness
    if vehicle.planar:
        return _planar_mode_labels(vehicle, stiffness)
    mass = vehicle.mass_diagonal
    _, shapes = eigh(0.5 * (stiffness + stiffness.T), np.diag(mass))
    axles = vehicle.axles
    labels = []
    for k in range(shapes.shape[1]):
        phi = shapes[:, k]
        energy = mass * phi ** 2
        energy = energy / energy.sum()
        if energy[:3].sum() > 0.5:
            labels.append(("bounce", "pitch", "roll")[int(np.argmax(energy[:3]))])
            continue
        wheel = int(np.argmax(energy[3:]))
        axle, side = wheel % axles, wheel // axles
        mate = axle + (1 - side) * axles
        if min(energy[3 + wheel], energy[3 + mate]) >= energy[3:].sum() / 3:
            how = "in phase" if phi[3 + wheel] * phi[3 + mate] > 0 else "anti-phase"
        else:
            how = ("left", "right")[side]
        labels.append(f"axle {axle + 1} wheel hop, {how}")
    return labels


def _planar_mode_labels(vehicle, stiffness: np.ndarray) -> list[str]:
    """Labels of a planar or articulated vehicle's modes: the DOF with the largest share
    ``phi_i (M phi)_i`` of the kinetic energy (body: bounce, pitch; articulated: bounce,
    tractor pitch, trailer pitch; else ``axle a wheel hop``)."""
    from scipy.linalg import eigh     # the generalized problem; scipy.linalg: 0.2 s to import

    mass = vehicle.mass
    _, shapes = eigh(0.5 * (stiffness + stiffness.T), mass)
    nb = vehicle.n_body
    names = ("bounce", "tractor pitch", "trailer pitch") if nb == 3 else ("bounce", "pitch")
    labels = []
    for k in range(shapes.shape[1]):
        phi = shapes[:, k]
        energy = phi * (mass @ phi)
        energy = energy / energy.sum()
        if energy[:nb].sum() > 0.5:
            labels.append(names[int(np.argmax(energy[:nb]))])
        else:
            labels.append(f"axle {int(np.argmax(energy[nb:])) + 1} wheel hop")
    return labels


def pavement_frequencies(plate) -> np.ndarray:
    """Return the plate's linear modal frequencies, Hz, ascending (flattened);
    ``plate``: a :class:`~vrcosim.fmus.linear.PlateLinear`."""
    return np.sort(plate.frequencies.ravel())


def _block_diagonal(blocks: list[np.ndarray]) -> np.ndarray:
    """The square ``blocks`` on the diagonal of one matrix (zeros elsewhere)."""
    size = sum(len(b) for b in blocks)
    out = np.zeros((size, size))
    at = 0
    for block in blocks:
        out[at:at + len(block), at:at + len(block)] = block
        at += len(block)
    return out


def coupled_omega_max(system) -> float:
    """Return the largest natural angular frequency of the linearised coupled system, rad/s.

    ``system``: a :class:`~vrcosim.fmus.linear.CoupledLinear`, vehicles on one plate (each
    couples to the plate through its tire springs at its contact points at ``t = 0``).

    The mass-normalised stiffness is ``[[K_v, C], [C^T, D + P]]``: the vehicles' (block
    diagonal), the tire springs' coupling ``C`` (nonzero on the wheels only), the
    pavement's *diagonal* linear modal stiffness ``D`` and the rank-(number of tires) term
    ``P`` of the tire springs on the plate. Up to :data:`DENSE_LIMIT` degrees of freedom it
    is solved densely; above, by inertia bisection (:func:`_largest_eigenvalue`), which
    needs no (NM * NN)^2 matrix.
    """
    if any(c.vehicle.planar for c in system.vehicles):
        return _coupled_omega_max_general(system)
    plate = system.plate
    blocks, masses, phis, k_ts, wheels = [], [], [], [], []
    offset = 0
    for c in system.vehicles:
        k_v = c.vehicle.stiffness
        blocks.append(0.5 * (k_v + k_v.T))
        masses.append(c.vehicle.mass_diagonal)
        phis.append(c.shapes)
        k_ts.append(c.k_t)
        wheels.append(offset + 3 + np.flatnonzero(c.inside))
        offset += len(c.vehicle.mass_diagonal)
    k_v = _block_diagonal(blocks)
    m_v = np.concatenate(masses)
    phi, k_t, wheels = np.vstack(phis), np.concatenate(k_ts), np.concatenate(wheels)
    n_v, n_p = len(m_v), len(plate.k_linear)
    if n_v + n_p <= DENSE_LIMIT:
        k_vp = np.zeros((n_v, n_p))
        k_vp[wheels] = -(k_t[:, None] * phi)          # tire force k_t (z_t - w) on the wheel
        k_pp = np.diag(plate.k_linear) + phi.T @ (k_t[:, None] * phi)
        stiffness = np.block([[k_v, k_vp], [k_vp.T, k_pp]])
        mass = np.concatenate([m_v, np.full(n_p, plate.modal_mass)])
        scale = 1.0 / np.sqrt(mass)
        sym = stiffness * scale[:, None] * scale[None, :]
        lam = np.linalg.eigvalsh(sym)[-1]
        return math.sqrt(max(lam, 0.0))
    lam = _largest_eigenvalue(k_v, m_v, plate.k_linear, plate.modal_mass, phi, k_t, wheels)
    return math.sqrt(max(lam, 0.0))


def _largest_eigenvalue(k_v, m_v, k_diag, modal_mass, phi, k_t, wheels) -> float:
    """Largest eigenvalue of the mass-normalised coupled stiffness by inertia bisection.

    ``M = [[A, C], [C^T, D + F^T K F]]`` with ``A`` the vehicle's (7 x 7), ``D`` diagonal
    (the plate's modes), ``F`` the mode shapes at the ``r`` tires and ``K = diag(k_t)``,
    ``C = W F`` (``W`` puts ``-k_t`` on the wheel rows). Since ``M_jj >= D_j``, the
    largest eigenvalue is at least ``max D``; for ``s > max D`` the number of eigenvalues
    above ``s`` is the number of positive eigenvalues of ``M - s I``, which Haynsworth's
    inertia additivity gives from ``r x r`` and ``7 x 7`` matrices only:
    ``B = E + F^T K F`` (``E = D - s``) has as many as ``-K^-1 - G``, ``G = F E^-1 F^T``,
    and the Schur complement ``A - s - W (G - G (K^-1 + G)^-1 G) W^T`` (Woodbury) adds
    its own. Bisection on that count converges to the eigenvalue to round-off;
    O(NM * NN * r^2) work per count, no (NM * NN)^2 matrix.
    """
    n_v, r = len(m_v), len(k_t)
    s_v = 1.0 / np.sqrt(m_v)
    a = k_v * s_v[:, None] * s_v[None, :]
    d = np.asarray(k_diag, dtype=float) / modal_mass
    f = phi / math.sqrt(modal_mass)                       # (r, n_p)
    w = np.zeros((n_v, r))
    w[wheels, np.arange(r)] = -np.asarray(k_t) * s_v[wheels]
    return _largest_eigenvalue_normalised(a, w, d, f, k_t)


def _largest_eigenvalue_normalised(a, w, d, f, k_t) -> float:
    """:func:`_largest_eigenvalue` on the mass-normalised vehicle stiffness ``a``, the
    normalised coupling ``w`` (``n_v x r``), the plate's ``d`` and shapes ``f``."""
    n_v, r = a.shape[0], len(k_t)
    k_inv = np.diag(1.0 / np.asarray(k_t, dtype=float))
    lam_a = np.linalg.eigvalsh(a)

    def above(sigma: float) -> int:
        """Number of eigenvalues of M above ``sigma`` (``sigma > max d``)."""
        e = d - sigma
        if r == 0:
            return int(np.sum(lam_a > sigma))
        g = (f / e) @ f.T
        g = 0.5 * (g + g.T)
        count = int(np.sum(np.linalg.eigvalsh(-k_inv - g) > 0.0))
        inner = g - g @ np.linalg.solve(k_inv + g, g)
        schur = a - sigma * np.eye(n_v) - w @ inner @ w.T
        return count + int(np.sum(np.linalg.eigvalsh(0.5 * (schur + schur.T)) > 0.0))

    lo = max(float(d.max()), float(lam_a[-1]))
    trace_p = float(np.sum(np.asarray(k_t) * np.sum(f ** 2, axis=1)))
    hi = max(abs(lam_a).max(), float(d.max())) + trace_p + float(np.linalg.norm(w @ f)) + 1.0
    lo_probe = lo * (1.0 + 4.0 * np.finfo(float).eps) + np.finfo(float).tiny
    if above(lo_probe) == 0:
        return lo
    lo = lo_probe
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if above(mid) > 0:
            lo = mid
        else:
            hi = mid
    return hi


def stability_limit(system) -> float:
    """Return the largest stable step ``2/omega_max`` of the quick-direct method, s
    (``system``: a :class:`~vrcosim.fmus.linear.CoupledLinear`)."""
    return 2.0 / coupled_omega_max(system)


def modes_report(system) -> dict:
    """Return ``{"vehicle": [Hz], "pavement": [Hz], "dt_max": s}`` of a
    :class:`~vrcosim.fmus.linear.CoupledLinear` of one vehicle on the plate."""
    return {
        "vehicle": [float(f) for f in vehicle_frequencies(system.vehicles[0].vehicle)],
        "pavement": [float(f) for f in pavement_frequencies(system.plate)],
        "dt_max": stability_limit(system),
    }


def _coupled_omega_max_general(system) -> float:
    """:func:`coupled_omega_max` for vehicles with a full mass matrix or shared wheel DOFs
    (planar, articulated): each vehicle mass-normalised by its Cholesky factor
    ``M = L L^T`` (``a = L^-1 K L^-T``), the tire springs coupling the plate through the
    wheel map ``W`` (``z_t = W^T q``) as ``-L^-1 W diag(k_t) F``."""
    blocks, couplings, phis, k_ts = [], [], [], []
    for c in system.vehicles:
        k_v = c.vehicle.stiffness
        chol_inv = np.linalg.inv(np.linalg.cholesky(c.vehicle.mass))
        blocks.append(chol_inv @ (0.5 * (k_v + k_v.T)) @ chol_inv.T)
        phis.append(c.shapes)
        k_ts.append(c.k_t)
        couplings.append(-(chol_inv @ c.vehicle.wheel_map[:, c.inside]) * c.k_t[None, :])
    a = _block_diagonal(blocks)
    n_v = a.shape[0]
    w = np.zeros((n_v, sum(len(k) for k in k_ts)))
    row = col = 0
    for block, c in zip(blocks, couplings):
        w[row:row + block.shape[0], col:col + c.shape[1]] = c
        row, col = row + block.shape[0], col + c.shape[1]
    phi, k_t = np.vstack(phis), np.concatenate(k_ts)
    plate = system.plate
    d = plate.k_linear / plate.modal_mass
    f = phi / math.sqrt(plate.modal_mass)
    n_p = len(plate.k_linear)
    if n_v + n_p <= DENSE_LIMIT:
        k_pp = np.diag(d) + f.T @ (k_t[:, None] * f)
        sym = np.block([[a, w @ f], [(w @ f).T, k_pp]])
        lam = np.linalg.eigvalsh(0.5 * (sym + sym.T))[-1]
        return math.sqrt(max(lam, 0.0))
    return math.sqrt(max(_largest_eigenvalue_normalised(a, w, d, f, k_t), 0.0))
