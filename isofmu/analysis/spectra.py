"""Elastic response spectra of an acceleration history: the ground's, and the floor (in-structure)
spectra of the base mat, the superstructure and the equipment.

The oscillator u'' + 2 zeta w u' + w^2 u = -a(t) is integrated by its exact discrete map for
an input linear between samples (the same first-order hold as the FMU, model.md "Input between
samples"; Nigam and Jennings 1969 give the same coefficients in closed form): over a step h,
[u; v]_{n+1} = E_zz [u; v]_n + E_za a_n + E_zr (a_{n+1} - a_n)/h with E the exponential of the
state matrix augmented by the input and its slope. E is the exponential of w h B with B free
of w (``maps``: the state scaled by w, a balancing), by scaling and squaring in numpy for every
period at once. The recursion runs in numpy over the samples, every period and series at once
(``_peaks``; a record longer than LOOP_MAX_SAMPLES goes through scipy.signal.lfilter instead, as
the map's second-order filter, since its second of import pays there). No discretisation
error: the spectrum of the interpolated record, read at the samples (a peak between samples is
not looked for, as in every spectrum code that works on the record's samples). Without scipy a
command's spectra cost tens of milliseconds, not the 1.7 s of importing scipy.signal.

PSa = w^2 Sd and PSv = w Sd (pseudo-acceleration, pseudo-velocity), Sd = max |u|.
"""

from dataclasses import dataclass

import numpy as np

#: 200 periods log-spaced from 0.01 s to 10 s (the issue's and most codes' range)
DEFAULT_PERIODS = (0.01, 10.0, 200)
DEFAULT_DAMPING = (0.05,)
#: ASCE 4 peak broadening of floor spectra: +-15 % of the period
BROADENING = 0.15
#: the periods a spectrum may ask for (s): 1 us (1 MHz, above any shock spectrum's range) to
#: 1e6 s (11.6 days, longer than any record). Beyond them a spectrum says nothing new (PSa is
#: the PGA below, Sd the record's ground displacement above, to many digits), and w^2 leaves
#: double precision below 1e-154 s (nan before: issue 20)
PERIOD_LIMITS = (1e-6, 1e6)
#: at most this many periods (each is one filter pass over every series)
MAX_PERIODS = 10_000


def period_problem(period):
    """Why ``period`` (s) is no spectrum period (outside PERIOD_LIMITS), or None."""
    low, high = PERIOD_LIMITS
    if low <= period <= high:
        return None
    return (f"must be between {low:g} and {high:g} s (beyond them a spectrum is the PGA, or the "
            "ground displacement, to many digits)")


@dataclass
class Spectra:
    """Spectra of one or more series: ``sd[..., d, p]`` for damping ``dampings[d]`` and period
    ``periods[p]``; the leading axes are those of the series given (none for one series)."""
    periods: np.ndarray
    dampings: np.ndarray
    sd: np.ndarray

    @property
    def omega(self):
        return 2.0 * np.pi / self.periods

    @property
    def psv(self):
        return self.sd * self.omega

    @property
    def psa(self):
        return self.sd * self.omega ** 2


def default_periods(lo=DEFAULT_PERIODS[0], hi=DEFAULT_PERIODS[1], count=DEFAULT_PERIODS[2]):
    return np.geomspace(lo, hi, count)


#: the Taylor degree of ``maps``' exponential at norm <= 1/2 (truncation below 1e-22)
TAYLOR = 18
#: records longer than this many samples are filtered by scipy.signal.lfilter (compiled): the
#: numpy recursion costs ~20-50 us a sample, the import of scipy.signal ~1.7 s once
LOOP_MAX_SAMPLES = 50_000


def maps(periods, damping, h):
    """exp(A h), shape (periods, 4, 4), of the state matrix A of [u, v, a, a'] (u'' + 2 zeta
    w u' + w^2 u = -a, a linear over the step). With D = diag(1, w, w^2, w^3),
    D^-1 A D = w B and B = [[0, 1, 0, 0], [-1, -2 zeta, -1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
    does not depend on w, so exp(A h) = D exp(w h B) D^-1 with exp(w h B) by scaling (1-norm
    <= 1/2) and squaring with a Taylor core, all periods of one scaling at once."""
    w = 2.0 * np.pi / np.asarray(periods, dtype=float)
    wh = w * h
    b = np.zeros((len(w), 4, 4))
    b[:, 0, 1] = b[:, 2, 3] = wh
    b[:, 1, 0] = b[:, 1, 2] = -wh
    b[:, 1, 1] = -2.0 * damping * wh
    norm = (1.0 + 2.0 * damping) * wh  # the largest column sum of |w h B|
    with np.errstate(divide="ignore"):
        s = np.where(norm > 0.5, np.ceil(np.log2(norm / 0.5)), 0.0).astype(int)
    e = np.empty_like(b)
    for k in np.unique(s):
        sel = s == k
        x = b[sel] * 0.5 ** k
        m = np.broadcast_to(np.eye(4), x.shape).copy()
        term = m.copy()
        for j in range(1, TAYLOR + 1):
            term = term @ x / j
            m += term
        for _ in range(k):
            m = m @ m
        e[sel] = m
    d = np.stack([np.ones_like(w), w, w * w, w ** 3], axis=1)
    return e * d[:, :, None] / d[:, None, :]


