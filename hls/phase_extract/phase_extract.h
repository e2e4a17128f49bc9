// Phase extraction: per range-Doppler cell the channel power sum (binary32), the phases of
// az1, az2, el1, el2 relative to ref and the ref channel's own phase, by CORDIC; one channel
// per clock (a cell every five clocks: one CORDIC and one squarer pair, time-shared).  The output word is the DMA cell (PKT_CELL_BITS = 128).
// Golden model: host/mlbiradar/fabric/phase_extract.py (bit-exact).  atan ROM:
// phase_extract_tables.h (generated).
#ifndef PHASE_EXTRACT_H
#define PHASE_EXTRACT_H

#include "fabric_dsp.h"
#include "phase_extract_tables.h"

namespace pex {

constexpr int NCH = radar::N_CHANNELS;
constexpr int ITER = radar::CORDIC_ITER;
constexpr int GUARD = radar::PHASE_GUARD;
constexpr int PHASE_BITS = radar::PHASE_BITS;
constexpr int ANGLE_BITS = PHASE_BITS + GUARD;  // accumulator units: 2^-22 turn
constexpr int NORM_TOP = radar::CORDIC_NORM_BITS - 1;  // normalise the larger component to bit 30
constexpr int POWER_SHIFT = radar::POWER_SHIFT;

typedef ap_int<radar::CORDIC_XY_BITS> xy_t;
typedef ap_int<ANGLE_BITS + 2> angle_t;
typedef ap_uint<2 * 32 + 4> power_acc_t;  // sum of 10 squares of 32-bit values < 2^66
typedef ap_int<PHASE_BITS> phase_t;

typedef axis_word<NCH * 2 * radar::DOP_OUT_BITS> cell_word_t;  // from doppler_fft

// Output word = one DMA cell (packets.CELL_LAYOUT): [31:0] power (binary32), then 16-bit
// phases az1, az2, el1, el2 (minus ref) at 32 + 16 (a - 1), the ref phase at REF_LSB, zero
// above.  As wide as radar_ctrl's s_axis (CELL_WIDTH), so no width converter sits between.
constexpr int OUT_BITS = radar::PKT_CELL_BITS;
constexpr int REF_LSB = 32 + (NCH - 1) * PHASE_BITS;  // 96
static_assert(REF_LSB + PHASE_BITS <= OUT_BITS, "power + 5 phases must fit the DMA cell");
typedef axis_word<OUT_BITS> out_word_t;  // {0, ref, el2, el1, az2, az1, power(binary32)}

}  // namespace pex

void phase_extract(hls::stream<pex::cell_word_t> &s_axis, hls::stream<pex::out_word_t> &m_axis,
                   ap_uint<32> n_cells, ap_uint<32> &cell_count, ap_uint<1> &tlast_error);

#endif  // PHASE_EXTRACT_H
