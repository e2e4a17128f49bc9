"""Golden models of the fabric DSP: exactness of the fixed-point structure, SQNR against the
float references, bit growth / overflow, CORDIC error bound, calibration of the map."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mlbiradar.config import RadarConfig
from mlbiradar.errors import InputError
from mlbiradar.fabric import FabricModel, FloatFabric, make_fabric, tone_gain_db
from mlbiradar.fabric import doppler_fft as D
from mlbiradar.fabric import formats as F
from mlbiradar.fabric import phase_extract as P
from mlbiradar.fabric import range_fft as R
from mlbiradar.fabric import signals as S
from mlbiradar.types import RawFrame


def sqnr_db(fixed, ref):
    return 10 * np.log10(np.sum(np.abs(ref) ** 2) / np.sum(np.abs(fixed - ref) ** 2))


SMALL = RadarConfig().replace(samples_per_chirp=1024, chirps_per_frame=16, max_range_m=150.0)


def test_rhe_matches_python_round_half_even():
    v = np.arange(-70000, 70000, 7, dtype=np.int64)
    for s in (1, 3, 16):
        want = np.array([round(int(a) / 2 ** s) for a in v])  # Python round() is half-even
        assert np.array_equal(F.rhe_shift(v, s), want)
        assert np.array_equal(F.rhe_float(v.astype(float), s), want)


@pytest.mark.parametrize("n", [64, 128, 1024])
def test_sdf_structure_is_an_fft(n):
    """With exact (unrounded) arithmetic the SDF stage order is the DFT in bit-reversed order:
    an impulse at 0 (twiddles never matter) and an exact check with large integers where
    the twiddle rounding error is far below the signal."""
    m = n // 2
    rng = np.random.default_rng(n)
    z = (rng.integers(-2 ** 20, 2 ** 20, (3, m)) + 1j * rng.integers(-2 ** 20, 2 ** 20, (3, m))).astype(complex)
    got = R.sdf_fixed(z)[..., R.bitrev_index(m)]
    assert sqnr_db(got, np.fft.fft(z, axis=-1)) > 85
    imp = np.zeros((1, m), complex)
    imp[0, 0] = 1000
    assert np.array_equal(R.sdf_fixed(imp), np.full((1, m), 1000 + 0j))


def test_range_fft_sqnr_realistic_and_full_scale():
    cfg = RadarConfig()
    rng = np.random.default_rng(1)
    k = cfg.n_range_bins
    res = {}
    x = S.quantise(S.noise(cfg, (16, cfg.samples_per_chirp), rng), cfg.adc_bits)
    res["thermal noise only"] = sqnr_db(R.range_fft_fixed(x, k), R.range_fft_float(x, k))
    x = S.realistic(cfg, 16, rng)
    res["noise + tones"] = sqnr_db(R.range_fft_fixed(x, k), R.range_fft_float(x, k))
    x = S.full_scale_tone(cfg, 8, rng)
    res["full-scale tone"] = sqnr_db(R.range_fft_fixed(x, k), R.range_fft_float(x, k))
    print("range FFT SQNR (dB):", {a: round(b, 1) for a, b in res.items()})
    for name, v in res.items():
        assert v >= 60.0, (name, v)


def test_range_fft_worst_case_growth_fits():
    """Worst-case inputs stay inside the documented widths: |X| <= 2^30 (int32 output) and
    no SDF value needs more than RFFT_DATA_BITS."""
    cfg = RadarConfig()
    n = cfg.samples_per_chirp
    x = S.worst_cases(n)
    xw = R.window_fixed(x)
    assert np.abs(xw).max() <= 2 ** (F.XW_BITS - 1)
    z = xw[..., 0::2] + 1j * xw[..., 1::2]
    zr = R.sdf_fixed(z)
    lim = 2 ** (F.RFFT_DATA_BITS - 1)
    assert max(np.abs(zr.real).max(), np.abs(zr.imag).max()) < lim
    X = R.range_fft_fixed(x, n // 2)
    assert np.abs(X.real).max() <= 2 ** 30 and np.abs(X.imag).max() <= 2 ** 30
    assert X[0, 0] == -(2 ** 30)  # DC of -32768 x Hann x 8 = -2^15 * 8 * N/2 exactly
    assert sqnr_db(X, R.range_fft_float(x, n // 2)) > 60


def test_range_fft_rejects_non_int16():
    with pytest.raises(TypeError):
        R.range_fft_fixed(np.zeros((2, 64)), 8)


def test_hann_window_properties():
    st = F.window_stats(F.range_window_q(8192) / 2 ** F.WIN_FRAC)
    assert st["enbw_bins"] == pytest.approx(1.5, abs=1e-3)
    assert st["coherent_gain"] == pytest.approx(0.5, abs=1e-4)
    assert -32.0 < st["highest_sidelobe_db"] < -31.0
    assert st["scalloping_loss_db"] == pytest.approx(1.42, abs=0.02)


@pytest.mark.parametrize("nd", [16, 64, 256])
def test_doppler_fft_sqnr_and_natural_order(nd):
    rng = np.random.default_rng(nd)
    k = 32
    prof = np.round(rng.normal(0, 2 ** 16, (5, nd, k))) + 1j * np.round(rng.normal(0, 2 ** 16, (5, nd, k)))
    # a moving target: tone at Doppler bin 3 in every range bin
    prof += np.round(2 ** 24 * np.exp(2j * np.pi * 3 * np.arange(nd) / nd))[None, :, None]
    cube, ovf = D.doppler_fft_fixed(prof)
    ref = D.doppler_fft_float(prof)
    assert not ovf
    assert sqnr_db(cube, ref) > 70
    assert np.all(np.argmax(np.abs(cube), axis=1) == 3)  # natural order


def test_doppler_fft_full_scale_fits_and_saturation_is_flagged():
    nd, k = 64, 4
    # full-scale zero-Doppler tone out of the range FFT: 2^15 * 8 * N/4 = 2^29 per chirp
    prof = np.full((5, nd, k), float(2 ** 29) + 0j)
    cube, ovf = D.doppler_fft_fixed(prof)
    assert not ovf and np.abs(cube.real).max() == pytest.approx(2 ** 30, rel=1e-4)
    prof = np.full((5, nd, k), (2 ** 31 - 1) - 1j * 2 ** 31)  # pathological: beyond any range-FFT output
    cube, ovf = D.doppler_fft_fixed(prof)
    assert ovf
    assert cube.real.max() == 2 ** 31 - 1 and cube.imag.min() == -(2 ** 31)


def test_power_is_exact():
    rng = np.random.default_rng(3)
    cells = rng.integers(-2 ** 31, 2 ** 31, (5, 200)) + 1j * rng.integers(-2 ** 31, 2 ** 31, (5, 200))
    cells[:, 0] = -(2 ** 31) - 1j * 2 ** 31
    got = P.power_fixed(cells)
    for c in range(cells.shape[1]):
        s = sum(int(cells[ch, c].real) ** 2 + int(cells[ch, c].imag) ** 2 for ch in range(5))
        q = round(s / 2 ** F.POWER_SHIFT)  # Python: exact big-int, half-even
        assert got[c] == float(np.float32(float(q)))  # q < 2^53: float(q) exact, then RNE to binary32
    assert got.dtype == np.float64


def test_cordic_phase_error_bound():
    rng = np.random.default_rng(4)
    n = 50000
    mag = 10 ** rng.uniform(0, 9.3, (5, n))
    c = (np.clip(np.round(rng.normal(size=(5, n)) * mag), -2 ** 31, 2 ** 31 - 1)
         + 1j * np.clip(np.round(rng.normal(size=(5, n)) * mag), -2 ** 31, 2 ** 31 - 1))
    c = c[:, (np.abs(c) > 0).all(axis=0)]
    err = (P.phases_fixed(c) - P.phases_float(c) + 2 ** 15) % 2 ** 16 - 2 ** 15
    worst = np.abs(err).max()
    print(f"CORDIC aux-ref phase error: max {worst:.3f} LSB = {worst * F.phase_lsb_rad() * 1e6:.1f} urad, "
          f"rms {np.sqrt(np.mean(err ** 2)):.3f} LSB")
    assert worst < 0.95
    # the ref channel's own phase: one channel's CORDIC, one rounding
    ph, ref = P.phase_words_fixed(c)
    assert np.array_equal(ph, P.phases_fixed(c)) and np.array_equal(ref, P.ref_phase_fixed(c))
    assert ref.dtype == np.int16 and ref.shape == c.shape[1:]
    err_ref = (ref - P.ref_phase_float(c) + 2 ** 15) % 2 ** 16 - 2 ** 15
    worst_ref = np.abs(err_ref).max()
    print(f"CORDIC ref phase error: max {worst_ref:.3f} LSB, rms {np.sqrt(np.mean(err_ref ** 2)):.3f} LSB")
    assert worst_ref < 0.74  # bound 0.5 + 0.14 + 0.08 + ~0.01 = 0.73
    # extremes and exact angles
    ext = np.array([[1 + 0j, 1j, -1 + 0j, -1j, -(2 ** 31) - 1j * 2 ** 31]] * 5)
    ext[0] = 1
    assert np.array_equal(P.phases_fixed(ext)[0], [0, 16384, -32768, -16384, -24576])
    assert np.array_equal(P.ref_phase_fixed(ext[1:]), [0, 16384, -32768, -16384, -24576])


def test_phase_words_wrap_to_int16_at_pi():
    """+pi and -pi are one word, -2^15, in the fixed model (as ap_int<16> wraps in the kernel)
    and in the float reference (np.angle's +pi would read +2^15)."""
    big = 2 ** 31 - 1
    ref = np.array([-big + 1j, -big - 1j, -1 + 0j, 1 + 0j, 1 + 0j])
    aux = np.array([1 + 0j, 1 + 0j, 1 + 0j, -big + 1j, -1 + 0j])
    c = np.stack([ref] + [aux] * 4)
    ph, r = P.phase_words_fixed(c)
    z = P.cordic_angle(c.real, c.imag)
    assert F.rhe_shift(z[0, :1], F.PHASE_GUARD)[0] == 2 ** 15  # the CORDIC lands past +pi ...
    assert r.tolist() == [-32768, -32768, -32768, 0, 0]  # ... and the word wraps
    assert ph[0].tolist() == [-32768] * 5  # aux - ref = -pi, +pi (rounds to +2^15), ...
    fr, fp = P.ref_phase_float(c), P.phases_float(c)
    assert fr.max() < 2 ** 15 and fp.max() < 2 ** 15 and fr[2] == -2 ** 15 and fp[0, 4] == -2 ** 15


def test_gate_tap_is_the_range_profile():
    rp = np.arange(5 * 8 * 16).reshape(5, 8, 16) * (1 + 1j)
    assert np.array_equal(P.range_gate_tap(rp, 7), rp[:, :, 7])
    with pytest.raises(ValueError):
        P.range_gate_tap(rp, 16)


def test_noise_floor_calibration():
    """Thermal noise at cfg.noise_psd_dbm_hz_at_adc reads rd_noise_floor_at_config_dbm."""
    cfg = RadarConfig()
    rng = np.random.default_rng(5)
    x = S.quantise(S.noise(cfg, (5, cfg.chirps_per_frame, cfg.samples_per_chirp), rng), cfg.adc_bits)
    p = FabricModel(cfg).process(RawFrame(0, 0, x))
    d = p.power_dbm()[:, 2:]  # skip bin 0 (real-valued for a real input: another distribution) and 1 (its Hann neighbour)
    mean_db = 10 * np.log10(np.mean(10 ** (d / 10)))
    # the 5-channel sum of |X|^2 is Gamma(5): its median sits 10 log10(4.671/5) below the mean
    from scipy.stats import gamma
    med_offset = 10 * np.log10(gamma(5).median() / 5)
    floor = cfg.rd_noise_floor_at_config_dbm
    print(f"noise map: mean {mean_db:.3f} dBm, median {np.median(d):.3f} dBm, floor {floor:.3f} dBm")
    assert abs(mean_db - floor) < 0.2
    assert abs(np.median(d) - (floor + med_offset)) < 0.2
    assert floor == pytest.approx(-100.0, abs=1e-9)


def test_tone_calibration():
    """A tone of P dBm on a bin centre at zero Doppler reads P + tone_gain_db (-3.52 dB: the
    Hann x Hann processing loss, -10 log10(ENBW_r ENBW_d))."""
    cfg = SMALL
    g = tone_gain_db(cfg)
    assert g == pytest.approx(-10 * math.log10(1.5 * 1.5), abs=0.01)
    n, nd, k0 = cfg.samples_per_chirp, cfg.chirps_per_frame, 20
    for p_dbm in (-40.0, -10.0):
        x = S.quantise(S.tone(cfg, p_dbm, k0, n, 0.7)[None, None, :].repeat(nd, 1).repeat(5, 0), 16)
        for fab in (FabricModel(cfg), FloatFabric(cfg)):
            prod = fab.process(RawFrame(0, 0, x))
            assert prod.power_dbm()[0, k0] == pytest.approx(p_dbm + g, abs=0.02), fab.name


def test_fabric_model_products_and_float_agreement():
    cfg = SMALL
    rng = np.random.default_rng(6)
    n, nd = cfg.samples_per_chirp, cfg.chirps_per_frame
    x = S.noise(cfg, (5, nd, n), rng)
    chirp = np.arange(nd)[None, :, None]
    ph = np.array([0.0, 0.5, -1.0, 2.0, -2.5])[:, None, None]
    i = np.arange(n)
    x = x + cfg.sine_amplitude_counts(-40) * np.cos(2 * np.pi * 30 * i / n + ph + 2 * np.pi * 2 * chirp / nd)
    raw = RawFrame(7, 1234, S.quantise(x, cfg.adc_bits))
    a = FabricModel(cfg).process(raw)
    b = make_fabric(cfg, "float").process(raw)
    k = cfg.n_range_bins
    assert a.cube.shape == (5, nd, k) and a.power.shape == (nd, k) and a.phases.shape == (4, nd, k)
    assert a.range_profiles.shape == (5, nd, k) and a.fabric == "fixed" and b.fabric == "float"
    assert (a.frame_index, a.first_chirp, a.n_chirps) == (7, 1234, nd)
    assert np.all(a.cube.real == np.round(a.cube.real)) and a.phases.dtype == np.int16
    assert sqnr_db(a.cube, b.cube) > 60
    assert sqnr_db(a.power, b.power) > 60
    # the target cell: Doppler bin 2, range bin 30; phases aux - ref as injected
    want = (ph[1:, 0, 0] - ph[0, 0, 0] + np.pi) % (2 * np.pi) - np.pi
    got = a.phases[:, 2, 30] * a.phase_lsb_rad
    assert np.allclose(np.angle(np.exp(1j * (got - want))), 0, atol=0.02)
    assert np.argmax(a.power[:, 30]) == 2
    # the ref channel's own phase: int16 words, the float chain's within a few LSB at the target
    assert a.ref_phase.shape == (nd, k) and a.ref_phase.dtype == np.int16
    assert b.ref_phase.shape == (nd, k)
    d = (a.ref_phase[2, 30] - b.ref_phase[2, 30] + 2 ** 15) % 2 ** 16 - 2 ** 15
    assert abs(d) < 20, d
    # and aux = ref + difference gives each channel's own phase
    own = np.angle(a.cube[1:, 2, 30]) / a.phase_lsb_rad
    e = (a.ref_phase[2, 30] + a.phases[:, 2, 30].astype(float) - own + 2 ** 15) % 2 ** 16 - 2 ** 15
    assert np.abs(e).max() < 2.0


def test_bad_frames_are_named():
    cfg = SMALL
    fab = FabricModel(cfg)
    with pytest.raises(InputError, match="samples"):
        fab.process(RawFrame(0, 0, np.zeros((5, 16, cfg.samples_per_chirp), np.float32)))
    with pytest.raises(InputError, match="shape"):
        fab.process(RawFrame(0, 0, np.zeros((4, 16, cfg.samples_per_chirp), np.int16)))
    with pytest.raises(InputError, match="n_chirps"):
        fab.process(RawFrame(0, 0, np.zeros((5, 12, cfg.samples_per_chirp), np.int16)))
    with pytest.raises(InputError, match="fabric"):
        make_fabric(cfg, "gpu")


def test_generated_tables_are_current():
    from mlbiradar.fabric import tables
    assert tables.main(["--check"]) == 0
    # the ROM headers carry exactly the model's arrays
    text = tables.render_range(RadarConfig())
    assert f"constexpr int K = {RadarConfig().n_range_bins};" in text
    first = text.split("WIN_HALF[4097] = {")[1].split("}")[0].split(",")
    assert [int(v) for v in first] == list(F.range_window_q(8192)[:4097])


def test_octant_twiddle_rom_gives_the_direct_values():
    """The kernel's octant folding reproduces rint(2^16 W_M^e) for every e."""
    for m in (32, 512, 4096):
        c, s = F.rfft_twiddles(m)
        th = 2 * np.pi * np.arange(m) / m
        assert np.array_equal(c, np.rint(np.cos(th) * 2 ** 16))
        assert np.array_equal(s, np.rint(-np.sin(th) * 2 ** 16))
