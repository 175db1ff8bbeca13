/*
 * Small dense linear algebra: see linalg.h (the twin of fmu_src/linalg.py).
 */
#include "linalg.h"

#include <math.h>
#include <string.h>

#include "constants.h"

/* Eigenvalues (ascending) of a small symmetric matrix by cyclic Jacobi rotations. */
void linalg_eigvals_symmetric(int n, double a[3][3], double out[3]) {
    int sweep, p, q, s;
    for (sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, scale = 0.0;
        for (p = 0; p < n; p++)
            for (q = 0; q < n; q++)
                if (p != q) off += a[p][q] * a[p][q]; else scale += a[p][p] * a[p][p];
        if (scale == 0.0) scale = 1.0;
        if (off <= 1e-32 * scale) break;
        for (p = 0; p < n - 1; p++)
            for (q = p + 1; q < n; q++) {
                double theta, t, c, sn;
                if (a[p][q] == 0.0) continue;
                theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                t = copysign(1.0, theta) / (fabs(theta) + sqrt(theta * theta + 1.0));
                c = 1.0 / sqrt(t * t + 1.0);
                sn = t * c;
                for (s = 0; s < n; s++) {  /* columns p, q */
                    double arp = a[s][p], arq = a[s][q];
                    a[s][p] = c * arp - sn * arq; a[s][q] = sn * arp + c * arq;
                }
                for (s = 0; s < n; s++) {  /* rows p, q */
                    double apr = a[p][s], aqr = a[q][s];
                    a[p][s] = c * apr - sn * aqr; a[q][s] = sn * apr + c * aqr;
                }
            }
    }
    for (p = 0; p < n; p++) out[p] = a[p][p];
    for (p = 1; p < n; p++)  /* insertion sort, ascending */
        for (q = p; q > 0 && out[q - 1] > out[q]; q--) {
            double tmp = out[q]; out[q] = out[q - 1]; out[q - 1] = tmp;
        }
}

/* -- the matrix exponential: balancing, scaling and squaring, Taylor core ------------------ */

/* The (double) products are summed in extended precision and rounded once, as the Python
 * kernel's math.fsum (correctly rounded) does: the maps of the two kernels then agree to the
 * last bit or two, which the accelerations (differences of large spring forces) need. */
static void matmul(int n, const double *a, const double *b, double *out) {
    double tmp[LINALG_NMAX * LINALG_NMAX];
    int p, q, s;
    for (p = 0; p < n; p++)
        for (q = 0; q < n; q++) {
            long double sum = 0.0L;
            for (s = 0; s < n; s++) {
                double product = a[p * n + s] * b[s * n + q];  /* rounded, as in Python */
                sum += product;
            }
            tmp[p * n + q] = (double)sum;
        }
    memcpy(out, tmp, (size_t)n * n * sizeof(double));
}

/* D^-1 A D with powers of two (exact in binary) that even out row and column norms
 * (Parlett-Reinsch): the state matrix has stiffness rows of size w^2 next to identity rows;
 * balancing brings its norm near the spectral radius, so squaring amplifies less round-off. */
void linalg_balance(int n, double *a, double *d) {
    int it, p, q;
    for (p = 0; p < n; p++) d[p] = 1.0;
    for (it = 0; it < 100; it++) {
        int converged = 1;
        for (p = 0; p < n; p++) {
            double c = 0.0, r = 0.0, f = 1.0, total;
            for (q = 0; q < n; q++)
                if (q != p) { c += fabs(a[q * n + p]); r += fabs(a[p * n + q]); }
            if (c == 0.0 || r == 0.0) continue;
            total = c + r;
            while (c < r / 2.0) { c *= 2.0; r /= 2.0; f *= 2.0; }
            while (c > r * 2.0) { c /= 2.0; r *= 2.0; f /= 2.0; }
            if (c + r < 0.95 * total) {
                converged = 0;
                d[p] *= f;
                for (q = 0; q < n; q++) { a[p * n + q] /= f; a[q * n + p] *= f; }
            }
        }
        if (converged) break;
    }
}

/* Beyond EXPM_SQUARINGS squarings they run on F = e^B - I (e^2B - I = 2F + F^2): a stiff
 * mode scales the slow modes' part of B to ~1e-15, which I + B would round away (linalg.py's
 * expm). */
