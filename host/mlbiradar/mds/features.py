"""Features of a track for the drone / bird / clutter classifier.

Micro-Doppler features come from the track's map (body-aligned, noise-normalised spectra)
and its HERM analysis; trajectory features from the track rows (tracks.csv columns).
All are chosen to be insensitive to range and to the absolute power calibration:
powers are taken relative to the noise (the maps are noise-normalised) or to the body.

=================  ==========================================================================
feature            meaning
=================  ==========================================================================
herm_z             HERM statistic of herm.estimate (track-integrated comb + flash statistics), clipped
herm_found         (not a model input) the estimator's HERM decision, used by classify.decide
body_snr_db        median body peak over noise (dB)
body_fluct_db      (not a model input) standard deviation of the per-frame body peak (dB)
                   around a straight line in time: a steady point reflector barely changes,
                   a bird's echo changes with its wing beat (posture, RCS); used by
                   classify.decide's bird rule
near_rel_db        excess power within 0.6..5 m/s of the body / body peak (dB): wings, limbs
far_rel_db         excess power beyond 5 m/s of the body / body peak (dB): the aliased HERM
                   plateau of rotors (their flashes fill the whole Doppler band)
near_z, far_z      the same excess sums in units of their noise standard deviation (how
                   sure it is that there is any: at low SNR the relative levels are noise)
near_spread_mps    rms speed offset of the near excess (m/s)
near_cv            frame-to-frame coefficient of variation of the near excess: wing beats
                   change the spectrum from frame to frame, a body does not
body_speed_mps     median |unwrapped body speed| (m/s)
speed_mps          median 3-D speed of the track (m/s)
hover_frac         fraction of track rows slower than 1 m/s
speed_std_mps      standard deviation of the 3-D speed (reported, not a classifier input)
vz_std_mps         standard deviation of the vertical speed (reported, not a classifier input)
log2_chirps        log2(chirps per frame) (the maps' resolution)
=================  ==========================================================================
"""
from __future__ import annotations

from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

from .herm import HermResult
from .maps import MdsMap, wrap_speed

#: the classifier's inputs.  The trajectory's speed spread and vertical-speed spread are
#: computed (for the JSON summary) but not used: on tracker output they mostly measure the
#: filter's noise, which differs between the generators and the tracker.
FEATURES = ("herm_z", "body_snr_db", "near_rel_db", "far_rel_db", "near_z", "far_z",
            "near_spread_mps", "near_cv", "body_speed_mps", "speed_mps", "hover_frac", "log2_chirps")

#: speed offsets (m/s) bounding the "near" band around the body, and the far band start
NEAR_MIN_MPS = 0.6
NEAR_MAX_MPS = 5.0
#: floor for the relative-power features (dB): below this nothing is measurable
REL_FLOOR_DB = -45.0


def _rel_db(x: float, ref: float) -> float:
    return float(max(10 * np.log10(max(x, 1e-12) / max(ref, 1e-12)), REL_FLOOR_DB))


def body_fluct_db(t_s: Sequence[float], body_snr_db: Sequence[float]) -> float:
    """Frame-to-frame fluctuation of the body peak (dB): the std of its residual from a
    straight line in time (a range or aspect trend over the track is not a fluctuation:
    an approaching steady reflector gains 40 log10 R dB), with the two fitted parameters'
    degrees of freedom given back; 0 with fewer than 4 frames."""
    y = np.asarray(body_snr_db, float)
    if len(y) < 4:
        return 0.0
    t = np.asarray(t_s, float)
    t = t - t.mean()
    A = np.stack([np.ones_like(t), t], axis=1)
    r = y - A @ np.linalg.lstsq(A, y, rcond=None)[0]
    return float(np.sqrt(np.sum(r ** 2) / (len(y) - 2)))


