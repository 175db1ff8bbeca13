"""Small dense linear algebra on lists of lists, standard library only (it ships inside the
FMU): the matrix exponential of the exact maps (balancing, scaling and squaring, Taylor core),
Gaussian elimination, Cramer's rule for the Newmark-Newton 3 x 3 systems, the eigenvalues of a
small symmetric matrix (eq. 22.12), products and Horner's rule. The native twin is
fmu_src/native/linalg.c, operation for operation."""

import math

from .constants import EXPM_SQUARINGS


def finite(x):
    """A real number (not a bool) that is neither NaN nor infinite."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def eigvals_symmetric(a):
    """Eigenvalues (ascending) of a small symmetric matrix by cyclic Jacobi rotations."""
    n = len(a)
    a = [row[:] for row in a]
    for _ in range(100):
        off = sum(a[i][j] * a[i][j] for i in range(n) for j in range(n) if i != j)
        scale = sum(a[i][i] * a[i][i] for i in range(n)) or 1.0
        if off <= 1e-32 * scale:
            break
        for p_ in range(n - 1):
            for q in range(p_ + 1, n):
                if a[p_][q] == 0.0:
                    continue
                theta = (a[q][q] - a[p_][p_]) / (2.0 * a[p_][q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for r in range(n):  # columns p, q
                    arp, arq = a[r][p_], a[r][q]
                    a[r][p_], a[r][q] = c * arp - s * arq, s * arp + c * arq
                for r in range(n):  # rows p, q
                    apr, aqr = a[p_][r], a[q][r]
                    a[p_][r], a[q][r] = c * apr - s * aqr, s * apr + c * aqr
    return sorted(a[i][i] for i in range(n))


def matmul(a, b):
    bt = list(zip(*b))
    return [[math.fsum(x * y for x, y in zip(row, col)) for col in bt] for row in a]


def solve(a, b):
    """Solve a X = b (b a matrix) by Gaussian elimination with partial pivoting."""
    n = len(a)
    aug = [list(a[i]) + list(b[i]) for i in range(n)]
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(aug[r][c]))
        if aug[piv][c] == 0.0:
            raise ZeroDivisionError("singular matrix")
        aug[c], aug[piv] = aug[piv], aug[c]
        for r in range(n):
            if r != c and aug[r][c] != 0.0:
                f = aug[r][c] / aug[c][c]
                aug[r] = [x - f * y for x, y in zip(aug[r], aug[c])]
    return [[x / aug[i][i] for x in aug[i][n:]] for i in range(n)]


def balance(a):
    """Diagonal similarity D^-1 A D with powers of two (exact in binary) that evens out row
    and column norms (Parlett-Reinsch). The state matrix of a structure has stiffness rows
    of size w^2 next to identity rows; balancing brings its norm near the spectral radius,
    which keeps the squaring phase of expm from amplifying round-off."""
    n = len(a)
    a = [row[:] for row in a]
    d = [1.0] * n
    for _ in range(100):
        converged = True
        for i in range(n):
            c = sum(abs(a[j][i]) for j in range(n) if j != i)
            r = sum(abs(a[i][j]) for j in range(n) if j != i)
            if c == 0.0 or r == 0.0:
                continue
            f, total = 1.0, c + r
            while c < r / 2.0:
                c, r, f = c * 2.0, r / 2.0, f * 2.0
            while c > r * 2.0:
                c, r, f = c / 2.0, r * 2.0, f / 2.0
            if c + r < 0.95 * total:
                converged = False
                d[i] *= f
                for j in range(n):
                    a[i][j] /= f
                    a[j][i] *= f
        if converged:
            break
    return a, d


def expm(a):
    """Matrix exponential: balancing, then scaling and squaring with a Taylor core
    (|A/2^s| <= 1/2; the truncated series of degree 20 leaves an error below 1e-25 relative
    at that norm), then the balancing undone: expm(A) = D expm(D^-1 A D) D^-1.

    Beyond EXPM_SQUARINGS squarings they run on F = e^B - I (e^2B - I = 2F + F^2), not on
    e^B: a stiff mode (a light or heavily damped equipment, rho h ~ 1e14: fifty squarings)
    scales the slow modes' part of B to ~1e-15, which I + B would round away; F keeps it to
    full relative precision (issue 20: m_e = 1e-12 kg gave 60 % wrong accelerations, now
    1e-13 of the map). With few squarings both are as exact; e^B keeps the earlier bits."""
    n = len(a)
    a, d = balance(a)
    sums = [sum(abs(x) for x in row) for row in a]
    if not all(r < math.inf for r in sums):  # an entry or a row's norm overflowed, or a NaN:
        return [[math.nan] * n for _ in range(n)]  # no exponential (the squarings' count: inf)
    norm = max(sums)
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    scale = 0.5 ** s
    a = [[x * scale for x in row] for row in a]
    direct = s <= EXPM_SQUARINGS
    # the series of e^B (from I + B) or of F = e^B - I (from B)
    e = [[float(i == j) + x for j, x in enumerate(row)] if direct else row[:]
         for i, row in enumerate(a)]
    term = a
    for k in range(2, 21):
        if max(abs(x) for row in term for x in row) < 1e-18:
            break
        term = [[x / k for x in row] for row in matmul(term, a)]
        e = [[x + y for x, y in zip(r1, r2)] for r1, r2 in zip(e, term)]
    for _ in range(s):
        if direct:
            e = matmul(e, e)
        else:
            e = [[2.0 * x + y for x, y in zip(r1, r2)] for r1, r2 in zip(e, matmul(e, e))]
    if not direct:
        e = [[float(i == j) + x for j, x in enumerate(row)] for i, row in enumerate(e)]
    return [[e[i][j] * d[i] / d[j] for j in range(n)] for i in range(n)]


def balanced_norm(a):
    """The largest column sum of |balance(a)|: near the spectral radius of a state matrix (the
    steppers' substeps are no longer than its inverse)."""
    bal, _ = balance(a)
    return max(sum(abs(x) for x in col) for col in zip(*bal))


def solve3(a, b):
    """Solve the 3 x 3 system a x = b (Cramer's rule is fine for a symmetric positive
    definite effective stiffness)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    det = (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
           + a02 * (a10 * a21 - a11 * a20))
    b0, b1, b2 = b
    x0 = (b0 * (a11 * a22 - a12 * a21) - a01 * (b1 * a22 - a12 * b2)
          + a02 * (b1 * a21 - a11 * b2)) / det
    x1 = (a00 * (b1 * a22 - a12 * b2) - b0 * (a10 * a22 - a12 * a20)
          + a02 * (a10 * b2 - b1 * a20)) / det
    x2 = (a00 * (a11 * b2 - b1 * a21) - a01 * (a10 * b2 - b1 * a20)
          + b0 * (a10 * a21 - a11 * a20)) / det
    return [x0, x1, x2]


def matvec(a, w):
    return [sum(x * y for x, y in zip(row, w)) for row in a]


def horner(coeffs, t):
    s = 0.0
    for c in reversed(coeffs):
        s = s * t + c
    return s
