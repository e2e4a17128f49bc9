"""Phase extraction at detections, with the per-channel calibration applied.

From each Detection we take the complex cube values at its peak cell (``det.channels``,
order ref, az1, az2, el1, el2) -- or, when a fabric delivered only phases, the fabric's
``det.phases_rad`` (aux vs ref) -- remove the calibrated channel gains and phase offsets
and form phi_i = arg(y_i conj(y_ref)), wrapped to (-pi, pi].

Channel SNR.  The detector's ``snr_db`` is the peak cell of the channel-power sum over the
local noise mean, i.e. (signal + noise) / noise of the sum, which for equal-gain channels
is 1 + rho with rho the per-channel SNR; so rho = 10^(snr/10) - 1 (floored).  With
calibrated gains all channels get the same rho scaled by their gain^2.
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ..types import Detection
from .geometry import wrap

RHO_MIN = 0.1


def channel_snr(snr_db, gains: Optional[np.ndarray] = None) -> np.ndarray:
    """(N, 5) linear per-channel SNR from the detections' snr_db (N,)."""
    s = np.atleast_1d(np.asarray(snr_db, float))
    rho = np.maximum(10 ** (s / 10) - 1, RHO_MIN)
    g2 = np.ones(5) if gains is None else np.asarray(gains, float) ** 2 / np.mean(np.asarray(gains, float) ** 2)
    return rho[:, None] * g2[None, :]


def detection_phases(dets: Sequence[Detection], offsets_rad: Optional[np.ndarray] = None,
                     gains: Optional[np.ndarray] = None, channels: Optional[np.ndarray] = None):
    """(phi (N, 4), channels (N, 5) calibrated complex or NaN) for a list of detections.
    channels (N, 5): replacement channel vectors (e.g. main-lobe combined), NaN rows = use
    the detection's own."""
    N = len(dets)
    phi = np.full((N, 4), np.nan)
    chans = np.full((N, 5), np.nan + 0j)
    beta = np.zeros(5) if offsets_rad is None else np.asarray(offsets_rad, float)
    g = np.ones(5) if gains is None else np.asarray(gains, float)
    corr = 1.0 / (g * np.exp(1j * beta))
    if N == 0:
        return phi, chans
    # gather every detection's vector at once (one array, not one small product per detection)
    chs = [d.channels for d in dets]
    try:
        raw = np.array(chs, complex)
        if raw.shape != (N, 5):
            raise ValueError
    except (TypeError, ValueError):
        raw = np.full((N, 5), np.nan + 0j)
        for i, ch in enumerate(chs):
            if ch is not None and len(ch) == 5:
                raw[i] = ch
    if channels is not None:
        use = np.all(np.isfinite(channels), axis=1)
        raw[use] = channels[use]
    good = np.all(np.isfinite(raw), axis=1) & np.any(raw != 0, axis=1)
    y = raw[good] * corr
    chans[good] = y
    phi[good] = np.angle(y[:, 1:] * np.conj(y[:, :1]))
    for i in np.flatnonzero(~good):
        d = dets[i]
        if d.phases_rad is not None and len(d.phases_rad) == 4:
            phi[i] = wrap(np.asarray(d.phases_rad, float) - (beta[1:] - beta[0]))
    return phi, chans


# --- main-lobe combination --------------------------------------------------------------
def _cosine_fit(w: np.ndarray):
    """(a0, a1) of w ~ a0 - a1 cos(2 pi n / N) (the fabric's windows are quantised Hann)."""
    n = np.arange(len(w))
    c = np.cos(2 * np.pi * n / len(w))
    A = np.stack([np.ones(len(w)), -c], 1)
    coef, *_ = np.linalg.lstsq(A, np.asarray(w, float), rcond=None)
    return float(coef[0]), float(coef[1])


def _dirichlet(f: np.ndarray, N: int) -> np.ndarray:
    """sum_n exp(j 2 pi f n / N), n = 0..N-1."""
    f = np.asarray(f, float)
    s = np.sin(np.pi * f / N)
    small = np.abs(s) < 1e-12
    val = np.where(small, N, np.sin(np.pi * f) / np.where(small, 1.0, s))
    return val * np.exp(1j * np.pi * f * (N - 1) / N)


