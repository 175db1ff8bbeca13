"""Host-side (numpy) views of the model: parameter sets, matrices, modal analysis and the damped
frequency response. The matrices come from the FMU's own kernel (``fmu_src/isofmu_kernel.py``), so the
tools and the FMU share one definition of eq. 22.11.
"""

import numpy as np

from isofmu import kernel

PARAMETER_NAMES = tuple(kernel.DEFAULTS)


def parameters(overrides=None, **kwargs):
    """A complete parameter set: Table 22.2 defaults, then ``overrides``/keyword overrides
    (keywords use ``_`` for ``.``: ``equipment_mass=...``)."""
    p = dict(kernel.DEFAULTS)
    p.update(overrides or {})
    for key, value in kwargs.items():
        name = key if key in p else key.replace("_", ".", 1)
        if name not in p:
            raise KeyError(f"unknown parameter {key!r}")
        p[name] = value
    return p


def matrices(p):
    """(M, K, C) as numpy arrays (3x3, or 2x2 for a fixed base; eq. 22.11/22.14)."""
    m, k, c = kernel.matrices(p)
    return np.diag(m), np.array(k, dtype=float), np.array(c, dtype=float)


def natural_frequencies(p):
    """Undamped natural frequencies (rad/s, ascending) from numpy's symmetric eigensolver
    applied to M^-1/2 K M^-1/2 (eq. 22.12)."""
    m, k, _ = matrices(p)
    s = 1.0 / np.sqrt(np.diag(m))
    lam = np.linalg.eigvalsh(k * s[:, None] * s[None, :])
    return np.sqrt(np.clip(lam, 0.0, None))


def modal_table(p):
    """Rows (name, value, unit) of the modal and design quantities the FMU also reports."""
    values = kernel.calculated_parameters(p)
    return [(name, value, unit) for (name, unit, _, _), value in zip(kernel.CALCULATED, values)]


def acceleration_transmissibility(p, omega):
    """Complex a/a_g of the absolute accelerations (e, s[, b]) in damped steady state.

    For a_g = A e^{i w t}: (K - w^2 M + i w C) X = -M r A gives the relative motion, and the
    absolute acceleration is -w^2 X + A. Returns an array of shape (len(omega), n_dof).
    """
    m, k, c = matrices(p)
    r = np.ones(len(m))
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    out = np.empty((len(omega), len(m)), dtype=complex)
    for i, w in enumerate(omega):
        x = np.linalg.solve(k - w * w * m + 1j * w * c, -m @ r)
        out[i] = -w * w * x + 1.0
    return out
