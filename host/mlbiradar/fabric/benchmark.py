"""Cost of the fabric models on this machine (offline only: on the board the fabric does it).

``bench_fabric(cfg)`` times one frame of each implementation and each fixed-point block;
``bench(quick)`` is the hook :mod:`mlbiradar.bench` calls (rows: name -> (value, unit)).
"""
from __future__ import annotations

import time
from typing import Dict

import numpy as np

from ..config import RadarConfig
from ..types import RawFrame
from . import signals as S


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_fabric(cfg: RadarConfig, repeats: int = 3, hls: bool = False) -> Dict[str, float]:
    """Seconds per frame (best of ``repeats``, one core) for a noise + tones frame of cfg."""
    from .doppler_fft import doppler_fft_fixed
    from .model import FabricModel
    from .phase_extract import phase_words_fixed, power_fixed
    from .range_fft import range_fft_fixed
    from .reference import FloatFabric

    rng = np.random.default_rng(0)
    x = S.realistic(cfg, cfg.n_channels * cfg.chirps_per_frame, rng).reshape(
        cfg.n_channels, cfg.chirps_per_frame, cfg.samples_per_chirp)
    raw = RawFrame(0, 0, x)
    model = FabricModel(cfg)
    model.process(raw)  # warm the table caches
    rp = range_fft_fixed(x, cfg.n_range_bins)
    cube, _ = doppler_fft_fixed(rp)
    out = {
        "fixed_s": _best(lambda: model.process(raw), repeats),
        "range_fft_s": _best(lambda: range_fft_fixed(x, cfg.n_range_bins), repeats),
        "doppler_fft_s": _best(lambda: doppler_fft_fixed(rp), repeats),
        "power_s": _best(lambda: power_fixed(cube), repeats),
        "phases_s": _best(lambda: phase_words_fixed(cube), repeats),  # 4 differences + ref
        "float_s": _best(lambda: FloatFabric(cfg).process(raw), repeats),
        "frame_period_s": cfg.frame_s,
        "samples": float(x.size),
    }
    if hls:
        from .hls_backend import HlsFabric
        h = HlsFabric(cfg)
        out["hls_s"] = _best(lambda: h.process(raw), 1)
    return out


def bench(quick: bool = False):
    rows = {}
    for n in ((64,) if quick else (64, 256)):
        cfg = RadarConfig(chirps_per_frame=n)
        r = bench_fabric(cfg, repeats=1 if quick else 3, hls=False)
        rows[f"FabricModel.process, {n}-chirp 5-channel frame"] = (r["fixed_s"] * 1e3, "ms (one core)")
        for blk in ("range_fft", "doppler_fft", "power", "phases"):
            rows[f"  {blk} model, {n} chirps"] = (r[f"{blk}_s"] * 1e3, "ms")
        rows[f"FloatFabric.process, {n} chirps"] = (r["float_s"] * 1e3, "ms")
        rows[f"range FFT model throughput, {n} chirps"] = (r["samples"] / r["range_fft_s"] / 1e6, "M samples/s")
    if not quick:
        r = bench_fabric(RadarConfig(), repeats=1, hls=True)
        rows["HlsFabric.process (C-simulated kernels), 64 chirps"] = (r["hls_s"] * 1e3, "ms")
    return rows
