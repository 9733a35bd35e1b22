"""Nonlinear-dynamics analysis of response records: pure functions of numpy arrays.

* :func:`power_spectrum`, :func:`spectral_peaks`, :func:`line_power_fraction` -- spectra;
* :func:`phase_trajectory` -- ``(x, dx/dt)``;
* :func:`poincare_section`, :func:`excitation_period`, :func:`count_clusters` -- stroboscopic
  Poincare section at the road excitation period ``L0 / v``;
* :func:`largest_lyapunov_wolf` -- Wolf et al. (1985) from a scalar time series;
* :func:`largest_lyapunov_benettin` -- Benettin's two-trajectory method for any stepping
  function (numpy state vectors by default; any state object with user callables);
* :func:`classify_motion` -- "periodic" | "quasi-periodic" | "chaotic".

Units: time in s, frequencies in Hz, exponents in nats per second (natural logarithm;
Wolf et al. quote bits per second: divide by ln 2 to compare).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy import signal
from scipy.interpolate import CubicSpline
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = [
    "power_spectrum", "spectral_peaks", "line_power_fraction", "phase_trajectory",
    "excitation_period", "poincare_section", "count_clusters", "embed",
    "largest_lyapunov_wolf", "LyapunovResult", "largest_lyapunov_benettin",
    "trajectory_scale", "classify_motion",
]


# --------------------------------------------------------------------------- spectra

def power_spectrum(x, fs: float, *, method: str = "welch", nperseg: int | None = None,
                   window: str = "hann", detrend: str | bool = "constant",
                   scaling: str = "density"):
    """Return the one-sided power spectrum of a uniformly sampled signal.

    Parameters
    ----------
    x : array_like, shape (n,)
        Signal (any unit ``U``), uniformly sampled.
    fs : float
        Sampling rate, Hz.
    method : {"welch", "periodogram"}
        ``scipy.signal.welch`` (averaged, 50 % overlap) or ``scipy.signal.periodogram``
        (one window over the whole record: finest resolution ``fs / n``).
    nperseg : int, optional
        Welch segment length. Default: the largest power of two <= n/4 (at least 256,
        at most n), i.e. about 7 averaged segments; resolution ``fs / nperseg``.
    window, detrend, scaling
        Passed to scipy (``scaling="density"``: U^2/Hz; ``"spectrum"``: U^2 per line).

    Returns
    -------
    f : ndarray, shape (m,)
        Frequencies, Hz.
    P : ndarray, shape (m,)
        Power spectral density (U^2/Hz) or power spectrum (U^2).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 8:
        raise ValueError("x must be one-dimensional with at least 8 samples")
    if method == "welch":
        if nperseg is None:
            nperseg = max(256, 1 << int(math.floor(math.log2(max(x.size // 4, 1)))))
        nperseg = int(min(nperseg, x.size))
        return signal.welch(x, fs=fs, window=window, nperseg=nperseg, detrend=detrend,
                            scaling=scaling)
    if method == "periodogram":
        return signal.periodogram(x, fs=fs, window=window, detrend=detrend, scaling=scaling)
    raise ValueError(f"method must be 'welch' or 'periodogram', got {method!r}")


def spectral_peaks(f, P, n: int | None = None, *, min_prominence: float = 1.0,
                   rel_height: float = 1e-8, fmin: float = 0.0, fmax: float | None = None,
                   refine: bool = True):
    """Return the discrete spectral lines of a spectrum, strongest first.

    Peaks are local maxima of ``log10 P`` whose topographic prominence is at least
    ``min_prominence`` decades (1.0 = 10 dB) and whose power is at least
    ``rel_height * max(P)`` (lines more than 80 dB below the strongest are ignored by
    default: numerical noise).

    Parameters
    ----------
    f, P : array_like, shape (m,)
        Frequencies (Hz, uniformly spaced) and power, e.g. from :func:`power_spectrum`.
    n : int, optional
        Keep at most the ``n`` strongest peaks.
    min_prominence : float
        Minimum prominence in decades of ``P``.
    rel_height : float
        Minimum power relative to the maximum of ``P`` in ``[fmin, fmax]``.
    fmin, fmax : float
        Frequency window, Hz (``fmin`` > 0 excludes the DC bin).
    refine : bool
        Refine each peak by a parabola through ``log P`` at the three bins around it
        (sub-bin frequency accuracy for smooth windows).

    Returns
    -------
    fp : ndarray, shape (k,)
        Peak frequencies, Hz, by decreasing power.
    Pp : ndarray, shape (k,)
        Peak powers (units of ``P``).
    """
    f = np.asarray(f, dtype=float)
    P = np.asarray(P, dtype=float)
    sel = f >= fmin
    if fmax is not None:
        sel &= f <= fmax
    idx = np.flatnonzero(sel)
    if idx.size < 3:
        return np.array([]), np.array([])
    Pw = P[idx]
    top = np.max(Pw)
    if not top > 0:
        return np.array([]), np.array([])
    logP = np.log10(np.maximum(Pw, top * 1e-300))
    peaks, _ = signal.find_peaks(logP, prominence=min_prominence,
                                 height=math.log10(top * rel_height))
    fp = f[idx][peaks].copy()
    Pp = Pw[peaks].copy()
    if refine and peaks.size:
        df = f[1] - f[0]
        for k, i in enumerate(peaks):
            if 0 < i < logP.size - 1:
                a, b, c = logP[i - 1], logP[i], logP[i + 1]
                den = a - 2 * b + c
                if den < 0:
                    delta = 0.5 * (a - c) / den
                    fp[k] += delta * df
                    Pp[k] = 10 ** (b - 0.25 * (a - c) * delta)
    order = np.argsort(Pp)[::-1]
    if n is not None:
        order = order[:n]
    return fp[order], Pp[order]


def line_power_fraction(f, P, peak_freqs, halfwidth: float | None = None) -> float:
    """Return the fraction of the spectrum's power within ``+-halfwidth`` of the peaks.

    Near 1 for periodic and quasi-periodic signals (a line spectrum; with a Hann window
    a line spreads over ~4 bins), markedly lower for a chaotic signal (broadband).

    Parameters
    ----------
    f, P : array_like, shape (m,)
        Spectrum (uniform ``f``), e.g. from :func:`power_spectrum`.
    peak_freqs : array_like
        Line frequencies, Hz (e.g. from :func:`spectral_peaks`).
    halfwidth : float, optional
        Half width of the window around each line, Hz; default 3 bins.
    """
    f = np.asarray(f, dtype=float)
    P = np.asarray(P, dtype=float)
    total = P[1:].sum()                          # DC bin excluded
    if not total > 0:
        return math.nan
    hw = 3.0 * (f[1] - f[0]) if halfwidth is None else float(halfwidth)
    mask = np.zeros(f.shape, dtype=bool)
    for fp in np.atleast_1d(peak_freqs):
        mask |= np.abs(f - fp) <= hw
    mask[0] = False
    return float(P[mask].sum() / total)


# --------------------------------------------------------------------------- phase, Poincare

def phase_trajectory(x, fs: float):
    """Return the phase trajectory ``(x, dx/dt)`` of a uniformly sampled signal.

    ``dx/dt`` by second-order central differences (``numpy.gradient``; one-sided at the
    ends). If the model provides the velocity, use it instead.

    Parameters
    ----------
    x : array_like, shape (n,)
        Signal, unit U.
    fs : float
        Sampling rate, Hz.

    Returns
    -------
    x : ndarray, shape (n,)
    xdot : ndarray, shape (n,)
        U/s.
    """
    x = np.asarray(x, dtype=float)
    return x, np.gradient(x, 1.0 / fs, edge_order=2)


def excitation_period(L0: float, v: float) -> float:
    """Return the road excitation period ``L0 / v`` (s) of a sinusoidal profile."""
    if not (L0 > 0 and v > 0):
        raise ValueError("L0 and v must be positive")
    return L0 / v


def poincare_section(t, x, xdot, period: float, phase: float = 0.0, *,
                     t_start: float | None = None, interp: str = "cubic"):
    """Return the stroboscopic Poincare section of ``(x, xdot)`` at a forcing period.

    Strobe times are ``t_k = (k + phase) * period`` (phase referred to ``t = 0``, the
    origin of the excitation ``sin(2 pi v t / L0)``), for every ``t_k`` inside
    ``[max(t[0], t_start), t[-1]]``; ``x`` and ``xdot`` are interpolated there.

    Parameters
    ----------
    t : array_like, shape (n,)
        Increasing times, s.
    x, xdot : array_like, shape (n,)
        Signal and its rate (U and U/s).
    period : float
        Strobe period, s (``L0 / v``; see :func:`excitation_period`).
    phase : float
        Strobe phase as a fraction of the period, in [0, 1).
    t_start : float, optional
        Ignore strobes before this time (transient), s.
    interp : {"cubic", "linear"}
        Interpolation between samples (cubic spline: error O(dt^4)).

    Returns
    -------
    tk, xk, xdotk : ndarray, shape (k,)
        Strobe times (s) and the section's points.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    xdot = np.asarray(xdot, dtype=float)
    if not (t.shape == x.shape == xdot.shape and t.ndim == 1):
        raise ValueError("t, x, xdot must be 1-D arrays of the same length")
    if not period > 0:
        raise ValueError("period must be positive")
    lo = t[0] if t_start is None else max(t[0], t_start)
    k0 = math.ceil(lo / period - phase - 1e-12)
    k1 = math.floor(t[-1] / period - phase + 1e-12)
    tk = (np.arange(k0, k1 + 1) + phase) * period
    tk = tk[(tk >= lo - 1e-12 * period) & (tk <= t[-1] + 1e-12 * period)]
    tk = np.clip(tk, t[0], t[-1])
    if interp == "cubic":
        return tk, CubicSpline(t, x)(tk), CubicSpline(t, xdot)(tk)
    if interp == "linear":
        return tk, np.interp(tk, t, x), np.interp(tk, t, xdot)
    raise ValueError(f"interp must be 'cubic' or 'linear', got {interp!r}")


def count_clusters(points, tol: float) -> int:
    """Return the number of clusters of points closer than ``tol`` (single linkage).

    Parameters
    ----------
    points : array_like, shape (k, d)
        Points, already scaled (dimensionless).
    tol : float
        Linking distance (same scale).
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.shape[0] == 0:
        return 0
    pairs = cKDTree(pts).query_pairs(tol, output_type="ndarray")
    k = pts.shape[0]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(k, k)) \
        if len(pairs) else coo_matrix((k, k))
    return int(connected_components(graph, directed=False)[0])


# --------------------------------------------------------------------------- Lyapunov: Wolf

def embed(x, dim: int, delay: int):
    """Return the delay embedding ``Y_i = (x_i, x_{i+delay}, ..., x_{i+(dim-1) delay})``.

    Returns
    -------
    ndarray, shape (n - (dim-1) delay, dim)
    """
    x = np.asarray(x, dtype=float)
    m = x.size - (dim - 1) * delay
    if dim < 1 or delay < 1 or m < 2:
        raise ValueError("series too short for this embedding")
    return np.stack([x[i * delay:i * delay + m] for i in range(dim)], axis=1)


def largest_lyapunov_wolf(x, fs: float, embedding_dim: int, delay: int, *,
                          evolve: int | None = None, theiler: int | None = None,
                          scale_min: float | None = None, scale_max: float | None = None,
                          max_angle: float = 0.3, return_details: bool = False):
    """Estimate the largest Lyapunov exponent of a scalar time series (Wolf et al. 1985).

    Fixed-evolution-time algorithm (Wolf, Swift, Swinney & Vastano, Physica D 16 (1985)
    285-317, Sec. 4 and the FET program): in the delay embedding, follow the separation
    between a fiducial trajectory and its nearest neighbour for ``evolve`` samples,
    accumulate ``log(d_end / d_start)``; when the evolved separation exceeds
    ``scale_max``, replace the neighbour by a point closer than ``scale_max`` (and farther
    than ``scale_min``) to the fiducial point whose separation vector makes the smallest
    angle with the evolved one (at most ``max_angle``; the constraints are relaxed by
    doubling ``scale_max`` and ``max_angle`` up to three times, and the nearest admissible
    point is taken if none qualifies). The exponent is the accumulated sum divided by the
    elapsed time.

    Parameters
    ----------
    x : array_like, shape (n,)
        Scalar record, uniformly sampled (transient removed).
    fs : float
        Sampling rate, Hz.
    embedding_dim : int
        Embedding dimension ``m`` (at least the attractor's dimension; >= 2 D_0 + 1 is safe).
    delay : int
        Embedding delay, samples (e.g. the first minimum of the mutual information, or a
        quarter of the dominant period).
    evolve : int, optional
        Evolution time between replacements, samples (default ``delay``).
    theiler : int, optional
        Neighbours closer in time than this (samples) are excluded (default
        ``embedding_dim * delay``): temporal neighbours are not attractor neighbours.
    scale_min, scale_max : float, optional
        Replacement distance bounds in the embedding (units of ``x``). Defaults: 0 (plus
        exact duplicates excluded) and 10 % of the embedded attractor's extent
        (``ptp(x)``), Wolf's recommended order of magnitude.
    max_angle : float
        Maximum orientation error accepted at a replacement, rad (Wolf: 0.3).
    return_details : bool
        Also return a dict (number of replacements, elapsed time, running estimate).

    Returns
    -------
    float
        Largest exponent, nats/s (or ``(exponent, details)``).

    Notes
    -----
    Known bias (Wolf et al. 1985, Sec. 6-7; Rosenstein et al. 1993; Eckmann & Ruelle
    1992): the estimate is biased low on strongly stretching attractors because each
    replacement loses part of the orientation along the most expanding direction and
    because separations that approach the attractor's size saturate (folding), and it
    is biased high for noisy or finite, very smooth data (replacement errors add
    spurious growth; a periodic or quasi-periodic signal returns a small positive
    number, not exactly 0). With ~10^4 points and good parameters Wolf et al. report a
    few percent on the Lorenz attractor; with default parameters expect roughly
    +-20 %. Results depend on ``embedding_dim``, ``delay``, ``evolve`` and the scales:
    report them with the exponent and compare with Benettin's method where a model is
    available.
    """
    x = np.asarray(x, dtype=float)
    Y = embed(x, int(embedding_dim), int(delay))
    M = Y.shape[0]
    ev = int(delay if evolve is None else evolve)
    th = int(embedding_dim * delay if theiler is None else theiler)
    if ev < 1 or M < 2 * ev + th + 2:
        raise ValueError("series too short for these parameters")
    extent = float(np.ptp(x))
    if not extent > 0:
        raise ValueError("constant signal")
    smax = 0.1 * extent if scale_max is None else float(scale_max)
    smin = 0.0 if scale_min is None else float(scale_min)
    usable = M - ev                    # candidates need `ev` samples of future
    tree = cKDTree(Y[:usable])

    def admissible(i, cand):
        cand = np.asarray(cand, dtype=np.intp)
        cand = cand[(np.abs(cand - i) > th) & (cand < usable)]
        if cand.size == 0:
            return cand, np.array([])
        d = np.linalg.norm(Y[cand] - Y[i], axis=1)
        ok = (d > smin) & (d > 0)
        return cand[ok], d[ok]

    def nearest(i):
        k = 8
        while True:
            kk = min(k, usable)
            d, c = tree.query(Y[i], k=kk)
            cand, dist = admissible(i, np.atleast_1d(c))
            if cand.size:
                return int(cand[np.argmin(dist)])
            if kk >= usable:
                return -1
            k *= 4

    def replacement(i, sep):
        nsep = np.linalg.norm(sep)
        for relax in range(4):
            radius = smax * 2 ** relax
            angle_max = max_angle * 2 ** relax
            cand, d = admissible(i, tree.query_ball_point(Y[i], radius))
            if cand.size == 0:
                continue
            cosang = (Y[cand] - Y[i]) @ sep / (d * nsep)
            ang = np.arccos(np.clip(cosang, -1.0, 1.0))
            ok = ang <= angle_max
            if np.any(ok):
                sub = np.flatnonzero(ok)
                return int(cand[sub[np.argmin(ang[sub])]])
        return nearest(i)

    i = 0
    j = nearest(i)
    if j < 0:
        raise ValueError("no admissible neighbour found")
    total, elapsed, replacements = 0.0, 0, 0
    running = []
    while i + ev < M and j + ev < M:
        d0 = np.linalg.norm(Y[j] - Y[i])
        i1, j1 = i + ev, j + ev
        d1 = np.linalg.norm(Y[j1] - Y[i1])
        if d0 > 0 and d1 > 0:
            total += math.log(d1 / d0)
            elapsed += ev
            running.append(total / (elapsed / fs))
        i, j = i1, j1
        if i + ev >= M:
            break
        if d1 > smax or d1 == 0 or j + ev >= M:
            jn = replacement(i, Y[j] - Y[i])
            if jn < 0:
                break
            if jn != j:
                replacements += 1
            j = jn
    if elapsed == 0:
        raise ValueError("no evolution step could be made")
    lam = total / (elapsed / fs)
    if return_details:
        return lam, {"replacements": replacements, "elapsed": elapsed / fs,
                     "running": np.array(running), "scale_max": smax, "evolve": ev,
                     "theiler": th}
    return lam


# --------------------------------------------------------------------------- Lyapunov: Benettin

@dataclass
class LyapunovResult:
    """Result of :func:`largest_lyapunov_benettin`."""

    exponent: float                 #: largest exponent, 1/(time unit of dt) (nats)
    times: np.ndarray               #: time of each renormalisation
    running: np.ndarray             #: running estimate sum(log growth) / time
    log_growth: np.ndarray          #: log(d / d0) of each renormalisation interval
    d0: float
    details: dict = field(default_factory=dict)


def trajectory_scale(X, floor: float = 1e-12):
    """Return a per-component scale (std along a trajectory) for :func:`largest_lyapunov_benettin`.

    Parameters
    ----------
    X : array_like, shape (n_samples, n_components)
        Reference trajectory (e.g. displacements, velocities, accelerations, internal
        variables of each DOF, each in its own unit).
    floor : float
        Lower bound relative to the largest scale (components that do not move).

    Returns
    -------
    ndarray, shape (n_components,)
        In the units of each component.
    """
    X = np.asarray(X, dtype=float)
    s = np.std(X, axis=0)
    top = np.max(s) if s.size else 0.0
    return np.maximum(s, floor * top if top > 0 else 1.0)


def largest_lyapunov_benettin(step_fn: Callable[[Any], Any], state0, n_steps: int,
                              dt: float, renorm_every: int = 1, d0: float = 1e-8, *,
                              norm: Callable[[np.ndarray], float] | None = None,
                              scale=None,
                              perturb: Callable[[Any, float], Any] | None = None,
                              distance: Callable[[Any, Any], float] | None = None,
                              rescale: Callable[[Any, Any, float], Any] | None = None,
                              transient: int = 0, seed: int | None = 0,
                              copy: Callable[[Any], Any] | None = None,
                              return_details: bool = False):
    """Largest Lyapunov exponent by Benettin's two-trajectory method.

    Advance a reference and a perturbed copy with the same ``step_fn``; every
    ``renorm_every`` steps measure their distance ``d``, add ``log(d / d0)`` and pull the
    perturbed one back to distance ``d0`` along the current separation
    (Benettin, Galgani, Giorgilli & Strelcyn, Meccanica 15 (1980) 9-20). The exponent
    is the sum divided by the elapsed time ``n_renorm * renorm_every * dt``.

    Parameters
    ----------
    step_fn : callable ``state -> state``
        Advances a state by ``dt`` (a map: ``dt = 1``). It may update its argument in
        place and return it: the two trajectories are always distinct objects. For a
        co-simulation, ``state`` can be any object (e.g. a pair of FMU state snapshots
        together with the master's held inputs); supply ``perturb``, ``distance`` and
        ``rescale`` for it.
    state0 : state
        Initial state (for numpy: array, shape (n,)).
    n_steps : int
        Steps after the transient.
    dt : float
        Time per step (s, or 1 for maps).
    renorm_every : int
        Steps between renormalisations (1 for maps; for flows a few steps, while the
        separation stays in the linear regime).
    d0 : float
        Separation after each renormalisation, in the *scaled* metric.
    norm : callable ``ndarray -> float``, optional
        Norm of the scaled difference vector (default Euclidean). Ignored if
        ``distance`` is given.
    scale : array_like, shape (n,), optional
        Per-component scale (units of each component). Distances are taken on the
        dimensionless ``(a - b) / scale`` so that no DOF dominates through its unit
        (metres against radians against m/s^2 of a previous acceleration against the
        internal variables of the viscoelastic layer). Use e.g. :func:`trajectory_scale`
        of a reference run. Default: 1 for every component (plain Euclidean).
        The limit exponent does not depend on the (finite, non-degenerate) scaling; the
        finite-time estimate and the requirement that ``d0`` be small for every DOF do.
    perturb : callable ``(state, d0) -> state``, optional
        Return a new state at distance ``d0`` from ``state``. Default: a random
        direction (seeded by ``seed``) in the scaled space, ``state + d0 * scale * u``.
    distance : callable ``(a, b) -> float``, optional
        Distance between two states. Default ``norm((a - b) / scale)``.
    rescale : callable ``(ref, other, factor) -> state``, optional
        Return ``ref + factor * (other - ref)`` (a new object, or ``other`` updated in
        place). For a discrete multistep state, *every* part of the state (previous
        accelerations, internal variables) must be rescaled, or the perturbation is
        not a state perturbation.
    transient : int
        Steps of the reference alone before the perturbation is introduced.
    seed : int, optional
        Seed of the default random perturbation direction.
    copy : callable ``state -> state``, optional
        Independent copy of a state (default ``numpy.array(state, copy=True)``); used
        once, to give the perturbation its own object when ``perturb`` returns its
        argument.
    return_details : bool
        Return a :class:`LyapunovResult` instead of the float.

    Returns
    -------
    float or LyapunovResult
        Largest exponent in nats per unit of ``dt``'s time unit.
    """
    n_steps, renorm_every = int(n_steps), int(renorm_every)
    if n_steps < renorm_every or renorm_every < 1:
        raise ValueError("need n_steps >= renorm_every >= 1")
    if not (d0 > 0 and dt > 0):
        raise ValueError("d0 and dt must be positive")
    vector_defaults = perturb is None or distance is None or rescale is None
    if vector_defaults:
        s = None if scale is None else np.asarray(scale, dtype=float)
        nrm = np.linalg.norm if norm is None else norm
    if distance is None:
        def distance(a, b):
            diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
            return float(nrm(diff if s is None else diff / s))
    if rescale is None:
        def rescale(ref, other, factor):
            ref = np.asarray(ref, dtype=float)
            return ref + factor * (np.asarray(other, dtype=float) - ref)
    if perturb is None:
        rng = np.random.default_rng(seed)

        def perturb(state, dist):
            st = np.asarray(state, dtype=float)
            u = rng.standard_normal(st.shape)
            u /= nrm(u)
            return st + dist * (u if s is None else u * s)
    if copy is None:
        def copy(state):
            return np.array(state, dtype=float, copy=True)

    ref = copy(state0)
    for _ in range(int(transient)):
        ref = step_fn(ref)
    other = perturb(copy(ref), d0)
    d_start = distance(ref, other)
    if not d_start > 0:
        raise ValueError("perturb() returned a state at zero distance")
    if abs(d_start - d0) > 1e-6 * d0:            # honour d0 in the caller's metric
        other = rescale(ref, other, d0 / d_start)
    n_renorm = n_steps // renorm_every
    logs = np.empty(n_renorm)
    for r in range(n_renorm):
        for _ in range(renorm_every):
            ref = step_fn(ref)
            other = step_fn(other)
        d = distance(ref, other)
        if not (d > 0 and math.isfinite(d)):
            raise FloatingPointError(f"separation became {d!r} at renormalisation {r}")
        logs[r] = math.log(d / d0)
        other = rescale(ref, other, d0 / d)
    interval = renorm_every * dt
    times = interval * np.arange(1, n_renorm + 1)
    running = np.cumsum(logs) / times
    lam = float(running[-1])
    if return_details:
        return LyapunovResult(exponent=lam, times=times, running=running, log_growth=logs,
                              d0=d0, details={"renorm_every": renorm_every, "dt": dt,
                                              "transient": transient})
    return lam


# --------------------------------------------------------------------------- classification

def classify_motion(poincare_x, poincare_v, scale, *, exponent: float | None = None,
                    period: float | None = None, n_lines: int | None = None,
                    line_fraction: float | None = None, cluster_tol: float = 1e-3,
                    max_period: int = 32, exponent_tol: float = 0.02,
                    min_line_fraction: float = 0.5, return_details: bool = False):
    """Classify a steady response as "periodic", "quasi-periodic" or "chaotic".

    Rules, in order:

    1. **periodic** if the Poincare points (transient removed) form at most
       ``max_period`` clusters of linking distance ``cluster_tol`` (relative to
       ``scale``) and each cluster is visited at least twice on average: a
       period-k orbit strobed at the forcing period gives exactly k points; a torus or a
       chaotic set gives as many distinct points as strobes. ``1e-3`` leaves room for
       integration/interpolation error, which is orders of magnitude smaller for a
       converged periodic orbit, while a quasi-periodic section of ``N`` points has gaps
       ~ 2 pi / N of its size.
    2. **chaotic** if an exponent is given and ``exponent * period > exponent_tol``
       (nats per forcing period; without ``period``, ``exponent > exponent_tol`` in
       nats per unit time). 0.02 nats per period (a perturbation grows e-fold in 50
       periods) is above the small positive values Wolf's method returns on
       quasi-periodic records (see its bias) and below the exponents of genuinely
       chaotic forced oscillators (typically 0.1-1 per period).
    3. **chaotic** if no exponent is given and the spectrum is broadband:
       ``line_fraction < min_line_fraction`` (less than half of the power in discrete
       lines; :func:`line_power_fraction`).
    4. otherwise **quasi-periodic** (non-positive exponent, Poincare points not finite
       -- a closed curve for a two-frequency torus -- and a line spectrum).

    ``n_lines`` (number of spectral lines) is recorded in the details: it is not decisive
    on its own (a periodic nonlinear response has many harmonics), but a periodic
    verdict with fewer than one line, or a chaotic verdict with a line fraction near 1,
    are flagged as ``inconsistent``.

    Parameters
    ----------
    poincare_x, poincare_v : array_like, shape (k,)
        Poincare section points (e.g. from :func:`poincare_section`).
    scale : tuple of float
        Characteristic sizes ``(sx, sv)`` of ``x`` and ``xdot`` (e.g. their std over the
        whole steady record), used to make the points dimensionless.
    exponent : float, optional
        Largest Lyapunov exponent, nats/s.
    period : float, optional
        Forcing (strobe) period, s.
    n_lines, line_fraction : optional
        From :func:`spectral_peaks` and :func:`line_power_fraction`.
    return_details : bool
        Also return a dict with the criteria's values.

    Returns
    -------
    str or (str, dict)
    """
    px = np.asarray(poincare_x, dtype=float)
    pv = np.asarray(poincare_v, dtype=float)
    sx, sv = (float(v) for v in scale)
    if not (sx > 0 and sv > 0):
        raise ValueError("scale must be positive")
    pts = np.column_stack([px / sx, pv / sv])
    n_points = pts.shape[0]
    n_clusters = count_clusters(pts, cluster_tol) if n_points else 0
    lam_per = None
    if exponent is not None:
        lam_per = exponent * period if period is not None else exponent
    periodic = n_points >= 2 and n_clusters <= max_period and n_points >= 2 * n_clusters
    if periodic:
        label = "periodic"
    elif lam_per is not None and lam_per > exponent_tol:
        label = "chaotic"
    elif lam_per is None and line_fraction is not None and line_fraction < min_line_fraction:
        label = "chaotic"
    else:
        label = "quasi-periodic"
    inconsistent = []
    if label == "periodic" and lam_per is not None and lam_per > exponent_tol:
        inconsistent.append("finite Poincare set but positive exponent")
    if label == "chaotic" and line_fraction is not None and line_fraction > 0.95:
        inconsistent.append("positive exponent but a line spectrum")
    if label == "periodic" and n_lines is not None and n_lines < 1:
        inconsistent.append("periodic but no spectral line")
    if not return_details:
        return label
    return label, {"n_points": n_points, "n_clusters": n_clusters,
                   "exponent_per_period": lam_per, "n_lines": n_lines,
                   "line_fraction": line_fraction, "inconsistent": inconsistent}