def mds_features(m: MdsMap, h: Optional[HermResult]) -> Dict[str, float]:
    f_, nb = m.power.shape
    dvb = m.speed_mps[1] - m.speed_mps[0]
    k = np.round((m.body_speed_mps - m.speed_mps[0]) / dvb).astype(int)
    idx = (np.arange(nb)[None, :] + k[:, None] - nb // 2) % nb
    a = np.take_along_axis(m.power, idx, axis=1) - 1.0  # excess, body in the centre bin
    off = m.speed_mps - m.speed_mps[nb // 2]  # offset from the body (centre) in m/s
    near = (np.abs(off) >= max(NEAR_MIN_MPS, 2.5 * m.dv)) & (np.abs(off) <= NEAR_MAX_MPS)
    far = np.abs(off) > NEAR_MAX_MPS
    body = np.maximum(10 ** (m.body_snr_db / 10) - 1, 1e-6)  # per frame
    near_f = a[:, near].sum(axis=1)
    far_f = a[:, far].sum(axis=1)
    near_tot = float(np.sum(near_f))
    # noise std of an excess sum over n bins of F frames of a noise-normalised spectrum:
    # each bin of the 5-channel sum has variance ~1/5; zero padding correlates neighbours
    n_ch = 5.0
    def _z(total, nbins):
        return float(np.clip(total / np.sqrt(max(nbins, 1) * f_ / (n_ch * m.pad)), -10, 200))
    w = np.clip(a[:, near].mean(axis=0), 0, None)
    spread = float(np.sqrt(np.sum(w * off[near] ** 2) / np.sum(w))) if np.sum(w) > 0 else 0.0
    nf = np.clip(near_f, 0, None)
    cv = float(np.std(nf) / (np.mean(nf) + 1e-9)) if f_ > 1 else 0.0
    return {
        "herm_z": float(np.clip(h.score_z if h is not None else 0.0, -5, 60)),
        # the estimator's decision (track-before-detect or, on long tracks, the pooled
        # statistic): not a model input, used by classify.decide
        "herm_found": float(bool(h is not None and h.found)),
        "body_snr_db": float(np.median(m.body_snr_db)),
        # not a model input: the echo's fluctuation (classify.bird_evidence)
        "body_fluct_db": body_fluct_db(m.t_s, m.body_snr_db),
        "near_rel_db": _rel_db(near_tot, float(np.sum(body))),
        "far_rel_db": _rel_db(float(np.sum(far_f)), float(np.sum(body))),
        "near_z": _z(near_tot, int(near.sum())),
        "far_z": _z(float(np.sum(far_f)), int(far.sum())),
        "near_spread_mps": spread,
        "near_cv": float(min(cv, 5.0)),
        "body_speed_mps": float(np.median(np.abs(m.body_speed_unwrapped_mps))),
        "log2_chirps": float(np.log2(m.n_chirps)),
    }


def trajectory_features(rows: Sequence[Mapping[str, float]]) -> Dict[str, float]:
    if not rows:
        return {"speed_mps": 0.0, "hover_frac": 0.0, "speed_std_mps": 0.0, "vz_std_mps": 0.0}
    v = np.array([[float(r["vx_mps"]), float(r["vy_mps"]), float(r["vz_mps"])] for r in rows])
    v = v[np.all(np.isfinite(v), axis=1)]
    if len(v) == 0:
        return {"speed_mps": 0.0, "hover_frac": 0.0, "speed_std_mps": 0.0, "vz_std_mps": 0.0}
    sp = np.linalg.norm(v, axis=1)
    return {"speed_mps": float(np.median(sp)), "hover_frac": float(np.mean(sp < 1.0)),
            "speed_std_mps": float(np.std(sp)), "vz_std_mps": float(np.std(v[:, 2]))}


def features(m: MdsMap, h: Optional[HermResult], rows: Sequence[Mapping[str, float]]) -> Dict[str, float]:
    d = mds_features(m, h)
    d.update(trajectory_features(rows))
    return d


def vector(d: Mapping[str, float]) -> np.ndarray:
    return np.array([float(d[k]) for k in FEATURES])
