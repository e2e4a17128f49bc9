// C-simulation testbench of phase_extract.
//   tb_phase_extract IN EXPECTED OUT
// IN: "n_cells" then n_cells x 5 x (re im).  EXPECTED (golden model,
// tests/test_hls_phase_extract.py): n_cells x (power_bits phase1..phase4 ref_phase), power
// as the binary32 bit pattern.  Writes OUT likewise; exits non-zero on any mismatch, and
// when a reserved bit of the output word is set.
#include <cstdio>
#include <cstdlib>

#include "phase_extract.h"

int main(int argc, char **argv) {
    using namespace pex;
    if (argc < 4) { std::fprintf(stderr, "usage: %s IN EXPECTED OUT\n", argv[0]); return 2; }
    FILE *fi = std::fopen(argv[1], "r"), *fe = std::fopen(argv[2], "r"), *fo = std::fopen(argv[3], "w");
    if (!fi || !fe || !fo) { std::fprintf(stderr, "cannot open files\n"); return 2; }
    int n;
    if (std::fscanf(fi, "%d", &n) != 1 || n < 1) { std::fprintf(stderr, "IN: bad header\n"); return 2; }
    hls::stream<cell_word_t> sin;
    hls::stream<out_word_t> sout;
    for (int c = 0; c < n; c++) {
        cell_word_t w;
        for (int ch = 0; ch < NCH; ch++) {
            long re, im;
            if (std::fscanf(fi, "%ld %ld", &re, &im) != 2) { std::fprintf(stderr, "IN truncated\n"); return 2; }
            w.data.range(64 * ch + 31, 64 * ch) = ap_uint<32>(ap_int<32>(re));
            w.data.range(64 * ch + 63, 64 * ch + 32) = ap_uint<32>(ap_int<32>(im));
        }
        w.last = (c == n - 1);
        sin.write(w);
    }
    ap_uint<32> count = 0;
    ap_uint<1> terr = 0;
    phase_extract(sin, sout, n, count, terr);
    long errors = 0;
    for (int c = 0; c < n; c++) {
        if (sout.empty()) { std::fprintf(stderr, "output short at %d\n", c); return 1; }
        const out_word_t o = sout.read();
        if (bool(o.last) != (c == n - 1)) { std::fprintf(stderr, "TLAST wrong at %d\n", c); errors++; }
        unsigned long pw = o.data.range(31, 0).to_uint64(), epw;
        if (std::fscanf(fe, "%lu", &epw) != 1) { std::fprintf(stderr, "EXPECTED truncated\n"); return 2; }
        std::fprintf(fo, "%lu", pw);
        if (pw != epw) { if (errors < 10) std::fprintf(stderr, "cell %d: power bits %lx expected %lx\n", c, pw, epw); errors++; }
        for (int a = 1; a < NCH; a++) {
            const long p = phase_t(o.data.range(32 + PHASE_BITS * a - 1, 32 + PHASE_BITS * (a - 1))).to_long();
            long ep;
            if (std::fscanf(fe, "%ld", &ep) != 1) { std::fprintf(stderr, "EXPECTED truncated\n"); return 2; }
            std::fprintf(fo, " %ld", p);
            if (p != ep) { if (errors < 10) std::fprintf(stderr, "cell %d ch %d: phase %ld expected %ld\n", c, a, p, ep); errors++; }
        }
        const long pr = phase_t(o.data.range(REF_LSB + PHASE_BITS - 1, REF_LSB)).to_long();
        long epr;
        if (std::fscanf(fe, "%ld", &epr) != 1) { std::fprintf(stderr, "EXPECTED truncated\n"); return 2; }
        std::fprintf(fo, " %ld", pr);
        if (pr != epr) { if (errors < 10) std::fprintf(stderr, "cell %d: ref phase %ld expected %ld\n", c, pr, epr); errors++; }
        if (o.data.range(OUT_BITS - 1, REF_LSB + PHASE_BITS) != 0) {
            if (errors < 10) std::fprintf(stderr, "cell %d: reserved bits set\n", c);
            errors++;
        }
        std::fprintf(fo, "\n");
    }
    if (terr != 0 || count != ap_uint<32>(n)) { std::fprintf(stderr, "tlast_error %d count %u\n", int(terr), unsigned(count)); errors++; }
    std::fclose(fo);
    std::printf("phase_extract: %d cells, %ld mismatches\n", n, errors);
    return errors ? 1 : 0;
}
