"""Road-friendliness metrics of tyre forces: dynamic load coefficient, fourth-power factor.

Definitions
-----------
* Dynamic load coefficient (Sweatman 1983; Cebon 1999, *Handbook of Vehicle-Road
  Interaction*, ch. 9): ``DLC = std(F) / F_static`` per wheel, the coefficient of
  variation of the wheel load. It is the same whether ``F`` holds the dynamic part only
  or the total load.
* Fourth-power road-damage (road stress) factor: by the AASHO "fourth-power law" the
  damage done by one pass of a load ``P`` scales as ``P^4``; averaged over the loads
  applied along the road (Eisenmann 1975; Cole & Cebon 1988/1992, Cebon 1999 ch. 10)

      Phi = mean(P^4) / F_static^4,   P = max(F_static + F_dyn, 0),

  the damage relative to the same static load applied without dynamics (Phi = 1 for a
  perfectly smooth ride). Negative total loads (a lifted wheel under bilateral contact)
  are clipped to zero: tension does not damage the pavement. For Gaussian dynamic
  loads with coefficient ``s = DLC``, ``Phi = 1 + 6 s^2 + 3 s^4`` (Eisenmann's road stress
  factor; :func:`gaussian_damage_factor`).

This is the time-averaged (equivalently, for constant speed, space-averaged) factor of
one wheel; Cole & Cebon's "weighted stress factor" additionally aggregates the loads of
all axles at each road location and takes a high percentile; not implemented here.

Shapes: ``F`` is ``(n,)`` for one wheel or ``(n, n_wheels)`` (time along axis 0);
``F_static`` is a scalar or ``(n_wheels,)``; forces in N (any consistent unit).
"""
from __future__ import annotations

import numpy as np

__all__ = ["dynamic_load_coefficient", "road_damage_factor", "gaussian_damage_factor",
           "road_damage_summary"]


def _prepare(F, F_static):
    F = np.asarray(F, dtype=float)
    F_static = np.asarray(F_static, dtype=float)
    if F.ndim not in (1, 2):
        raise ValueError(f"F must have shape (n,) or (n, n_wheels), got {F.shape}")
    wheels = F.shape[1] if F.ndim == 2 else 1
    if F_static.ndim > 1 or (F_static.ndim == 1 and F_static.size not in (1, wheels)):
        raise ValueError(f"F_static shape {F_static.shape} does not match F shape {F.shape}")
    if np.any(F_static <= 0):
        raise ValueError("F_static must be positive")
    if F.ndim == 1 and F_static.ndim == 1:
        F_static = F_static.reshape(())
    return F, F_static


def dynamic_load_coefficient(F, F_static):
    """Return ``DLC = std(F) / F_static`` per wheel (dimensionless).

    Parameters
    ----------
    F : array_like, shape (n,) or (n, n_wheels)
        Wheel-load record (dynamic part or total), N.
    F_static : float or array_like, shape (n_wheels,)
        Static wheel load(s), N.

    Returns
    -------
    float or ndarray, shape (n_wheels,)
    """
    F, F_static = _prepare(F, F_static)
    return np.std(F, axis=0) / F_static


def road_damage_factor(F, F_static, *, dynamic: bool = True, exponent: float = 4.0):
    """Return the fourth-power road-damage factor ``mean(P^4) / F_static^4`` per wheel.

    Parameters
    ----------
    F : array_like, shape (n,) or (n, n_wheels)
        Wheel loads, N: the dynamic part (``dynamic=True``, the vehicle model's default
        output) or the total load (``dynamic=False``).
    F_static : float or array_like, shape (n_wheels,)
        Static wheel load(s), N.
    exponent : float
        Damage-law exponent (4 for the fourth-power law).

    Returns
    -------
    float or ndarray, shape (n_wheels,)
        1 for a constant load; > 1 with load fluctuations.
    """
    F, F_static = _prepare(F, F_static)
    total = F + F_static if dynamic else F
    P = np.maximum(total, 0.0) / F_static
    return np.mean(P ** exponent, axis=0)


def gaussian_damage_factor(dlc):
    """Return ``1 + 6 s^2 + 3 s^4``, the fourth-power factor of Gaussian loads with DLC ``s``."""
    s = np.asarray(dlc, dtype=float)
    return 1.0 + 6.0 * s ** 2 + 3.0 * s ** 4


def road_damage_summary(F, F_static, *, dynamic: bool = True) -> dict:
    """Return ``{"dlc", "damage_factor", "gaussian_damage_factor"}`` per wheel (arrays)."""
    dlc = np.atleast_1d(dynamic_load_coefficient(F, F_static))
    return {
        "dlc": dlc,
        "damage_factor": np.atleast_1d(road_damage_factor(F, F_static, dynamic=dynamic)),
        "gaussian_damage_factor": gaussian_damage_factor(dlc),
    }
