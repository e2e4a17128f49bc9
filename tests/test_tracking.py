"""Unit tests of the tracker's parts: measurement model, filters, gating, life cycle."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mlbiradar.errors import InputError
from mlbiradar.tracking import TRACK_COLUMNS, Tracker, TrackerParams
from mlbiradar.tracking.filters import IMMFilter
from mlbiradar.tracking.models import ConstantVelocity, RadarMeasurementModel, markov_matrix
from mlbiradar.types import Detection


def _det(cfg, r, az, el, v, snr_db=25.0, t=0.0, frame=0, extra=None):
    return Detection(t_s=t, frame=frame, range_bin=r / cfg.range_bin_m,
                     doppler_bin=v / cfg.speed_resolution_mps, range_m=r,
                     radial_velocity_mps=v, snr_db=snr_db, power_dbm=-80.0,
                     channels=np.zeros(5, complex), azimuth_deg=az, elevation_deg=el,
                     extra=extra or {})


@pytest.fixture()
def mm(cfg):
    return RadarMeasurementModel(cfg, TrackerParams())


def test_jacobian_matches_finite_differences(mm):
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = np.concatenate([rng.uniform([-300, 50, -20], [300, 900, 150]), rng.uniform(-15, 15, 3)])
        H = mm.jacobian(x)
        Hn = np.zeros_like(H)
        for i in range(6):
            e = np.zeros(6)
            e[i] = 1e-4
            Hn[:, i] = (mm.function(x + e) - mm.function(x - e)) / 2e-4
        np.testing.assert_allclose(H, Hn, rtol=1e-5, atol=1e-9)


def test_stacked_model_and_filters_match_one_at_a_time(mm, cfg):
    """The tracker works on stacks (every hypothesis at once): the stacked measurement
    model equals the one-state formulas, and the stacked prediction, gate and update of
    many states give each state what it gets alone (no mixing of rows)."""
    from mlbiradar.tracking.association import Hypothesiser, MeasurementBatch
    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(-300, 300, 7), rng.uniform(50, 900, 7), rng.uniform(-20, 150, 7),
                         rng.uniform(-15, 15, (7, 3))])
    z, H = mm.linearise_many(X)
    for k in range(len(X)):
        np.testing.assert_allclose(z[k], mm.function(X[k]), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(H[k], mm.jacobian(X[k]), rtol=1e-12, atol=1e-15)
    p = TrackerParams()
    imm = IMMFilter([ConstantVelocity(q, p.q_vertical_scale) for q in p.q_models_m2s3],
                    p.sojourn_s, p.mode_init, mm)
    P0 = np.diag([25, 25, 25, 9, 9, 9.0])
    states = [imm.initial(0.0, x, P0 * (1 + k)) for k, x in enumerate(X)]
    preds = [imm.predict(s, cfg.frame_s) for s in states]
    Xp, Pp, mup = imm.predict_many(np.stack([s.x for s in states]), np.stack([s.P for s in states]),
                                   np.stack([s.mu for s in states]), cfg.frame_s)
    for k, pr in enumerate(preds):
        np.testing.assert_allclose(Xp[k], pr.x, rtol=1e-13)
        np.testing.assert_allclose(Pp[k], pr.P, rtol=1e-12)
    # detections near three of the states (one without angles), and one far from all
    dets = [_det(cfg, *_zdeg(mm.function(X[k]) + [1.0, 0.001, -0.001, 0.3]), snr_db=20.0) for k in (0, 3, 5)]
    dets[1].azimuth_deg = dets[1].elevation_deg = float("nan")
    dets.append(_det(cfg, 1500.0, 0.0, 0.0, 5.0))
    batch = MeasurementBatch.from_detections(mm, dets)
    hyp = Hypothesiser(mm, p.gate_probability)
    xm = np.stack([pr.combined()[0] for pr in preds])
    Pm = np.stack([pr.combined()[1] for pr in preds])
    flags = np.arange(len(X)) % 2 == 0
    C, U = hyp.costs_many(xm, Pm, batch, flags, np.full(len(X), 2.0), ~flags)
    assert (C < 1e9).sum() >= 3
    for k in range(len(X)):
        c, u = hyp.costs(xm[k], Pm[k], batch, bool(flags[k]), 2.0, bool(~flags[k]))
        np.testing.assert_allclose(C[k], c, rtol=1e-12)
        np.testing.assert_array_equal(U[k], u)
    for k, mi in ((0, 0), (3, 1)):
        one, ll = imm.update(preds[k], batch.meas[mi])
        xs, Ps, mus, lls = imm.update_many(Xp[k:k + 1], Pp[k:k + 1], mup[k:k + 1], batch.z[mi:mi + 1],
                                           batch.r[mi:mi + 1], np.flatnonzero(batch.mask[mi]))
        np.testing.assert_allclose(xs[0], one.x, rtol=1e-12)
        np.testing.assert_allclose(Ps[0], one.P, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(mus[0], one.mu, rtol=1e-12)
        assert lls[0] == pytest.approx(ll, rel=1e-12)


def _zdeg(z):
    return z[0], math.degrees(z[1]), math.degrees(z[2]), z[3]


def test_bistatic_range_and_inverse(mm, cfg):
    # the half path through the TX beside the array differs from |p| by about x_tx u_x / 2
    p = np.array([200.0, 400.0, 60.0])
    r, az, el, _ = mm.function(np.concatenate([p, np.zeros(3)]))
    tx = np.asarray(cfg.tx_position_m)
    assert r == pytest.approx(0.5 * (np.linalg.norm(p) + np.linalg.norm(p - tx)), abs=1e-9)
    assert abs(r - np.linalg.norm(p)) > 0.1  # the bias the model removes is real
    assert math.degrees(az) == pytest.approx(math.degrees(math.atan2(200, 400)))
    q = mm.position_from(r, az, el)
    np.testing.assert_allclose(q, p, atol=1e-6)


def test_doppler_residual_unwrapped_against_prediction(mm, cfg):
    V = cfg.unambiguous_speed_mps
    zp = np.array([500.0, 0.0, 0.0, -30.0])  # approaching faster than V_un
    z = np.array([500.0, 0.0, 0.0, -30.0 + 2 * V + 0.2])  # what the Doppler FFT shows
    y = mm.residual(z, zp)
    assert y[3] == pytest.approx(0.2, abs=1e-9)
    z2 = np.array([500.0, math.pi - 0.01, 0.0, 0.0])
    zp2 = np.array([500.0, -math.pi + 0.01, 0.0, 0.0])
    assert mm.residual(z2, zp2)[1] == pytest.approx(-0.02, abs=1e-12)


def test_noise_model_crb_and_stage_sigma(cfg):
    p = TrackerParams(angle_crb_scale=1.0, angle_floor_deg=0.0)
    m = RadarMeasurementModel(cfg, p)
    s = m.sigmas(20.0, 0.0, 0.0)
    l_el = max(cfg.el_spacing_half_wl) * cfg.wavelength_m / 2
    assert s[2] == pytest.approx(cfg.wavelength_m / (10 * 2 * math.pi * l_el))  # eq. (15)
    assert m.sigmas(30.0, 0.0, 0.0)[2] == pytest.approx(s[2] / math.sqrt(10))
    assert m.sigmas(20.0, math.radians(60), 0.0)[1] == pytest.approx(2 * s[1])  # 1/cos(az)
    # the angle stage's own sigma wins over the CRB
    meas = m.measurement(_det(cfg, 500, 1.0, 2.0, 3.0, extra={"angle_sigma_deg": [0.3, 0.4]}), 0)
    assert math.degrees(math.sqrt(meas.R[1, 1])) == pytest.approx(0.3)
    assert math.degrees(math.sqrt(meas.R[2, 2])) == pytest.approx(0.4)
    assert s[0] > cfg.range_bin_m * p.range_floor_bins
    assert s[3] >= cfg.speed_resolution_mps * p.doppler_floor_bins


def test_motion_models():
    cv = ConstantVelocity(2.0, 0.5)
    Q = cv.covar(0.04)
    assert np.all(np.linalg.eigvalsh(Q) > 0)
    assert Q[2, 2] == pytest.approx(0.5 * Q[0, 0])
    T = markov_matrix((4.0, 1.0), 0.04)
    np.testing.assert_allclose(T.sum(axis=1), 1.0)
    assert T[0, 1] == pytest.approx(1 - math.exp(-0.01))
    # a longer step switches more
    assert markov_matrix((4.0, 1.0), 0.16)[0, 1] > T[0, 1]


def test_imm_filter_is_consistent(cfg):
    """NEES of the IMM-EKF on a CV target measured with the filter's own noise model."""
    p = TrackerParams()
    mm = RadarMeasurementModel(cfg, p)
    imm = IMMFilter([ConstantVelocity(q, p.q_vertical_scale) for q in p.q_models_m2s3],
                    p.sojourn_s, p.mode_init, mm)
    rng = np.random.default_rng(7)
    nees = []
    for run in range(16):
        x_true = np.array([-50.0, 450.0, 40.0, 6.0, -2.0, 0.5])
        P0 = np.diag([25, 25, 25, 9, 9, 9.0])
        s = imm.initial(0.0, x_true + rng.multivariate_normal(np.zeros(6), P0), P0)
        dt = cfg.frame_s
        for k in range(1, 100):
            x_true[:3] += x_true[3:] * dt
            t = k * dt
            pred = imm.predict(s, t)
            z = mm.function(x_true)
            sig = mm.sigmas(22.0, z[1], z[2])
            z = z + sig * rng.standard_normal(4)
            det = _det(cfg, z[0], math.degrees(z[1]), math.degrees(z[2]), z[3], snr_db=22.0)
            s, ll = imm.update(pred, mm.measurement(det, 0))
            assert math.isfinite(ll)
        xm, Pm = s.combined()
        e = xm - x_true
        nees.append(e @ np.linalg.solve(Pm, e))
    # mean NEES of a consistent 6-state filter is 6; 16 runs: 95 % band ~ [4.3, 8.0]
    # (the high-noise model makes the mixture a little conservative)
    assert 2.5 < np.mean(nees) < 8.5, np.mean(nees)


