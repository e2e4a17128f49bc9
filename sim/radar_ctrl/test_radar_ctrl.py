"""cocotb testbench of rtl/radar_ctrl.sv (registers + sysref_sync + radar_timing + metadata
FIFO + frame_packer): a run configured and read back over AXI4-Lite through the generated
register table, started on SYSREF, with the DMA packets parsed by mlbiradar.packets."""
from __future__ import annotations

import logging

import cocotb
from cocotb.triggers import ClockCycles, ReadOnly, RisingEdge, Timer, with_timeout
from cocotbext.axi import (AxiLiteBus, AxiLiteMaster, AxiStreamBus, AxiStreamFrame,
                           AxiStreamSink, AxiStreamSource)

from mlbiradar import packets as P
from mlbiradar.regmap.tables import BLOCKS
from tbutil import pause_gen, reset, rng, start_clock

CLK_NS = 4.0
REGS = BLOCKS["radar_ctrl"]["registers"]


class Regs:
    """Field access over AXI4-Lite, from the generated host table."""

    def __init__(self, m):
        self.m = m

    async def read(self, reg):
        r = await self.m.read(REGS[reg]["offset"], 4)
        assert int(r.resp) == 0, f"{reg}: read response {r.resp}"
        return int.from_bytes(r.data, "little")

    async def fields(self, reg):
        v = await self.read(reg)
        return {n: (v >> f["lsb"]) & ((1 << f["width"]) - 1) for n, f in REGS[reg]["fields"].items()}

    async def write(self, reg, **vals):
        cur = None
        word = 0
        for n, f in REGS[reg]["fields"].items():
            if n in vals:
                v = vals[n]
            elif f["access"] == "rw":
                cur = await self.fields(reg) if cur is None else cur
                v = cur[n]
            else:
                v = 0
            word |= v << f["lsb"]
        r = await self.m.write(REGS[reg]["offset"], word.to_bytes(4, "little"))
        assert int(r.resp) == 0

    async def get(self, reg):
        (v,) = (await self.fields(reg)).values()
        return v


