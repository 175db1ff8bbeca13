"""Fragility fits (isofmu.analysis.fragility, Baker 2015) against scipy's own estimators: the
IDA closed form against scipy.stats.lognorm.fit (its maximum-likelihood lognormal, which
differs from Baker's eq. 4 only by the n - 1), the multiple-stripe maximum likelihood against
scipy.optimize.minimize of Baker's eq. 11, and synthetic capacities drawn from a known lognormal
recovered within their sampling error; the bootstrap band against the sampling error of
ln theta."""

import math

import numpy as np
import pytest
from scipy import optimize, stats

from isofmu.analysis import fragility

THETA, BETA = 0.45, 0.35  # g, of ln IM: the synthetic equipment's capacity


def test_ida_closed_form_is_the_lognormal_of_scipy_with_n_minus_1():
    rng = np.random.default_rng(5)
    im = THETA * np.exp(BETA * rng.standard_normal(30))
    fit = fragility.ida_fit(im)
    shape, loc, scale = stats.lognorm.fit(im, floc=0.0)
    assert loc == 0.0
    assert fit.median == pytest.approx(scale, rel=1e-9)
    # scipy's shape is the maximum-likelihood sigma (n); Baker 2015 eq. 4 divides by n - 1
    assert fit.dispersion == pytest.approx(shape * math.sqrt(30 / 29), rel=1e-7)
    assert fit.records == 30 and fit.method == "ida"


def test_ida_fit_needs_two_distinct_intensities():
    assert fragility.ida_fit([0.3]) is None
    assert fragility.ida_fit([0.3, 0.3]) is None


def stripes_of(capacities, levels):
    """Counts of records whose capacity is at or below each stripe (they exceed there)."""
    n = np.full(len(levels), len(capacities))
    z = np.array([int(np.sum(capacities <= x)) for x in levels])
    return n, z


def scipy_msa(levels, n, z, start):
    """Baker 2015 eq. 11 maximised by scipy (Nelder-Mead on ln theta, ln beta)."""
    def nll(v):
        p = stats.norm.cdf(np.log(levels / math.exp(v[0])) / math.exp(v[1]))
        p = np.clip(p, 1e-300, 1 - 1e-16)
        return -np.sum(stats.binom.logpmf(z, n, p))
    res = optimize.minimize(nll, [math.log(start[0]), math.log(start[1])],
                            method="Nelder-Mead",
                            options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 20000})
    assert res.success
    return math.exp(res.x[0]), math.exp(res.x[1])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_msa_maximum_likelihood_equals_scipys_optimiser(seed):
    rng = np.random.default_rng(seed)
    levels = np.linspace(0.05, 1.0, 20)
    capacities = THETA * np.exp(BETA * rng.standard_normal(40))
    n, z = stripes_of(capacities, levels)
    fit = fragility.msa_fit(levels, n, z)
    theta, beta = scipy_msa(levels, n, z, (0.3, 0.5))
    assert fit.median == pytest.approx(theta, rel=1e-6)
    assert fit.dispersion == pytest.approx(beta, rel=1e-6)
    assert fit.method == "msa" and fit.records == 40
    # the maximum: no neighbour has a higher likelihood (eq. 11 as the module writes it)
    best = fragility.log_likelihood(levels, n, z, fit.median, fit.dispersion)
    for dt, db in [(1.001, 1), (0.999, 1), (1, 1.001), (1, 0.999)]:
        assert fragility.log_likelihood(levels, n, z, fit.median * dt,
                                        fit.dispersion * db) < best


def test_msa_with_uneven_stripes_and_counts_equals_scipy():
    """Stripes with different record counts (a stripe short of records)."""
    levels = np.array([0.1, 0.2, 0.3, 0.45, 0.6, 0.9])
    n = np.array([10, 12, 9, 15, 10, 7])
    z = np.array([0, 1, 2, 7, 6, 6])
    fit = fragility.msa_fit(levels, n, z)
    theta, beta = scipy_msa(levels, n, z, (0.4, 0.4))
    assert fit.median == pytest.approx(theta, rel=1e-6)
    assert fit.dispersion == pytest.approx(beta, rel=1e-6)


def test_separated_stripes_have_no_maximum():
    levels = np.array([0.1, 0.2, 0.3, 0.4])
    n = np.array([7, 7, 7, 7])
    assert fragility.msa_fit(levels, n, np.array([0, 0, 7, 7])) is None
    assert fragility.msa_fit(levels, n, np.array([0, 0, 3, 7])) is None  # quasi: 0.2 | 0.3
    assert fragility.msa_fit(levels, n, np.zeros(4, int)) is None
    assert fragility.msa_fit(levels, n, n) is None
    assert fragility.msa_fit(levels, n, np.array([0, 1, 3, 7])) is not None


