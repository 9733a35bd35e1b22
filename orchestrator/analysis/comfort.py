"""Ride comfort per ISO 2631-1:1997: Wk weighting, weighted rms, crest factor, VDV, comfort band.

Frequency weighting Wk (vertical whole-body vibration, seated/standing/recumbent z axis),
ISO 2631-1 Annex A, as the product of four analogue filters (``s = j 2 pi f``,
``w_i = 2 pi f_i``):

* band limiting, high-pass  ``H_h = s^2 / (s^2 + w1 s / Q1 + w1^2)``,
* band limiting, low-pass   ``H_l = w2^2 / (s^2 + w2 s / Q1 + w2^2)``, ``Q1 = 1/sqrt(2)``,
* acceleration-velocity transition
  ``H_t = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)``,
* upward step ``H_s = (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2) * (w5/w6)^2``,

with f1 = 0.4, f2 = 100, f3 = f4 = 12.5, Q4 = 0.63, f5 = 2.37, Q5 = 0.91, f6 = 3.35,
Q6 = 0.91 (Hz). The standard's Table 3 values of Wk (e.g. 0.482 at 1 Hz, 1.054 at 6.3 Hz)
follow from these filters (see the tests).

Input signals are accelerations in m/s^2 sampled uniformly at ``fs`` Hz.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

__all__ = [
    "WK_PARAMETERS", "COMFORT_BANDS", "wk_zpk", "wk_transfer", "wk_magnitude", "weight_wk",
    "rms", "weighted_rms", "crest_factor", "vdv", "comfort_band", "comfort_label",
    "RideComfort", "ride_comfort",
]

#: ISO 2631-1 Table A.2 parameters of Wk (Hz and dimensionless Q).
WK_PARAMETERS = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91,
                     f6=3.35, Q6=0.91)

#: ISO 2631-1 Annex C.2.3 (public transport comfort): (lower, upper, label), m/s^2 rms.
#: The ranges overlap in the standard; ``upper`` of the last is open.
COMFORT_BANDS = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)


def _quadratic_roots(a2, a1, a0):
    return np.roots([a2, a1, a0]).astype(complex)


def wk_zpk(params: dict | None = None):
    """Return the analogue Wk filter as zeros, poles and gain (in rad/s).

    Parameters
    ----------
    params : dict, optional
        Overrides of :data:`WK_PARAMETERS`.

    Returns
    -------
    z, p : ndarray of complex
        Zeros (4) and poles (8) in the s plane, rad/s.
    k : float
        Gain, so that ``H(s) = k prod(s - z) / prod(s - p)``.
    """
    q = dict(WK_PARAMETERS, **(params or {}))
    w1, w2, w3, w4, w5, w6 = (2 * math.pi * q[f"f{i}"] for i in range(1, 7))
    q1 = 1.0 / math.sqrt(2.0)
    zeros, poles, gain = [], [], 1.0
    # high-pass: s^2 / (s^2 + w1/Q1 s + w1^2)
    zeros += [0.0, 0.0]
    poles += list(_quadratic_roots(1.0, w1 / q1, w1 ** 2))
    # low-pass: w2^2 / (s^2 + w2/Q1 s + w2^2)
    poles += list(_quadratic_roots(1.0, w2 / q1, w2 ** 2))
    gain *= w2 ** 2
    # transition: (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2) = (w4^2/w3) (s + w3) / (s^2 + ...)
    zeros += [-w3]
    poles += list(_quadratic_roots(1.0, w4 / q["Q4"], w4 ** 2))
    gain *= w4 ** 2 / w3
    # upward step: (s^2 + w5/Q5 s + w5^2)/w5^2 / ((s^2 + w6/Q6 s + w6^2)/w6^2) * (w5/w6)^2
    zeros += list(_quadratic_roots(1.0, w5 / q["Q5"], w5 ** 2))
    poles += list(_quadratic_roots(1.0, w6 / q["Q6"], w6 ** 2))
    gain *= (w6 ** 2 / w5 ** 2) * (w5 / w6) ** 2
    return np.array(zeros, dtype=complex), np.array(poles, dtype=complex), float(gain)


def wk_transfer(f, params: dict | None = None):
    """Return the complex Wk response ``H(j 2 pi f)``.

    Parameters
    ----------
    f : array_like
        Frequency, Hz (>= 0).

    Returns
    -------
    ndarray of complex, shape of ``f``
    """
    z, p, k = wk_zpk(params)
    s = 2j * math.pi * np.asarray(f, dtype=float)
    num = np.ones_like(s) * k
    for zi in z:
        num = num * (s - zi)
    den = np.ones_like(s)
    for pi in p:
        den = den * (s - pi)
    return num / den


def wk_magnitude(f, params: dict | None = None):
    """Return ``|Wk(f)|`` (dimensionless), same shape as ``f`` (Hz)."""
    return np.abs(wk_transfer(f, params))


def weight_wk(a, fs: float, method: str = "bilinear", params: dict | None = None):
    """Apply the Wk weighting to an acceleration record.

    Parameters
    ----------
    a : array_like, shape (n,)
        Acceleration, m/s^2, sampled at ``fs``.
    fs : float
        Sampling rate, Hz.
    method : {"bilinear", "fft"}
        ``"bilinear"``: the analogue filter mapped by the bilinear transform
        (``scipy.signal.bilinear_zpk``) and run causally as second-order sections from
        rest; frequency warping ``f_a = fs/pi tan(pi f/fs)`` is below 0.1 % up to 16 Hz
        at ``fs >= 1 kHz`` (use ``fs >= ~500 Hz``; the 0.4 Hz high-pass needs a few
        seconds to settle, so discard the start when computing rms).
        ``"fft"``: multiply the DFT by ``H(j 2 pi f)`` (exact magnitude at the DFT
        frequencies, circular, no start transient but wrap-around at the ends).

    Returns
    -------
    ndarray, shape (n,)
        Weighted acceleration ``a_w(t)``, m/s^2.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 1:
        raise ValueError("a must be one-dimensional")
    if not fs > 0:
        raise ValueError(f"fs must be positive, got {fs!r}")
    if method == "bilinear":
        z, p, k = wk_zpk(params)
        zd, pd, kd = signal.bilinear_zpk(z, p, k, fs)
        sos = signal.zpk2sos(zd, pd, kd)
        return signal.sosfilt(sos, a)
    if method == "fft":
        n = a.size
        f = np.fft.rfftfreq(n, 1.0 / fs)
        return np.fft.irfft(np.fft.rfft(a) * wk_transfer(f, params), n)
    raise ValueError(f"method must be 'bilinear' or 'fft', got {method!r}")