def _peaks(accel, e, h):
    """max |u| of every series (rows of accel) and period (e: ``maps``) from rest at the first
    sample: z_{k+1} = E_zz z_k + E_za a_k + E_zr (a_{k+1} - a_k)/h, in numpy over the
    samples, every oscillator at once."""
    p00, p01, p10, p11 = e[:, 0, 0], e[:, 0, 1], e[:, 1, 0], e[:, 1, 1]
    e02, e03, e12, e13 = e[:, 0, 2], e[:, 0, 3], e[:, 1, 2], e[:, 1, 3]
    a = accel[:, :, None]
    r = (np.diff(accel, axis=-1) / h)[:, :, None]
    u = np.zeros((len(accel), len(e)))
    v, peak, scratch = np.zeros_like(u), np.zeros_like(u), np.empty_like(u)
    for k in range(accel.shape[1] - 1):
        ak, rk = a[:, k], r[:, k]
        new = p00 * u
        new += p01 * v
        new += e02 * ak
        new += e03 * rk
        v *= p11
        v += p10 * u
        v += e12 * ak
        v += e13 * rk
        u = new
        np.maximum(peak, np.abs(u, out=scratch), out=peak)
    return peak


def sdof_filters(periods, damping, h):
    """(num, den, zi), one row per period, of the filters a_n -> u_n for step h (the map of
    ``maps`` as scipy.signal.lfilter's filter, for long records).

    With z_{n+1} = P z_n + q0 a_n + q1 a_{n+1} (q0 = E_za - E_zr/h, q1 = E_zr/h) the
    displacement obeys den(z) u = num(z) a, den = det(zI - P) and
    num = e1' adj(zI - P) (q0 + q1 z), both of degree 2. ``zi`` is the filter state (scipy's
    transposed direct form), per unit a_0, for filtering a_1, a_2, ... after a start at rest at
    the first sample (u_0 = 0): the past is a_0 = 1, a_{-1} = 0, u_0 = 0 and the virtual
    u_{-1} of z_{-1} = -P^-1 q1, from which the recursion lands on z_0 = 0."""
    e = maps(periods, damping, h)
    p00, p01, p10, p11 = e[:, 0, 0], e[:, 0, 1], e[:, 1, 0], e[:, 1, 1]
    q1 = e[:, :2, 3] / h
    q0 = e[:, :2, 2] - q1
    # e1' adj(zI - P) = [z - p11, p01], times (q0 + q1 z); highest power of z first
    num = np.stack([q1[:, 0],
                    q0[:, 0] - p11 * q1[:, 0] + p01 * q1[:, 1],
                    -p11 * q0[:, 0] + p01 * q0[:, 1]], axis=1)
    det = p00 * p11 - p01 * p10
    den = np.stack([np.ones_like(w), -(p00 + p11), det], axis=1)
    # det u_before = -(adj(P) q1)_0: no division by det = exp(-2 zeta w h), which underflows to
    # 0 for a damped oscillator much stiffer than the step (nan before: issue 20)
    zi = np.stack([num[:, 1] + (p11 * q1[:, 0] - p01 * q1[:, 1]), num[:, 2]], axis=1)
    return num, den, zi


def response_spectra(accel, h, periods=None, dampings=DEFAULT_DAMPING):
    """Displacement spectra of ``accel`` (m/s2, samples h apart along the last axis; any
    leading axes are more series of the same length), each oscillator at rest at the first
    sample."""
    accel = np.asarray(accel, dtype=float)
    periods = default_periods() if periods is None else np.asarray(periods, dtype=float)
    dampings = np.atleast_1d(np.asarray(dampings, dtype=float))
    rows = accel.reshape(-1, accel.shape[-1])
    sd = np.empty((len(rows), len(dampings), len(periods)))
    for d, zeta in enumerate(dampings):
        if rows.shape[1] <= LOOP_MAX_SAMPLES:
            sd[:, d] = _peaks(rows, maps(periods, zeta, h), h)
            continue
        from scipy.signal import lfilter  # compiled; its import pays only for long records
        first, rest = rows[:, :1], rows[:, 1:]
        for i, (num, den, zi) in enumerate(zip(*sdof_filters(periods, zeta, h))):
            u, _ = lfilter(num, den, rest, axis=-1, zi=first * zi)
            sd[:, d, i] = np.max(np.abs(u), axis=-1, initial=0.0)
    return Spectra(periods, dampings, sd.reshape(accel.shape[:-1] + sd.shape[1:]))


def demand_at(spectra, period, broadening=BROADENING):
    """PSa at ``period`` from the spectrum broadened by +-``broadening`` (ASCE 4 practice for
    floor spectra: the uncertainty of the structure's frequencies): the largest ordinate of
    ``spectra`` between (1 - b) T and (1 + b) T, per damping (and any leading axes)."""
    keep = (spectra.periods >= (1 - broadening) * period) & \
           (spectra.periods <= (1 + broadening) * period)
    return spectra.psa[..., keep].max(axis=-1)
