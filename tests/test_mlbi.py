"""MLBI angle estimation: geometry and sign conventions, the phase plane, the joint ML
estimate with the shared-reference covariance, the track-level ambiguity hypothesis, the
paper's clustering, the stage, and the static-target Monte Carlo against the CRB."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from mlbiradar.capture import TRUTH_DTYPE
from mlbiradar.mlbi.ambiguity import consistency_mask, viterbi
from mlbiradar.mlbi.cluster import paper_assign
from mlbiradar.mlbi.estimator import MLBIEstimator, phase_covariance, phase_weight
from mlbiradar.mlbi.geometry import ArrayGeometry, azel_to_uw, uw_to_azel, wrap, xyz_to_azel
from mlbiradar.mlbi.planes import PhasePlane
from mlbiradar.mlbi.stage import AngleStage
from mlbiradar.mlbi.synth import channel_vectors, detections_along


def polar(r, az, el):
    a, e = np.radians(az), np.radians(el)
    return np.stack(np.broadcast_arrays(r * np.cos(e) * np.sin(a), r * np.cos(e) * np.cos(a), r * np.sin(e)), -1)


@pytest.fixture(scope="module")
def geom(cfg):
    return ArrayGeometry.from_config(cfg)


@pytest.fixture(scope="module")
def est(geom):
    return MLBIEstimator(geom)


def phases(y):
    return np.angle(y[:, 1:] * np.conj(y[:, :1]))


# --- geometry and conventions ----------------------------------------------------------------
def test_spacings_read_from_positions(cfg):
    g = ArrayGeometry.from_config(cfg)
    assert g.az_xy == tuple(cfg.az_spacing_half_wl) and g.el_xy == tuple(cfg.el_spacing_half_wl)
    g34 = ArrayGeometry.from_config(cfg.replace(az_spacing_half_wl=(3, 4), el_spacing_half_wl=(3, 4)))
    assert g34.az_xy == (3, 4) and g34.el_xy == (3, 4)
    # the design matrix follows the positions, in radians per unit direction cosine
    assert np.allclose(g.design[:, 0], [-math.pi * 6, -math.pi * 13, 0, 0])
    assert np.allclose(g.design[:, 1], [0, 0, -math.pi * 7, -math.pi * 15])


def test_sign_convention_target_to_plus_x(geom):
    """Phase grows with delay: a target to +x is closer to az1/az2 -> negative az phases,
    and the estimator reports positive azimuth."""
    p = polar(500.0, 3.0, 0.0)[None]
    ph = geom.exact_phase(p)[0]
    assert ph[0] < 0 and ph[1] < 0 and abs(ph[2]) < 0.01 * abs(ph[0])  # el: only the Fresnel term
    up = geom.exact_phase(polar(500.0, 0.0, 2.0)[None])[0]
    assert up[2] < 0 and up[3] < 0


def test_tx_offset_cancels_and_near_field_term(cfg, geom):
    p = polar(np.array([60.0, 100.0, 700.0]), np.array([20.0, -30.0, 5.0]), np.array([10.0, 3.0, -2.0]))
    assert np.allclose(geom.exact_phase(p), geom.exact_phase(p, cfg.tx_position_m), atol=1e-9)
    r = np.linalg.norm(p, axis=1)
    u, w = p[:, 0] / r, p[:, 2] / r
    exact = geom.exact_phase(p)
    far = geom.far_field_phase(u, w)
    nf = geom.near_field_term(u, w, r)
    assert np.max(np.abs(exact - far)) > 0.01  # the Fresnel term matters at short range
    assert np.max(np.abs(exact - far - nf)) < 5e-4  # third order: 2e-4 rad at 60 m


def test_azel_conversions_nonzero_elevation():
    az, el = np.array([-40.0, 10.0, 35.0]), np.array([25.0, -5.0, 40.0])
    u, w = azel_to_uw(az, el)
    assert np.allclose(u, np.cos(np.radians(el)) * np.sin(np.radians(az)))
    a2, e2 = uw_to_azel(u, w)
    assert np.allclose(a2, az) and np.allclose(e2, el)
    a3, e3 = xyz_to_azel(polar(300.0, az, el))
    assert np.allclose(a3, az) and np.allclose(e3, el)


# --- phase plane ---------------------------------------------------------------------------
@pytest.mark.parametrize("X,Y", [(6, 13), (7, 15), (3, 4)])
def test_phase_plane_lines(X, Y):
    pl = PhasePlane(X, Y)
    assert math.isclose(pl.unambiguity_limit, math.pi / math.hypot(X, Y))
    assert math.isclose(pl.alpha, math.atan(X / Y))
    s = np.linspace(-0.999, 0.999, 4001)
    p1, p2 = pl.ideal_point(s)
    p1n, _ = pl.rotate(p1, p2)
    # every noiseless point sits on an ideal line (eq. 16/17): phi1n is a multiple of the spacing
    k = p1n / pl.line_spacing
    assert np.max(np.abs(k - np.round(k))) < 1e-9
    # and the paper's assignment recovers s from it
    s_hat, idx, dist = pl.assign(p1, p2)
    assert np.max(np.abs(s_hat - s)) < 1e-9 and np.max(dist) < 1e-9
    # eq. (16): slope Y/X in the (phi1, phi2) plane
    for ln in pl.lines[:5]:
        e = ln.endpoints(X, Y)
        if abs(e[1, 0] - e[0, 0]) > 1e-6:
            assert math.isclose((e[1, 1] - e[0, 1]) / (e[1, 0] - e[0, 0]), Y / X, rel_tol=1e-9)
    # one segment per wrap of either phase; a line may enter and leave the square twice
    assert X + Y - 1 <= len(set(pl.ms)) <= len(pl.lines) <= X + Y + 2


def test_plane_rejects_bad_ratio():
    with pytest.raises(ValueError):
        PhasePlane(6, 12)


# --- estimator -----------------------------------------------------------------------------
@pytest.mark.parametrize("spacing", [((6, 13), (7, 15)), ((3, 4), (3, 4))])
def test_noiseless_estimate_exact(cfg, spacing):
    c = cfg.replace(az_spacing_half_wl=spacing[0], el_spacing_half_wl=spacing[1])
    g = ArrayGeometry.from_config(c)
    e = MLBIEstimator(g)
    az, el = np.meshgrid(np.linspace(-60, 60, 25), np.linspace(-20, 40, 13))
    az, el = az.ravel(), el.ravel()
    R = 150.0
    p = polar(R, az, el)
    phi = wrap(g.exact_phase(p, c.tx_position_m))
    r = e.estimate(phi, 1e6, np.full(len(az), R))
    assert np.max(np.abs(r.az_deg - az)) < 1e-3 and np.max(np.abs(r.el_deg - el)) < 1e-3


def test_phase_covariance_shared_reference(geom, rng=np.random.default_rng(0)):
    """The four differences are correlated through the reference: the model covariance
    matches the empirical one, and Sherman-Morrison gives its inverse."""
    rho = np.array([100.0, 80.0, 120.0, 60.0, 90.0])
    p = np.tile(polar(400.0, 10.0, 5.0), (40000, 1))
    y = channel_vectors(geom, p, 0.0, rng, gains=np.sqrt(rho))
    phi = phases(y)
    emp = np.cov(wrap(phi - np.angle(np.mean(np.exp(1j * phi), axis=0))).T)
    model = phase_covariance(rho)
    assert np.allclose(emp, model, rtol=0.06, atol=2e-4)
    assert model[0, 2] > 0.5 * model[0, 0] * 0.1  # off-diagonal (shared ref) is not zero
    assert np.allclose(phase_weight(rho) @ model, np.eye(4), atol=1e-9)


def test_correlated_estimate_beats_independent_pairs(geom, est):
    """With a noisier reference the joint GLS (full covariance) is measurably better than
    solving the two pairs with the correlation ignored."""
    rng = np.random.default_rng(1)
    rho = np.array([25.0, 400.0, 400.0, 400.0, 400.0])  # weak reference channel
    N = 3000
    az = rng.uniform(-20, 20, N)
    el = rng.uniform(-5, 20, N)
    p = polar(600.0, az, el)
    y = channel_vectors(geom, p, 0.0, rng, gains=np.sqrt(rho))
    phi = phases(y)
    full = est.estimate(phi, np.tile(rho, (N, 1)), np.full(N, 600.0))
    # "independent" model: diagonal covariance with the same per-difference variances
    ok = (np.abs(full.az_deg - az) < 1) & (np.abs(full.el_deg - el) < 1)
    assert ok.mean() > 0.97
    u, w = azel_to_uw(az, el)
    unw = phi + 2 * np.pi * full.n
    var = np.diag(phase_covariance(rho))
    A = geom.design
    Wd = np.diag(1 / var)
    uw_ind = np.linalg.solve(A.T @ Wd @ A, A.T @ Wd @ (unw - geom.near_field_term(u, w, 600.0)).T).T
    e_full = np.hypot(full.u - u, full.w - w)[ok]
    e_ind = np.hypot(uw_ind[:, 0] - u, uw_ind[:, 1] - w)[ok]
    assert np.sqrt(np.mean(e_full ** 2)) < 0.8 * np.sqrt(np.mean(e_ind ** 2))
    # and the joint estimate attains its CRB
    crb = np.sqrt(np.trace(full.cov_uw[0]))
    assert np.sqrt(np.mean(e_full ** 2)) < 1.1 * crb


def test_crb_matches_multi_element_formula(cfg, est):
    """For one axis with equal channel SNR the joint bound is facts.md's
    var(sin) = 1 / (2 SNR (2 pi)^2 sum (p - pbar)^2) over the five elements, p in
    wavelengths, up to the coupling of the two axes through the common phase."""
    rho = 100.0
    C = est.crb_uw(rho)
    x = np.array([p[0] for p in cfg.rx_positions_m]) / cfg.wavelength_m
    z = np.array([p[2] for p in cfg.rx_positions_m]) / cfg.wavelength_m
    H = np.stack([np.ones(5), 2 * np.pi * x, 2 * np.pi * z], 1)
    full = np.linalg.inv(2 * rho * H.T @ H)[1:, 1:]
    assert np.allclose(C, full, rtol=1e-9)
    bound = lambda p: 1 / (2 * rho * (2 * np.pi) ** 2 * np.sum((p - p.mean()) ** 2))  # noqa: E731
    # between the azimuth sub-array alone (ref, az1, az2) and all five elements on one line
    assert bound(x) < C[0, 0] < bound(x[:3])
    assert bound(z) < C[1, 1] < bound(z[[0, 3, 4]])


# --- track-level ambiguity hypothesis ---------------------------------------------------------
def run_stage(cfg, dets, truth=None, out_dir=None, calibration=None):
    ctx = SimpleNamespace(cfg=cfg, out_dir=out_dir, calibration=calibration, truth=truth, figures=[],
                          report_sections=[], metrics={}, detections=[])
    st = AngleStage(ctx)
    st.begin(ctx)
    by_frame = {}
    for d in dets:
        by_frame.setdefault(d.frame, []).append(d)
    for f in sorted(by_frame):
        st.frame(ctx, None, by_frame[f])
    return ctx, st


def truth_rows(t, p, tid=1):
    tr = np.zeros(len(t), TRUTH_DTYPE)
    tr["t_s"], tr["target_id"] = t, tid
    tr["x_m"], tr["y_m"], tr["z_m"] = p[:, 0], p[:, 1], p[:, 2]
    return tr


def sparse_flight(geom, seed, snr_lo=12.0, snr_hi=18.0, n=40):
    """The campaign's sampling: 40 frames over 70 s (1.8 s apart), azimuth and elevation sweep."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 70, n)
    p = polar(200 + 550 * t / 70, -35 + 70 * t / 70, 1 + 20 * t / 70)
    dets = detections_along(geom, t, p, rng.uniform(snr_lo, snr_hi, n), rng)
    for i, d in enumerate(dets):
        d.frame = i
    return t, p, dets


