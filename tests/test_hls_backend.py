"""--fabric hls: the kernels through the C ABI give exactly FabricModel's products."""
from __future__ import annotations

import numpy as np
import pytest

from mlbiradar.config import RadarConfig
from mlbiradar.fabric import FabricModel, HlsFabric, make_fabric
from mlbiradar.fabric import phase_extract as P
from mlbiradar.fabric import signals as S
from mlbiradar.types import RawFrame

pytestmark = pytest.mark.csim


def test_hls_backend_identical_products():
    cfg = RadarConfig().replace(samples_per_chirp=1024, chirps_per_frame=16, max_range_m=150.0)
    rng = np.random.default_rng(30)
    n, nd = cfg.samples_per_chirp, cfg.chirps_per_frame
    x = S.noise(cfg, (5, nd, n), rng)
    i = np.arange(n)
    x = x + cfg.sine_amplitude_counts(-30) * np.cos(2 * np.pi * 17.3 * i / n + rng.uniform(0, 6, (5, nd, 1)))
    x = x + cfg.sine_amplitude_counts(-5) * np.cos(2 * np.pi * 2 * i / n)  # strong leakage-like tone
    fab = make_fabric(cfg, "hls")
    assert isinstance(fab, HlsFabric)
    fab.gate = 17
    model = FabricModel(cfg)
    for f in range(2):
        raw = RawFrame(f, f * 100, S.quantise(x if f == 0 else x[:, ::-1].copy(), cfg.adc_bits))
        a, b = fab.process(raw), model.process(raw)
        for name in ("cube", "power", "phases", "ref_phase", "range_profiles"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert (a.power_to_dbm_db, a.phase_lsb_rad, a.n_chirps) == (b.power_to_dbm_db, b.phase_lsb_rad, b.n_chirps)
        assert np.array_equal(fab.last_tap, P.range_gate_tap(b.range_profiles, 17))
        assert a.fabric == "hls"
    assert fab.flags == 0 and not fab.overflow and not fab.tlast_error
