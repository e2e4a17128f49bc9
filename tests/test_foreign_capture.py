"""Issue 3 on a capture written by another tool: a beat-signal generator that knows only
docs/capture-format.md (json + numpy, no mlbiradar import), a drone flying a straight line
off boresight, then ``mlbiradar process``.  Angles and the 3-D track must come out as on
the project's own simulator: nothing in the chain may lean on the simulator's metadata.
"""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

C = 299_792_458.0
F_START, BW, TC, PRI, FS, SPC, N = 5.466e9, 60e6, 41e-6, 0.6e-3, 204.8e6, 8192, 64
HALF_WL = C / (F_START + BW / 2) / 2
RX = np.array([[0, 0, 0], [6 * HALF_WL, 0, 0], [13 * HALF_WL, 0, 0], [0, 0, 7 * HALF_WL],
               [0, 0, 15 * HALF_WL]])
TX = np.array([-0.6, 0.0, 0.0])
FRAME_STEP = 400  # chirps from one frame's start to the next (0.24 s): a gapped recording
N_FRAMES = 14
P0 = np.array([120.0, 520.0, 60.0])  # m: az 13.0 deg, el 6.5 deg, 537 m
VEL = np.array([-4.0, 6.0, 1.5])  # m/s: range rate +2.1 m/s (away), across the beam
AMP, NOISE = 1.0, 6.0  # counts: about 30 dB per range-Doppler cell after both FFTs


def _write(base, rng):
    """The recipe of the format page: chirp-major int16 data, one segment per chirp."""
    S = BW / TC
    t = np.arange(SPC) / FS
    caps, truth, n = [], [], 0
    with open(f"{base}.sigmf-data", "wb") as f:
        for fr in range(N_FRAMES):
            first = fr * FRAME_STEP
            x = np.empty((N, SPC, 5))
            for k in range(N):
                p = P0 + VEL * (first + k) * PRI
                tau = (np.linalg.norm(p - TX) + np.linalg.norm(p - RX, axis=1)) / C  # (5,)
                theta = 2 * np.pi * F_START * tau - np.pi * S * tau ** 2
                s = AMP * np.cos(2 * np.pi * S * tau[None, :] * t[:, None] + theta[None, :])
                s[t[:, None] < tau[None, :]] = 0.0  # no echo before it arrives
                x[k] = s + rng.normal(0.0, NOISE, s.shape)
                caps.append({"core:sample_start": n * SPC, "radar:chirp_index": first + k})
                n += 1
            np.rint(x).astype("<i2").tofile(f)
            tc = (first + N / 2) * PRI
            truth.append((tc, P0 + VEL * tc))
    meta = {"global": {"core:datatype": "ri16_le", "core:sample_rate": FS, "core:num_channels": 5,
                       "core:version": "1.2.0",
                       "core:extensions": [{"name": "radar", "version": "1.0.0", "optional": False}],
                       "radar:carrier_hz": F_START, "radar:bandwidth_hz": BW, "radar:chirp_s": TC,
                       "radar:pri_s": PRI, "radar:samples_per_chirp": SPC, "radar:chirps_per_frame": N,
                       "radar:channel_names": ["ref", "az1", "az2", "el1", "el2"],
                       "radar:rx_positions_m": RX.tolist(), "radar:tx_position_m": TX.tolist()},
            "captures": caps, "annotations": []}
    with open(f"{base}.sigmf-meta", "w") as f:
        json.dump(meta, f)
    return truth


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_angles_and_track_from_a_capture_written_by_another_tool(tmp_path):
    from mlbiradar.cli import main
    truth = _write(tmp_path / "foreign", np.random.default_rng(7))
    out = tmp_path / "out"
    assert main(["process", str(tmp_path / "foreign"), "--out", str(out), "--no-progress"]) == 0

    t_true = np.array([t for t, _ in truth])
    p_true = np.array([p for _, p in truth])
    rng_true = np.linalg.norm(p_true, axis=1)
    az_true = np.degrees(np.arctan2(p_true[:, 0], p_true[:, 1]))
    el_true = np.degrees(np.arcsin(p_true[:, 2] / rng_true))

    dets = _rows(out / "detections.csv")
    # the drone is the only target: every frame has a detection at its range
    near = {}
    for d in dets:
        i = int(np.argmin(abs(t_true - float(d["t_s"]))))
        if abs(float(d["range_m"]) - rng_true[i]) < 5.0:
            near.setdefault(i, []).append(d)
    assert len(near) == N_FRAMES, f"frames with the drone detected: {sorted(near)}"
    az_err = [float(near[i][0]["azimuth_deg"]) - az_true[i] for i in sorted(near)]
    el_err = [float(near[i][0]["elevation_deg"]) - el_true[i] for i in sorted(near)]
    # ~31 dB: the CRB on the 13 and 15 lambda/2 baselines is ~0.03 deg, so 0.2 deg is ~7 sigma,
    # and a wrong ambiguity (a neighbouring phase line) would be off by degrees
    assert np.max(np.abs(az_err)) < 0.2, az_err
    assert np.max(np.abs(el_err)) < 0.25, el_err
    assert len(dets) <= N_FRAMES + 2, f"{len(dets)} detections: false alarms on a noise-only scene"

    tracks = _rows(out / "tracks.csv")
    ids = {r["track_id"] for r in tracks}
    assert len(ids) == 1, f"one drone, tracks {ids}"
    err = []
    for r in tracks:
        i = int(np.argmin(abs(t_true - float(r["t_s"]))))
        assert abs(float(r["t_s"]) - t_true[i]) < 1e-6
        err.append(np.array([float(r["x_m"]), float(r["y_m"]), float(r["z_m"])]) - p_true[i])
    assert len(err) >= N_FRAMES - 4, f"track reported on {len(err)} of {N_FRAMES} frames"
    rmse = float(np.sqrt(np.mean(np.sum(np.square(err), axis=1))))
    assert rmse < 3.0, rmse
