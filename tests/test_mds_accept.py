"""Micro-Doppler acceptance (issue 4) on the project's simulator and fixed-point fabric.

Simulations use samples_per_chirp = 2048 (the slow time of a gate does not depend on the
range-FFT length) with the targets' RCS raised by the SNR the short window loses
(mlbiradar.mds.simeval.snr_compensation_db, checked here against point targets), and only
the frames needed.  Seeds 41.., 81.. and 61.. are not used by the classifier's training
(mlbiradar.mds.train uses the part's own generator, seeds 1000..).
"""
from __future__ import annotations

import numpy as np
import pytest

from mlbiradar.config import RadarConfig
from mlbiradar.mds import maps, simeval
from mlbiradar.mds.analysis import analyze


def test_short_window_snr_compensation_matches_the_simulator():
    cfg = simeval.fast_config(64)
    for r in (300.0, 700.0):
        measured = simeval.point_snr_db(8192, range_m=r) - simeval.point_snr_db(cfg.samples_per_chirp, range_m=r)
        assert simeval.snr_compensation_db(cfg, r) == pytest.approx(measured, abs=1.5)


def _herm_case(range_m, seed, n_frames):
    rng = np.random.default_rng(seed)
    recs, rows, info = simeval.simulate_track("drone", range_m, 256, n_frames, seed, rng=rng,
                                              overrides={"rcs_dbsm": -20.0})
    res = analyze(info["config"], recs, rows)
    truth = float(np.mean(info["rotor_rates_hz"]))
    assert res.herm.found, res.herm
    assert abs(res.herm.rotor_rate_hz / truth - 1) < 0.05, (res.herm.rotor_rate_hz, truth)
    assert res.herm.n_lines >= 1
    assert res.cls == "drone"
    return res


@pytest.mark.parametrize("range_m,seed,n_frames", [(300.0, 41, 6), (700.0, 42, 12)])
def test_herm_lines_and_rotor_rate_on_simulated_quadcopter(range_m, seed, n_frames):
    """256 chirps per frame, a -20 dBsm quadcopter (4 rotors x 2 blades, 85-130 rev/s, the
    simulator's default blade RCS fraction 0.05), back-to-back frames: HERM lines found and
    the rotor rate within 5 % of the true mean.  docs/mds.md gives the detection probability
    against range (4/4 at 300-600 m with 6 frames; 8/11 at 650-750 m with 12)."""
    _herm_case(range_m, seed, n_frames)


@pytest.mark.slow
def test_herm_lines_at_800_m_with_24_frames():
    """800 m, 24 frames (3.7 s of 256-chirp frames).  The detection probability at 800 m is
    about one half at 3.7 s and two thirds at 11 s (docs/mds.md: 3/6 and 6/13 at 24 frames,
    9/13 at 72 frames on fresh seeds), not the issue's "every track": this seed is a
    regression case of a found one; the rate must be within 5 %."""
    _herm_case(800.0, 530000, 24)


def test_bird_at_prf_over_10_is_no_herm():
    """Blind rates (docs/mds.md section 3): the one miss of the fresh mixed set before them,
    a simulated bird (seed 98019: 435 m, 19 dB, 64 chirps, 32 frames) on which the comb at
    83.5 rev/s = PRF/10 scored 10.6 and called it a drone."""
    rng = np.random.default_rng(98019)
    r = float(rng.uniform(200, 800))  # as simeval.evaluate draws it
    recs, rows, info = simeval.simulate_track("bird", r, 64, 32, 98019, rng=rng)
    res = analyze(info["config"], recs, rows)
    assert not res.herm.found, res.herm.score_z
    assert res.cls == "bird", res.cls


