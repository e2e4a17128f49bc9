"""Static-clutter cancellation in a gate's slow time, before the micro-Doppler analysis.

Ground clutter (and the receiver's leakage) returns at 0 m/s.  When it shares the range
gate of a moving target it is a tone at 0 Doppler that can be far stronger than the body
(``make demo``'s ``azimuth_test``: 55 dB over noise in the first frames): it and its window
sidelobes fill the near/far bands the features measure (near_rel_db +13.5, far_rel_db
+19.8 dB over the body), which the classifier never saw.  Leaving the zero-Doppler bins
out of the sums does not help: a Hann window's sidelobes of a 55 dB line still fill the
near band.  Removing the line itself does: within one frame a static return is the same
complex value on every chirp, so in the slow time it is ``c * s`` with ``s`` the window
already applied to the slow time (all ones for the range-gate tap, Hann when the slow time
is recovered from the cube by ``gate.CubeSlowTime``).  Its amplitude is estimated per frame
and channel by weighted least squares (see :func:`cancel_static`: on the board path the
projection onto the window shape, on the tap a Hann-weighted mean) and ``x - c s`` is the
slow time without it, all its sidelobes included.

This is done only where it cannot hurt the target:

* the body's radial speed (wrapped into [-V_un, V_un)) must be at least
  :data:`CLEAR_CELLS` Doppler resolution cells from 0 (a body whose speed wraps onto 0
  Doppler counts as at 0) -- a hovering drone's body line *is* at 0 Doppler and would be
  cancelled with the clutter;
* the static part must be demonstrably there: its energy at least
  :data:`MIN_STATIC_SNR_DB` over what noise alone puts into one projection (one degree of
  freedom per channel: ``static_db`` is that ratio).  A clutter-free track is then left exactly as it was (its maps,
  features and HERM statistics unchanged); where the projection only holds a moving body's
  leakage it changes only the bins around 0 Doppler (subtracting ``c s`` changes the
  Hann map only in bins 0 and +-1).
"""
from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np

from .maps import window as window_shape, wrap_speed

#: the body must be this many Doppler resolution cells from 0 m/s for the static part of
#: its gate to be cancelled: a Hann main lobe spans +-2 cells, so at 3 cells the body's own
#: energy in the static projection is ~30 dB below its peak (rect tap: ~20 dB)
CLEAR_CELLS = 3.0
#: ... and at least this fast (m/s): a track's range rate is uncertain by some tenths of a
#: m/s (a hovering drone's station-keeping wobble), and at 256 chirps 3 cells are only
#: 0.53 m/s; 1 m/s is also where the trajectory features call a target hovering
CLEAR_MIN_MPS = 1.0
#: cancel only a static part at least this far (dB) above noise in the projection
MIN_STATIC_SNR_DB = 10.0


def slow_time_shape(map_window: str, n: int) -> np.ndarray:
    """The window already applied to the slow time, from the map window the analysis uses:
    the range-gate tap's slow time is raw and the maps window it (``"hann"``, or another
    taper) -> ones; slow time recovered from the cube is already Hann-windowed and the
    maps then use ``"rect"`` (see ``stage.MdsStage.frame``, ``commands.mds``) -> Hann."""
    return window_shape("hann", n) if map_window == "rect" else np.ones(n)


def clear_of_zero(v, v_un: float, dv: float) -> np.ndarray:
    """Speeds (m/s, wrapped or not) whose Doppler is clear of 0 (module constants)."""
    v = np.asarray(v, float)
    fin = np.isfinite(v)
    a = np.abs(wrap_speed(np.where(fin, v, 0.0), v_un))
    return fin & (a >= max(CLEAR_CELLS * dv, CLEAR_MIN_MPS))


def cancel_static(x: np.ndarray, body_speed_mps: Optional[Sequence[float]], noise_power,
                  *, v_un: float, dv: float, shape: np.ndarray,
                  measured_speed_mps: Optional[Sequence[float]] = None) -> Tuple[np.ndarray, np.ndarray]:
    """(x without its static part where allowed, (F,) the cancelled static power in dB over
    noise, NaN where nothing was cancelled).

    x: (F, n_channels, N) slow time; body_speed_mps: (F,) radial body speed (m/s, wrapped or
    not) or None (then nothing is cancelled: with no speed the body may be at 0 Doppler);
    noise_power: (F,) per chirp and channel; shape: (N,) the window already in x;
    measured_speed_mps: (F,) the body as found on a map of x (if given, it must be clear of
    0 too: a clutter line stronger than the body near the reference, or a reference that
    is off, puts it at 0 and nothing is cancelled)."""
    x = np.asarray(x)
    f_ = x.shape[0]
    out_db = np.full(f_, np.nan)
    if body_speed_mps is None:
        return x, out_db
    v = np.asarray(body_speed_mps, float).reshape(f_)
    s_ = np.asarray(shape, float)
    n = s_.size
    # weighted least squares for c in x = c s + body + noise, weight g = h (Hann): on the
    # board path (s = Hann) this is the projection onto the window shape, on the tap
    # (s = 1) a Hann-weighted mean instead of the plain mean: the plain mean holds a body
    # 3 cells away at -20 dB (rect leakage, 1/(pi k)), which, subtracted, the Hann map
    # would show as a -20 dB line at 0 m/s; with the Hann weight the body's share is its
    # Hann (board: Hann^2) leakage, < -30 dB beyond 2.5 cells.  For a static return both
    # are exact.
    g = window_shape("hann", n)
    c = np.einsum("fcn,n->fc", x, g) / float(np.sum(s_ * g))  # (F, n_ch)
    # noise variance of c: per-chirp noise noise_power * s^2 / mean(s^2) (noise_power is
    # measured on the slow time as it is, windowed or not)
    npow = np.maximum(np.asarray(noise_power, float).reshape(f_), 1e-300)
    var_c = npow * float(np.sum(g ** 2 * s_ ** 2) / np.mean(s_ ** 2)) / float(np.sum(s_ * g)) ** 2
    e = np.mean(np.abs(c) ** 2, axis=1) / var_c  # static part over noise, per channel
    clear = clear_of_zero(v, v_un, dv)
    if measured_speed_mps is not None:
        clear &= clear_of_zero(np.asarray(measured_speed_mps, float).reshape(f_), v_un, dv)
    do = clear & (e >= 10 ** (MIN_STATIC_SNR_DB / 10))
    if not np.any(do):
        return x, out_db
    y = x.copy()
    y[do] = x[do] - (c[do][..., None] * s_[None, None, :]).astype(x.dtype)
    out_db[do] = 10 * np.log10(e[do])
    return y, out_db
