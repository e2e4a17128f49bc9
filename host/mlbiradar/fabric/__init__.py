"""Bit-accurate golden models of the fabric DSP and their float references.

    RawFrame --range_fft--> range profiles --doppler_fft--> cube --phase_extract--> power, phases, ref phase

* :class:`FabricModel` (``fabric="fixed"``): the fixed-point models, bit for bit what the HLS
  kernels in ``hls/range_fft``, ``hls/doppler_fft``, ``hls/phase_extract`` compute.
* :class:`mlbiradar.fabric.reference.FloatFabric` (``fabric="float"``): the same chain in float64.
* :class:`mlbiradar.fabric.hls_backend.HlsFabric` (``fabric="hls"``): the C-simulated kernels.

This ``__init__`` stays light: names are imported lazily so that sibling modules (``dds``,
``decimator``, ``capture5``) can be imported without pulling in the FFT models.
"""
from __future__ import annotations

import importlib

__all__ = ["FabricModel", "FloatFabric", "HlsFabric", "make_fabric", "tone_gain_db", "bench", "bench_fabric"]

_LAZY = {
    "FabricModel": ("mlbiradar.fabric.model", "FabricModel"),
    "make_fabric": ("mlbiradar.fabric.model", "make_fabric"),
    "tone_gain_db": ("mlbiradar.fabric.model", "tone_gain_db"),
    "FloatFabric": ("mlbiradar.fabric.reference", "FloatFabric"),
    "HlsFabric": ("mlbiradar.fabric.hls_backend", "HlsFabric"),
    "bench": ("mlbiradar.fabric.benchmark", "bench"),
    "bench_fabric": ("mlbiradar.fabric.benchmark", "bench_fabric"),
}


def __getattr__(name):
    if name in _LAZY:
        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'mlbiradar.fabric' has no attribute {name!r}")