def rms(x) -> float:
    """Return the root-mean-square of ``x`` (units of ``x``)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def weighted_rms(a, fs: float, *, discard: float = 0.0, method: str = "bilinear") -> float:
    """Return the Wk-weighted rms acceleration ``a_w`` (ISO 2631-1 eq. 1), m/s^2.

    Parameters
    ----------
    a : array_like, shape (n,)
        Unweighted acceleration, m/s^2.
    fs : float
        Sampling rate, Hz.
    discard : float
        Seconds removed from the start of the *weighted* signal (filter transient).
    method : str
        See :func:`weight_wk`.
    """
    aw = weight_wk(a, fs, method)
    return rms(aw[int(round(discard * fs)):])


def crest_factor(aw) -> float:
    """Return ``max |a_w| / rms(a_w)`` of a weighted acceleration (dimensionless)."""
    aw = np.asarray(aw, dtype=float)
    r = rms(aw)
    return float(np.max(np.abs(aw)) / r) if r > 0 else math.nan


def vdv(aw, fs: float) -> float:
    """Return the fourth-power vibration dose value ``(integral a_w^4 dt)^(1/4)``, m/s^1.75.

    ISO 2631-1 eq. 5 (rectangle rule at the sampling interval ``1/fs``).
    """
    aw = np.asarray(aw, dtype=float)
    return float((np.sum(aw ** 4) / fs) ** 0.25)


def comfort_band(a_w: float) -> tuple[str, ...]:
    """Return the ISO 2631-1 Annex C comfort label(s) of a weighted rms value, m/s^2.

    The standard's ranges overlap (e.g. 0.5-0.63 is both "a little uncomfortable" and
    "fairly uncomfortable"); every matching label is returned, mildest first.
    Boundaries: a value equal to a range's upper limit belongs to the next range only
    (``lower <= a_w < upper``).
    """
    a_w = float(a_w)
    if not a_w >= 0:
        raise ValueError(f"a_w must be >= 0, got {a_w!r}")
    return tuple(label for lo, hi, label in COMFORT_BANDS if lo <= a_w < hi)


def comfort_label(a_w: float) -> str:
    """Return :func:`comfort_band` joined by ``" / "`` (one string for tables)."""
    return " / ".join(comfort_band(a_w))


@dataclass(frozen=True)
class RideComfort:
    """Summary of :func:`ride_comfort` (SI units)."""

    a_w: float              #: Wk-weighted rms, m/s^2
    crest_factor: float     #: max|a_w(t)| / a_w
    vdv: float              #: vibration dose value, m/s^1.75
    duration: float         #: s, of the evaluated part
    vdv_ratio: float        #: VDV / (a_w T^(1/4)); ISO 2631-1 6.3.3: > 1.75 calls for VDV
    use_vdv: bool           #: crest factor > 9 (ISO 2631-1 6.2.1): report VDV as well
    band: tuple             #: comfort_band(a_w)


def ride_comfort(a, fs: float, *, discard: float = 0.0, method: str = "bilinear",
                 crest_limit: float = 9.0) -> RideComfort:
    """Return the ISO 2631-1 ride-comfort figures of a vertical acceleration record.

    Parameters
    ----------
    a : array_like, shape (n,)
        Unweighted vertical acceleration (e.g. the body's ``z_b''``), m/s^2.
    fs : float
        Sampling rate, Hz.
    discard : float
        Seconds dropped from the start of the weighted signal (filter/run transients).
    crest_limit : float
        Crest factor above which the basic rms method is not sufficient (ISO: 9).
    """
    aw = weight_wk(a, fs, method)[int(round(discard * fs)):]
    if aw.size == 0:
        raise ValueError("nothing left after discard")
    r = rms(aw)
    cf = crest_factor(aw)
    dose = vdv(aw, fs)
    duration = aw.size / fs
    ratio = dose / (r * duration ** 0.25) if r > 0 else math.nan
    return RideComfort(a_w=r, crest_factor=cf, vdv=dose, duration=duration, vdv_ratio=ratio,
                       use_vdv=bool(cf > crest_limit), band=comfort_band(r))