def test_bird_next_to_prf_over_8_is_no_herm():
    """Blind rates (docs/mds.md section 3): a simulated bird (251 m, 36 dB, 8.1 Hz wing beat;
    64 chirps, 64 frames) whose comb and flash statistics peak near PRF/8 = 104.2 rev/s
    scored 10.0 there, above the threshold, without the blind-rate set."""
    rng = np.random.default_rng(640003)
    recs, rows, info = simeval.simulate_track("bird", 251.0, 64, 64, 640003, rng=rng, anchor="middle")
    res = analyze(info["config"], recs, rows)
    assert not res.herm.found, res.herm.score_z
    assert res.cls != "drone", res.cls


@pytest.mark.slow
def test_herm_lines_at_800_m_long_observation():
    """800 m, 48 back-to-back frames (7.4 s), 4096 samples per chirp (SNR compensation flat
    with range), the drone at 800 m in the middle of the observation (739-862 m): HERM
    lines found (the whole track or a 24-frame window, herm.estimate_track) and the rate
    within 5 %.  docs/mds.md: 7/13 fresh tracks at 7.4 s, 11/13 at 11.1 s, 13/13 at 14.7 s
    (seed 620009 is one of them; here its scenario is drawn for 48 frames, a shorter
    flight of the same drone; 96 frames would take a minute to simulate)."""
    rng = np.random.default_rng(620009)
    recs, rows, info = simeval.simulate_track("drone", 800.0, 256, 48, 620009, rng=rng,
                                              overrides={"rcs_dbsm": -20.0}, anchor="middle",
                                              samples_per_chirp=4096)
    res = analyze(info["config"], recs, rows)
    truth = float(np.mean(info["rotor_rates_hz"]))
    assert res.herm.found, res.herm
    assert abs(res.herm.rotor_rate_hz / truth - 1) < 0.05, (res.herm.rotor_rate_hz, truth)
    assert res.cls == "drone"


@pytest.mark.parametrize("n", [64, 256])
def test_speed_resolution_measured_on_the_heat_map(n):
    """Rayleigh resolution (peak to first null of the body line) on the simulated map:
    eq. (11) gives 0.710 m/s (64) and 0.178 m/s (256); the paper rounds them to 0.7 / 0.2."""
    rng = np.random.default_rng(81)
    recs, rows, info = simeval.simulate_track("drone", 400.0, n, 3, 81, rng=rng,
                                              overrides={"rcs_dbsm": -20.0})
    x = np.stack([r.x for r in recs])
    res = maps.rayleigh_resolution_mps(info["config"], x, [r.noise_power for r in recs], pad=32,
                                       ref_speed_mps=[r.radial_velocity_mps for r in recs])
    eq11 = RadarConfig(chirps_per_frame=n).speed_resolution_mps
    assert np.median(res) == pytest.approx(eq11, rel=0.10)
    paper = {64: 0.7, 256: 0.2}[n]
    assert abs(np.median(res) - paper) / paper < 0.15  # the paper's rounded value


@pytest.mark.slow
def test_drone_bird_discrimination_on_fresh_simulated_tracks():
    """A small fresh set (mixed ranges 280-750 m, 64 and 256 chirps, 32 / 12 frames as in
    docs/mds.md's evaluation, measured SNR >= 15 dB): no drone called a bird or the
    reverse, at most one ``unknown`` (the issue asks >= 95 % with unknown wrong; the full
    set is in docs/mds.md).  The one allowed: "bird" needs positive evidence (wing sidebands
    or a fluctuating echo), and the bird of seed 64 (256 chirps, 520 m) happens to give a
    steady echo (0.6 dB frame to frame, no near-body excess): `unknown` since the
    out-of-distribution guard, `bird` before."""
    cases = [("drone", 64, 300.0), ("bird", 64, 280.0), ("hover", 256, 450.0),
             ("bird", 256, 520.0), ("drone", 256, 600.0), ("bird", 64, 380.0),
             ("drone", 256, 750.0), ("bird", 256, 720.0)]
    wrong, n_eval = [], 0
    for i, (kind, n, r) in enumerate(cases):
        seed = 61 + i
        recs, rows, info = simeval.simulate_track(kind, r, n, 12 if n == 256 else 32, seed,
                                                  rng=np.random.default_rng(seed))
        if simeval.measured_snr_db(info["config"], recs) < 15.0:
            continue  # outside the SNR >= 15 dB (a dim bird far out)
        n_eval += 1
        res = analyze(info["config"], recs, rows)
        want = "bird" if kind == "bird" else "drone"
        if res.cls != want:
            wrong.append((kind, n, r, res.cls, res.confidence, res.reason))
    assert n_eval >= 6
    assert all(w[3] == "unknown" for w in wrong), wrong
    assert len(wrong) <= 1, wrong


