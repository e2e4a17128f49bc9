"""Float64 references of the fabric blocks with the FabricModel API (fabric="float").

Same windows (ideal, unquantised), same scale factors (x 2^XW_FRAC after the window,
/ 2^DOP_SHIFT after the Doppler FFT, / 2^POWER_SHIFT for the power), no rounding, no
saturation: the difference to :class:`~mlbiradar.fabric.model.FabricModel` is exactly the
fixed-point error, which the tests and docs/fabric.md report as SQNR.
"""
from __future__ import annotations

import numpy as np

from ..config import RadarConfig
from ..types import FrameProducts, RawFrame
from . import formats as F
from .doppler_fft import doppler_fft_float
from .model import check_frame, power_to_dbm_db
from .phase_extract import phases_float, power_float, ref_phase_float
from .range_fft import range_fft_float


class FloatFabric:
    name = "float"

    def __init__(self, cfg: RadarConfig):
        self.cfg = cfg
        self.overflow = False

    def range_profiles(self, samples: np.ndarray) -> np.ndarray:
        return range_fft_float(samples, self.cfg.n_range_bins)

    def process(self, raw: RawFrame) -> FrameProducts:
        s = check_frame(self.cfg, raw)
        rp = self.range_profiles(s)
        cube = doppler_fft_float(rp)
        return FrameProducts(
            frame_index=raw.frame_index, first_chirp=raw.first_chirp, n_chirps=s.shape[1],
            cube=cube, power=power_float(cube), power_to_dbm_db=power_to_dbm_db(self.cfg, s.shape[1]),
            phases=phases_float(cube), phase_lsb_rad=F.phase_lsb_rad(), range_profiles=rp,
            fabric=self.name, ref_phase=ref_phase_float(cube))
