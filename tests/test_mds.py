"""Micro-Doppler part: unit tests on the part's own slow-time generator (fast)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from mlbiradar.config import RadarConfig
from mlbiradar.errors import InputError
from mlbiradar.mds import classify, gate, herm, maps, synth
from mlbiradar.mds.analysis import analyze


def _map(cfg, seg, **kw):
    x = np.stack([r.x for r in seg.records])
    return x, maps.build_map(cfg, x, [r.noise_power for r in seg.records], [r.t_s for r in seg.records],
                             pad=herm.PAD, ref_speed_mps=[r.radial_velocity_mps for r in seg.records], **kw)


def test_noise_only_map_reads_zero_db():
    cfg = RadarConfig(chirps_per_frame=64)
    rng = np.random.default_rng(1)
    x = (rng.standard_normal((40, 5, 64)) + 1j * rng.standard_normal((40, 5, 64))) / np.sqrt(2)
    for win in maps.WINDOWS:
        p = maps.doppler_spectra(x, np.ones(40), win, pad=2)
        assert abs(p.mean() - 1) < 0.02, win


def test_speed_axis_and_wrap_from_the_track():
    cfg = RadarConfig(chirps_per_frame=256)
    ax = maps.speed_axis(cfg, 256)
    assert ax[129] - ax[128] == pytest.approx(cfg.speed_resolution_mps)
    assert ax[0] == pytest.approx(-cfg.unambiguous_speed_mps)
    # a body at 30 m/s wraps to 30 - 2 V_un; the track's range rate unwraps it
    seg = synth.drone(cfg, np.random.default_rng(2), n_frames=3, speed_mps=0.0, blade_to_body=0.0)
    n = np.arange(256) * cfg.pri_s
    v = 30.0
    tone = np.exp(2j * np.pi * (2 * v / cfg.wavelength_m) * n)
    x = np.stack([r.x + 3 * tone[None, :] for r in seg.records])
    m = maps.build_map(cfg, x, [1.0] * 3, [0, 1, 2], ref_speed_mps=[v] * 3)
    assert np.all(m.body_wraps == 1)
    assert np.allclose(m.body_speed_unwrapped_mps, v, atol=cfg.speed_resolution_mps / 2)
    assert np.allclose(m.body_speed_mps, v - 2 * cfg.unambiguous_speed_mps, atol=cfg.speed_resolution_mps / 2)


@pytest.mark.parametrize("n", [64, 256])
def test_rayleigh_resolution_matches_eq11(n):
    cfg = RadarConfig(chirps_per_frame=n)
    seg = synth.drone(cfg, np.random.default_rng(5), n_frames=4, snr_db=30, speed_mps=8, blade_to_body=0.1)
    x = np.stack([r.x for r in seg.records])
    res = maps.rayleigh_resolution_mps(cfg, x, [1.0] * 4, pad=32,
                                       ref_speed_mps=[r.radial_velocity_mps for r in seg.records])
    assert np.median(res) == pytest.approx(cfg.speed_resolution_mps, rel=0.05)


@pytest.mark.parametrize("n,frames", [(256, 8), (64, 30)])
def test_herm_rotor_rate_on_synthetic_quadcopter(n, frames):
    """256 chirps: lines resolved, detected and the rate within 5 %.  64 chirps: the
    aliased lines nearly fill the 26 Hz bins, the detection statistic stays below the
    threshold at this SNR, but the estimate is still within 5 %."""
    cfg = RadarConfig(chirps_per_frame=n)
    ok = 0
    for seed in range(4):
        seg = synth.drone(cfg, np.random.default_rng(100 + seed), n_frames=frames, snr_db=30,
                          blade_to_body=0.5, rotor_rate_hz=100.0 + 7 * seed)
        x, m = _map(cfg, seg)
        h = herm.estimate(cfg, x, m)
        tr = seg.truth["rotor_rate_hz"]
        ok += (h.found or n < 256) and abs(h.rotor_rate_hz / tr - 1) < 0.05
        if h.found:
            assert h.n_lines >= 4
            assert h.line_spacing_mps == pytest.approx(h.flash_rate_hz * cfg.wavelength_m / 2)
    assert ok >= 3


def test_blind_rates_are_the_small_denominator_fractions_of_the_prf():
    """The comb's teeth fold into few groups near f = PRF/q (q = 6 ... 11 in the prior
    range): those rates are blind; ordinary rates (100 rev/s: f/PRF = 3/25) are not."""
    cfg = RadarConfig(chirps_per_frame=256)
    prf = 1.0 / cfg.pri_s
    grid = herm.N_BLADES * np.arange(*herm.ROTOR_RATE_PRIOR_HZ, 0.1)
    excl = herm.BODY_EXCLUSION_MPS / cfg.speed_resolution_mps / (256 * cfg.pri_s)
    blind = herm.blind_rates(grid, prf, excl, herm.BLIND_GROUP_HZ)
    for q in range(6, 12):
        assert blind[np.argmin(np.abs(grid - prf / q))], q
    for rot in (90.0, 100.0, 110.0, 130.0):
        assert not blind[np.argmin(np.abs(grid - 2 * rot))], rot
    assert 0.05 < blind.mean() < 0.15  # docs/mds.md: 11.9 %


def test_long_track_is_also_tested_window_by_window():
    """A hovering drone whose rotors are seen for 24 frames and then not (the same gate, the
    blades gone): the whole 48-frame track's statistic is diluted below the threshold, its
    first 24-frame window passes; a 48-frame track without rotors passes in no window."""
    cfg = RadarConfig(chirps_per_frame=256)

    def track(blades_first, blades_last, seed=301):
        rng = np.random.default_rng(seed)
        a = synth.drone(cfg, rng, n_frames=24, snr_db=24, hover=True, blade_to_body=blades_first,
                        rotor_rate_hz=100.0)
        b = synth.drone(cfg, rng, n_frames=24, snr_db=24, hover=True, blade_to_body=blades_last,
                        rotor_rate_hz=100.0, t0=a.records[-1].t_s + cfg.frame_s)
        recs = a.records + b.records
        x = np.stack([r.x for r in recs])
        m = maps.build_map(cfg, x, [r.noise_power for r in recs], [r.t_s for r in recs], pad=herm.PAD,
                           ref_speed_mps=[r.radial_velocity_mps for r in recs])
        return x, m, [r.noise_power for r in recs]

    x, m, npow = track(0.35, 1e-6)
    assert not herm.estimate(cfg, x, m, noise_power=npow).found
    h = herm.estimate_track(cfg, x, m, noise_power=npow)
    assert h.found and h.window == [0, herm.WINDOW_FRAMES]
    assert abs(h.rotor_rate_hz / 100.0 - 1) < 0.05
    x, m, npow = track(1e-6, 1e-6)
    assert not herm.estimate_track(cfg, x, m, noise_power=npow).found


def test_herm_not_found_in_noise_and_clutter():
    cfg = RadarConfig(chirps_per_frame=256)
    for seed in range(4):
        seg = synth.clutter(cfg, np.random.default_rng(200 + seed), n_frames=8, snr_db=30)
        x, m = _map(cfg, seg)
        assert not herm.estimate(cfg, x, m).found


def test_classifier_on_fresh_synthetic_tracks():
    """Held-out generator seeds (training used 1000...): most tracks right, none absurd."""
    cfg = RadarConfig(chirps_per_frame=256)
    model = classify.load()
    right = 0
    cases = [("drone", dict(blade_to_body=0.5, snr_db=28)), ("bird", dict(snr_db=28)),
             ("clutter", dict(snr_db=45))]
    for i, (cls, kw) in enumerate(cases * 3):
        rng = np.random.default_rng(555000 + i)
        seg = getattr(synth, cls)(cfg, rng, n_frames=8, **kw)
        res = analyze(cfg, seg.records, seg.rows, model=model)
        right += res.cls == cls
        assert res.cls in ("drone", "bird", "clutter", "unknown")
        assert 0 <= res.confidence <= 1
    assert right >= 8


def test_model_file_errors(tmp_path):
    p = tmp_path / "m.json"
    p.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        classify.load(p)
    d = json.loads(classify.MODEL_PATH.read_text())
    d["features"] = ["x"]
    p.write_text(json.dumps(d))
    with pytest.raises(InputError, match="features"):
        classify.load(p)
    d = json.loads(classify.MODEL_PATH.read_text())
    del d["W"]
    p.write_text(json.dumps(d))
    with pytest.raises(InputError, match="W"):
        classify.load(p)


def test_gate_noise_and_best_gate():
    rng = np.random.default_rng(3)
    rp = (rng.standard_normal((5, 64, 100)) + 1j * rng.standard_normal((5, 64, 100))) * 2.0
    rp[:, :, 40] += 30 * np.exp(2j * np.pi * 0.1 * np.arange(64))[None, :]
    rp[:, :, 10] += 1000.0  # static clutter: removed before the noise estimate
    assert gate.noise_power(rp) == pytest.approx(8.0, rel=0.05)
    assert gate.noise_power(rp, around=40) == pytest.approx(8.0, rel=0.08)
    assert gate.best_gate(rp, 39.4) == 40
    assert gate.best_gate(rp, 41.0) == 40


class _P:  # a minimal FrameProducts stand-in for the stage
    def __init__(self, rp, k):
        self.range_profiles, self.cube, self.frame_index = rp, None, k


def test_stage_memory_is_bounded_and_rows_get_a_class(tmp_path):
    from types import SimpleNamespace
    from mlbiradar.mds import stage as st
    from mlbiradar.types import Detection
    cfg = RadarConfig(chirps_per_frame=64)
    ctx = SimpleNamespace(cfg=cfg, out_dir=tmp_path, tracks=None, figures=[], report_sections=[], metrics={})
    s = st.MdsStage(ctx)
    s.begin(ctx)
    rng = np.random.default_rng(4)
    old = st.MAX_RECORDS
    st.MAX_RECORDS = 50
    try:
        seg = synth.drone(cfg, rng, n_frames=120, snr_db=30, blade_to_body=0.5, range_m=300.0, speed_mps=5)
        rows = []
        for k, r in enumerate(seg.records):
            rp = (rng.standard_normal((5, 64, 200)) + 1j * rng.standard_normal((5, 64, 200))).astype(np.complex64) / np.sqrt(2)
            b = int(round(r.range_m / cfg.range_bin_m))
            rp[:, :, b] = r.x
            det = Detection(t_s=r.t_s, frame=k, range_bin=float(b), doppler_bin=0.0, range_m=b * cfg.range_bin_m,
                            radial_velocity_mps=r.radial_velocity_mps, snr_db=30.0, power_dbm=-70.0,
                            channels=np.zeros(5, complex))
            s.frame(ctx, _P(rp, k), [det])
            assert len(s.records) <= st.MAX_RECORDS
            row = dict(seg.rows[k], track_id=7, range_m=b * cfg.range_bin_m)
            rows.append(row)
        assert s.n_dropped > 0
        ctx.tracks = rows
        s.end(ctx)
    finally:
        st.MAX_RECORDS = old
    assert all("class" in r and "class_confidence" in r for r in ctx.tracks)
    assert ctx.tracks[0]["class"] in ("drone", "bird", "clutter", "unknown")
    assert ctx.metrics["mds"]["tracks"][7]["n_frames"] >= 20
    assert ctx.figures and ctx.figures[0][1].exists()


def test_command_needs_track_or_gate(tmp_path):
    from mlbiradar.cli import main
    import mlbiradar.cli as cli
    if "mds" not in cli.COMMANDS:
        pytest.fail("mds is not registered in cli.COMMANDS")
    assert main(["mds", str(tmp_path / "nothing"), "--out", str(tmp_path / "o")]) == 2


def test_bench_mds_returns_costs():
    from mlbiradar.mds import bench_mds
    r = bench_mds(RadarConfig(chirps_per_frame=64), n_frames=6, repeats=1)
    assert r["track_analysis_s"] > 0 and r["per_frame_record_s"] > 0


def test_stage_without_tracks_uses_detection_chains(tmp_path):
    from types import SimpleNamespace
    from mlbiradar.mds import stage as st
    from mlbiradar.types import Detection
    cfg = RadarConfig(chirps_per_frame=256)
    ctx = SimpleNamespace(cfg=cfg, out_dir=tmp_path, tracks=None, figures=[], report_sections=[], metrics={})
    s = st.MdsStage(ctx)
    s.begin(ctx)
    rng = np.random.default_rng(9)
    seg = synth.drone(cfg, rng, n_frames=6, snr_db=30, blade_to_body=0.5, range_m=400.0, speed_mps=3)
    for k, r in enumerate(seg.records):
        rp = (rng.standard_normal((5, 256, 200)) + 1j * rng.standard_normal((5, 256, 200))).astype(np.complex64) / np.sqrt(2)
        b = int(round(r.range_m / cfg.range_bin_m))
        rp[:, :, b] = r.x
        det = Detection(t_s=r.t_s, frame=k, range_bin=float(b), doppler_bin=0.0, range_m=b * cfg.range_bin_m,
                        radial_velocity_mps=r.radial_velocity_mps, snr_db=30.0, power_dbm=-70.0,
                        channels=np.zeros(5, complex))
        s.frame(ctx, _P(rp, k), [det])
    s.end(ctx)
    ch = ctx.metrics["mds"]["detection_chains"]["d1"]
    assert ch["n_frames"] == 6
    assert ctx.figures and "detection chain" in ctx.figures[0][0]


def test_cube_slow_time_per_gate_equals_the_whole_cube_transform():
    """The board path recovers a gate's slow time from the cube (no range-gate tap) gate by
    gate; it must equal the inverse Doppler FFT of the whole cube bit for bit."""
    from mlbiradar.mds import gate
    rng = np.random.default_rng(0)
    cube = rng.normal(size=(5, 64, 96)) + 1j * rng.normal(size=(5, 64, 96))
    full = np.fft.ifft(cube, axis=1)
    st = gate.CubeSlowTime(cube)
    assert st.shape == cube.shape
    for g in (0, 17, 95):
        assert np.array_equal(st[:, :, g], full[:, :, g])
    idx = np.array([3, 4, 5, 40, 90])
    assert np.array_equal(st[:, :, idx], full[:, :, idx])
    assert gate.noise_power(st, around=40) == gate.noise_power(full, around=40)
    assert gate.noise_power(st) == gate.noise_power(full)
    assert gate.best_gate(st, 17.3) == gate.best_gate(full, 17.3)
    with pytest.raises(TypeError):
        st[0]
