"""Phase extraction golden model: channel power sum, CORDIC phases, range-gate tap.

Per range-Doppler cell (``hls/phase_extract``, one cell of all five channels per clock):

* power: ``q = rhe(sum_c (re_c^2 + im_c^2) / 2^16)`` (exact 66-bit sum, one rounding,
  q < 2^50), delivered as the IEEE-754 binary32 nearest to q (round to nearest even): a
  32-bit word (docs/architecture.md budgets 32 b) with 24 significant bits over the whole
  dynamic range, from the thermal floor (~2^12) to a full-scale tone (~2^46).  The host's
  CFAR reads it.
* phases: each channel goes through a CORDIC in vectoring mode:
  1. block normalisation: left shift by ``max(0, 30 - floor(log2 max(|x|, |y|)))`` (a
     priority encoder) so the shift-add truncation is negligible for weak cells too;
  2. quadrant pre-rotation by +-pi/2 into the right half plane;
  3. CORDIC_ITER = 18 micro-rotations with arithmetic (floor) shifts, angle accumulated in
     2^-(PHASE_BITS + PHASE_GUARD) = 2^-22 turn units from a rounded atan(2^-i) ROM.
  The aux-minus-ref angle is rounded half-even once to PHASE_BITS = 16 bits, LSB = 2 pi/2^16
  = 95.9 urad, as a 16-bit two's-complement word: [-2^15, 2^15), i.e. [-pi, pi) -- the one
  value -32768 stands for +-pi, and +2^15 is never emitted (it wraps to -2^15, as the
  kernel's ap_int<16> does).  Error bound (aux - ref): final rounding 0.5 LSB + two channels
  x (ROM rounding 18 x 0.5 x 2^-6 = 0.14 LSB + CORDIC residual atan(2^-17) = 0.08 LSB +
  shift truncation ~0.01 LSB) = 0.96 LSB = 92 urad.  The test measures it (max 0.70 LSB).
* reference phase: the ref channel's own CORDIC angle, rounded and wrapped the same way (one
  half-even rounding from 2^-22 to 2^-16 turn, then modulo 2^16 into [-2^15, 2^15)).  Near
  -pi the CORDIC's angle may land a little past +pi (its residual), so the wrap matters: it
  reads -2^15 there as the differences do.  Error bound: 0.5 + 0.14 + 0.08 + ~0.01 = 0.73
  LSB.  The board's DMA cell carries it (bits [111:96]) so the host can rebuild a cube with
  the channels' absolute phases, which its zero-Doppler canceller needs (docs/board.md).
* range-gate tap: the range-FFT output of one gate for every chirp and channel (the
  slow-time signal micro-Doppler needs); ``hls/doppler_fft`` streams it out of its corner
  turn memory, so the model is a selection, bit for bit the range profile values.
"""
from __future__ import annotations

import numpy as np

from . import formats as F


def power_fixed(cube: np.ndarray) -> np.ndarray:
    """sum over channels (axis 0) of |X|^2, >> POWER_SHIFT rounded half-even; float64 (exact)."""
    re = np.real(cube).astype(np.int64)
    im = np.imag(cube).astype(np.int64)
    s = F.POWER_SHIFT
    mask = (1 << s) - 1
    sq_r = re * re  # <= 2^62, exact in int64
    sq_i = im * im
    hi = (sq_r >> s).sum(axis=0) + (sq_i >> s).sum(axis=0)
    lo = (sq_r & mask).sum(axis=0) + (sq_i & mask).sum(axis=0)
    q = hi + (lo >> s)
    r = lo & mask
    half = 1 << (s - 1)
    q = q + ((r > half) | ((r == half) & ((q & 1) == 1)))
    return q.astype(np.float32).astype(np.float64)  # int -> binary32, round to nearest even