def ambiguity_shares(cfg, geom, seeds):
    from mlbiradar.mlbi import report
    sm, single = [], []
    for s in seeds:
        t, p, dets = sparse_flight(geom, s)
        ctx, st = run_stage(cfg, dets)
        res = st.smooth()
        ev = report.evaluate(st, res, truth_rows(t, p))
        sm.append(np.all(ev["n_smooth"] == ev["n_true"], axis=1).mean())
        single.append(np.all(ev["n_ml"] == ev["n_true"], axis=1).mean())
    return np.array(sm), np.array(single)


def test_track_hypothesis_resolves_ambiguity_sparse_frames(cfg, geom):
    """12-18 dB, frames 1.8 s apart: a single frame picks the right lines only ~70 % of the
    time; the track-level hypothesis gets >= 99 %."""
    sm, single = ambiguity_shares(cfg, geom, range(6))
    assert single.mean() < 0.85  # the test is not trivial
    assert sm.mean() >= 0.99, (sm, single)


def test_one_bad_frame_cannot_flip_track(cfg, geom):
    rng = np.random.default_rng(7)
    t = np.arange(30) * 0.5
    p = polar(400 + 5 * t, 10 + 0.2 * t, 5.0 + 0 * t)
    dets = detections_along(geom, t, p, 25.0, rng)
    for i, d in enumerate(dets):
        d.frame = i
    # frame 15: phases of a neighbouring line (what a burst of interference would give)
    bad = dets[15]
    g = geom
    u, w = azel_to_uw(10 + 0.2 * t[15] + 18.0, 5.0)
    fake = np.exp(1j * np.r_[0, g.far_field_phase(u, w)])
    bad.channels = 100 * fake
    ctx, st = run_stage(cfg, dets)
    st.smooth()
    az = np.array([d.azimuth_deg for d in dets])
    az_true, _ = xyz_to_azel(p)
    others = np.r_[0:15, 16:30]
    assert np.max(np.abs(az[others] - az_true[others])) < 0.3
    # the bad frame itself is either rejected by the consistency check or put back on the
    # track's line (its phases' candidate set holds the true line too)
    assert (not dets[15].extra["angle_valid"]) or abs(dets[15].azimuth_deg - az_true[15]) < 1.0