def test_params_are_validated(cfg):
    with pytest.raises(InputError, match="bogus"):
        Tracker(cfg, bogus=1)
    with pytest.raises(InputError, match="confirm_m"):
        Tracker(cfg, confirm_m=8, confirm_n=5)
    with pytest.raises(InputError, match="sojourn_s"):
        Tracker(cfg, q_models_m2s3=(1.0, 2.0, 3.0))
    with pytest.raises(InputError, match="gate_probability"):
        Tracker(cfg, gate_probability=1.0)


def test_time_must_increase(cfg):
    trk = Tracker(cfg)
    trk.update(1.0, [])
    with pytest.raises(InputError, match="t_s"):
        trk.update(1.0, [])


def _fly(cfg, trk, p0, v, n, start=0, dt=None, nan_from=None, extra_dets=lambda k, t: []):
    """A noiseless CV target; returns the rows of the last frame."""
    mm = trk.mm
    dt = dt or cfg.frame_s
    rows = []
    V = cfg.unambiguous_speed_mps
    for k in range(start, start + n):
        t = (k + 0.5) * dt
        x = np.concatenate([np.asarray(p0) + np.asarray(v) * t, v])
        r, az, el, rd = mm.function(x)
        rd = (rd + V) % (2 * V) - V
        az_d, el_d = math.degrees(az), math.degrees(el)
        if nan_from is not None and k >= nan_from:
            az_d = el_d = float("nan")
        rows = trk.update(t, [_det(cfg, r, az_d, el_d, rd, t=t, frame=k)] + extra_dets(k, t))
    return rows


