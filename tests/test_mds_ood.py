"""The track classifier outside its training distribution (issue 4, lead's defect report):
a quadratic logistic model extrapolates to a posterior near 1 far from its training data,
so "bird" must rest on positive evidence and out-of-range features must give "unknown"
with a capped confidence.  Each case below was `bird` with confidence ~1.0 before the
guard (measured by the lead on `make demo` and on tests/test_foreign_capture.py)."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from mlbiradar.config import RadarConfig
from mlbiradar.errors import InputError
from mlbiradar.mds import classify, synth
from mlbiradar.mds.analysis import analyze

# features measured by the MDS stage in `mlbiradar demo` (build/demo/demo_summary.json,
# metrics.mds.tracks) before the guard: drones in gapped 64-chirp frames whose gate also
# holds ground clutter (excess above the body, far beyond anything in training)
DEMO_AZIMUTH_TEST = dict(herm_z=3.08, body_snr_db=26.77, near_rel_db=13.48, far_rel_db=19.83,
                         near_z=200.0, far_z=200.0, near_spread_mps=2.59, near_cv=4.58,
                         body_speed_mps=8.96, log2_chirps=6.0, speed_mps=10.11, hover_frac=0.0)
DEMO_RANGE_TEST_BACK = dict(herm_z=3.47, body_snr_db=24.87, near_rel_db=-22.74, far_rel_db=11.12,
                            near_z=200.0, far_z=200.0, near_spread_mps=3.39, near_cv=4.39,
                            body_speed_mps=13.98, log2_chirps=6.0, speed_mps=13.99, hover_frac=0.0)


@pytest.fixture(scope="module")
def model():
    return classify.load()


@pytest.mark.parametrize("feats,n", [(DEMO_AZIMUTH_TEST, 23), (DEMO_RANGE_TEST_BACK, 25)])
def test_demo_drones_out_of_range_are_unknown(model, feats, n):
    p = model.proba(classify.vector(feats))[0]
    assert model.classes[int(np.argmax(p))] == "bird" and p.max() > 0.99  # what it was
    cls, conf, post, why = classify.decide_why(model, feats, n)
    assert cls == "unknown"
    assert why.startswith("out_of_range:")
    assert conf <= classify.OOD_CONFIDENCE_CAP


def test_herm_detection_still_decides_drone_out_of_range(model):
    f = dict(DEMO_AZIMUTH_TEST, herm_found=1.0)
    cls, conf, _, why = classify.decide_why(model, f, 23)
    assert (cls, why) == ("drone", "herm") and conf >= classify.HERM_DRONE_CONFIDENCE


def _steady_point_target(cfg, rng, n_frames, frame_dt_s, snr_db, speed_mps=7.0, radial=False,
                         range_m=540.0):
    """A rotor-free, wing-free point reflector of constant RCS (no Swerling fluctuation).
    radial: flying straight at the radar, its echo growing as 1/R^2 (snr_db at range_m)."""
    tt = synth._frame_times(cfg, n_frames, frame_dt_s, 0.0)
    if radial:
        u = np.array([0.2, 0.97, 0.1]) / np.linalg.norm([0.2, 0.97, 0.1])
        t = tt - tt[0, 0]
        pos = (range_m - speed_mps * t)[..., None] * u
        vel = np.broadcast_to(-speed_mps * u, pos.shape)
    else:
        pos, vel = synth._trajectory(rng, "drone", tt, range_m, speed_mps, 6.0)
    r = np.linalg.norm(pos, axis=-1)
    sig = np.exp(1j * 4 * np.pi * r / cfg.wavelength_m)
    if radial:
        sig = sig * (range_m / r) ** 2
    return synth._assemble(cfg, rng, sig, tt, pos, vel, 5, snr_db, np.ones((n_frames, 1)), "drone", {})


@pytest.mark.parametrize("snr_db,frame_dt", [(31.0, 0.24), (31.0, 2.5), (14.0, 2.5)])
def test_steady_point_target_is_not_a_bird(model, snr_db, frame_dt):
    """Gapped frames of a bare moving reflector: no wings, no fluctuation -> unknown."""
    cfg = RadarConfig(chirps_per_frame=64)
    seg = _steady_point_target(cfg, np.random.default_rng(4242), 14, frame_dt, snr_db)
    res = analyze(cfg, seg.records, seg.rows, model=model)
    assert res.features["body_fluct_db"] < classify.BIRD_FLUCT_DB
    assert res.cls == "unknown", (res.cls, res.reason, res.posteriors)
    assert res.confidence <= classify.OOD_CONFIDENCE_CAP


def test_approaching_steady_target_trend_is_no_fluctuation(model):
    """A steady reflector closing from 750 m at 14 m/s, frames 2.5 s apart (the demo's
    range_test leg): its echo grows by 40 log10 R (7 dB over the track), a trend, not a
    wing beat."""
    cfg = RadarConfig(chirps_per_frame=64)
    seg = _steady_point_target(cfg, np.random.default_rng(77), 12, 2.5, 20.0, speed_mps=14.0,
                               radial=True, range_m=750.0)
    res = analyze(cfg, seg.records, seg.rows, model=model)
    b = res.map.body_snr_db
    assert b[-1] - b[0] > 4.0  # the trend is there
    assert np.std(b) > classify.BIRD_FLUCT_DB  # a plain std would call it fluctuation
    assert res.features["body_fluct_db"] < classify.BIRD_FLUCT_DB
    assert res.cls != "bird", (res.cls, res.reason)


def test_steady_point_targets_never_birds(model):
    """A sweep of steady rotor-free targets (8-35 dB, 2-18 m/s, back-to-back or gapped
    frames, 64 and 256 chirps): never `bird`, and `drone` only rarely (a spurious far
    excess; docs/mds.md: 5 of 160)."""
    out = []
    for n, nf in ((64, 14), (256, 8)):
        cfg = RadarConfig(chirps_per_frame=n)
        for s in range(12):
            rng = np.random.default_rng(9000 + s)
            snr, sp, dt = float(rng.uniform(8, 35)), float(rng.uniform(2, 18)), float(rng.choice([0.0, 1.0, 2.5]))
            seg = _steady_point_target(cfg, rng, nf, dt, snr, speed_mps=sp)
            out.append(analyze(cfg, seg.records, seg.rows, model=model).cls)
    assert "bird" not in out
    assert out.count("drone") <= 2


def test_flapping_bird_keeps_its_evidence(model):
    """The part's own birds: the same tracks as before are still birds, and say why."""
    cfg = RadarConfig(chirps_per_frame=64)
    n_bird = 0
    for i in range(4):
        seg = synth.bird(cfg, np.random.default_rng(556000 + i), n_frames=16, snr_db=26)
        res = analyze(cfg, seg.records, seg.rows, model=model)
        assert res.cls in ("bird", "unknown")
        if res.cls == "bird":
            n_bird += 1
            assert res.reason in ("model+wings", "model+fluctuation")
    assert n_bird >= 3


