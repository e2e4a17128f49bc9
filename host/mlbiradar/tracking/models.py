"""Motion and measurement models (the Stone Soup split: transition model, measurement model).

State: ``[x, y, z, vx, vy, vz]`` in the radar frame (x right along the azimuth baseline,
y boresight, z up; metres, m/s), reference antenna at the origin.

Measurement of one detection: ``[range, azimuth, elevation, radial velocity]`` with

* range = half the path TX -> target -> reference RX, ``(|p - tx| + |p - ref|) / 2``: the
  beat frequency measures the whole path (``cfg.beat_to_range``), and the TX antenna sits
  ``cfg.tx_position_m`` beside the array, so the monostatic |p| would be biased by up to
  |tx|/2 (0.3 m).  Modelled exactly; track rows report the range from the reference.
* azimuth = atan2(x, y), elevation = asin(z / |p|), from the reference antenna (the
  interferometer measures direction cosines at the array; docs/interfaces.md).
* radial velocity = d/dt of that half path (positive = receding), wrapped by the Doppler
  FFT into [-V_un, V_un): the residual is unwrapped against the prediction.

Angles are carried in radians inside the filters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from ..config import RadarConfig
from .params import TrackerParams

NX = 6  #: state dimension
NZ = 4  #: full measurement dimension (range, azimuth, elevation, radial velocity)
I_R, I_AZ, I_EL, I_RD = 0, 1, 2, 3


# --------------------------------------------------------------------------------------
# motion
# --------------------------------------------------------------------------------------
class ConstantVelocity:
    """Nearly-constant-velocity model driven by continuous white acceleration.

    ``q`` is the spectral density (m^2/s^3) of the horizontal acceleration; the vertical
    one is ``q * q_vertical_scale``.  Continuous-time noise keeps the model the same for
    any frame interval (64- or 256-chirp frames, missed frames).
    """

    def __init__(self, q: float, q_vertical_scale: float = 1.0):
        self.q = float(q)
        self.qv = np.array([q, q, q * q_vertical_scale], dtype=float)

    def matrix(self, dt: float) -> np.ndarray:
        F = np.eye(NX)
        F[0, 3] = F[1, 4] = F[2, 5] = dt
        return F

    def covar(self, dt: float) -> np.ndarray:
        Q = np.zeros((NX, NX))
        d3, d2 = dt ** 3 / 3.0, dt ** 2 / 2.0
        for i in range(3):
            Q[i, i] = d3 * self.qv[i]
            Q[i, i + 3] = Q[i + 3, i] = d2 * self.qv[i]
            Q[i + 3, i + 3] = dt * self.qv[i]
        return Q


def markov_matrix(sojourn_s: Sequence[float], dt: float) -> np.ndarray:
    """IMM mode-transition matrix for a step of dt seconds.

    Model j is left with probability 1 - exp(-dt / sojourn_j), spread evenly over the
    other models.
    """
    n = len(sojourn_s)
    if n == 1:
        return np.ones((1, 1))
    P = np.zeros((n, n))
    for j, s in enumerate(sojourn_s):
        leave = 1.0 - math.exp(-max(dt, 0.0) / s)
        P[j, :] = leave / (n - 1)
        P[j, j] = 1.0 - leave
    return P


# --------------------------------------------------------------------------------------
# measurement
# --------------------------------------------------------------------------------------
@dataclass
class Measurement:
    """One detection turned into a measurement vector with its noise."""

    z: np.ndarray  #: (4,) range m, azimuth rad, elevation rad, radial velocity m/s
    R: np.ndarray  #: (4, 4) noise covariance (diagonal)
    mask: np.ndarray  #: (4,) bool, which components were measured (angles may be NaN)
    snr_db: float
    index: int  #: position of the detection in the frame's list

    @property
    def has_angles(self) -> bool:
        return bool(self.mask[I_AZ] and self.mask[I_EL])


class RadarMeasurementModel:
    """Bistatic range, azimuth, elevation and radial velocity of a Cartesian state."""

    def __init__(self, cfg: RadarConfig, params: TrackerParams):
        self.cfg = cfg
        self.p = params
        self.ref = np.asarray(cfg.rx_positions_m[0], dtype=float)
        self.tx = np.asarray(cfg.tx_position_m, dtype=float)
        self._ref_tx = np.stack([self.ref, self.tx])
        self.v_un = float(cfg.unambiguous_speed_mps)
        lam = cfg.wavelength_m
        h = lam / 2
        # long baselines of the two interferometers (eq. 15 uses the longer one, l2)
        self.l_az = max(cfg.az_spacing_half_wl) * h
        self.l_el = max(cfg.el_spacing_half_wl) * h
        self.lam = lam

    # --- h(x) and its Jacobian ---------------------------------------------------------
    def function(self, x: np.ndarray) -> np.ndarray:
        p, v = x[:3], x[3:]
        a = p - self.ref
        b = p - self.tx
        da, db = math.sqrt(a @ a), math.sqrt(b @ b)
        r = 0.5 * (da + db)
        az = math.atan2(a[0], a[1])
        el = math.asin(max(-1.0, min(1.0, a[2] / da)))
        rd = 0.5 * (a / da + b / db) @ v
        return np.array([r, az, el, rd])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        p, v = x[:3], x[3:]
        a = p - self.ref
        b = p - self.tx
        da, db = math.sqrt(a @ a), math.sqrt(b @ b)
        ua, ub = a / da, b / db
        H = np.zeros((NZ, NX))
        H[I_R, :3] = 0.5 * (ua + ub)
        rho2 = a[0] ** 2 + a[1] ** 2
        rho = math.sqrt(rho2)
        H[I_AZ, 0] = a[1] / rho2
        H[I_AZ, 1] = -a[0] / rho2
        # d asin(z/d)/dp = (e_z d - z u) / (d * rho)
        H[I_EL, :3] = (np.array([0.0, 0.0, 1.0]) * da - a[2] * ua) / (da * rho)
        # d(u.v)/dp = (v - u (u.v)) / d
        H[I_RD, :3] = 0.5 * ((v - ua * (ua @ v)) / da + (v - ub * (ub @ v)) / db)
        H[I_RD, 3:] = 0.5 * (ua + ub)
        return H

    def function_many(self, X: np.ndarray) -> np.ndarray:
        """h(x) of a stack of states X (K, 6) -> (K, 4); the same formulas as function."""
        return self.linearise_many(X, jacobian=False)[0]

    def jacobian_many(self, X: np.ndarray) -> np.ndarray:
        """Jacobians of a stack of states X (K, 6) -> (K, 4, 6); as jacobian."""
        return self.linearise_many(X)[1]

    def linearise_many(self, X: np.ndarray, jacobian: bool = True):
        """(h(X) (K, 4), Jacobians (K, 4, 6) or None) of a stack of states X (K, 6): the
        formulas of function and jacobian, sharing their intermediate terms, with the two
        antennas (reference, TX) stacked so that each term is one array operation."""
        p, v = X[:, :3], X[:, 3:]
        AB = p[:, None, :] - self._ref_tx  # (K, 2, 3): from the reference, from the TX
        dd = np.sqrt(np.einsum("kai,kai->ka", AB, AB))  # (K, 2): da, db
        U = AB / dd[:, :, None]  # unit vectors ua, ub
        g = 0.5 * U.sum(axis=1)  # d range / d p = d radial velocity / d v
        a, da = AB[:, 0], dd[:, 0]
        z = np.empty((len(X), NZ))
        z[:, I_R] = 0.5 * dd.sum(axis=1)
        z[:, I_AZ] = np.arctan2(a[:, 0], a[:, 1])
        z[:, I_EL] = np.arcsin(np.clip(a[:, 2] / da, -1.0, 1.0))
        z[:, I_RD] = np.einsum("ki,ki->k", g, v)
        if not jacobian:
            return z, None
        H = np.zeros((len(X), NZ, NX))
        H[:, I_R, :3] = g
        H[:, I_RD, 3:] = g
        rho2 = np.einsum("ki,ki->k", a[:, :2], a[:, :2])
        H[:, I_AZ, 0] = a[:, 1] / rho2
        H[:, I_AZ, 1] = -a[:, 0] / rho2
        # d asin(z/d)/dp = (e_z d - z u) / (d * rho)
        el = -a[:, 2:3] * U[:, 0]
        el[:, 2] += da
        H[:, I_EL, :3] = el / (da * np.sqrt(rho2))[:, None]
        # d(u.v)/dp = (v - u (u.v)) / d, for both paths
        uv = np.einsum("kai,ki->ka", U, v)
        H[:, I_RD, :3] = 0.5 * ((v[:, None, :] - U * uv[:, :, None]) / dd[:, :, None]).sum(axis=1)
        return z, H

    def residual(self, z: np.ndarray, zp: np.ndarray) -> np.ndarray:
        """z - zp with the azimuth wrapped to (-pi, pi] and the radial velocity unwrapped
        against the prediction (the Doppler FFT folds it into +-V_un)."""
        y = z - zp
        y[..., I_AZ] = (y[..., I_AZ] + math.pi) % (2 * math.pi) - math.pi
        period = 2 * self.v_un
        y[..., I_RD] = y[..., I_RD] - period * np.round(y[..., I_RD] / period)
        return y

    # --- inverse, for initiation ---------------------------------------------------------
    def position_from(self, r_half: float, az: float, el: float) -> np.ndarray:
        """Point at half-path r_half in direction (az, el) seen from the reference."""
        u = np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])
        # (d + |d u - b|) / 2 = r with b = tx - ref: squaring |d u - b| = 2 r - d gives
        # d = (4 r^2 - |b|^2) / (4 r - 2 u.b), exactly
        b = self.tx - self.ref
        d = (4 * r_half ** 2 - b @ b) / (4 * r_half - 2 * (u @ b))
        return self.ref + d * u

    # --- noise ---------------------------------------------------------------------------
    def sigmas(self, snr_db: float, az: float, el: float,
               angle_sigma: Optional[Tuple[float, float]] = None) -> np.ndarray:
        """1-sigma of range (m), azimuth, elevation (rad), radial velocity (m/s)."""
        return np.array(self._sigmas(snr_db, az, el, angle_sigma))

    def _sigmas(self, snr_db: float, az: float, el: float,
                angle_sigma: Optional[Tuple[float, float]] = None) -> Tuple[float, float, float, float]:
        p, cfg = self.p, self.cfg
        snr_db = snr_db if math.isfinite(snr_db) else p.snr_default_db
        snr = 10 ** (snr_db / 10)
        s_r = cfg.range_bin_m * math.sqrt(p.range_k ** 2 / snr + p.range_floor_bins ** 2)
        s_v = cfg.speed_resolution_mps * math.sqrt(p.doppler_k ** 2 / snr + p.doppler_floor_bins ** 2)
        floor = math.radians(p.angle_floor_deg)
        if angle_sigma is not None:
            s_az, s_el = (math.radians(s) for s in angle_sigma)
        else:
            # paper eq. (15): sigma_theta = lambda / (sqrt(SNR) 2 pi l cos(theta)).  The
            # horizontal baseline measures the direction cosine cos(el) sin(az), so the
            # azimuth sigma also grows with 1/cos(el).
            ca = max(math.cos(az), 0.2) if math.isfinite(az) else 1.0
            ce = max(math.cos(el), 0.2) if math.isfinite(el) else 1.0
            base = self.lam / (math.sqrt(snr) * 2 * math.pi)
            s_az = p.angle_crb_scale * base / (self.l_az * ca * ce)
            s_el = p.angle_crb_scale * base / (self.l_el * ce)
        s_az = math.sqrt(s_az ** 2 + floor ** 2)
        s_el = math.sqrt(s_el ** 2 + floor ** 2)
        return s_r, s_az, s_el, s_v

    def measurement(self, det, index: int) -> Measurement:
        """Turn a :class:`mlbiradar.types.Detection` into a Measurement."""
        z, var, mask, snr = self.measurement_arrays(det)
        return Measurement(z=np.array(z), R=np.diag(var), mask=np.array(mask), snr_db=snr, index=index)

    def measurement_arrays(self, det):
        """(z, noise variances, measured mask, SNR dB) of a detection as plain tuples (the
        tracker builds a frame's arrays from these, without a Measurement per detection).
        Unmeasured components (NaN angles) have z = 0 and mask False."""
        az = math.radians(det.azimuth_deg) if det.azimuth_deg is not None else float("nan")
        el = math.radians(det.elevation_deg) if det.elevation_deg is not None else float("nan")
        v = float(det.radial_velocity_mps)
        z = (float(det.range_m), az, el, v)
        mask = tuple(math.isfinite(c) for c in z)
        snr = float(det.snr_db)
        s_r, s_az, s_el, s_v = self._sigmas(snr, az, el, _angle_sigma_of(det))
        notch = self.p.mti_notch_bins * self.cfg.speed_resolution_mps
        if notch > 0 and math.isfinite(v) and abs(v) < notch:
            s_v = math.sqrt(s_v ** 2 + notch ** 2 / 3)
        z = tuple(c if m else 0.0 for c, m in zip(z, mask))
        return z, (s_r ** 2, s_az ** 2, s_el ** 2, s_v ** 2), mask, snr


def _angle_sigma_of(det) -> Optional[Tuple[float, float]]:
    """The angle stage's own uncertainty, when it gives one.

    Accepted forms in det.extra: "angle_sigma_deg" as a number (both axes) or a pair
    (azimuth, elevation); or "azimuth_sigma_deg" and "elevation_sigma_deg".
    """
    ex = getattr(det, "extra", None) or {}
    s = ex.get("angle_sigma_deg")
    if type(s) is tuple and len(s) == 2:  # the angle stage's own form: no array needed
        try:
            sa, se = float(s[0]), float(s[1])
        except (TypeError, ValueError):
            sa = se = math.nan
        if math.isfinite(sa) and math.isfinite(se) and sa > 0 and se > 0:
            return sa, se
    elif s is not None:
        arr = np.atleast_1d(np.asarray(s, dtype=float))
        if arr.size == 1 and math.isfinite(arr[0]) and arr[0] > 0:
            return float(arr[0]), float(arr[0])
        if arr.size == 2 and np.all(np.isfinite(arr)) and np.all(arr > 0):
            return float(arr[0]), float(arr[1])
    sa, se = ex.get("azimuth_sigma_deg"), ex.get("elevation_sigma_deg")
    if sa is not None and se is not None:
        sa, se = float(sa), float(se)
        if math.isfinite(sa) and math.isfinite(se) and sa > 0 and se > 0:
            return sa, se
    return None
