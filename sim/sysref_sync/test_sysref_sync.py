"""cocotb testbench of rtl/sysref_sync.sv against a cycle model of its specification.

SYSREF is driven asynchronously (its edges fall at a random point inside the clock period).
The model works from what the first synchroniser flop sampled at each clock edge:
an edge sampled at clock k (level 0 at k-1, 1 at k) is the i-th rising edge; it is selected
when i % div == 0 and gives sysref_tick in the cycle after clock k + SYNC_STAGES + delay;
`start` is the first tick after an arm pulse.
"""
from __future__ import annotations

import cocotb
from cocotb.triggers import ClockCycles, ReadOnly, RisingEdge, Timer

from tbutil import reset, rng, start_clock

CLK_NS = 4.0


class Recorder:
    def __init__(self, dut):
        self.dut = dut
        self.samp, self.arm, self.tick, self.start, self.locked, self.period = [], [], [], [], [], []
        self.level = []
        self.running = True

    async def run(self):
        d = self.dut
        while self.running:
            await RisingEdge(d.clk)
            self.samp.append(int(d.sysref_in.value))  # the level the first flop takes
            self.arm.append(int(d.arm.value))
            await ReadOnly()
            self.tick.append(int(d.sysref_tick.value))
            self.start.append(int(d.start.value))
            self.locked.append(int(d.locked.value))
            self.period.append(int(d.period.value))
            self.level.append(int(d.sysref_level.value))


def model(samp, arm, stages, div, delay):
    """Expected sysref_tick and start per clock edge (value right after that edge)."""
    n = len(samp)
    tick = [0] * n
    i = 0
    for k in range(n):
        if samp[k] and not (samp[k - 1] if k else 0):  # SYSREF is low before recording
            if i % max(div, 1) == 0 and k + stages + delay < n:
                tick[k + stages + delay] = 1
            i += 1
    start = [0] * n
    armed = False
    for k in range(n):
        if tick[k] and armed:
            start[k] = 1
            armed = False
        if arm[k]:
            armed = True
    return tick, start


async def drive_sysref(dut, r, period_cycles, n_edges, high_cycles=4, glitch_at=None):
    """SYSREF with edges at a random fraction of the clock period (asynchronous)."""
    # a whole number of picoseconds: a float of ns such as 2.042 need not be one exactly
    await Timer(r.randint(300, int(CLK_NS * 1000) - 300), unit="ps")
    for e in range(n_edges):
        p = period_cycles + (3 if glitch_at is not None and e == glitch_at else 0)
        dut.sysref_in.value = 1
        await Timer(high_cycles * CLK_NS, unit="ns")
        dut.sysref_in.value = 0
        await Timer((p - high_cycles) * CLK_NS, unit="ns")


@cocotb.test()
@cocotb.parametrize(div=[1, 3], delay=[0, 5])
async def test_tick_and_start(dut, div, delay):
    r = rng()
    stages = len(dut.sync_ff)
    dut.sysref_in.value = 0
    dut.arm.value = 0
    dut.clear.value = 0
    dut.cfg_div.value = div
    dut.cfg_delay.value = delay
    await start_clock(dut, CLK_NS)
    await reset(dut)
    rec = Recorder(dut)
    cocotb.start_soon(rec.run())
    period = 20
    drv = cocotb.start_soon(drive_sysref(dut, r, period, 12))
    await ClockCycles(dut.clk, r.randint(5, 70))
    await Timer(1, unit="ns")
    dut.arm.value = 1
    await RisingEdge(dut.clk)
    await Timer(1, unit="ns")
    dut.arm.value = 0
    await drv
    await ClockCycles(dut.clk, 30)
    rec.running = False
    await RisingEdge(dut.clk)
    tick, start = model(rec.samp, rec.arm, stages, div, delay)
    n = min(len(tick), len(rec.tick))
    bad = [k for k in range(n) if tick[k] != rec.tick[k]]
    assert not bad, f"sysref_tick differs at cycles {bad[:8]} (stages={stages} div={div} delay={delay})"
    assert rec.start[:n] == start[:n], "start strobe differs from the model"
    assert sum(rec.start) == 1, f"start fired {sum(rec.start)} times for one arm"
    assert rec.locked[-1] == 1 and rec.period[-1] == period, (rec.locked[-1], rec.period[-1])
    assert int(dut.sticky_period_err.value) == 0
    assert int(dut.edge_count.value) == 12
    # sysref_level (the RF-DC's user_sysref) is the sampled SYSREF, SYNC_STAGES clocks later
    lv = [rec.samp[k - stages + 1] if k >= stages - 1 else 0 for k in range(len(rec.level))]
    assert rec.level[stages:] == lv[stages:], "sysref_level is not the synchronised SYSREF"


@cocotb.test()
async def test_period_error_sticky(dut):
    """A SYSREF period that changes sets the sticky error and drops lock; clear resets it."""
    r = rng()
    dut.sysref_in.value = 0
    dut.arm.value = 0
    dut.clear.value = 0
    dut.cfg_div.value = 1
    dut.cfg_delay.value = 0
    await start_clock(dut, CLK_NS)
    await reset(dut)
    await drive_sysref(dut, r, 16, 8, glitch_at=4)
    await ClockCycles(dut.clk, 5)
    assert int(dut.sticky_period_err.value) == 1
    # a steady SYSREF again; clear once two equal periods have been seen
    drv = cocotb.start_soon(drive_sysref(dut, r, 16, 8))
    n0 = int(dut.edge_count.value)
    while int(dut.edge_count.value) < n0 + 3:
        await RisingEdge(dut.clk)
    dut.clear.value = 1
    await RisingEdge(dut.clk)
    dut.clear.value = 0
    await drv
    await ClockCycles(dut.clk, 5)
    assert int(dut.sticky_period_err.value) == 0 and int(dut.locked.value) == 1
    # SYSREF stops: lock is lost after 2^PERIOD_WIDTH clocks without an edge
    await ClockCycles(dut.clk, 2 ** len(dut.period) + 4)
    assert int(dut.locked.value) == 0