class MainLobe:
    """GLS combination of the 3 x 3 cells around a detection's peak, per channel.

    A tone at fractional offset delta from cell k appears in cell k + l with the windowed
    DFT P(delta - l) = a0 D(delta - l) - a1/2 (D(delta - l - 1) + D(delta - l + 1)) per axis
    (D the Dirichlet kernel, a0/a1 the window's cosine coefficients); white noise becomes
    correlated between cells with rho(l) = sum w^2 e^{-j 2 pi l n/N} / sum w^2.  The 2-D pattern
    and covariance are Kronecker products, and the per-channel amplitude estimate
    a = p^H C^-1 y / p^H C^-1 p recovers the window's processing loss: its SNR is
    G = (p^H C^-1 p) C_00 / |p_0|^2 times that of the peak cell alone (up to ~3 dB for Hann
    in both dimensions).  The phases of a are what the interferometer uses and G scales the
    channel SNR in the estimate and its CRB."""

    def __init__(self, range_window: np.ndarray, doppler_window: np.ndarray):
        self.Nr, self.Nd = len(range_window), len(doppler_window)
        self._Ndr = np.array([self.Nd, self.Nr], float)[:, None, None]
        self.cr = _cosine_fit(range_window)
        self.cd = _cosine_fit(doppler_window)
        l = np.arange(-1, 2)

        def corr(w):
            w2 = np.asarray(w, float) ** 2
            n = np.arange(len(w2))
            lag = l[:, None] - l[None, :]
            rho = (w2[None, None, :] * np.exp(-2j * np.pi * lag[..., None] * n / len(w2))).sum(-1) / w2.sum()
            return rho

        self.Cr = corr(range_window)
        self.Cd = corr(doppler_window)
        self.C = np.kron(self.Cd, self.Cr)
        self.Cinv = np.linalg.inv(self.C)  # constant: inverted once, not per detection

    def pattern(self, delta, N: int, c) -> np.ndarray:
        """(..., 3) windowed-DFT values of a tone at offset delta (...,) in cells -1, 0, 1."""
        a0, a1 = c
        # one Dirichlet evaluation at the five offsets delta - (-2 .. 2) serves all three
        # cells' terms D(delta - l) and D(delta - l -+ 1)
        D = _dirichlet(np.asarray(delta, float)[..., None] - np.arange(-2, 3), N)
        return a0 * D[..., 1:4] - a1 / 2 * (D[..., 2:5] + D[..., 0:3])

    def combine_many(self, patches: np.ndarray, dd: np.ndarray, dr: np.ndarray):
        """Vectorised combine: patches (N, 5, 3, 3) -> amplitudes (N, 5), gains (N,)."""
        # both axes' patterns from one Dirichlet evaluation (as pattern(), stacked)
        D = _dirichlet(np.stack([np.asarray(dd, float), np.asarray(dr, float)])[..., None] - np.arange(-2, 3),
                       self._Ndr)
        (a0d, a1d), (a0r, a1r) = self.cd, self.cr
        pd = a0d * D[0, :, 1:4] - a1d / 2 * (D[0, :, 2:5] + D[0, :, 0:3])  # (N, 3)
        pr = a0r * D[1, :, 1:4] - a1r / 2 * (D[1, :, 2:5] + D[1, :, 0:3])
        p = (pd[:, :, None] * pr[:, None, :]).reshape(-1, 9)  # kron per row
        Ci_p = p @ self.Cinv.T
        den = np.sum(p.conj() * Ci_p, axis=1).real
        y = patches.reshape(patches.shape[0], patches.shape[1], 9)
        a = np.einsum("ncj,nj->nc", y, Ci_p.conj()) / den[:, None]
        G = den * self.C[4, 4].real / np.abs(p[:, 4]) ** 2
        return a, G

    def combine(self, patch: np.ndarray, dd: float, dr: float):
        """patch (5, 3, 3) [channel, Doppler -1..1, range -1..1]; dd, dr fractional offsets.
        Returns (amplitudes (5,), gain G)."""
        p = np.kron(self.pattern(dd, self.Nd, self.cd), self.pattern(dr, self.Nr, self.cr))
        Ci_p = self.Cinv @ p
        den = np.vdot(p, Ci_p).real
        y = patch.reshape(patch.shape[0], 9)
        a = (y @ Ci_p.conj()) / den
        G = den * self.C[4, 4].real / abs(p[4]) ** 2
        return a, float(G)
