"""ISO 8608 random road profiles by harmonic superposition (pure numpy, FMU-safe).

This module is bundled inside ``Vehicle.fmu``: it imports only numpy and the standard
library.

Model
-----
ISO 8608:2016 describes the vertical displacement PSD of a road track (one-sided, in the
spatial frequency ``n``, cycle/m) as

    Gd(n) = Gd(n0) * (n / n0) ** (-w),     n0 = 0.1 cycle/m,  waviness w = 2,

with the geometric-mean values of the classes (units 1e-6 m^3)

    A: 16, B: 64, C: 256, D: 1024, E: 4096, F: 16384, G: 65536, H: 262144

(each class has four times the PSD, i.e. twice the rms, of the previous one).

Synthesis
---------
The band ``[n_min, n_max]`` is split into ``N`` bins (logarithmic by default, so that the
long waves that drive the body modes get as many harmonics as the short ones). Each
bin ``[a_k, b_k]`` contributes one cosine

    r(x) = sum_k A_k cos(2 pi n_k x + phi_k),   A_k = sqrt(2 * integral_{a_k}^{b_k} Gd dn),

with ``phi_k`` uniform on ``[0, 2 pi)`` and, by default (``jitter=True``), ``n_k`` drawn
uniformly inside its bin (this removes the spurious spatial periodicity of equally
spaced lines). Because ``A_k`` is built from the exact integral of ``Gd`` over the bin,
the spatial mean-square of the profile equals

    sigma^2 = sum_k A_k^2 / 2 = integral_{n_min}^{n_max} Gd(n) dn

exactly (up to the finite-length averaging of the cross terms), whatever ``N`` is
(:func:`theoretical_variance` gives that integral in closed form).

Left and right tracks are two independent realisations drawn, in that order, from
``numpy.random.default_rng(seed)``: independent frequencies and phases, hence
uncorrelated in the ensemble sense (the ISO standard defines no left/right coherence).

Default band: 0.011 to 2.83 cycle/m, the range of the ISO 8608 classification
(wavelengths ~91 m down to ~0.35 m); at 20 m/s that is 0.22-57 Hz, which contains the
body (0.76-1.63 Hz) and wheel-hop (12.1-12.6 Hz) modes of the chapter's truck. Shorter
waves are filtered by the tyre contact patch anyway.

Sign: the profile is a zero-mean random field; the vehicle model's convention (positive
downward) can use it as it is.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ISO8608_CLASSES", "N0", "WAVINESS", "N_MIN", "N_MAX", "N_HARMONICS",
    "gd_n0", "psd", "theoretical_variance", "ISO8608Road", "iso8608_road",
]

#: Geometric-mean Gd(n0) of the ISO 8608 classes, m^3 (= m^2 / (cycle/m)).
ISO8608_CLASSES = {
    "A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6,
    "E": 4096e-6, "F": 16384e-6, "G": 65536e-6, "H": 262144e-6,
}
N0 = 0.1            #: reference spatial frequency, cycle/m
WAVINESS = 2.0      #: ISO 8608 waviness w
N_MIN = 0.011       #: default lower band edge, cycle/m
N_MAX = 2.83        #: default upper band edge, cycle/m
N_HARMONICS = 200   #: default number of harmonics per track

_CHUNK = 1 << 20    # max (points x harmonics) evaluated at once, bounds memory


def gd_n0(road_class: str) -> float:
    """Return the geometric-mean ``Gd(n0)`` of an ISO 8608 class, m^3.

    Parameters
    ----------
    road_class : str
        One of ``"A"`` ... ``"H"`` (case-insensitive).
    """
    key = str(road_class).strip().upper()
    if key not in ISO8608_CLASSES:
        raise ValueError(f"road_class must be one of A..H, got {road_class!r}")
    return ISO8608_CLASSES[key]


def psd(n, road_class: str = "C", waviness: float = WAVINESS, n0: float = N0):
    """Return the ISO 8608 displacement PSD ``Gd(n) = Gd(n0) (n/n0)^-w``, m^3.

    Parameters
    ----------
    n : array_like
        Spatial frequency, cycle/m (> 0).
    road_class : str
        ISO 8608 class ``"A"`` ... ``"H"``.
    waviness : float
        Exponent ``w`` (ISO 8608: 2).
    n0 : float
        Reference spatial frequency, cycle/m (ISO 8608: 0.1).

    Returns
    -------
    ndarray
        ``Gd(n)``, same shape as ``n``, m^2/(cycle/m).
    """
    n = np.asarray(n, dtype=float)
    return gd_n0(road_class) * (n / n0) ** (-waviness)


def _psd_integral(a, b, gd0: float, waviness: float, n0: float):
    """Closed-form integral of ``gd0 (n/n0)^-w`` from ``a`` to ``b`` (arrays allowed)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if abs(waviness - 1.0) < 1e-12:
        return gd0 * n0 * np.log(b / a)
    e = 1.0 - waviness
    return gd0 * n0 ** waviness * (b ** e - a ** e) / e


