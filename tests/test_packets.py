"""The DMA packet format: golden model and parser (mlbiradar.packets)."""
import struct
import zlib

import numpy as np
import pytest

from mlbiradar import packets as P
from mlbiradar.errors import InputError


@pytest.mark.parametrize("dw", P.DATA_WIDTHS)
def test_roundtrip(dw):
    r = np.random.default_rng(dw)
    cells = [int(x) for x in r.integers(0, 2**31, 24)]
    cells = [c | (c << 31) if dw > 32 else c for c in cells]
    m = P.FrameMeta(frame_index=7, first_chirp=448, timestamp=(1 << 40) + 12345)
    buf = P.build_packet(m, 6, 4, cells, data_width=dw, sequence=3)
    assert len(buf) == 32 + 24 * dw // 8 + 16
    assert len(buf) % (dw // 8) == 0
    p = P.parse_packet(buf, dw)
    assert (p.frame_index, p.first_chirp, p.timestamp, p.n_bins, p.n_chirps, p.sequence) == \
        (7, 448, (1 << 40) + 12345, 6, 4, 3)
    assert p.cell_ints() == cells and p.complete and p.flag_names() == []
    assert p.crc == zlib.crc32(buf[:-4])
    assert P.beats_to_bytes(P.bytes_to_beats(buf, dw), dw) == buf


def test_layout_is_little_endian_words():
    buf = P.build_packet(P.FrameMeta(1, 2, 3), 1, 1, [0xAABBCCDD], data_width=32)
    assert buf[:4] == b"MLBI"
    w = struct.unpack("<8I", buf[:32])
    assert w[1] == P.VERSION and w[2:6] == (1, 2, 3, 0) and w[6] == 1 | (1 << 16)
    assert struct.unpack_from("<I", buf, 32)[0] == 0xAABBCCDD
    assert struct.unpack_from("<3I", buf, 36) == (1, 0, 0)


def test_flags_reported():
    buf = P.build_packet(P.FrameMeta(), 4, 2, list(range(5)), data_width=64,
                         header_flags=P.HDR_META_MISSING, cells_dropped=3,
                         trailer_flags=P.TRL_OVERFLOW | P.TRL_SHORT)
    p = P.parse_packet(buf, 64)
    assert not p.complete and p.expected_cells == 8 and p.cells_sent == 5
    assert p.flag_names() == ["meta_missing", "overflow", "short"]


@pytest.mark.parametrize("corrupt, key", [
    (lambda b: b[:20], "length"),
    (lambda b: b[:-2], "length"),
    (lambda b: b"XLBI" + b[4:], "magic"),
    (lambda b: b[:4] + b"\x02" + b[5:], "version"),
    (lambda b: b[:40] + bytes([b[40] ^ 1]) + b[41:], "crc"),
])
def test_malformed_packets_name_the_field(corrupt, key):
    buf = P.build_packet(P.FrameMeta(1, 2, 3), 2, 2, [1, 2, 3, 4], data_width=32)
    with pytest.raises(InputError) as e:
        P.parse_packet(corrupt(buf), 32)
    assert f": {key}:" in str(e.value)


def test_cell_count_must_match_payload():
    buf = bytearray(P.build_packet(P.FrameMeta(), 2, 2, [1, 2, 3, 4], data_width=32))
    struct.pack_into("<I", buf, len(buf) - 16, 3)  # claim 3 cells
    struct.pack_into("<I", buf, len(buf) - 4, zlib.crc32(bytes(buf[:-4])))
    with pytest.raises(InputError, match="cells_sent"):
        P.parse_packet(bytes(buf), 32)


def test_bad_widths_and_values():
    with pytest.raises(InputError, match="data_width"):
        P.parse_packet(b"\0" * 64, 48)
    with pytest.raises(InputError, match="n_bins"):
        P.build_packet(P.FrameMeta(), 1 << 16, 1, [], data_width=32)
    with pytest.raises(InputError, match="cells\\[0\\]"):
        P.build_packet(P.FrameMeta(), 1, 1, [1 << 32], data_width=32)


def test_decode_cells():
    power, ph = 123456, [-3, 32767, -32768, 5, -32768]
    cell = power
    for i, v in enumerate(ph):
        cell |= (v & 0xFFFF) << (32 + 16 * i)
    words = P.cells_to_words([cell, 0], 4)
    d = P.decode_cells(words)
    assert d["power"].tolist() == [power, 0]
    assert [d[k][0] for k in ("phase_az1", "phase_az2", "phase_el1", "phase_el2", "phase_ref")] == ph
    # the layout: non-overlapping fields from bit 0 up, the rest of the 128-bit cell reserved
    spans = sorted((lsb, lsb + w) for _, lsb, w, _ in P.CELL_LAYOUT)
    assert spans[0][0] == 0 and all(a[1] == b[0] for a, b in zip(spans, spans[1:]))
    assert P.CELL_RESERVED_LSB == spans[-1][1] == 112 < P.CELL_BITS == 128


def test_model_closes_short_and_long_frames():
    m = P.PackerModel(2, 2, 32)
    short = P.parse_packet(m.frame([1, 2, 3], P.FrameMeta(0, 0, 0)), 32)
    long_ = P.parse_packet(m.frame([1, 2, 3, 4, 5, 6], None), 32)
    assert short.trailer_flags == P.TRL_SHORT and short.cells_sent == 3 and short.sequence == 0
    assert long_.trailer_flags == P.TRL_LONG and long_.cell_ints() == [1, 2, 3, 4]
    assert long_.header_flags == P.HDR_META_MISSING and long_.sequence == 1


@pytest.mark.parametrize("dw", [32, 128])
def test_rtl_vectors_match_the_model(root, dw):
    """The packets the RTL packer emitted in simulation (committed by its cocotb test) are
    the packets the golden model builds from the same inputs."""
    import json
    v = json.loads((root / "sim" / "frame_packer" / "vectors" / f"rtl_packets_w{dw}.json").read_text())
    model = P.PackerModel(v["cfg_bins"], v["cfg_chirps"], v["data_width"])
    assert len(v["frames"]) == len(v["packets"]) >= 4
    for f, pkt in zip(v["frames"], v["packets"]):
        meta = None if f["meta"] is None else P.FrameMeta(*f["meta"])
        cells = [int(c, 16) for c in f["cells"]]
        assert bytes.fromhex(pkt) == model.frame(cells, meta)
        P.parse_packet(bytes.fromhex(pkt), dw)


def test_cell_width_is_one_number(root):
    """The product cell's width: packets.CELL_BITS = the kernel's output word (radar_params.h's
    PKT_CELL_BITS, generated from it) = radar_ctrl's CELL_WIDTH default (its s_axis, and the
    stream to the DMA)."""
    import re
    assert f"constexpr int PKT_CELL_BITS = {P.CELL_BITS};" in (root / "hls" / "common" / "radar_params.h").read_text()
    h = (root / "hls" / "phase_extract" / "phase_extract.h").read_text()
    assert "OUT_BITS = radar::PKT_CELL_BITS" in h and "typedef axis_word<OUT_BITS> out_word_t" in h
    rtl = (root / "rtl" / "radar_ctrl.sv").read_text()
    assert int(re.search(r"parameter\s+int\s+CELL_WIDTH\s*=\s*(\d+)", rtl).group(1)) == P.CELL_BITS
