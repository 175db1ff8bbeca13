"""Lognormal fragility functions P(exceed | IM = x) = Phi(ln(x / theta) / beta) fitted to the runs
of an incremental dynamic analysis (Baker 2015, "Efficient analytical fragility function fitting
using dynamic structural analysis", Earthquake Spectra 31(1)):

* from IDA, the intensities at which each record first exceeds the limit state (Baker eq. 3-4,
  the method of moments of ln IM): ln theta = mean ln IM_i, beta = the sample standard deviation
  of ln IM_i (n - 1);
* from multiple stripes, by maximum likelihood of the binomial counts: z_j of n_j records exceed
  at the stripe x_j (Baker eq. 11), which is probit regression of the exceedances on ln x:
  P = Phi(a + b ln x), theta = exp(-a / b), beta = 1 / b, fitted by Newton-Raphson on the
  exact Hessian (the probit log-likelihood is concave in (a, b), so Newton with step halving
  converges from any start, quadratically near the maximum; Fisher scoring would converge only
  linearly, the probit not being the binomial's canonical link). Counts that a threshold
  separates (every stripe below it without an exceedance, every stripe above it all
  exceeded) have no maximum (beta -> 0): no fit, said so.
* a confidence band from a bootstrap over records: the records drawn with replacement, the fit
  again (``bootstrap``), percentiles of theta, beta and of P(x) on a grid of intensities.

numpy and the standard library only (no scipy at run time: its import costs a second).
"""

import math
from typing import NamedTuple

import numpy as np

#: Newton stops when its step of (a, b) is below this (relative), or after
#: MAX_ITERATIONS
TOLERANCE = 1e-12
MAX_ITERATIONS = 100


class Fit(NamedTuple):
    median: float       # theta, in the unit of the intensities
    dispersion: float   # beta, of ln IM
    records: int        # records it is fitted to
    method: str         # "ida" or "msa"


def normal_cdf(x):
    """Phi(x), elementwise (erfc keeps the lower tail's relative precision; math.erfc over the
    few values of a fit, mapped: np.vectorize costs a hundred microseconds a call)."""
    x = np.asarray(x, dtype=float)
    flat = (-x / math.sqrt(2.0)).ravel()
    return 0.5 * np.fromiter(map(math.erfc, flat.tolist()), float, len(flat)).reshape(x.shape)


def normal_pdf(x):
    x = np.asarray(x, dtype=float)
    return np.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


def probability(fit, x):
    """P(exceed | IM = x) of a Fit (x > 0)."""
    return normal_cdf(np.log(np.asarray(x, dtype=float) / fit.median) / fit.dispersion)


def ida_fit(intensities):
    """The lognormal of the intensities at first exceedance, one per record (Baker 2015 eq.
    3-4): theta = exp(mean ln IM), beta = std(ln IM) with n - 1; None for fewer than two or
    intensities that are all equal (beta = 0)."""
    ln = np.log(np.asarray(intensities, dtype=float))
    if len(ln) < 2:
        return None
    beta = float(np.std(ln, ddof=1))
    if not beta > 0:
        return None
    return Fit(float(math.exp(np.mean(ln))), beta, len(ln), "ida")


def ida_fits(intensities):
    """``ida_fit`` of every row of the 2-D ``intensities`` at once (e.g. a bootstrap's draws):
    a list of Fit or None."""
    ln = np.log(np.asarray(intensities, dtype=float))
    if ln.shape[1] < 2:
        return [None] * len(ln)
    beta = np.std(ln, axis=1, ddof=1)
    theta = np.exp(np.mean(ln, axis=1))
    return [Fit(float(t), float(b), ln.shape[1], "ida") if b > 0 else None
            for t, b in zip(theta, beta)]


