"""Ground motions as the FMU sees them: synthetic motions (harmonic, sine sweep, white noise,
Kanai-Tajimi) as ``Record``s, and any record's value at the communication points.

All accelerations are in m/s2, frequencies in rad/s, times in s. Random motions are seeded and
reproducible (numpy's PCG64 generator).
"""

import math

import numpy as np

from ..fmu import kernel, sampler
from .records import Record


def _grid(duration, dt):
    n = int(round(duration / dt))
    return np.arange(n + 1) * dt


def ramp_envelope(t, ramp):
    """Raised-cosine ramp from 0 to 1 over the first ``ramp`` seconds (1 if ramp <= 0)."""
    if ramp <= 0:
        return np.ones_like(t)
    return np.where(t < ramp, 0.5 * (1.0 - np.cos(np.pi * np.clip(t / ramp, 0, 1))), 1.0)


def harmonic(amplitude, frequency, duration, dt, ramp=0.0, phase=0.0):
    """a_g(t) = A sin(w t + phase), optionally ramped in."""
    t = _grid(duration, dt)
    a = amplitude * np.sin(frequency * t + phase) * ramp_envelope(t, ramp)
    return Record(t, a, dt, f"harmonic: {amplitude:g} m/s2 at {frequency:g} rad/s",
                  description="harmonic")


def sine_sweep(amplitude, start_frequency, end_frequency, duration, dt, method="log", ramp=0.0):
    """Constant-amplitude sweep from ``start_frequency`` to ``end_frequency`` (rad/s), with the
    instantaneous frequency changing linearly or exponentially ('log') in time."""
    t = _grid(duration, dt)
    w0, w1 = start_frequency, end_frequency
    if method == "linear":
        phase = w0 * t + 0.5 * (w1 - w0) / duration * t**2
    else:  # exponential sweep: w(t) = w0 (w1/w0)^(t/T)
        k = math.log(w1 / w0) / duration
        phase = w0 * (np.expm1(k * t) / k) if k != 0 else w0 * t
    a = amplitude * np.sin(phase) * ramp_envelope(t, ramp)
    return Record(t, a, dt, f"{method} sine sweep {w0:g}-{w1:g} rad/s, {amplitude:g} m/s2",
                  description="sine_sweep")


def jennings_envelope(t, rise, strong, decay):
    """Jennings-Housner-Tsai envelope: (t/t1)^2 rise, 1 until t2, then exp(-c (t - t2))."""
    t1, t2 = rise, rise + strong
    return np.where(t < t1, (t / t1) ** 2 if t1 > 0 else 1.0,
                    np.where(t <= t2, 1.0, np.exp(-decay * (t - t2))))


def white_noise(rms, duration, dt, seed, envelope=None):
    """Gaussian white noise of standard deviation ``rms`` at every sample (band: 0 to pi/dt)."""
    t = _grid(duration, dt)
    a = np.random.default_rng(seed).normal(0.0, rms, size=len(t))
    if envelope is not None:
        a *= jennings_envelope(t, *envelope)
    return Record(t, a, dt, f"white noise, rms {rms:g} m/s2, seed {seed}",
                  description="white_noise")


def kanai_tajimi(s0, omega_g, zeta_g, duration, dt, seed, envelope=None):
    """Kanai-Tajimi ground acceleration: white noise of two-sided spectral density ``s0``
    (m2/s3 per rad/s) filtered by the soil layer (omega_g, zeta_g):

        x_f'' + 2 zeta_g omega_g x_f' + omega_g^2 x_f = -w(t),   a_g = -(2 zeta_g omega_g x_f'
        + omega_g^2 x_f)

    The filter is integrated exactly for noise held over each sample (variance 2 pi s0 / dt).
    """
    t = _grid(duration, dt)
    w = np.random.default_rng(seed).normal(0.0, math.sqrt(2 * math.pi * s0 / dt), size=len(t))
    if envelope is not None:
        w *= jennings_envelope(t, *envelope)
    a_f = [[0.0, 1.0, 0.0], [-omega_g**2, -2 * zeta_g * omega_g, -1.0], [0.0, 0.0, 0.0]]
    e = np.array(kernel.expm([[x * dt for x in row] for row in a_f]))
    phi, gam = e[:2, :2], e[:2, 2]
    z = np.zeros(2)
    acc = np.empty(len(t))
    for i, wi in enumerate(w):
        acc[i] = -(omega_g**2 * z[0] + 2 * zeta_g * omega_g * z[1])
        z = phi @ z + gam * wi
    return Record(t, acc, dt, f"Kanai-Tajimi, S0 {s0:g} m2/s3, omega_g {omega_g:g} rad/s, "
                  f"zeta_g {zeta_g:g}, seed {seed}", description="kanai_tajimi")


#: how the input varies over a communication step: "linear" (first-order hold: the record's
#: line, sent as ground_acceleration and ground_acceleration_slope) or "zero" (held; the FMU's
#: behaviour for a master that sends no slope)
HOLDS = ("linear", "zero")


def _sampler(record):
    """The record as the one sampler of the project plays it (``isofmu.fmu.sampler``)."""
    if isinstance(record, sampler.Record):
        return record
    return sampler.Record(record.dt, record.accel.tolist(), record.source)


def input_at(record, times):
    """The ground acceleration at communication points, by the one sampler the
    GroundMotionSource FMU plays records with (``isofmu.fmu.sampler``): the sample itself at a
    sample time (to 1e-9 sample intervals, so k * step hits the samples exactly), the linear
    interpolation between samples, 0 after the record's end (the scenario refuses times past
    the end unless it pads with zeros). So ``isofmu run`` and the SSP system feed the structure
    the same numbers, bit for bit."""
    at = _sampler(record).at
    return np.array([at(float(t)) for t in times])


def step_inputs(record, times, hold):
    """The FMU's inputs for the communication steps starting at ``times``: the record's value
    there (zero hold), or rows (value, slope of the record's line over the interval starting
    there) for a first-order hold -- exact when the step is the record's dt or divides it."""
    rec = _sampler(record)
    if hold == "zero":
        return np.array([rec.at(float(t)) for t in times])
    return np.array([(rec.at(float(t)), rec.slope_at(float(t))) for t in times]).reshape(-1, 2)


def resample(record, step):
    """The record at the times k * step up to its end, by the one sampler's linear
    interpolation (the PGA and any sample between the new points can be lost: the caller says
    so)."""
    n = int(math.floor(record.duration / step * (1 + 1e-12))) + 1
    times = np.round(np.arange(n) * step, 12)
    note = (f"resampled from dt = {record.dt!r} s to {step!r} s by linear interpolation "
            f"({len(record.time)} -> {n} samples)")
    return Record(times, input_at(record, times), step, record.source, record.units,
                  record.description, record.scale, record.notes + [note],
                  metadata=dict(record.metadata), warnings=list(record.warnings))