def test_bird_evidence_rules():
    base = dict(near_z=20.0, near_rel_db=-18.0, far_rel_db=-40.0, far_z=0.0, body_fluct_db=0.3,
                body_snr_db=25.0)
    assert classify.bird_evidence(base, 12) == "wings"
    # a bright point target's window leakage is not a wing
    assert classify.bird_evidence(dict(base, near_rel_db=-28.0), 12) == ""
    # excess above the body, or weaker than the band-wide excess: not wings
    assert classify.bird_evidence(dict(base, near_rel_db=5.0), 12) == ""
    assert classify.bird_evidence(dict(base, far_rel_db=-10.0), 12) == ""
    weak = dict(base, near_z=10.0)  # steady point targets reach 11.9
    assert classify.bird_evidence(weak, 12) == ""
    assert classify.bird_evidence(dict(weak, body_fluct_db=3.0), 12) == "fluctuation"
    # at low SNR noise alone makes a steady echo vary: the threshold grows with it
    assert classify.bird_evidence(dict(weak, body_fluct_db=2.0, body_snr_db=8.0), 12) == ""
    assert classify.bird_evidence(dict(weak, body_fluct_db=3.0), 3) == ""  # too few frames
    assert classify.bird_evidence(dict(weak, body_fluct_db=3.0, far_z=20.0), 12) == ""


def test_model_without_training_ranges_is_refused(tmp_path):
    d = json.loads(classify.MODEL_PATH.read_text())
    del d["meta"]["x_lo"]
    p = tmp_path / "m.json"
    p.write_text(json.dumps(d))
    with pytest.raises(InputError, match="x_lo"):
        classify.load(p)


def test_fit_stores_training_ranges():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(90, len(classify.FEATURES)))
    y = np.repeat([0, 1, 2], 30)
    m = classify.fit(X, y, iters=5)
    for c in classify.CLASSES:
        assert np.all(np.array(m.meta["x_lo"][c]) <= np.array(m.meta["x_hi"][c]))
    x = X[0].copy()
    assert m.out_of_range(x, "drone") == ()
    x[2] = 50.0  # near_rel_db far beyond every class
    assert m.out_of_range(x, "drone") == ("near_rel_db",)


@pytest.mark.slow
def test_foreign_point_target_is_unknown(tmp_path):
    """tests/test_foreign_capture.py's independent generator (ideal point target, no
    micro-Doppler, 537 m, ~31 dB, frames every 0.24 s) through `mlbiradar process`."""
    from test_foreign_capture import _write
    from mlbiradar.cli import main
    _write(tmp_path / "foreign", np.random.default_rng(7))
    out = tmp_path / "out"
    assert main(["process", str(tmp_path / "foreign"), "--out", str(out), "--no-progress"]) == 0
    with open(out / "tracks.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows
    assert {r["class"] for r in rows} == {"unknown"}
    assert max(float(r["class_confidence"]) for r in rows) <= classify.OOD_CONFIDENCE_CAP
