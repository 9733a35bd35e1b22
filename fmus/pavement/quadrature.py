"""Exact quadrature of trigonometric polynomials on ``[0, L]``.

The Galerkin projection of the pavement's nonlinear terms integrates products of the
mode shapes ``sin(m pi x / L)`` and ``cos(m pi x / L)``. Such a product is a finite
trigonometric sum of one parity:

* an even number of sine factors (any number of cosines) gives a pure *cosine* series
  ``sum_k a_k cos(k pi x / L)``;
* an odd number of sine factors gives a pure *sine* series ``sum_k b_k sin(k pi x / L)``.

On the uniform grid ``x_j = j L / N`` (``j = 0..N``):

* the trapezoidal rule is exact for ``cos(k pi x / L)`` for every ``k < 2 N``;
* the "sine weights" of :func:`sine_weights` (the DST-I interpolant integrated exactly)
  are exact for ``sin(k pi x / L)`` for every ``1 <= k <= N - 1``.

So with ``N >= 3 M + 1`` intervals both rules are exact for the quadratic (three sine
factors, ``k <= 3M``) and cubic (four factors, ``k <= 4M``) nonlinear terms of ``M`` modes.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["grid", "cosine_weights", "sine_weights", "intervals_for"]


def intervals_for(n_modes: int, factor: int = 1) -> int:
    """Return the number of grid intervals that makes the projection of ``n_modes`` exact.

    Parameters
    ----------
    n_modes : int
        Highest mode number along this axis.
    factor : int
        Refinement factor (>= 1); 1 is already exact, larger values only test that claim.
    """
    if n_modes < 1 or factor < 1:
        raise ValueError(f"`n_modes` and `factor` must be >= 1, got {n_modes} and {factor}")
    return factor * (3 * n_modes + 1)


def grid(length: float, n_intervals: int) -> np.ndarray:
    """Return the ``n_intervals + 1`` nodes ``j * length / n_intervals``, m."""
    return np.arange(n_intervals + 1) * (length / n_intervals)


def cosine_weights(length: float, n_intervals: int) -> np.ndarray:
    """Trapezoidal weights on :func:`grid`, exact for ``cos(k pi x / L)``, ``k < 2N``."""
    weights = np.full(n_intervals + 1, length / n_intervals)
    weights[0] *= 0.5
    weights[-1] *= 0.5
    return weights


def sine_weights(length: float, n_intervals: int) -> np.ndarray:
    """Weights on :func:`grid` exact for ``sin(k pi x / L)``, ``1 <= k <= N - 1``.

    The interior samples determine the sine coefficients ``b_k`` by the DST-I, and
    ``int_0^L sin(k pi x / L) dx = L (1 - (-1)^k) / (k pi)``; the weights are that linear
    functional written out. Endpoint weights are zero (every sine vanishes there).
    """
    n = n_intervals
    k = np.arange(1, n)
    theta = np.arange(n + 1) * (math.pi / n)
    integral_of_mode = (1.0 - (-1.0) ** k) / k  # int_0^pi sin(k theta) d theta
    weights = (2.0 / n) * np.sin(np.outer(theta, k)) @ integral_of_mode
    weights[0] = weights[-1] = 0.0
    return weights * (length / math.pi)
