"""The benchmark runs (quick mode) and produces its table; no timing is asserted."""
from __future__ import annotations

import math

from mlbiradar import bench


def test_bench_quick_runs_and_writes(tmp_path, capsys):
    out = tmp_path / "benchmarks.md"
    assert bench.main(["--quick", "--out", str(out)]) == 0
    text = out.read_text()
    printed = capsys.readouterr().out
    for n in ("| 64 | detect |", "| 256 | detect |", "| 64 | **total** |", "FabricModel (fixed point) per 64-chirp"):
        assert n in text and n in printed
    assert "Measured" in text and "cores" in text
    # every host-chain row has a finite time (a stage that only records the frame, as
    # TrackStage does, prints 0.00 ms); detect and the total take measurable time
    rows = [r for r in text.splitlines() if r.startswith("| 64 |") or r.startswith("| 256 |")]
    wall = {(r.split("|")[1].strip(), r.split("|")[2].strip()): float(r.split("|")[3]) for r in rows}
    assert all(math.isfinite(v) and v >= 0 for v in wall.values())
    for n in ("64", "256"):
        assert wall[(n, "detect")] > 0 and wall[(n, "**total**")] > 0
        # the board's path adds the DMA receive (parse + decode) to the same chain
        assert wall[(n, "DMA receive (parse + decode)")] > 0
    assert "| chirps | part (board path) |" in text


def test_host_chain_flies_fresh_flights():
    """Every repeat is a new flight: the online tracker sees time-consistent frames only,
    so it never holds more confirmed tracks than there are targets."""
    import numpy as np
    from mlbiradar.config import RadarConfig
    from mlbiradar.fabric import FloatFabric
    cfg = RadarConfig(chirps_per_frame=64)
    rng = np.random.default_rng(1)
    fab = FloatFabric(cfg)
    prods = [fab.process(bench.synthetic_raw(cfg, i, rng)) for i in range(10)]
    h = bench.host_chain(cfg, prods, 2, ["mlbiradar.mlbi.stage:AngleStage", "mlbiradar.tracking.stage:TrackStage"])
    assert h["_frames"] == 10 and h["_flights"] == 2
    assert 1 <= h["_online_tracks"] <= 3  # three targets fly; no stale tracks of a first pass
    assert h["tracking (online update)"] > 0 and h["_cpu"]["detect"] > 0
    assert set(h["_end"]) == {"mlbiradar.mlbi.stage:AngleStage", "mlbiradar.tracking.stage:TrackStage"}