def separated(levels, counts, exceedances):
    """Whether a threshold separates the stripes (those without an exceedance all below those
    with one, also with a shared stripe: quasi-complete separation): the likelihood then has
    no maximum. Also true when no stripe or every stripe has exceedances only. Rows of 2-D
    counts are separate fits (an array of flags)."""
    x = np.asarray(levels, dtype=float)
    n, z = np.asarray(counts), np.asarray(exceedances)
    safe = np.max(np.where(z < n, x, -np.inf), axis=-1)
    failed = np.min(np.where(z > 0, x, np.inf), axis=-1)
    out = safe <= failed
    return bool(out) if out.ndim == 0 else out


def msa_fit(levels, counts, exceedances, records=None):
    """Maximum likelihood of Phi(ln(x / theta) / beta) for ``exceedances`` z_j of ``counts``
    n_j at the stripes ``levels`` x_j (Baker 2015 eq. 11) by Newton-Raphson on the probit
    model P = Phi(a + b ln x); None where the counts are separated (``separated``: no maximum)
    or Newton does not converge. ``records``: the number the Fit says (default max n_j)."""
    return msa_fits(levels, np.asarray(counts)[None], np.asarray(exceedances)[None],
                    records)[0]


def msa_fits(levels, counts, exceedances, records=None):
    """``msa_fit`` of every row of the 2-D ``counts`` and ``exceedances`` (one fit a row, e.g.
    a bootstrap's draws), all rows' Newton iterations at once; a list of Fit or None."""
    x = np.log(np.asarray(levels, dtype=float))
    z = np.asarray(exceedances, dtype=float)
    n = np.broadcast_to(np.asarray(counts, dtype=float), z.shape)
    rows = len(z)
    fits = [None] * rows
    active = np.nonzero(~np.asarray(separated(x, n, z)).reshape(rows))[0]
    if not len(active):
        return fits
    # the start: the least-squares line through the empirical probits (clipped from 0 and 1)
    y = _probit(np.clip((z[active] + 0.5) / (n[active] + 1.0), 1e-3, 1 - 1e-3))
    dx = x - x.mean()
    b = (y - y.mean(axis=1, keepdims=True)) @ dx / max(float(dx @ dx), 1e-300)
    a = y.mean(axis=1) - b * x.mean()
    bad = ~(b > 0)
    a[bad], b[bad] = -x.mean() / max(float(np.std(x)), 1e-3), 1.0 / max(float(np.std(x)), 1e-3)
    coef = np.stack([a, b], axis=1)
    nn, zz = n[active], z[active]
    ll, d1, d2 = _derivatives(coef, x, nn, zz)
    for _ in range(MAX_ITERATIONS):
        g0, g1 = d1.sum(axis=1), d1 @ x
        h00, h01, h11 = d2.sum(axis=1), d2 @ x, d2 @ (x * x)
        det = h00 * h11 - h01 * h01
        good = (det > 0) & (h00 < 0)  # concave: negative definite, else degenerate (no fit)
        det = np.where(good, det, 1.0)
        step = -np.stack([h11 * g0 - h01 * g1, h00 * g1 - h01 * g0], axis=1) / det[:, None]
        step[~good] = 0.0
        trial = _derivatives(coef + step, x, nn, zz)
        for _ in range(40):  # halved until the likelihood does not fall (a safeguard)
            fell = trial[0] < ll - 1e-12 * np.abs(ll)
            if not fell.any():
                break
            step[fell] /= 2
            again = _derivatives(coef[fell] + step[fell], x, nn[fell], zz[fell])
            for t, v in zip(trial, again):
                t[fell] = v
        coef = coef + step
        ll, d1, d2 = trial
        small = np.max(np.abs(step) / np.maximum(np.abs(coef), 1.0), axis=1) < TOLERANCE
        for k in np.nonzero(small & good)[0]:
            a, b = coef[k]
            if b > 0 and math.isfinite(a):
                fits[active[k]] = Fit(float(math.exp(-a / b)), float(1.0 / b), int(
                    records if records is not None else n[active[k]].max()), "msa")
        keep = ~small & good
        if not keep.any():
            break
        active, coef, nn, zz = active[keep], coef[keep], nn[keep], zz[keep]
        ll, d1, d2 = ll[keep], d1[keep], d2[keep]
    return fits