def test_confirmation_rows_and_columns(cfg):
    trk = Tracker(cfg, confirm_m=3, confirm_n=4)
    rows = _fly(cfg, trk, [10.0, 300.0, 30.0], [3.0, -4.0, 0.5], 2)
    assert rows == []  # still tentative after 2 frames
    rows = _fly(cfg, trk, [10.0, 300.0, 30.0], [3.0, -4.0, 0.5], 1, start=2)
    assert len(rows) == 1 and tuple(rows[0]) == TRACK_COLUMNS
    assert rows[0]["track_id"] == 1
    rows = _fly(cfg, trk, [10.0, 300.0, 30.0], [3.0, -4.0, 0.5], 60, start=3)
    t = rows[0]["t_s"]
    truth = np.array([10.0, 300.0, 30.0]) + np.array([3.0, -4.0, 0.5]) * t
    est = np.array([rows[0]["x_m"], rows[0]["y_m"], rows[0]["z_m"]])
    assert np.linalg.norm(est - truth) < 0.5
    assert rows[0]["vx_mps"] == pytest.approx(3.0, abs=0.5)
    assert rows[0]["range_m"] == pytest.approx(np.linalg.norm(truth), abs=0.5)
    assert rows[0]["azimuth_deg"] == pytest.approx(math.degrees(math.atan2(truth[0], truth[1])), abs=0.1)


def test_nan_angles_update_range_and_doppler(cfg):
    trk = Tracker(cfg)
    p0, v = [0.0, 400.0, 30.0], [0.0, 5.0, 0.0]  # radial flight: range and Doppler suffice
    _fly(cfg, trk, p0, v, 40)
    tr = trk.confirmed()[0]
    _, P_before = tr.estimate()
    rows = _fly(cfg, trk, p0, v, 20, start=40, nan_from=40)
    assert len(rows) == 1
    assert tr.last_use is not None and not tr.last_use[1] and tr.last_use[0]  # range, no angles
    t = rows[0]["t_s"]
    assert rows[0]["y_m"] == pytest.approx(400 + 5 * t, abs=0.5)
    _, P_after = tr.estimate()
    # the range direction stays sharp while the angles only coast
    assert P_after[1, 1] < 1.0


def test_far_detection_is_not_associated_and_clutter_makes_no_track(cfg):
    trk = Tracker(cfg)
    rng = np.random.default_rng(3)

    def clutter(k, t):  # a random false alarm each frame, never twice in the same place
        return [_det(cfg, rng.uniform(50, 1200), rng.uniform(-45, 45), rng.uniform(-20, 20),
                     rng.uniform(-20, 20), snr_db=14.0, t=t, frame=k)]
    rows = _fly(cfg, trk, [50.0, 500.0, 40.0], [-4.0, 2.0, 0.0], 200, extra_dets=clutter)
    assert len(rows) == 1
    assert len({t.track_id for t in trk.confirmed()}) == 1
    assert trk._next_id == 2  # no confirmed track other than the target ever existed


def test_track_is_deleted_after_coasting(cfg):
    trk = Tracker(cfg, max_coast_s=0.5)
    _fly(cfg, trk, [0.0, 300.0, 20.0], [2.0, 0.0, 0.0], 30)
    assert len(trk.confirmed()) == 1
    n = 0
    t = trk.t_s
    while trk.confirmed():
        t += cfg.frame_s
        rows = trk.update(t, [])
        n += 1
        assert n < 100
    assert 0.5 <= n * cfg.frame_s <= 0.5 + 2 * cfg.frame_s
