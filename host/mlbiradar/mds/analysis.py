"""One track (or gate) through the whole MDS analysis: map -> HERM -> features -> class."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

from ..config import RadarConfig
from . import classify, clutter, features as feat, herm, maps
from .synth import Record


@dataclass
class TrackMds:
    map: maps.MdsMap
    herm: herm.HermResult
    features: Dict[str, float]
    cls: str
    confidence: float
    posteriors: Dict[str, float]
    n_frames: int
    #: which rule decided the class (classify.decide_why)
    reason: str = "model"

    def summary(self) -> dict:
        m = self.map
        return {
            "n_frames": self.n_frames,
            "chirps_per_frame": m.n_chirps,
            "t_start_s": float(m.t_s[0]), "t_end_s": float(m.t_s[-1]),
            "speed_resolution_mps": m.dv, "unambiguous_speed_mps": m.v_un,
            "body_speed_mps_median": float(np.median(m.body_speed_unwrapped_mps)),
            "body_speed_wrapped_frames": int(np.sum(m.body_wraps != 0)),
            "body_snr_db_median": float(np.median(m.body_snr_db)),
            "herm": self.herm.to_dict(),
            "herm_spacing_hz": self.herm.flash_rate_hz if self.herm.found else None,
            "herm_spacing_mps": self.herm.line_spacing_mps if self.herm.found else None,
            "rotor_rate_hz": self.herm.rotor_rate_hz if self.herm.found else None,
            "n_rotors": self.herm.n_rotors,
            "features": self.features,
            "class": self.cls, "class_confidence": self.confidence, "posteriors": self.posteriors,
            "class_reason": self.reason,
        }


def track_radial_velocity(rows: Sequence[Mapping[str, float]], t_s: Sequence[float]) -> Optional[np.ndarray]:
    """Range rate v . r/|r| of the track interpolated at times t_s (unwrapped: it comes from
    positions and velocities, not from the Doppler)."""
    if not rows:
        return None
    t = np.array([float(r["t_s"]) for r in rows])
    p = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in rows])
    v = np.array([[float(r["vx_mps"]), float(r["vy_mps"]), float(r["vz_mps"])] for r in rows])
    rr = np.sum(p * v, axis=1) / np.maximum(np.linalg.norm(p, axis=1), 1e-9)
    o = np.argsort(t)
    return np.interp(np.asarray(t_s, float), t[o], rr[o])


def analyze(cfg: RadarConfig, records: Sequence[Record], rows: Sequence[Mapping[str, float]] = (),
            model: Optional[classify.Model] = None, window: str = "hann",
            ref_speed_mps: Optional[Sequence[float]] = None) -> TrackMds:
    """Analyse the records of one track (all with the same chirp count)."""
    if not records:
        raise ValueError("no records to analyse")
    x = np.stack([r.x for r in records])
    npow = np.array([r.noise_power for r in records])
    t = np.array([r.t_s for r in records])
    if ref_speed_mps is None:
        ref = track_radial_velocity(rows, t) if rows else None
        if ref is None:
            ref = np.array([r.radial_velocity_mps for r in records])
            ref = ref if np.all(np.isfinite(ref)) else None
    else:
        ref = np.asarray(ref_speed_mps, float)
    # static clutter in the gate: cancelled per frame where the body is clear of 0 m/s
    # (clutter.cancel_static), by the track's / detection's speed and by the body found on
    # a first map (without a reference only the latter; a clutter line stronger than the
    # body puts it at 0: nothing is cancelled)
    c = cfg.replace(chirps_per_frame=x.shape[-1])
    v_meas = maps.build_map(cfg, x, npow, t, win=window, pad=1, ref_speed_mps=ref).body_speed_mps
    x, static_db = clutter.cancel_static(x, v_meas if ref is None else ref, npow,
                                         v_un=c.unambiguous_speed_mps, dv=c.speed_resolution_mps,
                                         shape=clutter.slow_time_shape(window, x.shape[-1]),
                                         measured_speed_mps=v_meas)
    m = maps.build_map(cfg, x, npow, t, win=window, pad=herm.PAD, ref_speed_mps=ref)
    h = herm.estimate_track(cfg, x, m, noise_power=npow)
    f = feat.features(m, h, rows)
    # not model inputs: how many frames had a static part cancelled, and its median level
    f["static_cancelled_frac"] = float(np.mean(np.isfinite(static_db)))
    f["static_db"] = float(np.nanmedian(static_db)) if np.any(np.isfinite(static_db)) else 0.0
    if not rows:
        # no track (a gate and a time span): the radial body speed stands in for the
        # trajectory (a lower bound of the speed; vertical motion unseen)
        sp = np.abs(m.body_speed_unwrapped_mps)
        f.update(speed_mps=float(np.median(sp)), hover_frac=float(np.mean(sp < 1.0)),
                 speed_std_mps=float(np.std(sp)), vz_std_mps=0.0)
    model = model or classify.load()
    cls, conf, post, why = classify.decide_why(model, f, len(records))
    return TrackMds(map=m, herm=h, features=f, cls=cls, confidence=conf, posteriors=post,
                    n_frames=len(records), reason=why)
