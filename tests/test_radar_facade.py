"""The Radar facade on the sim backend: one API, and the board's packet path exercised."""
import numpy as np
import pytest

from mlbiradar.errors import InputError
from mlbiradar.radar import Radar


def _small_radar(**kw):
    r = Radar("sim", scenario="static", params={"frames": 3, "range_m": 300.0}, **kw)
    r.configure(samples_per_chirp=1024, chirps_per_frame=16, max_range_m=600)
    return r


def test_sim_backend_frames_and_detects_the_target():
    r = _small_radar()
    with r:
        got = list(r.frames())
    assert [p.frame_index for p in got] == [0, 1, 2]
    p = got[0]
    assert p.cube.shape == (5, 16, r.cfg.n_range_bins)
    assert not r.detect(p), "a static target sits at zero Doppler: the MTI removes it"
    dets = r.detect(p, mti=False)
    assert dets, "without MTI the static 300 m target must be detected"
    near = [d for d in dets if abs(d.range_m - 300.0) <= 2 * r.cfg.range_bin_m]
    assert near and max(d.snr_db for d in near) > 10


def test_packet_path_gives_the_same_power_and_phases():
    a, b = _small_radar(), _small_radar(via_packets=True)
    a.start(); b.start()
    pa, pb = next(a.frames(1)), next(b.frames(1))
    assert pb.fabric == "board"
    assert np.array_equal(pa.power, pb.power)
    # 16-bit phase words compared modulo 2^16: +pi and -pi are the same angle
    assert np.all((pa.phases.astype(np.int64) - pb.phases) % 2**16 == 0)
    assert b.backend.receiver.stats.frames == 1 and b.backend.receiver.stats.gaps == 0


def test_frames_limit_and_errors():
    r = _small_radar()
    with pytest.raises(RuntimeError, match="start"):
        next(r.frames())
    r.start()
    assert len(list(r.frames(2))) == 2 and len(list(r.frames())) == 1
    with pytest.raises(InputError, match="backend"):
        Radar("fpga")


def test_scenario_keeps_its_chirps_unless_asked():
    r = Radar("sim", scenario="hover", params={"frames": 1})
    assert r.configure().chirps_per_frame == 256  # the hover scenario is a 256-chirp one
    r2 = Radar("sim", scenario="hover", params={"frames": 1})
    assert r2.configure(chirps_per_frame=64).chirps_per_frame == 64


def test_chain_and_truth_on_the_sim_backend():
    r = _small_radar()
    r.start()
    p = next(r.frames(1))
    chain = r.chain()
    dets, rows = chain.step(p)
    assert isinstance(dets, list) and isinstance(rows, list)
    truth = r.truth(p.t_center_s(r.cfg.pri_s))
    assert len(truth) == 1 and truth[0][1] == 1