class TB:
    def __init__(self, dut):
        self.dut = dut
        self.r = rng()
        self.dw = len(dut.s_axis_tdata)
        self.src = AxiStreamSource(AxiStreamBus.from_prefix(dut, "s_axis"), dut.clk, dut.rst, byte_lanes=1)
        self.sink = AxiStreamSink(AxiStreamBus.from_prefix(dut, "m_axis"), dut.clk, dut.rst)
        self.regs = Regs(AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axil"), dut.clk, dut.rst))
        for name in ("s_axis", "m_axis", "s_axil"):
            logging.getLogger(f"cocotb.{dut._name}.{name}").setLevel(logging.WARNING)
        self.sent = []  # cells of each product frame sent
        self.frame_ts = []  # timestamp at each frame_start
        self.start_cycle, self.tick_cycles, self.dds_cycles = [], [], []
        self.cells_per_frame = 0

    async def start(self):
        self.dut.sysref_in.value = 0
        await start_clock(self.dut, CLK_NS)
        await reset(self.dut)
        cocotb.start_soon(self.sysref(32))
        cocotb.start_soon(self.monitor())
        cocotb.start_soon(self.products())

    async def sysref(self, period):
        # a whole number of picoseconds: a float of ns such as 2.042 need not be one exactly
        await Timer(self.r.randint(300, int(CLK_NS * 1000) - 300), unit="ps")
        while True:
            self.dut.sysref_in.value = 1
            await Timer(4 * CLK_NS, unit="ns")
            self.dut.sysref_in.value = 0
            await Timer((period - 4) * CLK_NS, unit="ns")

    async def monitor(self):
        d = self.dut
        c = 0
        while True:
            await RisingEdge(d.clk)
            await ReadOnly()
            c += 1
            if int(d.sync.start.value):
                self.start_cycle.append(c)
            if int(d.sync.sysref_tick.value):
                self.tick_cycles.append(c)
            if int(d.dds_trigger.value):
                self.dds_cycles.append(c)
            if int(d.frame_start.value):
                self.frame_ts.append(int(d.timing.timestamp.value))

    async def products(self):
        """Stand-in for the DSP chain: a frame of cells after each timing frame ends."""
        d = self.dut
        while True:
            await RisingEdge(d.clk)
            if int(d.timing.frame_end.value) and self.cells_per_frame:
                cells = [self.r.getrandbits(self.dw) for _ in range(self.cells_per_frame)]
                self.sent.append(cells)
                self.src.send_nowait(AxiStreamFrame(cells, tuser=[1] + [0] * (len(cells) - 1)))

    async def configure(self, pri=40, chirp=20, rx_delay=4, rx_len=16, chirps=4, gap=1, frames=3,
                        div=2, delay=3, bins=4, drop_en=0):
        g = self.regs
        await g.write("PRI", cycles=pri)
        await g.write("CHIRP_LEN", cycles=chirp)
        await g.write("RX_DELAY", cycles=rx_delay)
        await g.write("RX_LEN", cycles=rx_len)
        await g.write("FRAME_CFG", chirps=chirps, gap=gap)
        await g.write("FRAME_COUNT", frames=frames)
        await g.write("SYSREF_CFG", div=div, delay=delay)
        await g.write("PACKER_CFG", bins=bins, chirps=chirps)
        await g.write("PACKER_CTRL", drop_en=drop_en)
        self.cells_per_frame = bins * chirps


@cocotb.test()
async def test_run_on_sysref_to_dma_packets(dut):
    tb = TB(dut)
    await tb.start()
    g = tb.regs
    # defaults come from RadarConfig through the generated table
    assert await g.get("PRI") == REGS["PRI"]["fields"]["cycles"]["reset"]
    assert await g.read("MAP_HASH") == BLOCKS["radar_ctrl"]["map_hash"]
    await tb.configure()
    await g.write("CONTROL", arm=1)
    assert (await g.fields("STATUS"))["armed"] == 1
    pkts = []
    for k in range(3):
        f = await with_timeout(tb.sink.recv(), 200, "us")
        pkts.append(P.parse_packet(bytes(f.tdata), tb.dw))
    await ClockCycles(dut.clk, 10)
    # the run began on a SYSREF tick (every 2nd edge, 3 clocks late), the DDS the clock after
    assert len(tb.start_cycle) == 1 and tb.start_cycle[0] in tb.tick_cycles
    assert tb.dds_cycles[0] == tb.start_cycle[0] + 1
    assert len(tb.dds_cycles) == 3 * 4
    for k, p in enumerate(pkts):
        assert p.complete, p.flag_names()
        assert (p.frame_index, p.first_chirp, p.n_bins, p.n_chirps, p.sequence) == (k, 5 * k, 4, 4, k)
        assert p.timestamp == tb.frame_ts[k], f"frame {k} timestamp"
        assert p.cell_ints() == tb.sent[k]
    st = await g.fields("STATUS")
    assert st["done"] == 1 and st["running"] == 0 and st["sysref_locked"] == 1, st
    assert await g.get("PACKETS") == 3
    assert await g.get("CHIRP_INDEX") == 2 * 5 + 4 and await g.get("FRAME_INDEX") == 2
    assert (await g.fields("SYSREF_STATUS"))["period"] == 32
    assert await g.read("STICKY") == 0
    for reg in ("FRAMES_DROPPED", "CELLS_DROPPED", "LEN_ERRORS", "META_DROPPED"):
        assert await g.get(reg) == 0, reg


@cocotb.test()
async def test_errors_flagged_in_registers(dut):
    tb = TB(dut)
    await tb.start()
    g = tb.regs
    # an impossible configuration is refused and flagged
    await tb.configure(pri=40, chirp=41)
    await g.write("CONTROL", arm=1)
    assert (await g.fields("STICKY"))["cfg_error"] == 1
    assert (await g.fields("STATUS"))["armed"] == 0
    await g.write("STICKY", cfg_error=1)
    assert await g.read("STICKY") == 0
    # a stalled DMA in drop mode: losses flagged and counted, survivors intact
    await tb.configure(frames=0, drop_en=1)
    tb.sink.pause = True
    await g.write("CONTROL", arm=1)
    while len(tb.sent) < 5:
        await RisingEdge(dut.clk)
    await g.write("CONTROL", stop=1)
    tb.sink.pause = False
    tb.sink.set_pause_generator(pause_gen(tb.r, 0.3, 4))
    while (await g.fields("STATUS"))["running"]:
        await ClockCycles(dut.clk, 20)
    await ClockCycles(dut.clk, 200)
    got = []
    while not tb.sink.empty():
        got.append(P.parse_packet(bytes(tb.sink.recv_nowait().tdata), tb.dw))
    sticky = await g.fields("STICKY")
    assert sticky["packer_overflow"] == 1, sticky
    n_packets, cells_dropped = await g.get("PACKETS"), await g.get("CELLS_DROPPED")
    frames_dropped = await g.get("FRAMES_DROPPED")
    assert n_packets == len(got) and cells_dropped > 0
    assert len(got) + frames_dropped == len(tb.sent)
    assert sum(p.cells_sent for p in got) + cells_dropped == sum(map(len, tb.sent))
    for p in got:
        it = iter(tb.sent[p.frame_index])
        assert all(any(x == y for y in it) for x in p.cell_ints())
    # clear: W1C the sticky bits, CONTROL.clear the counters
    await g.write("STICKY", **{n: 1 for n in REGS["STICKY"]["fields"]})
    await g.write("CONTROL", clear=1)
    assert await g.read("STICKY") == 0
    for reg in ("PACKETS", "FRAMES_DROPPED", "CELLS_DROPPED", "LEN_ERRORS"):
        assert await g.get(reg) == 0, reg