def test_viterbi_prefers_smooth_path():
    T, K = 6, 3
    uw = np.zeros((T, K, 2))
    uw[:, 0, 0] = 0.1  # the smooth truth
    uw[:, 1, 0] = 0.4
    uw[:, 2, 0] = -0.3
    cost = np.full((T, K), 4.0)
    cost[:, 0] = 1.0
    cost[3] = [9.0, 0.0, 5.0]  # one frame prefers a neighbouring line
    k = viterbi(cost, uw, np.full(T, 1e-4), np.arange(T) * 0.04, np.full(T, 500.0))
    assert list(k) == [0] * T


def test_consistency_mask_flags_jump():
    t = np.arange(12.0)
    u = 0.01 * t
    u[6] += 0.3
    ok = consistency_mask(t, np.full(12, 500.0), u, np.zeros(12), np.full(12, 0.002))
    assert not ok[6] and ok[np.r_[0:6, 7:12]].all()


def test_paper_clustering_dense_frames(cfg, geom):
    """Dense frames (26 per second) as in the paper's field test: the clustering of phi1n
    resolves the lines and rejects stray points."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 30, 0.0384)
    p = polar(300 + 5 * t, -20 + 1.2 * t, 2.0 + 0 * t)
    y = channel_vectors(geom, p, 22.0, rng)
    phi = phases(y)
    pl = PhasePlane(*geom.az_xy)
    s, line, lab = paper_assign(pl, t, phi[:, 0], phi[:, 1])
    u_true = p[:, 0] / np.linalg.norm(p, axis=1)
    ok = np.abs(s - u_true) < 0.05
    assert np.mean(lab >= 0) > 0.95
    assert ok[lab >= 0].mean() >= 0.99


def test_group_pooling_and_second_target(cfg, geom):
    """Looks at one target in one frame (body + rotor lines) are pooled: the error falls;
    a second target at the same range keeps its own angle."""
    rng = np.random.default_rng(11)
    n = 20
    t = np.arange(n) * 0.5
    p = polar(500.0 + 0 * t, 5.0 + 0 * t, 3.0 + 0 * t)
    dets = []
    for look in range(4):
        ds = detections_along(geom, t, p, 14.0, rng)
        for i, d in enumerate(ds):
            d.frame = i
            d.range_m += 0.5 * look
        dets += ds
    other = detections_along(geom, t, polar(501.0 + 0 * t, -30.0 + 0 * t, 10.0 + 0 * t), 30.0, rng)
    for i, d in enumerate(other):
        d.frame = i
    ctx, st = run_stage(cfg, dets + other)
    st.smooth()
    az = np.array([d.azimuth_deg for d in dets])
    assert np.all(np.abs(az - 5.0) < 0.5)
    az_o = np.array([d.azimuth_deg for d in other])
    assert np.all(np.abs(az_o + 30.0) < 0.5)
    crb_single = st.est.crb_azel_deg(10 ** 1.4, *azel_to_uw(5.0, 3.0))[0]
    assert np.sqrt(np.mean((az - 5.0) ** 2)) < 0.75 * crb_single


def test_stage_outputs_for_tracker_and_report(cfg, geom, tmp_path):
    t, p, dets = sparse_flight(geom, 2, 18, 30)
    ctx, st = run_stage(cfg, dets, truth_rows(t, p), tmp_path)
    st.end(ctx)
    d = dets[5]
    assert len(d.extra["angle_sigma_deg"]) == 2 and all(s > 0 for s in d.extra["angle_sigma_deg"])
    assert len(d.extra["n2"]) == 2
    names = {Path(f).name for _, f in ctx.figures}
    for ax in ("az", "el"):
        for kind in ("phase_plane", "phi1n"):
            assert f"mlbi_{kind}_{ax}.png" in names
        assert f"mlbi_{ax}_vs_truth.png" in names
    assert all(Path(f).stat().st_size > 1000 for _, f in ctx.figures)
    assert "Table I" in ctx.report_sections[0]
    assert ctx.metrics["angle_az_err_p95_deg_all"] < 0.5
    assert ctx.metrics["ambiguity_correct_smoothed"] >= 0.99


# --- Monte Carlo against the CRB (static target) -------------------------------------------------
def static_mc(cfg, spacing, snr_db, trials=40, frames=32, seed=0):
    c = cfg.replace(az_spacing_half_wl=spacing[0], el_spacing_half_wl=spacing[1])
    g = ArrayGeometry.from_config(c)
    rng = np.random.default_rng(seed)
    err_az, err_el, crb_az, crb_el, wrong = [], [], [], [], 0
    for k in range(trials):
        az0, el0 = rng.uniform(-40, 40), rng.uniform(-10, 30)
        t = np.arange(frames) * c.frame_s
        p = np.tile(polar(400.0, az0, el0), (frames, 1))
        dets = detections_along(g, t, p, snr_db, rng)
        for i, d in enumerate(dets):
            d.frame = i
        ctx, st = run_stage(c, dets)
        st.smooth()
        az = np.array([d.azimuth_deg for d in dets])
        el = np.array([d.elevation_deg for d in dets])
        sa, se = st.est.crb_azel_deg(10 ** (snr_db / 10), *azel_to_uw(az0, el0))
        # a wrong line is a jump of many sigma (>= 8 deg here); noise alone stays within 6
        wrong += int(np.sum(np.abs(az - az0) > 6 * sa) + np.sum(np.abs(el - el0) > 6 * se))
        err_az.append(az - az0)
        err_el.append(el - el0)
        crb_az.append(np.full(frames, sa))
        crb_el.append(np.full(frames, se))
    f = lambda x: float(np.sqrt(np.mean(np.concatenate(x) ** 2)))  # noqa: E731
    return f(err_az), f(crb_az), f(err_el), f(crb_el), wrong


@pytest.mark.slow
@pytest.mark.parametrize("spacing", [((6, 13), (7, 15)), ((3, 4), (3, 4))], ids=["paper", "3:4"])
@pytest.mark.parametrize("snr_db", [15.0, 20.0, 30.0])
def test_static_monte_carlo_rmse_within_1p3_crb(cfg, spacing, snr_db):
    ra, ca, re, ce, wrong = static_mc(cfg, spacing, snr_db)
    assert wrong == 0
    assert ra <= 1.3 * ca, (ra, ca)
    assert re <= 1.3 * ce, (re, ce)



# --- main-lobe combination ------------------------------------------------------------------
def test_mainlobe_pattern_and_gain():
    """The 3x3 GLS combination: its pattern is the windowed DFT of a tone, and the phase
    difference of two channels gets the variance reduction G it claims."""
    from mlbiradar.detect import periodic_hann
    from mlbiradar.mlbi.phase import MainLobe
    Nd, Nr = 32, 64
    wd, wr = periodic_hann(Nd), periodic_hann(Nr)
    ml = MainLobe(wr, wd)
    rng = np.random.default_rng(4)
    nd, nr = np.arange(Nd)[:, None], np.arange(Nr)[None, :]
    fd, fr = 7.3, 20.6
    d0, r0 = 7, 21
    tone = np.exp(2j * np.pi * (fd * nd / Nd + fr * nr / Nr))
    X = np.fft.fft2(tone * wd[:, None] * wr[None, :])
    pat = np.kron(ml.pattern(fd - d0, Nd, ml.cd), ml.pattern(fr - r0, Nr, ml.cr))
    assert np.allclose(X[d0 - 1:d0 + 2, r0 - 1:r0 + 2].ravel(), pat, rtol=1e-9, atol=1e-9)
    dphi_peak, dphi_comb, G = [], [], None
    amp = 0.35  # per-sample amplitude for a peak SNR of ~ 18 dB
    for _ in range(600):
        chans = []
        for c in range(5):
            x = amp * tone * np.exp(1j * 0.4 * c) + (rng.standard_normal((Nd, Nr)) + 1j * rng.standard_normal((Nd, Nr))) / np.sqrt(2)
            chans.append(np.fft.fft2(x * wd[:, None] * wr[None, :])[d0 - 1:d0 + 2, r0 - 1:r0 + 2])
        patch = np.stack(chans)
        a, G = ml.combine(patch, fd - d0, fr - r0)
        dphi_peak.append(np.angle(patch[1, 1, 1] * np.conj(patch[0, 1, 1])))
        dphi_comb.append(np.angle(a[1] * np.conj(a[0])))
    v_peak = np.var(wrap(np.array(dphi_peak) - 0.4))
    v_comb = np.var(wrap(np.array(dphi_comb) - 0.4))
    assert G > 1.4  # ~0.8-1.2 dB per axis from the two neighbours of the peak
    assert v_peak / v_comb == pytest.approx(G, rel=0.2)


def test_mainlobe_vectorised_equals_single():
    from mlbiradar.detect import periodic_hann
    from mlbiradar.mlbi.phase import MainLobe
    ml = MainLobe(periodic_hann(128), periodic_hann(64))
    rng = np.random.default_rng(2)
    P = rng.standard_normal((6, 5, 3, 3)) + 1j * rng.standard_normal((6, 5, 3, 3))
    dd, dr = rng.uniform(-0.5, 0.5, 6), rng.uniform(-0.5, 0.5, 6)
    a, G = ml.combine_many(P, dd, dr)
    for i in range(6):
        a1, g1 = ml.combine(P[i], dd[i], dr[i])
        assert np.allclose(a[i], a1) and math.isclose(G[i], g1, rel_tol=1e-12)


def test_candidate_search_equals_direct_form(geom, est, rng=np.random.default_rng(3)):
    """The search's GEMM form over the candidate table (J = phi'Q phi + 2 c'Q phi + c'Q c)
    against the direct per-candidate GLS residual r'Wr, and its K best against a full sort."""
    N = 9
    phi = rng.uniform(-np.pi, np.pi, (N, 4))
    rho = 10 ** rng.uniform(1.0, 3.0, (N, 5))
    e = est.estimate(phi, rho)  # far field: the costs are the ranked ones
    W = phase_weight(rho)
    A = geom.design
    unw = phi[:, None, :] + 2 * math.pi * est.cands[None]
    F = np.einsum("ia,nij,jb->nab", A, W, A)
    B = np.linalg.solve(F, np.einsum("ia,nij->naj", A, W))
    uw = np.einsum("naj,nmj->nma", B, unw)
    r = unw - uw @ A.T
    J = np.einsum("nmi,nij,nmj->nm", r, W, r)
    J[np.sum(uw ** 2, axis=-1) > 1.05] = np.inf
    ref = np.sort(J, axis=1)[:, :est.k_best]
    assert np.allclose(e.cand_cost, ref, rtol=1e-9, atol=1e-8)
    k0 = np.argmin(J, axis=1)
    assert np.array_equal(e.n, est.cands[k0])
    assert np.allclose(e.cand_uw[:, 0], uw[np.arange(N), k0], atol=1e-12)


