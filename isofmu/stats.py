"""Statistics of output signals that scenario results and ``[[expect]]`` bounds are made of."""

import math

import numpy as np


def peak(t, y):
    """(max |y|, the time of it); the first time if the maximum repeats."""
    i = int(np.argmax(np.abs(y)))
    return float(abs(y[i])), float(t[i])


def fitted_amplitude(t, y, omega):
    """Amplitude of the best-fitting sinusoid (plus offset) of frequency omega."""
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(math.hypot(coef[0], coef[1]))