def test_a_known_lognormal_is_recovered_within_its_sampling_error():
    """Capacities drawn from LN(theta, beta): the IDA closed form and the stripes' maximum
    likelihood both recover theta within 3 standard errors of ln theta (beta / sqrt(n)) and
    beta within 3 of its own (beta / sqrt(2 (n - 1)))."""
    n = 400
    rng = np.random.default_rng(2015)
    capacities = THETA * np.exp(BETA * rng.standard_normal(n))
    levels = np.geomspace(0.05, 2.0, 30)
    fits = [fragility.ida_fit(capacities),
            fragility.msa_fit(levels, *stripes_of(capacities, levels))]
    for fit in fits:
        assert abs(math.log(fit.median / THETA)) < 3 * BETA / math.sqrt(n), fit
        assert abs(fit.dispersion - BETA) < 3 * BETA / math.sqrt(2 * (n - 1)) + 0.01, fit


def test_bootstrap_band_matches_the_sampling_error_and_covers_the_fit():
    n = 60
    rng = np.random.default_rng(7)
    capacities = THETA * np.exp(BETA * rng.standard_normal(n))
    fit = fragility.ida_fit(capacities)
    grid = np.geomspace(0.05, 2.0, 50)
    band = fragility.bootstrap(lambda idx: fragility.ida_fit(capacities[idx]), n, grid,
                               samples=2000, seed=3, confidence=0.90)
    assert band.fitted == band.samples == 2000
    # the 90 % interval of theta: about +-1.645 beta / sqrt(n) in ln theta (within 25 %)
    width = math.log(band.median[1] / band.median[0])
    assert width == pytest.approx(2 * 1.645 * fit.dispersion / math.sqrt(n), rel=0.25)
    assert band.median[0] < fit.median < band.median[1]
    p = fragility.probability(fit, grid)
    inside = (band.low <= p + 1e-12) & (p <= band.high + 1e-12)
    assert inside.mean() > 0.95
    again = fragility.bootstrap(lambda idx: fragility.ida_fit(capacities[idx]), n, grid,
                                samples=2000, seed=3, confidence=0.90)
    assert again.median == band.median  # seeded: the same band


def test_normal_cdf_equals_scipy():
    x = np.linspace(-12, 12, 97)
    np.testing.assert_allclose(fragility.normal_cdf(x), stats.norm.cdf(x), rtol=1e-13,
                               atol=0)


def test_many_stripe_fits_at_once_equal_each_fit_alone_and_the_bootstrap_is_the_same():
    """msa_fits (every bootstrap draw's Newton at once) against msa_fit row by row, and the
    batched bootstrap against the draw-by-draw one (the same seeded draws)."""
    rng = np.random.default_rng(11)
    levels = np.linspace(0.05, 1.0, 20)
    capacities = THETA * np.exp(BETA * rng.standard_normal(9))
    exceed = capacities[:, None] <= levels[None, :]
    draws = rng.integers(0, 9, size=(200, 9))
    counts = exceed[draws].sum(axis=1)
    together = fragility.msa_fits(levels, 9, counts, records=9)
    alone = [fragility.msa_fit(levels, np.full(20, 9), c, records=9) for c in counts]
    assert sum(f is None for f in alone) < 200
    for a, b in zip(together, alone):
        assert (a is None) == (b is None)
        if a is not None:
            assert a.median == pytest.approx(b.median, rel=1e-10)
            assert a.dispersion == pytest.approx(b.dispersion, rel=1e-10)
    grid = np.geomspace(0.05, 2.0, 30)
    one = fragility.bootstrap(lambda idx: fragility.msa_fit(levels, np.full(20, 9),
                                                            exceed[idx].sum(axis=0)),
                              9, grid, samples=300, seed=4)
    many = fragility.bootstrap(lambda d: fragility.msa_fits(levels, 9, exceed[d].sum(axis=1)),
                               9, grid, samples=300, seed=4, batch=True)
    assert one.fitted == many.fitted
    np.testing.assert_allclose(many.median, one.median, rtol=1e-10)
    np.testing.assert_allclose(many.low, one.low, rtol=1e-9, atol=1e-12)


def test_many_closed_forms_at_once_equal_each_alone():
    rng = np.random.default_rng(12)
    draws = THETA * np.exp(BETA * rng.standard_normal((50, 7)))
    draws[3] = 0.3  # all equal: no dispersion, no fit
    for row, fit in zip(draws, fragility.ida_fits(draws)):
        alone = fragility.ida_fit(row)
        assert (fit is None) == (alone is None)
        if fit is not None:
            assert fit.median == pytest.approx(alone.median, rel=1e-13)
            assert fit.dispersion == pytest.approx(alone.dispersion, rel=1e-12)
