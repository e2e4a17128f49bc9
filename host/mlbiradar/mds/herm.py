"""HERM lines: blade-flash rate, rotor rotation rate and rotor count from a micro-Doppler map.

What the radar sees (see docs/mds.md for the derivation)
--------------------------------------------------------
A two-bladed rotor's return is periodic with the *flash period* 1/(N_B f_rot): its
spectrum is a comb of lines at the body Doppler + k N_B f_rot (the HERM lines), flat in
amplitude out to the tip Doppler 2 v_tip / lambda (about 2.7 kHz for a 12 cm blade at
100 rev/s), i.e. about 2 pi R_tip / lambda ~ 15 harmonics on each side.  The slow time is
sampled at the PRF (1667 Hz), so these lines alias: line k appears at
``(k N_B f_rot) mod PRF``.  The flash lasts ~0.7 ms, about one PRI, so the samples of a
flash are few and their height depends on where the PRI grid falls.

Consequences for an estimator:

* the aliased comb of f fills the Doppler band with ~30 lines per rotor; at 256 chirps
  (6.5 Hz bins) they are resolved, at 64 chirps (26 Hz bins) they nearly fill the band;
* when f / PRF is close to a fraction p/q with small q, the sampled signal is (nearly)
  periodic with q PRIs and any rate j PRF / q (j coprime to q) explains the same line set:
  f is only determined up to this *alias set* (sub-multiples f/m, rational images p' f / p).
  The estimator therefore searches a prior range of rotor rates (:data:`ROTOR_RATE_PRIOR_HZ`,
  small multirotors) and reports the alias set's members it could not exclude.

Estimator (per frame, then integrated over the track):

1. *coherent channel combination* (:func:`beamform`): the rotors are within 0.3 m of the
   body, so they reach the five channels with the body's relative phases; each frame's
   channels are phase-aligned on the body tone's least-squares amplitude and summed with
   unit-norm weights: the target gains 7 dB against the noise (the non-coherent sum of the
   maps gains only sqrt(5) in a detection statistic);
2. per frame and candidate flash rate f, two statistics of the combined slow time, each
   standardised over the rate grid (median / MAD):
   *spectral comb* -- the noise-normalised, body-aligned excess spectrum summed over the
   distinct aliased teeth ``(k f) mod PRF``, k = ±1..±K, divided by the square root of
   their number (the matched filter for equal lines in white noise), teeth near the body
   skipped; *flash autocorrelation* -- the body tone removed, the intensity ``|y|^2``
   autocorrelated, the mean correlation at lags m / (f PRI) taken (the flash train in time);
   rates near PRF/q whose teeth fold into few groups are blind (:func:`blind_rates`: no
   evidence there; their heavy-tailed comb gave false detections on birds);
3. *track-before-detect* (:func:`track_rate`): the per-frame sums are added along the best
   path through the rate grid that drifts at most :data:`RATE_DRIFT_PER_S` per second (the
   flight controller changes rotor rates by ~1 %: a frame average smears the high
   harmonics, which hold most of the teeth); the statistic is the best path's excess over
   the median path / sqrt(frames), or, when larger, the same for the sum of the four best
   separated paths within ±6 % (:func:`multi_rotor_paths`: at the high harmonics each rotor
   of a quadcopter has its own lines, one comb collects mainly one rotor);
4. found when the statistic is >= :func:`detect_threshold` (calibrated on tracks without
   rotors); the flash rate is the best path's mean, each frame's rate refined on a finer
   grid; with four rotor paths the rotor rate is their mean (the rotors' own rates).

The rotor rate is ``flash / N_B`` (N_B = :data:`N_BLADES`: for an even blade count the
flash rate is N_B f_rot; the radar cannot tell N_B from f_rot, so N_B is a stated
assumption).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from typing import List, Optional, Tuple

import numpy as np

from ..config import RadarConfig
from .maps import MdsMap, wrap_speed

#: blades per rotor assumed when converting the flash rate into a rotor rate
N_BLADES = 2
#: prior range of rotor rotation rates searched (rev/s): small multirotors hover at
#: about 80-130 rev/s; the range must not contain 2x or 1/2x of a plausible truth
ROTOR_RATE_PRIOR_HZ = (70.0, 160.0)
#: the comb's teeth extend up to this Doppler offset (Hz): tips up to ~80 m/s at 5.5 GHz
COMB_MAX_DOPPLER_HZ = 2900.0
#: teeth closer than this many Doppler bins to the body are not used (body main lobe)
BODY_EXCLUSION_BINS = 3
#: ... nor teeth closer than this to the body in speed: wings, limbs, wind-blown clutter
#: and the body's own spread put excess power there that is no rotor line
BODY_EXCLUSION_MPS = 5.0
#: zero padding of the spectra used by the estimator
PAD = 2
#: detection threshold on the integrated statistic (DETECT_Z + DETECT_Z_PER_FRAME x frames;
#: the per-frame term is 0: with the four-rotor sum taken over the local median the
#: largest value of a track without rotors does not grow with its length).  Measured on
#: 160 synthetic bird / clutter tracks (64 and 256 chirps, 3-72 frames) and 29 simulator
#: birds (6-24 frames): largest 8.4 (docs/mds.md)
DETECT_Z = 9.0
DETECT_Z_PER_FRAME = 0.0


def detect_threshold(n_frames: int) -> float:
    return DETECT_Z + DETECT_Z_PER_FRAME * n_frames
#: blind rates (:func:`blind_rates`): a rate is blind when its comb's teeth, grouped
#: within one Doppler bin, form fewer groups than this fraction of their number, or fewer
#: than this many groups
BLIND_MIN_FRACTION = 0.5
BLIND_MIN_GROUPS = 10
#: ... teeth closer than this (Hz), or than one Doppler bin of the frame when that is
#: wider, form one group: two 256-chirp bins, one 64-chirp bin (26 Hz).  With one 256-chirp
#: bin a synthetic clutter track still scored 9.4 at 83.6 rev/s; with 13 Hz at 64 chirps a
#: simulated bird scored 9.0 at 105.0 rev/s, next to PRF/8 (docs/mds.md)
BLIND_GROUP_HZ = 13.0
#: long tracks (more than WINDOW_FRAMES frames of at least WINDOW_MIN_CHIRPS chirps) are
#: also tested window by window, WINDOW_FRAMES frames moved by WINDOW_STEP
#: (:func:`estimate_track`; calibrated on rotor-free tracks of 48-96 frames, docs/mds.md)
WINDOW_FRAMES = 24
WINDOW_STEP = 12
WINDOW_MIN_CHIRPS = 256
#: a tooth is a visible HERM line when its frame-averaged excess is this many sigma
LINE_SIGMA = 4.0
#: largest relative drift of the flash rate per second the track-before-detect follows:
#: the flight controller changes rotor rates by ~1 % rms over seconds (the simulator:
#: two 0.1-0.5 Hz sinusoids of 1 % each, at most 2 pi 0.5 Hz x 2 % = 6 %/s)
RATE_DRIFT_PER_S = 0.02
#: ... and at most this much between two frames however far apart they are
MAX_REL_STEP = 0.03
#: rotors summed by the multi-rotor statistic (a quadcopter), searched within this
#: relative span of the best rate (rotor rates differ by a few per cent), at least this
#: far apart in Doppler resolution cells (1 / frame) at the highest harmonic: 2 cells =
#: 0.9 Hz of flash rate at 256 chirps, 3.7 Hz at 64 (where the rotors are not resolved)
MULTI_ROTOR_N = 4
MULTI_ROTOR_SPAN = 0.06
MULTI_ROTOR_SEP_CELLS = 2.0


@dataclass
class HermResult:
    found: bool
    score_z: float  #: combined statistic at the estimate (spectral z + autocorrelation z)
    spectral_z: float
    acf_z: float
    flash_rate_hz: float  #: blade-flash rate = HERM line spacing in Doppler
    rotor_rate_hz: float  #: flash_rate / N_BLADES
    line_spacing_mps: float  #: HERM line spacing as a speed (flash * lambda / 2)
    n_blades_assumed: int
    n_rotors: Optional[int]  #: rotors resolved (None when not resolved)
    rotor_rates_hz: List[float] = field(default_factory=list)
    #: visible lines: (harmonic k, wrapped speed offset from the body in m/s, excess dB)
    lines: List[Tuple[int, float, float]] = field(default_factory=list)
    n_lines: int = 0
    per_frame_rotor_hz: List[float] = field(default_factory=list)
    #: [first frame, frames] of the window of a long track that found the lines
    #: (:func:`estimate_track`); None when the whole track was used
    window: Optional[List[int]] = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["lines"] = [{"k": k, "offset_mps": o, "excess_db": e} for k, o, e in self.lines]
        return d


def remove_body(cfg: RadarConfig, x: np.ndarray, body_speed_mps: np.ndarray) -> np.ndarray:
    """Subtract, per frame and channel, the least-squares tone at the body Doppler."""
    f_, nch, n = x.shape
    t = np.arange(n) * cfg.pri_s
    fd = 2 * np.asarray(body_speed_mps, float) / cfg.wavelength_m
    e = np.exp(2j * np.pi * fd[:, None] * t[None, :])  # (F, N)
    a = np.einsum("fcn,fn->fc", x, e.conj()) / n
    return x - a[..., None] * e[:, None, :]


def flash_acf_frames(cfg: RadarConfig, x_nobody: np.ndarray) -> np.ndarray:
    """Per-frame normalised autocorrelation of the flash intensity: (F, N)."""
    inten = np.sum(x_nobody.real ** 2 + x_nobody.imag ** 2, axis=1)  # (F, N)
    f_, n = inten.shape
    d = inten - inten.mean(axis=1, keepdims=True)
    d /= np.sqrt(np.mean(d ** 2, axis=1, keepdims=True) + 1e-30)
    spec = np.fft.fft(d, n=2 * n, axis=1)
    r = np.fft.ifft(spec.real ** 2 + spec.imag ** 2, axis=1).real[:, :n]
    return r / (n - np.arange(n))[None, :]


def acf_comb_frames(r: np.ndarray, flash_hz: np.ndarray, pri_s: float, frac: float = 0.75) -> np.ndarray:
    """acf_comb of every frame's autocorrelation r (F, N) -> (F, G), the lag table once."""
    n = r.shape[1]
    lmax = frac * n
    T = 1.0 / (np.asarray(flash_hz, float) * pri_s)
    mmax = max(1, int(lmax // T.min()))
    lag = np.arange(1, mmax + 1)[None, :] * T[:, None]
    valid = lag <= lmax
    lag = np.where(valid, lag, 0.0)
    i0 = np.floor(lag).astype(int)
    fr = lag - i0
    cnt = valid.sum(axis=1)
    w = np.where(valid, 1.0, 0.0) / np.maximum(cnt, 1)[:, None]
    v = r[:, i0] * (1 - fr) + r[:, np.minimum(i0 + 1, n - 1)] * fr  # (F, G, M)
    out = np.sum(v * w, axis=-1)
    return np.where(cnt[None, :] > 0, out, -1.0)


def aligned_excess(m: MdsMap) -> np.ndarray:
    """Frame-averaged spectrum, each frame shifted so the body sits in the centre bin, minus
    the noise level (1): the excess power relative to the noise, per bin."""
    f_, nb = m.power.shape
    dvb = m.speed_mps[1] - m.speed_mps[0]
    k = np.round((m.body_speed_mps - m.speed_mps[0]) / dvb).astype(int)
    idx = (np.arange(nb)[None, :] + k[:, None] - nb // 2) % nb
    a = np.take_along_axis(m.power, idx, axis=1)
    return a.mean(axis=0) - 1.0


def blind_rates(flash_hz: np.ndarray, prf_hz: float, exclusion_hz: float, cell_hz: float) -> np.ndarray:
    """Mask of the candidate flash rates whose comb folds onto too few distinct places.

    Near f = p PRF / q with small q the sampled flash train is (nearly) periodic with q
    PRIs and the teeth (k f) mod PRF, k = +-1 .. +-K, pile up in about q - 1 groups (teeth
    k and k + q lie q |f - p PRF / q| apart): the comb samples the spectrum at only those few
    Doppler offsets and its statistic has a heavy tail on any broad spectrum (birds and
    clutter gave false detections at PRF/10 = 83.3 and PRF/8 = 104.2 rev/s).  Teeth closer
    than ``cell_hz`` form one group (the estimator uses the larger of BLIND_GROUP_HZ and
    the frame's Doppler bin); a rate is blind when its teeth form fewer than
    BLIND_MIN_FRACTION x their number of groups, or fewer than BLIND_MIN_GROUPS.
    Independent of the data: for this waveform 11.9 % of the prior range at 256 chirps
    (seven zones 1.1-2.1 rev/s wide around PRF/11, PRF/10, PRF/9, PRF/8, PRF/7, PRF/6 and
    2 PRF/11) and 24.6 % at 64 chirps (the same zones, 2.3-4.3 rev/s wide): docs/mds.md."""
    f = np.asarray(flash_hz, float)
    kmax = max(1, int(COMB_MAX_DOPPLER_HZ // f.min()))
    kk = np.arange(1, kmax + 1)
    ks = np.concatenate([kk, -kk])[None, :]
    inband = np.abs(ks) * f[:, None] <= COMB_MAX_DOPPLER_HZ
    b = (ks * f[:, None]) % prf_hz
    use = inband & (np.minimum(b, prf_hz - b) > exclusion_hz)
    n = use.sum(axis=1)
    srt = np.sort(np.where(use, b, 2 * prf_hz), axis=1)  # unused teeth last
    between_used = np.arange(srt.shape[1] - 1)[None, :] < (n - 1)[:, None]
    groups = 1 + np.sum(between_used & (np.diff(srt, axis=1) > cell_hz), axis=1)
    # the circle closes: the last and the first group merge when the wrap gap is small
    last = np.take_along_axis(srt, np.maximum(n - 1, 0)[:, None], axis=1)[:, 0]
    wrap = srt[:, 0] + prf_hz - last
    groups = np.where((n > 1) & (wrap <= cell_hz) & (groups > 1), groups - 1, groups)
    groups = np.where(n > 0, groups, 0)
    return (groups < BLIND_MIN_FRACTION * n) | (groups < BLIND_MIN_GROUPS)


@lru_cache(maxsize=16)
def _blind_on_grid(lo: float, hi: float, step_hz: float, prf_hz: float, exclusion_hz: float,
                   group_hz: float) -> np.ndarray:
    """blind_rates on the estimator's rate grid, computed once per waveform (3 ms)."""
    m = blind_rates(np.arange(lo, hi, step_hz), prf_hz, exclusion_hz, group_hz)
    m.setflags(write=False)
    return m


def _teeth(f: float, nb: int, binhz: float, excl: float):
    kk = np.arange(1, int(COMB_MAX_DOPPLER_HZ // f) + 1)
    ks = np.concatenate([kk, -kk])
    b = (ks * f / binhz) % nb
    good = np.minimum(b, nb - b) > excl
    return ks[good], b[good]


def comb_plan(nb: int, flash_hz: np.ndarray, binhz: float, excl: float):
    """The teeth of every candidate flash rate on a spectrum of nb bins (body in the centre
    bin): interpolation indices and weights, and the mask of the *distinct* teeth.  A
    tooth that aliases onto a bin already used by a lower harmonic adds nothing (a comb at
    PRF/q would otherwise count its q bins many times over).  Independent of the data, so
    computed once for all frames of a track."""
    f = np.asarray(flash_hz, float)
    kmax = max(1, int(COMB_MAX_DOPPLER_HZ // f.min()))
    kk = np.arange(1, kmax + 1)
    ks = np.concatenate([kk, -kk])[None, :]
    inband = np.abs(ks) * f[:, None] <= COMB_MAX_DOPPLER_HZ
    b = (ks * f[:, None] / binhz) % nb
    good = inband & (np.minimum(b, nb - b) > excl)
    bb = (b + nb // 2) % nb
    order = np.argsort(np.abs(ks[0]), kind="stable")
    bb, good = bb[:, order], good[:, order]
    i0 = np.floor(bb).astype(int)
    fr = bb - i0
    rb = np.where(good, np.round(bb).astype(int) % nb, -1)
    idx = np.argsort(rb, axis=1, kind="stable")
    srt = np.take_along_axis(rb, idx, axis=1)
    first = np.ones_like(srt, dtype=bool)
    first[:, 1:] = srt[:, 1:] != srt[:, :-1]
    uniq = np.zeros_like(first)
    np.put_along_axis(uniq, idx, first, axis=1)
    use = uniq & (rb >= 0)
    cnt = use.sum(axis=1)
    wt = np.where(use, 1.0, 0.0) / np.sqrt(np.maximum(cnt, 1))[:, None]
    return i0 % nb, (i0 + 1) % nb, fr, wt


def apply_comb(excess: np.ndarray, plan) -> np.ndarray:
    """Comb sums of one spectrum (nb,) -> (G,) or of several (F, nb) -> (F, G)."""
    i0, i1, fr, wt = plan
    e = np.asarray(excess)
    v = e[..., i0] * (1 - fr) + e[..., i1] * fr
    return np.sum(v * wt, axis=-1)


def spectral_comb(excess: np.ndarray, flash_hz: np.ndarray, binhz: float, excl: float) -> np.ndarray:
    """Sum of the excess over the distinct aliased teeth / sqrt(their number), for every
    candidate flash rate (the matched filter for equal lines in white noise)."""
    return apply_comb(excess, comb_plan(len(excess), flash_hz, binhz, excl))


def _z(s: np.ndarray) -> np.ndarray:
    med = np.median(s)
    mad = 1.4826 * np.median(np.abs(s - med))
    return (s - med) / (mad + 1e-12)


def beamform(cfg: RadarConfig, x: np.ndarray, body_speed_mps: np.ndarray) -> np.ndarray:
    """Coherent sum of the receive channels, phase-aligned on the body, per frame.

    The rotors sit within 0.3 m of the body, so their returns reach the five channels with
    the body's relative phases (the array's steering vector at the target's direction).
    The body tone's least-squares amplitude a_c in each channel estimates that vector;
    y = sum_c conj(u_c) x_c with u = a / |a| (unit norm) keeps the noise power per chirp
    unchanged and multiplies the power of everything from the target's direction by the
    channel count (5: +7 dB).  The non-coherent sum of the maps gains only sqrt(5) in the
    detection statistic.  Returns (F, N) complex."""
    x = np.asarray(x)
    f_, nch, n = x.shape
    t = np.arange(n) * cfg.pri_s
    fd = 2 * np.asarray(body_speed_mps, float) / cfg.wavelength_m
    e = np.exp(2j * np.pi * fd[:, None] * t[None, :])
    a = np.einsum("fcn,fn->fc", x, e.conj()) / n  # (F, C) body amplitude per channel
    u = a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-30)
    return np.einsum("fc,fcn->fn", u.conj(), x)


def frame_excess(y: np.ndarray, noise_power: np.ndarray, body_speed_mps: np.ndarray, cfg: RadarConfig,
                 win: str, pad: int) -> np.ndarray:
    """Per-frame noise-normalised excess spectra (F, N*pad) of the beamformed slow time,
    each rolled so the body sits in the centre bin (one channel: noise bins are
    exponential with mean 1, the excess has mean 0 and standard deviation 1)."""
    from .maps import doppler_spectra, speed_axis
    p = doppler_spectra(y[:, None, :], noise_power, win, pad)
    f_, nb = p.shape
    sp = speed_axis(cfg, y.shape[-1], pad)
    dvb = sp[1] - sp[0]
    k = np.round((np.asarray(body_speed_mps) - sp[0]) / dvb).astype(int)
    idx = (np.arange(nb)[None, :] + k[:, None] - nb // 2) % nb
    return np.take_along_axis(p, idx, axis=1) - 1.0


def _z_rows(s: np.ndarray) -> np.ndarray:
    med = np.median(s, axis=-1, keepdims=True)
    mad = 1.4826 * np.median(np.abs(s - med), axis=-1, keepdims=True)
    return (s - med) / (mad + 1e-12)


def track_rate(z: np.ndarray, t_s: np.ndarray, step_hz: float, grid: np.ndarray,
               drift_per_s: float = None, max_rel_step: float = None):
    """Track-before-detect of a slowly drifting flash rate over the frames.

    z: (F, G) per-frame statistic on the rate grid.  The best path may move by at most
    drift_per_s (relative rate change per second, times the frame spacing; capped at
    max_rel_step) between frames; V(f) = z_t(f) + max over the allowed window of V_{t-1}.
    Returns (V at the last frame, best path as grid indices)."""
    drift_per_s = RATE_DRIFT_PER_S if drift_per_s is None else drift_per_s
    max_rel_step = MAX_REL_STEP if max_rel_step is None else max_rel_step
    f_, g = z.shape
    v = z[0].copy()
    back = np.zeros((f_, g), dtype=np.int32)
    t = np.asarray(t_s, float)
    fmid = float(np.median(grid))
    for i in range(1, f_):
        dt = abs(t[i] - t[i - 1]) if np.isfinite(t[i] - t[i - 1]) else 1.0
        w = int(np.ceil(min(drift_per_s * dt, max_rel_step) * fmid / step_hz))
        w = max(w, 1)
        vp = np.concatenate([np.full(w, -np.inf), v, np.full(w, -np.inf)])
        win = np.lib.stride_tricks.sliding_window_view(vp, 2 * w + 1)  # (G, 2w+1)
        j = np.argmax(win, axis=1)
        back[i] = np.arange(g) + j - w
        v = z[i] + win[np.arange(g), j]
    path = np.zeros(f_, dtype=int)
    path[-1] = int(np.argmax(v))
    for i in range(f_ - 1, 0, -1):
        path[i - 1] = back[i, path[i]]
    return v, path


def multi_rotor_paths(v: np.ndarray, grid: np.ndarray, j: int, step_hz: float, sep_hz: float):
    """Grid indices of up to MULTI_ROTOR_N separated local maxima of the integrated
    statistic V within +-MULTI_ROTOR_SPAN of the best rate: the paths of the other rotors.
    A multirotor's rotors turn a few per cent apart and drift independently; at the high
    harmonics (which hold most of the comb's teeth) each rotor's lines are resolved, so
    one comb collects mainly one rotor, and the sum of the rotors' paths collects them all.
    Returns (indices, median of V within the span)."""
    idx = np.where(np.abs(grid - grid[j]) <= MULTI_ROTOR_SPAN * grid[j])[0]
    dd = v[idx]
    lm = np.where((dd[1:-1] >= dd[:-2]) & (dd[1:-1] >= dd[2:]))[0] + 1
    picked: List[int] = []
    for i in lm[np.argsort(dd[lm])[::-1]]:
        if all(abs(i - p) * step_hz >= sep_hz for p in picked):
            picked.append(int(i))
        if len(picked) == MULTI_ROTOR_N:
            break
    return [int(idx[i]) for i in picked], float(np.median(v[idx]))


def estimate(cfg: RadarConfig, x: np.ndarray, m: MdsMap, *, n_blades: int = N_BLADES,
             rotor_prior_hz: Tuple[float, float] = ROTOR_RATE_PRIOR_HZ,
             step_hz: float = 0.1, noise_power=None) -> HermResult:
    """HERM analysis of F frames of gate slow time x (F, n_channels, N) and their map m
    (computed with pad=PAD, any window; the body speeds and frame times of m are used).

    noise_power: (F,) noise per chirp and channel (that of the map); when omitted it is
    taken from the median of each frame's beamformed spectrum."""
    x = np.asarray(x)
    f_, nch, n = x.shape
    c = cfg.replace(chirps_per_frame=n)
    nb = m.power.shape[1]
    binhz = 1.0 / (n * cfg.pri_s) / m.pad
    lo, hi = rotor_prior_hz[0] * n_blades, rotor_prior_hz[1] * n_blades
    hi = min(hi, 0.5 / cfg.pri_s)
    grid = np.arange(lo, hi, step_hz)
    excl = max(BODY_EXCLUSION_BINS, BODY_EXCLUSION_MPS / c.speed_resolution_mps) * m.pad
    # 1. coherent combination of the channels on the body's phases
    y = beamform(cfg, x, m.body_speed_mps)
    if noise_power is None:
        from .maps import doppler_spectra
        p0 = doppler_spectra(y[:, None, :], np.ones(f_), m.window, m.pad)
        npow = np.median(p0, axis=1) / np.log(2)  # median of an exponential = ln 2 x mean
    else:
        npow = np.asarray(noise_power, float).reshape(f_)
    ex = frame_excess(y, npow, m.body_speed_mps, cfg, m.window, m.pad)  # (F, nb)
    # 2. per-frame statistics on the rate grid: spectral comb and flash autocorrelation
    yb = remove_body(cfg, y[:, None, :], m.body_speed_mps)
    plan = comb_plan(nb, grid, binhz, excl)
    ss = apply_comb(ex, plan)  # (F, G)
    sa = acf_comb_frames(flash_acf_frames(cfg, yb), grid, cfg.pri_s)
    zt = _z_rows(ss) + _z_rows(sa)  # (F, G)
    # blind rates carry no evidence (their comb samples only a few Doppler offsets)
    blind = _blind_on_grid(float(lo), float(hi), float(step_hz), 1.0 / cfg.pri_s, float(excl * binhz),
                           max(BLIND_GROUP_HZ, 1.0 / (n * cfg.pri_s)))
    zt[:, blind] = 0.0
    # 3. non-coherent integration along a drifting rate (track-before-detect)
    t = np.asarray(m.t_s, float)
    v, path = track_rate(zt, t, step_hz, grid)
    # the path's summed per-frame contrast, in units of one frame's: grows as sqrt(F) for a
    # rotor, stays at the (calibrated) maximum of a noise path otherwise.  (Standardising
    # V over the rate grid instead caps a strong drone's score: its aliased lines partly
    # match every candidate rate and inflate the spread.)
    j_end = int(path[-1])
    # the best path's excess over the median path (the median absorbs the bias of the
    # drift window's maximum, which grows with the number of frames)
    vmed = float(np.median(v))
    score1 = float((v[j_end] - vmed) / np.sqrt(f_))
    # ... and the sum of MULTI_ROTOR_N rotors' paths (the better of the two: a single
    # rotor, or rotors at one rate, keep the single-path score)
    kmax = max(1, int(COMB_MAX_DOPPLER_HZ // grid[j_end]))
    sep = MULTI_ROTOR_SEP_CELLS / (n * cfg.pri_s) / kmax  # resolution cells at the top harmonic
    rot_idx, local_med = multi_rotor_paths(v, grid, j_end, step_hz, sep)
    # over the *local* median (within the span): a broad hump of V -- a bird's wing-beat
    # harmonics favouring multiples of its flap rate -- has many separated local maxima,
    # but they do not stand above their surroundings as four rotors' narrow paths do
    score_m = (float(np.sum(v[rot_idx] - local_med) / np.sqrt(len(rot_idx) * f_))
               if len(rot_idx) == MULTI_ROTOR_N else -np.inf)
    score = max(score1, score_m)
    found = bool(score >= detect_threshold(f_))
    # refine each frame's rate on a finer grid with its spectral comb, around the path
    per_frame_f = []
    for i in range(f_):
        fine = np.arange(grid[path[i]] - 2 * step_hz, grid[path[i]] + 2 * step_hz, step_hz / 10)
        per_frame_f.append(float(fine[int(np.argmax(spectral_comb(ex[i], fine, binhz, excl)))]))
    per_frame_f = np.array(per_frame_f)
    f_hat = float(np.mean(per_frame_f))
    # frame-averaged statistics (reported) and lines / rotors on the frame-averaged excess
    excess = ex.mean(axis=0)
    j = int(np.argmin(np.abs(grid - f_hat)))
    zs_avg = float(_z(ss.mean(axis=0))[j])  # the comb is linear: comb of the mean = mean of combs
    za_avg = float(_z(sa.mean(axis=0))[j])
    sigma = 1.0 / np.sqrt(f_)
    ks, b = _teeth(f_hat, nb, binhz, excl)
    lines = []
    for k, bi in zip(ks, b):
        bb = int(np.round(bi + nb // 2)) % nb
        e = float(max(excess[bb], excess[(bb - 1) % nb], excess[(bb + 1) % nb]))
        if e > LINE_SIGMA * sigma:
            off = float(wrap_speed(k * f_hat * cfg.wavelength_m / 2, c.unambiguous_speed_mps))
            lines.append((int(k), off, float(10 * np.log10(1 + e))))
    lines.sort(key=lambda t_: abs(t_[0]))
    # resolved rotors: the rotors' paths of the multi-rotor statistic, each shifted by the
    # best path's mean offset from its end (the rates are reported as track means)
    rotor_rates: List[float] = []
    n_rot: Optional[int] = None
    rotor_hat = f_hat / n_blades
    if found and score_m >= score1:
        shift = f_hat - float(grid[j_end])
        rotor_rates = sorted(float(grid[i] + shift) / n_blades for i in rot_idx)
        n_rot = len(rotor_rates)
        rotor_hat = float(np.mean(rotor_rates))
    per_frame = [float(f / n_blades) for f in per_frame_f] if found else []
    return HermResult(found=found, score_z=score, spectral_z=zs_avg,
                      acf_z=za_avg, flash_rate_hz=f_hat, rotor_rate_hz=rotor_hat,
                      line_spacing_mps=f_hat * cfg.wavelength_m / 2, n_blades_assumed=n_blades,
                      n_rotors=n_rot, rotor_rates_hz=rotor_rates, lines=lines,
                      n_lines=len(lines), per_frame_rotor_hz=per_frame)


def estimate_track(cfg: RadarConfig, x: np.ndarray, m: MdsMap, *, noise_power=None, **kw) -> HermResult:
    """HERM analysis of a whole track and, when it is long, of its windows.

    The track-before-detect statistic grows with the frame count only while its path keeps
    to a rotor; at 800 m a rotor's rates wander off the path within seconds and the sum
    over a long track stops growing (docs/mds.md, section 3).  A tracked drone is seen for
    many seconds, so a track of more than WINDOW_FRAMES frames (of at least
    WINDOW_MIN_CHIRPS chirps) is also tested on every window of WINDOW_FRAMES frames (3.7 s
    at 256 chirps) moved by WINDOW_STEP; the lines are found when the whole track or any
    window passes the threshold, and the rate is that of the best window.  The false-alarm
    rate of this "any window" test was measured directly on rotor-free tracks of 48-96
    frames (docs/mds.md), not derived from the single test's."""
    x = np.asarray(x)
    h = estimate(cfg, x, m, noise_power=noise_power, **kw)
    f_, _, n = x.shape
    if h.found or n < WINDOW_MIN_CHIRPS or f_ <= WINDOW_FRAMES:
        return h
    npow = None if noise_power is None else np.asarray(noise_power, float).reshape(f_)
    best = None
    for a in range(0, f_ - WINDOW_FRAMES + 1, WINDOW_STEP):
        sl = slice(a, a + WINDOW_FRAMES)
        mw = replace(m, t_s=np.asarray(m.t_s)[sl], power=m.power[sl], body_speed_mps=m.body_speed_mps[sl],
                     body_wraps=m.body_wraps[sl], body_snr_db=m.body_snr_db[sl])
        hw = estimate(cfg, x[sl], mw, noise_power=None if npow is None else npow[sl], **kw)
        hw.window = [a, WINDOW_FRAMES]
        if best is None or hw.score_z > best.score_z:
            best = hw
    return best if best is not None and best.found else h