def _bench_frames(cfg, n):
    from mlbiradar.mlbi.bench import _frames
    return _frames(cfg, n, np.random.default_rng(0))


def test_bounded_history_same_online_outputs(cfg):
    """Live use: a bounded history keeps memory bounded and gives the same per-frame
    angles as the unbounded (offline) stage."""
    import copy
    frames = _bench_frames(cfg, 60)
    frames2 = copy.deepcopy(frames)
    ctx = SimpleNamespace(cfg=cfg, out_dir=None, calibration=None, truth=None)
    full, live = AngleStage(ctx), AngleStage(SimpleNamespace(**vars(ctx), angle_history_frames=5))
    assert live.history_frames == 5 and full.history_frames is None
    most = 0
    for f1, f2 in zip(frames, frames2):
        full.frame(ctx, None, f1)
        live.frame(ctx, None, f2)
        for a, b in zip(f1, f2):
            assert (a.azimuth_deg, a.elevation_deg, a.extra["n2"], a.extra["angle_sigma_deg"]) == \
                (b.azimuth_deg, b.elevation_deg, b.extra["n2"], b.extra["angle_sigma_deg"])
        most = max(most, len(live.dets))
    n = len(frames[0])
    assert len(full.dets) == 60 * n and most <= 2 * 5 * n
    res = live.smooth()  # the end pass over what is held still works
    assert len(res["t"]) == len(live.dets) and np.all(np.diff(res["t"]) >= 0)
    assert AngleStage(ctx, history_frames="auto").history_frames == math.ceil(60.0 / cfg.frame_s)
    with pytest.raises(Exception, match="angle_history_frames"):
        AngleStage(ctx, history_frames=0)
