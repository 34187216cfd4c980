/* The compiled scanner of ``time v1 ... vN`` text lines, in C (parsers/_scan.py builds and loads it).

   The same parser as the numba kernel in parsers/_scan_numba.py, line for line: exact int64 ns times
   (integer digit arithmetic, up to 9 decimals), values by Clinger's fast path (a mantissa of at most
   2^53 and 10^k with k <= 22 are exact doubles, so one IEEE division or product is the correctly
   rounded value), and -1 at the first line outside that layout (the general reader then explains).
   Every loop stops at a line end and buf[stop - 1] is one, so no read passes stop - 1.
   Built with -ffp-contract=off and without -ffast-math: each value is one rounded operation. */

#include <stdint.h>
#include <string.h>

static const double POW10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

#define IS_DIGIT(c) ((uint8_t)((c) - '0') <= 9)

int64_t il_count_lines(const uint8_t *buf, int64_t start, int64_t stop) {
    int64_t n = 0;
    const uint8_t *p = buf + start, *end = buf + stop;
    while (p < end) {
        const uint8_t *q = memchr(p, '\n', (size_t)(end - p));
        if (q == NULL) break;
        n++;
        p = q + 1;
    }
    return n;
}

/* Parse the lines of buf[start:stop] into rows row, row + 1, ...: times into t_out[row], value j of a
   row into v_out[row * row_stride + j * col_stride] (strides in doubles). Returns the number of rows,
   or -1 at the first line this scanner does not take. */
int64_t il_parse_piece(const uint8_t *buf, int64_t start, int64_t stop, int64_t ncols, int64_t *t_out,
                       double *v_out, int64_t row_stride, int64_t col_stride, int64_t row) {
    uint64_t pos = (uint64_t)start;
    const uint64_t end = (uint64_t)stop;
    const int64_t first_row = row;
    union {
        uint64_t u;
        double d;
    } nan_bits = {0x7ff8000000000000ULL}; /* numpy's nan, whatever the sign written */
    while (pos < end) {
        /* --- time: [-+]digits[.digits] -> exact int64 ns */
        uint8_t c = buf[pos];
        int neg = c == '-';
        if (c == '-' || c == '+') c = buf[++pos];
        uint64_t sec = 0;
        int nint = 0;
        while (IS_DIGIT(c)) {
            sec = sec * 10 + (uint64_t)(c - '0');
            nint++;
            c = buf[++pos];
        }
        uint64_t frac = 0;
        int nfrac = 0;
        if (c == '.') {
            c = buf[++pos];
            while (IS_DIGIT(c)) {
                if (nfrac == 9) return -1; /* sub-ns digits: the general reader rounds and says so */
                frac = frac * 10 + (uint64_t)(c - '0');
                nfrac++;
                c = buf[++pos];
            }
        }
        if (nint + nfrac == 0 || nint > 10 || sec > 9000000000ULL) return -1; /* beyond int64 ns */
        for (int k = nfrac; k < 9; k++) frac *= 10;
        const int64_t t = (int64_t)(sec * 1000000000ULL + frac);
        t_out[row] = neg ? -t : t;
        /* --- values */
        for (int64_t j = 0; j < ncols; j++) {
            if (c != ' ' && c != '\t') return -1; /* no separator: a short line or a glued token */
            while (c == ' ' || c == '\t') c = buf[++pos];
            neg = c == '-';
            if (c == '-' || c == '+') c = buf[++pos];
            uint64_t m = 0;
            int ndig = 0, nfr = 0, dot = 0;
            while (IS_DIGIT(c)) {
                m = m * 10 + (uint64_t)(c - '0');
                ndig++;
                c = buf[++pos];
            }
            if (c == '.') {
                dot = 1;
                c = buf[++pos];
                while (IS_DIGIT(c)) {
                    m = m * 10 + (uint64_t)(c - '0');
                    ndig++;
                    nfr++;
                    c = buf[++pos];
                }
            }
            double *out = v_out + row * row_stride + j * col_stride;
            if (ndig == 0) { /* nan / inf in any case, as printf writes them */
                const int lc = c | 32;
                const int c1 = (lc == 'n' || lc == 'i') ? (buf[pos + 1] | 32) : 0;
                if (dot) return -1; /* ".nan" is no number */
                if (lc == 'n' && c1 == 'a' && (buf[pos + 2] | 32) == 'n') {
                    *out = nan_bits.d;
                } else if (lc == 'i' && c1 == 'n' && (buf[pos + 2] | 32) == 'f') {
                    *out = neg ? -__builtin_inf() : __builtin_inf();
                } else {
                    return -1;
                }
                pos += 3;
                c = buf[pos];
                continue;
            }
            if (ndig > 18 || m > 9007199254740992ULL) return -1; /* the mantissa is not an exact double */
            int64_t exp10 = -nfr;
            if ((c | 32) == 'e') {
                c = buf[++pos];
                const int eneg = c == '-';
                if (c == '-' || c == '+') c = buf[++pos];
                int64_t e = 0;
                int ne = 0;
                while (IS_DIGIT(c)) {
                    if (ne < 5) e = e * 10 + (c - '0');
                    ne++;
                    c = buf[++pos];
                }
                if (ne == 0 || ne > 4) return -1;
                exp10 += eneg ? -e : e;
            }
            double v;
            if (m == 0) {
                v = 0.0;
            } else if (exp10 < 0) {
                if (exp10 < -22) return -1;
                v = (double)m / POW10[-exp10];
            } else {
                if (exp10 > 22) return -1;
                v = (double)m * POW10[exp10];
            }
            *out = neg ? -v : v;
        }
        /* --- end of line: trailing blanks, optional \r, then \n */
        while (c == ' ' || c == '\t' || c == '\r') c = buf[++pos];
        if (c != '\n') return -1;
        pos++;
        row++;
    }
    return row - first_row;
}
