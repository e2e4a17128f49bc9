"""Evaluation on the project's simulator and fabric model (not the part's own generator).

``python -m mlbiradar.mds.simeval --n 20 --seed 70000`` simulates single-target tracks
(quadcopter, hovering quadcopter, bird) at random ranges with ``mlbiradar.sim``, runs the
fixed-point ``FabricModel``, gates each frame at the target (truth range) and classifies
the track; prints the confusion matrix and the rotor-rate errors.

Speed: the simulation uses ``samples_per_chirp = 2048`` (the range FFT length does not
matter for the slow time of a gate), which shortens the sampled window 4 x and costs SNR:
the FFT's coherent gain and, more, the share of the window the delayed echo fills; the
targets' RCS is raised by exactly that loss (:func:`snr_compensation_db`, checked against
point targets simulated with both sample counts in the tests), so tracks have the SNR of
the full 8192-sample window.  The SNR that
selects tracks is the *measured* one: the median over frames of the body's peak in the
rectangular-window map of the gate over the noise (what the detector calls SNR), and a
track is kept only if it is at least ``--min-snr`` (the coarse 20 m gates of the short FFT
add a straddle loss, so measured SNRs run several dB below the radar equation's).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..config import RadarConfig
from . import classify, gate
from .analysis import analyze
from .synth import Record

FULL_SAMPLES = 8192
FAST_SAMPLES = 2048  #: 10 us window: the echo of a target at 800 m still fills 47 % of it


def fast_config(chirps: int, max_range_m: float = 1000.0, samples_per_chirp: int = FAST_SAMPLES) -> RadarConfig:
    return RadarConfig().replace(samples_per_chirp=samples_per_chirp, max_range_m=max_range_m,
                                 chirps_per_frame=chirps)


def point_snr_db(samples_per_chirp: int, rcs_dbsm: float = -20.0, range_m: float = 400.0) -> float:
    """Measured SNR (rect map, range-gate tap) of a constant-RCS point target (used by the
    tests to check :func:`snr_compensation_db`)."""
    from ..capture import read_capture
    from ..fabric import FabricModel
    from ..sim import simulate
    from .maps import build_map
    base = RadarConfig().replace(samples_per_chirp=samples_per_chirp, max_range_m=1000.0)
    sc = {"name": "snrcal", "chirps_per_frame": 64, "frames": 1,
          "targets": [{"id": 1, "kind": "point", "rcs_dbsm": rcs_dbsm, "rcs_model": "constant",
                       "position_m": [0.0, range_m, 0.0]}]}
    with tempfile.TemporaryDirectory(prefix="mds-snrcal-") as tmp:
        cap = read_capture(simulate(sc, cfg=base, out_dir=tmp, seed=1))
        cfg = cap.config()
        pr = FabricModel(cfg).process(cap.frame(0))
        x, g, npow, _ = gate.gate_slow_time(pr, cfg, range_m=range_m)
    m = build_map(cfg, x[None], [npow], [0.0], win="rect")
    return float(m.body_snr_db[0])


def echo_gain(cfg: RadarConfig, range_m: float) -> float:
    """Amplitude share of the echo in the range FFT: the echo arrives tau = 2R/c after the
    sweep and the window start (the simulator gates it, eq. 5's second rect), so only the
    window's weights from tau on collect it.  The range FFT's window is Hann (its low
    weights at the start make the loss smaller than the bare time share)."""
    from ..config import C0
    n = cfg.samples_per_chirp
    w = 0.5 - 0.5 * np.cos(2 * np.pi * (np.arange(n) + 0.5) / n)
    k0 = int(np.ceil(2 * range_m / C0 * cfg.sample_rate_hz))
    return float(w[k0:].sum() / w.sum())


def snr_compensation_db(cfg: RadarConfig, range_m: float) -> float:
    """RCS boost (dB) that gives a short-window simulation the SNR of the full window at
    range_m: the coherent gain of the FFT length, 10 log10(8192 / N), and the echo's share
    of the window, which a short window loses fast (at 1024 samples = 5 us, the echo of a
    target at 400 m fills only 47 % of it, and beyond 750 m none of it)."""
    full = cfg.replace(samples_per_chirp=FULL_SAMPLES)
    ef, es = echo_gain(full, range_m), echo_gain(cfg, range_m)
    if es <= 0.05:
        raise ValueError(f"samples_per_chirp={cfg.samples_per_chirp}: the {cfg.window_s * 1e6:.1f} us window "
                         f"holds almost none of the echo of a target at {range_m:.0f} m")
    return 10 * math.log10(FULL_SAMPLES / cfg.samples_per_chirp) + 20 * math.log10(ef / es)


def expected_snr_db(range_m: float, rcs_dbsm: float, chirps: int) -> float:
    """Doppler-cell SNR of a target with the full 8192-sample window (radar equation)."""
    cfg = RadarConfig(chirps_per_frame=chirps)
    return cfg.received_power_dbm(range_m, 10 ** (rcs_dbsm / 10)) - cfg.rd_noise_floor_at_config_dbm


def scenario(kind: str, range_m: float, chirps: int, n_frames: int, rng: np.random.Generator,
             rcs_boost_db: float, frame_interval_s: Optional[float] = None,
             overrides: Optional[dict] = None, anchor: str = "start") -> Tuple[dict, dict]:
    """A one-target scenario dict for mlbiradar.sim, and the target's nominal parameters.

    anchor: "start" puts the target at range_m at the first frame; "middle" at the middle
    of the observation (long tracks: a 15 s track at 18 m/s moves 270 m, and "a drone at
    800 m" should mean the range it is observed around, not where it started)."""
    frame_s = chirps * 0.6e-3
    dur = (frame_interval_s or frame_s) * n_frames + 1.0
    az = math.radians(rng.uniform(-30, 30))
    h = rng.uniform(5, 40)
    p0 = np.array([range_m * math.sin(az), range_m * math.cos(az), h])
    if kind == "hover":
        speed = 0.0
    elif kind == "bird":
        speed = rng.uniform(6, 18)
    else:
        speed = rng.uniform(3, 18)
    hd = rng.uniform(0, 2 * math.pi)
    v = speed * np.array([math.cos(hd), math.sin(hd), rng.normal(0, 0.05)])
    if anchor == "middle":
        p0 = p0 - v * (frame_interval_s or frame_s) * n_frames / 2
    elif anchor != "start":
        raise ValueError(f"anchor must be 'start' or 'middle', not {anchor!r}")
    p1 = p0 + v * dur
    t = {"id": 1, "kind": "quadcopter" if kind == "drone" else kind,
         "waypoints": [[0.0] + p0.tolist(), [dur] + p1.tolist()], "interpolation": "linear"}
    if kind == "bird":
        t.update(rcs_dbsm=rng.uniform(-27, -20), wingspan_m=rng.uniform(0.5, 1.3),
                 flap_hz=rng.uniform(3, 9), flap_amplitude_deg=rng.uniform(30, 50))
    else:
        t.update(rcs_dbsm=rng.uniform(-23, -17), rotor_rate_hz=rng.uniform(85, 130))
    if overrides:
        t.update(overrides)
    nominal = dict(t)
    t = dict(t, rcs_dbsm=t["rcs_dbsm"] + rcs_boost_db)
    sc = {"name": f"mds_{kind}", "description": f"MDS evaluation: one {kind}",
          "chirps_per_frame": chirps, "frames": n_frames,
          "frame_interval_s": frame_interval_s or frame_s, "targets": [t]}
    return sc, nominal


def simulate_track(kind: str, range_m: float, chirps: int, n_frames: int, seed: int,
                   frame_interval_s: Optional[float] = None, overrides: Optional[dict] = None,
                   workdir: Optional[Path] = None, rng: Optional[np.random.Generator] = None,
                   anchor: str = "start", samples_per_chirp: int = FAST_SAMPLES):
    """(records, rows, info) of one simulated track gated at its truth range.

    samples_per_chirp: 2048 by default; long tracks whose range changes by 100 m or more
    use 4096, whose SNR compensation is nearly flat with range (3.4 dB at 600 m, 4.4 dB at
    950 m, against 9.2 ... 17.9 dB at 2048: the compensation is computed at range_m only)."""
    from ..capture import read_capture
    from ..fabric import FabricModel
    from ..sim import simulate
    rng = rng or np.random.default_rng(seed)
    cfg = fast_config(chirps, samples_per_chirp=samples_per_chirp)
    sc, nominal = scenario(kind, range_m, chirps, n_frames, rng, snr_compensation_db(cfg, range_m),
                           frame_interval_s, overrides, anchor)
    tmp = Path(workdir or tempfile.mkdtemp(prefix="mds-simeval-"))
    path = simulate(sc, cfg=cfg, out_dir=tmp, seed=seed, name=f"{kind}_{seed}")
    cap = read_capture(path)
    ccfg = cap.config()
    meta = json.loads(Path(path).read_text())["global"]
    tinfo = meta.get("sim:targets", [{}])[0]
    truth = cap.truth
    fab = FabricModel(ccfg)
    records, rows = [], []
    for raw in cap.frames():
        pr = fab.process(raw)
        t_c = pr.t_center_s(ccfg.pri_s)
        tr = truth[np.argmin(np.abs(truth["t_s"] - t_c))]
        p = np.array([tr["x_m"], tr["y_m"], tr["z_m"]])
        v = np.array([tr["vx_mps"], tr["vy_mps"], tr["vz_mps"]])
        r = float(np.linalg.norm(p))
        x, g, npow, win = gate.gate_slow_time(pr, ccfg, range_m=r)
        records.append(Record(t_s=t_c, frame=pr.frame_index, x=x, noise_power=npow, range_m=r,
                              radial_velocity_mps=float(v @ p / r)))
        rows.append({"t_s": t_c, "track_id": 1, "x_m": p[0], "y_m": p[1], "z_m": p[2],
                     "vx_mps": v[0], "vy_mps": v[1], "vz_mps": v[2], "range_m": r})
    info = {"kind": kind, "range_m": range_m, "chirps": chirps, "seed": seed,
            "rcs_dbsm": nominal["rcs_dbsm"], "expected_snr_db": expected_snr_db(range_m, nominal["rcs_dbsm"], chirps),
            "rotor_rates_hz": tinfo.get("rotor_rates_hz"), "flap_hz": tinfo.get("flap_hz"), "config": ccfg}
    for f in tmp.glob(f"{kind}_{seed}*"):
        f.unlink()
    return records, rows, info


def measured_snr_db(cfg: RadarConfig, records) -> float:
    """Median body peak over noise in the rectangular-window map (the detector's SNR)."""
    from .maps import build_map
    x = np.stack([r.x for r in records])
    m = build_map(cfg, x, [r.noise_power for r in records], [r.t_s for r in records], win="rect",
                  ref_speed_mps=[r.radial_velocity_mps for r in records])
    return float(np.median(m.body_snr_db))


def evaluate(n_per_class: int, seed0: int, chirps=(64, 256), min_snr_db: float = 15.0,
             progress: bool = False, frames: Optional[Dict[int, int]] = None,
             range_m: Tuple[float, float] = (200.0, 800.0)) -> dict:
    model = classify.load()
    labels = list(classify.CLASSES) + [classify.UNKNOWN]
    C = np.zeros((len(classify.CLASSES), len(labels)), dtype=int)
    rotor_err = []
    items = []
    k = 0
    for n in chirps:
        n_frames = (frames or {}).get(n, 6 if n >= 256 else 16)
        for kind in ("drone", "hover", "bird"):
            reps = n_per_class if kind == "bird" else max(1, n_per_class // 2) if kind == "hover" else n_per_class - n_per_class // 2
            done = 0
            while done < reps:
                seed = seed0 + k
                k += 1
                rng = np.random.default_rng(seed)
                rcs_guess = -20.0 if kind != "bird" else -23.5
                r = float(rng.uniform(*range_m))
                if expected_snr_db(r, rcs_guess - 3, n) - 9.0 < min_snr_db - 3:
                    continue
                recs, rows, info = simulate_track(kind, r, n, n_frames, seed, rng=rng)
                snr = measured_snr_db(info["config"], recs)
                if snr < min_snr_db:
                    continue
                res = analyze(info["config"], recs, rows, model=model)
                true = "bird" if kind == "bird" else "drone"
                C[classify.CLASSES.index(true), labels.index(res.cls)] += 1
                if res.herm.found and info["rotor_rates_hz"]:
                    rotor_err.append(res.herm.rotor_rate_hz / float(np.mean(info["rotor_rates_hz"])) - 1)
                items.append({"kind": kind, "chirps": n, "range_m": round(r, 1), "seed": seed,
                              "snr_db": round(snr, 1), "class": res.cls,
                              "confidence": round(res.confidence, 3), "reason": res.reason,
                              "herm_found": res.herm.found,
                              "rotor_rate_hz": res.herm.rotor_rate_hz,
                              "true_rotor_hz": float(np.mean(info["rotor_rates_hz"])) if info["rotor_rates_hz"] else None})
                done += 1
                if progress:
                    print(items[-1], flush=True)
    db = C[:2, :2].trace() / max(C[:2].sum(), 1)
    return {"confusion": C.tolist(), "labels": labels, "drone_bird_accuracy": float(db),
            "rotor_rel_err": rotor_err, "items": items}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mlbiradar.mds.simeval", description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=10, help="tracks per class (drone = moving + hovering) and chirp count")
    ap.add_argument("--seed", type=int, default=70000)
    ap.add_argument("--min-snr", type=float, default=15.0)
    ap.add_argument("--json", default=None, help="write the result here")
    ap.add_argument("--frames64", type=int, default=16, help="frames per 64-chirp track")
    ap.add_argument("--frames256", type=int, default=6, help="frames per 256-chirp track")
    ap.add_argument("--chirps", default="64,256", help="chirp counts, comma-separated")
    ap.add_argument("--min-range", type=float, default=200.0, help="shortest range drawn (m)")
    ap.add_argument("--max-range", type=float, default=800.0, help="longest range drawn (m)")
    a = ap.parse_args(argv)
    t0 = time.time()
    res = evaluate(a.n, a.seed, chirps=tuple(int(c) for c in a.chirps.split(",")),
                   min_snr_db=a.min_snr, progress=True,
                   frames={64: a.frames64, 256: a.frames256}, range_m=(a.min_range, a.max_range))
    from .train import format_confusion
    print(format_confusion(np.array(res["confusion"])))
    print(f"drone/bird accuracy {res['drone_bird_accuracy']:.3f}; {len(res['items'])} tracks in {time.time() - t0:.0f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
