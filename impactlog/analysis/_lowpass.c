/* The 2nd-order low-pass section of impactlog.analysis.filters.lowpass2 in C (filters.py builds this
 * file once into the cache through impactlog._native.shared_library and loads it with ctypes): the
 * transposed direct form II loop of lowpass2's NumPy route, operation for operation (built with
 * -ffp-contract=off and no fast math, so every value is the same IEEE operation; tests check the two
 * routes bit for bit).
 *
 * x: (n, m) C-contiguous, out: (n, m) C-contiguous; coef = [b0, b1, b2, a1, a2]; z0, z1: (m,) the
 * starting state (zi * x[0]), overwritten with the final state.
 */
#include <stdint.h>

void il_sos2(const double *x, int64_t n, int64_t m, const double *coef, double *z0, double *z1, double *out)
{
    const double b0 = coef[0], b1 = coef[1], b2 = coef[2], a1 = coef[3], a2 = coef[4];
    for (int64_t i = 0; i < n; i++) {
        const double *xi = x + i * m;
        double *yo = out + i * m;
        for (int64_t j = 0; j < m; j++) {
            const double xv = xi[j];
            const double yv = b0 * xv + z0[j];
            z0[j] = b1 * xv - a1 * yv + z1[j];
            z1[j] = b2 * xv - a2 * yv;
            yo[j] = yv;
        }
    }
}