void linalg_expm(int n, const double *a_in, double *out) {
    double a[LINALG_NMAX * LINALG_NMAX], d[LINALG_NMAX], term[LINALG_NMAX * LINALG_NMAX];
    double sq[LINALG_NMAX * LINALG_NMAX], norm = 0.0, scale;
    int p, q, s = 0, k, direct;
    memcpy(a, a_in, (size_t)n * n * sizeof(double));
    linalg_balance(n, a, d);
    for (p = 0; p < n; p++) {
        double row = 0.0;
        for (q = 0; q < n; q++) row += fabs(a[p * n + q]);
        if (!(row < INFINITY)) {  /* an entry or the row's norm overflowed, or a NaN: no */
            for (p = 0; p < n * n; p++) out[p] = NAN;  /* exponential (linalg.py's NaNs; */
            return;  /* the squarings' count ceil(log2(inf)) is no int) */
        }
        if (row > norm) norm = row;
    }
    if (norm > 0.5) s = (int)ceil(log2(norm / 0.5));
    if (s < 0) s = 0;
    scale = ldexp(1.0, -s);
    direct = s <= EXPM_SQUARINGS;
    for (p = 0; p < n * n; p++) out[p] = term[p] = a[p] *= scale;
    if (direct)  /* the series of e^B from I + B, or of F = e^B - I from B */
        for (p = 0; p < n; p++) out[p * n + p] = 1.0 + out[p * n + p];
    for (k = 2; k <= 20; k++) {  /* Taylor series: below 1e-25 relative at |A| <= 1/2 */
        double biggest = 0.0;
        for (p = 0; p < n * n; p++) if (fabs(term[p]) > biggest) biggest = fabs(term[p]);
        if (biggest < 1e-18) break;
        matmul(n, term, a, term);
        for (p = 0; p < n * n; p++) {
            term[p] /= k;
            out[p] += term[p];
        }
    }
    for (k = 0; k < s; k++) {
        if (direct) {
            matmul(n, out, out, out);
        } else {
            matmul(n, out, out, sq);
            for (p = 0; p < n * n; p++) out[p] = 2.0 * out[p] + sq[p];
        }
    }
    if (!direct)
        for (p = 0; p < n; p++) out[p * n + p] = 1.0 + out[p * n + p];
    for (p = 0; p < n; p++)
        for (q = 0; q < n; q++) out[p * n + q] *= d[p] / d[q];
}

double linalg_balanced_norm(int n, const double *a) {
    double bal[LINALG_NMAX * LINALG_NMAX], d[LINALG_NMAX], norm = 0.0;
    int p, q;
    memcpy(bal, a, (size_t)n * n * sizeof(double));
    linalg_balance(n, bal, d);
    for (q = 0; q < n; q++) {
        double col = 0.0;
        for (p = 0; p < n; p++) col += fabs(bal[p * n + q]);
        if (col > norm) norm = col;
    }
    return norm;
}

/* -- small systems --------------------------------------------------------------------------- */

int linalg_invert(int n, double a[3][3], double inv[3][3]) {
    double aug[3][6];
    int p, q, col;
    for (p = 0; p < n; p++)
        for (q = 0; q < 2 * n; q++) aug[p][q] = q < n ? a[p][q] : (q - n == p);
    for (col = 0; col < n; col++) {
        int piv = col;
        for (p = col + 1; p < n; p++) if (fabs(aug[p][col]) > fabs(aug[piv][col])) piv = p;
        if (aug[piv][col] == 0.0) return 1;
        if (piv != col)
            for (q = 0; q < 2 * n; q++) {
                double t = aug[col][q]; aug[col][q] = aug[piv][q]; aug[piv][q] = t;
            }
        for (p = 0; p < n; p++)
            if (p != col && aug[p][col] != 0.0) {
                double f = aug[p][col] / aug[col][col];
                for (q = 0; q < 2 * n; q++) aug[p][q] -= f * aug[col][q];
            }
    }
    for (p = 0; p < n; p++)
        for (q = 0; q < n; q++) inv[p][q] = aug[p][n + q] / aug[p][p];
    return 0;
}

void linalg_solve3(const double a[3][3], const double rhs[3], double x[3]) {
    double a00 = a[0][0], a01 = a[0][1], a02 = a[0][2], a10 = a[1][0], a11 = a[1][1];
    double a12 = a[1][2], a20 = a[2][0], a21 = a[2][1], a22 = a[2][2];
    double b0 = rhs[0], b1 = rhs[1], b2 = rhs[2];
    double det = (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
                  + a02 * (a10 * a21 - a11 * a20));
    x[0] = (b0 * (a11 * a22 - a12 * a21) - a01 * (b1 * a22 - a12 * b2)
            + a02 * (b1 * a21 - a11 * b2)) / det;
    x[1] = (a00 * (b1 * a22 - a12 * b2) - b0 * (a10 * a22 - a12 * a20)
            + a02 * (a10 * b2 - b1 * a20)) / det;
    x[2] = (a00 * (a11 * b2 - b1 * a21) - a01 * (a10 * b2 - b1 * a20)
            + b0 * (a10 * a21 - a11 * a20)) / det;
}