def _derivatives(coef, x, n, z):
    """Per row of ``coef`` (a, b) the binomial log-likelihood at eta = a + b x and its first
    and second derivatives in eta per stripe: with the inverse Mills ratios l1 = phi /
    Phi(eta) and l0 = phi / Phi(-eta), d1 = z l1 - (n - z) l0 and d2 = -z l1 (eta + l1) -
    (n - z) l0 (l0 - eta), both tails from erfc (one call); where a tail underflows its ratio
    is the asymptote |eta|."""
    eta = coef[:, :1] + coef[:, 1:] * x
    up, down = normal_cdf(np.stack([eta, -eta]))
    dens = normal_pdf(eta)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        l1 = np.where(up > 1e-300, dens / up, -eta)
        l0 = np.where(down > 1e-300, dens / down, eta)
        ll = np.sum(np.where(z > 0, z * np.log(up), 0.0) +
                    np.where(n > z, (n - z) * np.log(down), 0.0), axis=1)
    d1 = z * l1 - (n - z) * l0
    d2 = -z * l1 * (eta + l1) - (n - z) * l0 * (l0 - eta)
    return ll, d1, d2


def _probit(p):
    """Phi^-1(p) approximately, by the logistic's ln(p / (1 - p)) / 1.702 (within 0.01 over
    most of (0, 1)): a start only; the scoring that follows converges from any start."""
    return np.log(p / (1.0 - p)) / 1.702


def log_likelihood(levels, counts, exceedances, median, dispersion):
    """The binomial log-likelihood of Baker 2015 eq. 11 (without the constant binomial
    coefficients) at (median, dispersion)."""
    p = probability(Fit(median, dispersion, 0, ""), levels)
    n, z = np.asarray(counts, float), np.asarray(exceedances, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = z * np.log(p) + (n - z) * np.log1p(-p)
    return float(np.sum(np.where((z == 0) & (p == 0) | (z == n) & (p == 1), 0.0, terms)))


class Band(NamedTuple):
    """A bootstrap over records: ``grid`` intensities, ``low``/``high`` the percentiles of
    P(grid) at the ``confidence``, ``median``/``dispersion`` their (low, high) percentiles,
    ``samples`` drawn and ``fitted`` (the draws with a fit: a draw may be separated or
    degenerate)."""
    grid: np.ndarray
    low: np.ndarray
    high: np.ndarray
    median: tuple
    dispersion: tuple
    samples: int
    fitted: int
    confidence: float


def bootstrap(fit_of, records, grid, samples=1000, seed=1, confidence=0.90, batch=False):
    """Draw ``records`` record indices with replacement ``samples`` times (numpy PCG64 seeded
    by ``seed``, one (samples, records) array), fit each draw (``fit_of(indices)`` -> Fit or
    None; with ``batch``, ``fit_of(every draw's indices)`` -> a list, e.g. of ``msa_fits``)
    and take the percentiles: the band of P(grid) and of theta and beta at ``confidence``
    (two-sided); None if fewer than ten draws have a fit."""
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, records, size=(samples, records))
    fits = fit_of(draws) if batch else [fit_of(d) for d in draws]
    fits = [f for f in fits if f is not None]
    if len(fits) < 10:
        return None
    tail = 50.0 * (1.0 - confidence)
    q = [tail, 100.0 - tail]
    theta = np.array([f.median for f in fits])
    beta = np.array([f.dispersion for f in fits])
    grid = np.asarray(grid, float)
    curves = normal_cdf(np.log(grid[None, :] / theta[:, None]) / beta[:, None])
    low, high = np.percentile(curves, q, axis=0)
    t, b = np.percentile(theta, q), np.percentile(beta, q)
    return Band(grid, low, high, (float(t[0]), float(t[1])), (float(b[0]), float(b[1])),
                samples, len(fits), confidence)