def cordic_angle(re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """CORDIC vectoring angle in 2^-(PHASE_BITS+PHASE_GUARD) turns (int64), any shape."""
    x = np.asarray(re, dtype=np.int64)
    y = np.asarray(im, dtype=np.int64)
    m = np.maximum(np.abs(x), np.abs(y))
    _, e = np.frexp(m.astype(np.float64))  # m = f 2^e, f in [0.5, 1): floor(log2 m) = e - 1
    sh = np.where(m > 0, np.maximum(0, (F.CORDIC_NORM_BITS - 1) - (e.astype(np.int64) - 1)), 0)
    x = x << sh
    y = y << sh
    quarter = 1 << (F.PHASE_BITS + F.PHASE_GUARD - 2)
    neg = x < 0
    up = y >= 0
    z = np.where(neg, np.where(up, quarter, -quarter), 0).astype(np.int64)
    x2 = np.where(neg, np.where(up, y, -y), x)
    y2 = np.where(neg, np.where(up, -x, x), y)
    x, y = x2, y2
    atan = F.cordic_atan_table()
    for i in range(F.CORDIC_ITER):
        d = np.where(y >= 0, 1, -1)
        xs = y >> i
        ys = x >> i
        x = x + d * xs
        y = y - d * ys
        z = z + d * int(atan[i])
    return z


def wrap_phase(p: np.ndarray) -> np.ndarray:
    """Wrap integer phase LSBs to the PHASE_BITS two's-complement range [-2^(B-1), 2^(B-1))."""
    half = 1 << (F.PHASE_BITS - 1)
    full = 1 << F.PHASE_BITS
    return ((p + half) & (full - 1)) - half


def phase_words_fixed(cube: np.ndarray):
    """(phases, ref_phase) as the kernel emits them, from one CORDIC pass over the channels.

    phases: channels 1..4 relative to channel 0, shape (4, ...); ref_phase: channel 0's own
    angle, shape (...); both int16 LSBs of 2 pi / 2^PHASE_BITS in [-2^15, 2^15)."""
    z = cordic_angle(np.real(cube), np.imag(cube))
    d = z[1:] - z[0:1]
    ph = wrap_phase(F.rhe_shift(d, F.PHASE_GUARD)).astype(np.int16)
    ref = wrap_phase(F.rhe_shift(z[0], F.PHASE_GUARD)).astype(np.int16)
    return ph, ref


def phases_fixed(cube: np.ndarray) -> np.ndarray:
    """Phases of channels 1..4 relative to channel 0, int16 LSBs of 2 pi / 2^PHASE_BITS."""
    return phase_words_fixed(cube)[0]


def ref_phase_fixed(cube: np.ndarray) -> np.ndarray:
    """Channel 0's own CORDIC phase, int16 LSBs of 2 pi / 2^PHASE_BITS in [-2^15, 2^15)."""
    z = cordic_angle(np.real(cube[0]), np.imag(cube[0]))
    return wrap_phase(F.rhe_shift(z, F.PHASE_GUARD)).astype(np.int16)


def power_float(cube: np.ndarray) -> np.ndarray:
    """Ideal power on the same scale (float64, no rounding)."""
    return (np.abs(cube) ** 2).sum(axis=0) * 2.0 ** -F.POWER_SHIFT


def _wrap_float_lsb(a: np.ndarray) -> np.ndarray:
    """Angles in LSBs wrapped to the int16 words' interval [-2^15, 2^15) (np.angle's +pi
    would read +2^15, a word the fixed-point fabric never emits: -2^15 is +-pi)."""
    half = float(1 << (F.PHASE_BITS - 1))
    return np.where(a >= half, a - 2 * half, a)


def phases_float(cube: np.ndarray) -> np.ndarray:
    """Ideal relative phases in LSBs (float, wrapped to [-pi, pi) as the int16 words)."""
    d = np.angle(cube[1:] * np.conj(cube[0:1]))
    return _wrap_float_lsb(d / F.phase_lsb_rad())


def ref_phase_float(cube: np.ndarray) -> np.ndarray:
    """Ideal phase of channel 0 in LSBs (float, wrapped to [-pi, pi))."""
    return _wrap_float_lsb(np.angle(cube[0]) / F.phase_lsb_rad())


def range_gate_tap(range_profiles: np.ndarray, gate: int) -> np.ndarray:
    """Slow-time range-FFT output of one gate: (n_ch, n_chirps) complex."""
    k = range_profiles.shape[-1]
    if not 0 <= int(gate) < k:
        raise ValueError(f"range_gate_tap: gate {gate} outside 0..{k - 1}")
    return range_profiles[..., int(gate)].copy()
