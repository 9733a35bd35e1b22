"""Each FMU alone under fmpy reproduces a closed-form result written here independently."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fmuhost import Host

W = (1, 2, 3, 4)


# ---------------------------------------------------------------- pavement
def navier_deflection(P, x0, y0, x, y, L, B, h1, E1, mu1, h2, E2, mu2, K, NM, NN):
    """Static deflection of the simply supported double-layer plate on a Winkler
    foundation under a point load P at (x0, y0), Navier series over NM x NN modes.

    Neutral layer (MODEL.md, eq. 9.26) and the bending stiffnesses (9.28-9.36) from the
    moments of ``z^2`` over each layer, z measured up from the neutral layer::

        w = sum_mn 4 P / (L B) sin(a x0) sin(g y0) sin(a x) sin(g y)
                 / (D_x1 (a^4 + g^4) + 2 (D_y1 + D_xy1) a^2 g^2 + K)
    """
    h0 = (E1 * h1 ** 2 + E2 * (2 * h1 + h2) * h2) / (2 * (E1 * h1 + E2 * h2))
    i_top = (h0 ** 3 - (h0 - h1) ** 3) / 3
    i_base = ((h0 - h1) ** 3 - (h0 - h1 - h2) ** 3) / 3
    e1, e2 = E1 / (1 - mu1 ** 2), E2 / (1 - mu2 ** 2)
    g1, g2 = E1 / (2 * (1 + mu1)), E2 / (2 * (1 + mu2))
    D_x1 = e1 * i_top + e2 * i_base
    D_y1 = mu1 * e1 * i_top + mu2 * e2 * i_base
    D_xy1 = 2 * g1 * i_top + 2 * g2 * i_base
    w = 0.0
    for m in range(1, NM + 1):
        a = m * math.pi / L
        for n in range(1, NN + 1):
            g = n * math.pi / B
            k = D_x1 * (a ** 4 + g ** 4) + 2 * (D_y1 + D_xy1) * a ** 2 * g ** 2 + K
            w += 4 * P / (L * B) * math.sin(a * x0) * math.sin(g * y0) \
                * math.sin(a * x) * math.sin(g * y) / k
    return w


PLATE = dict(L=600.0, B=24.0, h1=0.09, E1=2400e6, mu1=0.35, h2=0.2, E2=1100e6, mu2=0.35,
             K=48e6, NM=3, NN=3)


def test_pavement_settles_to_the_navier_deflection(fmu_paths):
    rho_h = 2.613e3 * 0.09 + 2.083e3 * 0.2
    omega = math.sqrt(PLATE["K"] / rho_h)                 # all low modes: about 43 Hz
    params = {**PLATE, "C": 2.0 * rho_h * omega,            # about critically damped
              "viscoelastic": False, "nonlinear": False}
    P, xc, yc = 5.0e4, 300.0, 12.0
    host = Host(fmu_paths["Pavement"], "pavement").start(params)
    try:
        # load 1 at the centre; loads 2..4 elsewhere, unloaded
        host.set({"F[1]": P, "x[1]": xc, "y[1]": yc,
                  **{f"F[{i}]": 0.0 for i in (2, 3, 4)},
                  **{f"x[{i}]": 250.0 + 10 * i for i in (2, 3, 4)},
                  **{f"y[{i}]": 6.0 + i for i in (2, 3, 4)}})
        w_of = {}
        for t_end in (0.30, 0.35):
            host.step(0.01, round((t_end - host.time) / 0.01))
            assert host.time == pytest.approx(t_end)
            w_of[t_end] = host.get(["w[1]", "w_probe", "w[2]", "wdot[1]"])
        static = navier_deflection(P, xc, yc, xc, yc, **PLATE)
        static2 = navier_deflection(P, xc, yc, 270.0, 8.0, **PLATE)
        # sanity of the series: odd modes only, foundation-dominated, 4 terms of 4P/(LBK)
        assert static == pytest.approx(16 * P / (600.0 * 24.0 * PLATE["K"]), rel=0.05)
        for w1, w_probe, w2, wdot1 in w_of.values():
            assert w1 == pytest.approx(static, rel=1e-6)
            assert w_probe == pytest.approx(static, rel=1e-6)   # probe default: centre
            assert w2 == pytest.approx(static2, rel=1e-6)
            assert abs(wdot1) < 1e-6 * static / 0.01
    finally:
        host.close()


# ---------------------------------------------------------------- vehicle
def _spectrum_peak(signal, dt, f_lo, f_hi):
    x = np.asarray(signal) - np.mean(signal)
    x = x * np.hanning(len(x))
    spec = np.abs(np.fft.rfft(x))
    freqs = np.fft.rfftfreq(len(x), dt)
    band = np.where((freqs >= f_lo) & (freqs <= f_hi))[0]
    k = band[np.argmax(spec[band])]
    a, b, c = np.log(spec[k - 1:k + 2])          # parabolic interpolation of the peak
    return freqs[k] + 0.5 * (a - c) / (a - 2 * b + c) * (freqs[1] - freqs[0])


def test_vehicle_free_response_shows_body_and_wheel_hop_frequencies(fmu_paths):
    # linear, undamped, standing still on a rigid road (w = wdot = 0): the roughness
    # under the tires is a constant step at t = 0, so what follows is a free vibration
    params = {"nonlinear": False, "v": 0.0, "x0": 0.575, "B0": 0.01, "L0": 2.3,
              **{f"c_s[{i}]": 0.0 for i in W}, **{f"c_t[{i}]": 0.0 for i in W}}
    host = Host(fmu_paths["Vehicle"], "vehicle").start(params)
    try:
        host.set({**{f"w[{i}]": 0.0 for i in W}, **{f"wdot[{i}]": 0.0 for i in W}})
        h, n = 0.005, 4000                                 # 20 s, sampled at 200 Hz
        rows = []
        for _ in range(n):
            host.step(h)
            rows.append(host.get(["z_b", "z_t[1]", "z_t[2]", "r[1]"]))
        z_b, z_t1, z_t2, r1 = np.array(rows).T
        assert np.all(r1 == r1[0]) and r1[0] == pytest.approx(0.01)
        # MODEL.md: 0.7562, 0.8098, 1.6303, 12.1137, 12.1357, 12.6053, 12.6492 Hz
        # (20 s record: 0.05 Hz bins, interpolated peaks)
        assert _spectrum_peak(z_b, h, 1.2, 3.0) == pytest.approx(1.6303, abs=0.01)   # bounce
        assert _spectrum_peak(z_b, h, 0.3, 1.2) == pytest.approx(0.8098, abs=0.01)   # pitch
        assert 12.10 <= _spectrum_peak(z_t1, h, 8.0, 20.0) <= 12.16      # front wheel hop
        assert 12.59 <= _spectrum_peak(z_t2, h, 8.0, 20.0) <= 12.67      # rear wheel hop
    finally:
        host.close()