def theoretical_variance(road_class: str = "C", n_min: float = N_MIN, n_max: float = N_MAX,
                         waviness: float = WAVINESS, n0: float = N0) -> float:
    """Return ``integral_{n_min}^{n_max} Gd(n) dn``, the profile variance over the band, m^2.

    For ``w = 2``: ``Gd(n0) n0^2 (1/n_min - 1/n_max)``.
    """
    _check_band(n_min, n_max)
    return float(_psd_integral(n_min, n_max, gd_n0(road_class), waviness, n0))


def _check_band(n_min, n_max):
    if not (n_min > 0 and n_max > n_min and math.isfinite(n_max)):
        raise ValueError(f"need 0 < n_min < n_max, got n_min={n_min!r}, n_max={n_max!r}")


class ISO8608Road:
    """Two independent ISO 8608 tracks (0 = left, 1 = right), evaluated at any ``x``.

    Parameters
    ----------
    road_class : str
        ISO 8608 class ``"A"`` ... ``"H"``.
    seed : int or None
        Seed of ``numpy.random.default_rng``; the same seed gives the same road.
    n_min, n_max : float
        Band of spatial frequencies, cycle/m (defaults 0.011 and 2.83).
    n_harmonics : int
        Number of harmonics per track (default 200).
    spacing : {"log", "linear"}
        Bin spacing over the band.
    jitter : bool
        Draw each harmonic's frequency uniformly inside its bin (default) instead of at
        the bin's (geometric or arithmetic) centre.
    waviness, n0 : float
        PSD exponent ``w`` and reference frequency (ISO 8608: 2 and 0.1 cycle/m).

    Attributes
    ----------
    n : ndarray, shape (2, N)
        Spatial frequency of each harmonic, cycle/m (row = track).
    amplitude : ndarray, shape (2, N)
        Amplitude ``A_k``, m.
    phase : ndarray, shape (2, N)
        Phase ``phi_k``, rad.
    variance : float
        ``integral Gd dn`` over the band, m^2 (equal to ``sum A_k^2 / 2`` of each track).

    Notes
    -----
    Cost of one call for 4 wheels and 200 harmonics: one (4, 200) cosine and sine,
    about 10-20 us. ``x`` values are used as given (no wrapping), in metres.
    """

    def __init__(self, road_class: str = "C", seed: int | None = 0, *, n_min: float = N_MIN,
                 n_max: float = N_MAX, n_harmonics: int = N_HARMONICS, spacing: str = "log",
                 jitter: bool = True, waviness: float = WAVINESS, n0: float = N0):
        _check_band(n_min, n_max)
        n_harmonics = int(n_harmonics)
        if n_harmonics < 1:
            raise ValueError(f"n_harmonics must be >= 1, got {n_harmonics}")
        if spacing == "log":
            edges = np.geomspace(n_min, n_max, n_harmonics + 1)
        elif spacing == "linear":
            edges = np.linspace(n_min, n_max, n_harmonics + 1)
        else:
            raise ValueError(f"spacing must be 'log' or 'linear', got {spacing!r}")
        self.road_class = str(road_class).strip().upper()
        self.seed = seed
        self.n_min, self.n_max = float(n_min), float(n_max)
        self.waviness, self.n0 = float(waviness), float(n0)
        self.spacing, self.jitter = spacing, bool(jitter)
        gd0 = gd_n0(self.road_class)
        lo, hi = edges[:-1], edges[1:]
        bin_power = _psd_integral(lo, hi, gd0, self.waviness, self.n0)
        amp = np.sqrt(2.0 * bin_power)
        rng = np.random.default_rng(seed)
        n_rows, phase_rows = [], []
        for _track in range(2):          # left, then right: independent draws
            if self.jitter:
                u = rng.random(n_harmonics)
                n_rows.append(lo + u * (hi - lo))
            else:
                n_rows.append(np.sqrt(lo * hi) if spacing == "log" else 0.5 * (lo + hi))
            phase_rows.append(rng.uniform(0.0, 2.0 * math.pi, n_harmonics))
        self.edges = edges
        self.n = np.vstack(n_rows)
        self.amplitude = np.vstack([amp, amp])
        self.phase = np.vstack(phase_rows)
        self.variance = float(_psd_integral(n_min, n_max, gd0, self.waviness, self.n0))
        # precomputed for evaluation
        self._k = 2.0 * math.pi * self.n                      # rad/m
        self._ak = self.amplitude * self._k                   # slope amplitudes
        self._rows = {}                                       # track pattern -> rows

    @property
    def rms(self) -> float:
        """Theoretical rms elevation ``sqrt(variance)``, m."""
        return math.sqrt(self.variance)

    def psd(self, n):
        """Return the target PSD ``Gd(n)`` of this road, m^3 (see :func:`psd`)."""
        return psd(n, self.road_class, self.waviness, self.n0)

    def evaluate(self, x, track=0):
        """Return the elevation ``r(x)`` and slope ``dr/dx`` at positions ``x``.

        Parameters
        ----------
        x : array_like, any shape
            Positions along the road, m.
        track : int or array_like of int
            0 (left) or 1 (right); a scalar, or an array broadcastable to ``x``'s shape
            (e.g. ``[0, 0, 1, 1]`` for wheels 1..4 of the vehicle model).

        Returns
        -------
        r : ndarray, shape of ``x``
            Elevation, m.
        drdx : ndarray, shape of ``x``
            Slope, m/m.
        """
        x = np.asarray(x, dtype=float)
        if x.size <= 16:                        # the per-step case: cached gathered rows
            xf = x.ravel()
            key = (x.shape, track if isinstance(track, int) else tuple(np.ravel(track).tolist()))
            rows = self._rows.get(key)
            if rows is None:
                tf = self._tracks(track, x.shape).ravel()
                rows = self._rows[key] = (self._k[tf], self.phase[tf],
                                          self.amplitude[tf], self._ak[tf])
            k, ph, amp, ak = rows
            arg = k * xf[:, None] + ph
            r = np.einsum("ij,ij->i", amp, np.cos(arg))
            s = -np.einsum("ij,ij->i", ak, np.sin(arg))
            return r.reshape(x.shape), s.reshape(x.shape)
        xf, tf = x.ravel(), self._tracks(track, x.shape).ravel()
        step = max(1, _CHUNK // self.n.shape[1])
        r = np.empty(xf.shape)
        s = np.empty(xf.shape)
        for i in range(0, xf.size, step):
            xi, ti = xf[i:i + step], tf[i:i + step]
            arg = self._k[ti] * xi[:, None] + self.phase[ti]
            r[i:i + step] = np.einsum("ij,ij->i", self.amplitude[ti], np.cos(arg))
            s[i:i + step] = -np.einsum("ij,ij->i", self._ak[ti], np.sin(arg))
        return r.reshape(x.shape), s.reshape(x.shape)

    __call__ = evaluate

    @staticmethod
    def _tracks(track, shape):
        tr = np.broadcast_to(np.asarray(track, dtype=np.intp), shape)
        if tr.size and (tr.min() < 0 or tr.max() > 1):
            raise ValueError("track must be 0 (left) or 1 (right)")
        return tr

    def elevation(self, x, track=0):
        """Return ``r(x)`` only, m (see :meth:`evaluate`)."""
        return self.evaluate(x, track)[0]

    def slope(self, x, track=0):
        """Return ``dr/dx`` only, m/m (see :meth:`evaluate`)."""
        return self.evaluate(x, track)[1]

    def __repr__(self):
        return (f"ISO8608Road(road_class={self.road_class!r}, seed={self.seed!r}, "
                f"n_min={self.n_min}, n_max={self.n_max}, n_harmonics={self.n.shape[1]}, "
                f"spacing={self.spacing!r}, jitter={self.jitter})")


def iso8608_road(road_class: str = "C", seed: int | None = 0, **kwargs) -> ISO8608Road:
    """Return an :class:`ISO8608Road` (convenience alias; same arguments)."""
    return ISO8608Road(road_class, seed, **kwargs)
