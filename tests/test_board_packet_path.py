"""The board's DMA packet path end to end on the sim backend (notebook 01's scene): with the
ref channel's phase in the cells the host rebuilds a cube its zero-Doppler canceller can use,
so the clutter residues of the packet path are (nearly) gone."""
from __future__ import annotations

import copy

import numpy as np
import pytest

import mlbiradar.board.dma as dma
from mlbiradar.radar import Radar
from mlbiradar.sim import build

N_FRAMES = 4


def _detections(via_packets: bool):
    """Notebook 01's scene and radar: the 3-D flight with the site's clutter, 30 s in, four
    frames 0.5 s apart, seed 1, the paper's 64 x 8192 waveform."""
    scene = build("flight_3d", {"frames": N_FRAMES})
    scene.update(start_s=30.0, frame_interval_s=0.5)
    r = Radar("sim", scenario=scene, seed=1, via_packets=via_packets)
    r.configure()
    r.start()
    out = [(p, r.detect(p)) for p in r.frames(N_FRAMES)]
    r.stop()
    if via_packets:
        st = r.backend.receiver.stats
        assert st.frames == N_FRAMES and st.gaps == st.bad_packets == st.incomplete == 0
    return out


@pytest.fixture(scope="module")
def full_cube():
    return _detections(False)


def test_packet_path_detections_match_the_full_cube(full_cube):
    pkt = _detections(True)
    full_n = [len(d) for _, d in full_cube]
    pkt_n = [len(d) for _, d in pkt]
    print(f"detections per frame: full cube {full_n}, packet path {pkt_n}")
    # measured: full cube [1, 1, 1, 1] (the drone), packet path [2, 2, 1, 4]
    assert full_n == [1] * N_FRAMES
    for (pf, df), (pp, dp) in zip(full_cube, pkt):
        assert pp.fabric == "board" and pp.ref_phase is not None
        assert np.array_equal(pf.power, pp.power) and np.array_equal(pf.ref_phase, pp.ref_phase)
        drone = df[0]
        same = [d for d in dp if abs(d.range_m - drone.range_m) < 0.5 and abs(d.doppler_bin - drone.doppler_bin) < 0.1]
        assert len(same) == 1 and abs(same[0].snr_db - drone.snr_db) < 0.5, (drone, dp)
        assert len(dp) <= 6
    extra = sum(pkt_n) - sum(full_n)
    assert extra <= 2.5 * N_FRAMES, pkt_n  # measured 5 in 4 frames (1.25 per frame)


def test_without_the_ref_phase_the_clutter_is_back(full_cube, monkeypatch):
    """The same packet path with bits [111:96] zeroed (the cells before the ref phase) gives
    the residues the board path had: 15-18 per frame (measured), so the test above tests
    the ref phase and not the scene."""
    encode = dma.encode_cells

    def without_ref(p):
        q = copy.copy(p)
        q.ref_phase = np.zeros_like(p.ref_phase)
        return encode(q)

    monkeypatch.setattr(dma, "encode_cells", without_ref)
    pkt_n = [len(d) for _, d in _detections(True)]
    print(f"detections per frame without the ref phase: {pkt_n}")
    assert min(pkt_n) >= 10, pkt_n  # measured [18, 15, 15, 17]