@pytest.mark.slow
def test_pipeline_stage_classifies_tracks(tmp_path):
    """The full host chain (fabric, detection, angles, tracking, MDS stage) on a capture
    with a hovering quadcopter and a bird: tracks.csv rows carry class and confidence."""
    from mlbiradar.pipeline import STAGES, process_capture
    from mlbiradar.sim import simulate
    assert STAGES[-1] == "mlbiradar.mds.stage:MdsStage"
    cfg = simeval.fast_config(256)
    boost = simeval.snr_compensation_db(cfg, 400.0)
    sc = {"name": "mds_pipe", "description": "hover + bird", "chirps_per_frame": 256, "frames": 12,
          "frame_interval_s": 0.3,
          "targets": [{"id": 1, "kind": "hover", "rcs_dbsm": -20.0 + boost,
                       "waypoints": [[0.0, 20.0, 400.0, 10.0], [20.0, 20.0, 400.0, 10.0]]},
                      {"id": 2, "kind": "bird", "rcs_dbsm": -22.0 + boost,
                       "waypoints": [[0.0, -50.0, 300.0, 20.0], [20.0, 150.0, 320.0, 22.0]]}]}
    cap = simulate(sc, cfg=cfg, out_dir=tmp_path, seed=11)
    ctx = process_capture(cap, tmp_path / "out", progress=False)
    assert ctx.tracks, "the tracker confirmed no track"
    text = (tmp_path / "out" / "tracks.csv").read_text().splitlines()
    assert "class" in text[0].split(",") and "class_confidence" in text[0].split(",")
    by = {}
    for row in ctx.tracks:
        by.setdefault(row["track_id"], row)
    classes = sorted(r["class"] for r in by.values())
    assert "drone" in classes and "bird" in classes, classes
    assert any(t == "MDS of track" or t.startswith("MDS of track") for t, _ in ctx.figures)


def test_mds_command_gate_mode(tmp_path):
    """``mlbiradar mds CAPTURE --gate R --t0 --t1 --out DIR`` writes the figure and the JSON."""
    import json
    from mlbiradar.cli import main
    from mlbiradar.sim import simulate
    cfg = simeval.fast_config(256)
    boost = simeval.snr_compensation_db(cfg, 350.0)
    sc = {"name": "mds_cmd", "description": "one quadcopter", "chirps_per_frame": 256, "frames": 4,
          "frame_interval_s": 256 * 0.6e-3,
          "targets": [{"id": 1, "kind": "hover", "rcs_dbsm": -20.0 + boost,
                       "waypoints": [[0.0, 0.0, 350.0, 10.0], [5.0, 0.0, 350.0, 10.0]]}]}
    cap = simulate(sc, cfg=cfg, out_dir=tmp_path, seed=5)
    out = tmp_path / "mds"
    assert main(["mds", str(cap), "--gate", "350", "--t0", "0", "--t1", "10", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    for key in ("body_speed_mps_median", "herm_spacing_hz", "rotor_rate_hz", "class", "class_confidence"):
        assert key in s
    assert (out / "mds.png").stat().st_size > 10000
    assert abs(s["body_speed_mps_median"]) < 1.0
    # a time span without frames is refused, naming the option
    assert main(["mds", str(cap), "--gate", "350", "--t0", "50", "--t1", "60", "--out", str(out)]) == 2
